"""Parameter sweeps: grids x seed replicas, run locally or on Dask, into a resumable CSV.

>>> from mrms.scenarios import get_scenario
>>> from mrms.sweep import Sweep, parse_grid, run_sweep
>>> sweep = Sweep(get_scenario("paper-case1"),
...               (parse_grid("controller.kp=1:3:1"), parse_grid("controller.kv=5,10")),
...               seeds=3)
>>> sweep.n_runs
18
>>> run_sweep(sweep, "results.csv", resume=True)  # doctest: +SKIP

See :mod:`mrms.sweep.grid` (syntax, seeds), :mod:`mrms.sweep.table`
(columns, crash safety) and :mod:`mrms.sweep.executors` (local pool, Dask).
"""

from mrms.sweep.executors import DaskExecutor, LocalExecutor
from mrms.sweep.grid import GridAxis, Sweep, SweepPoint, parse_grid
from mrms.sweep.runner import run_point
from mrms.sweep.sweep import SweepSummary, run_sweep, sweep_columns
from mrms.sweep.table import STATUSES, metric_names, read_table

__all__ = [
    "STATUSES",
    "DaskExecutor",
    "GridAxis",
    "LocalExecutor",
    "Sweep",
    "SweepPoint",
    "SweepSummary",
    "metric_names",
    "parse_grid",
    "read_table",
    "run_point",
    "run_sweep",
    "sweep_columns",
]
