"""Run a :class:`~mrms.sweep.grid.Sweep` into a CSV table, resumable."""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mrms.sweep.executors import Executor, LocalExecutor
from mrms.sweep.grid import Sweep
from mrms.sweep.table import SweepTable, metric_names

__all__ = ["SweepSummary", "has_network", "run_sweep", "sweep_columns", "sweep_plan"]

log = logging.getLogger(__name__)

_SAVED = "sweep's saved runs"
_SAVED_MARKERS = ("point-*",)


@dataclass(frozen=True)
class SweepSummary:
    """What a finished :func:`run_sweep` left in its table.

    Attributes:
        path: The CSV file.
        n_runs: Runs in the sweep.
        n_resumed: Runs already in the table before this call (``resume``).
        counts: Rows per status (``ok``, ``diverged``, ``error``), all rows.
        first_error: ``"point P (key=value, ..., seed S): reason"`` of the
            lowest-numbered row with status ``error``; ``""`` if none.
    """

    path: Path
    n_runs: int
    n_resumed: int
    counts: dict[str, int] = field(default_factory=dict)
    first_error: str = ""

    @property
    def n_failed(self) -> int:
        """Rows with status ``error`` (diverged runs are results, not failures)."""
        return self.counts.get("error", 0)


def has_network(sweep: Sweep) -> bool:
    """True when the sweep's runs may have a network: the base experiment has a
    ``[network]`` table or a grid axis sets a ``network`` key."""
    return bool(sweep.base.network) or any(k == "network" or k.startswith("network.")
                                           for k in sweep.keys)


def sweep_columns(sweep: Sweep) -> list[str]:
    """The table's columns (see :mod:`mrms.sweep.table`); with a network
    (:func:`has_network`) the ``net_*`` summary columns follow the metrics
    (:func:`mrms.results.network.network_columns`)."""
    from mrms.results.network import network_columns

    net = list(network_columns()) if has_network(sweep) else []
    return ["point", "replica", *sweep.keys, "seed", "initial_seed", "status", "synchronized",
            *metric_names(), *net, "error", "wall_time_s"]


def sweep_plan(sweep: Sweep) -> dict[str, Any]:
    """JSON description of the sweep, kept beside the table to guard ``--resume``."""
    return {
        "version": 1,
        "experiment": sweep.base.to_dict(),
        "grid": [[a.key, list(a.values)] for a in sweep.axes],
        "seeds": sweep.seeds,
        "base_seed": sweep.base_seed,
        "independent_seeds": sweep.independent_seeds,
        "columns": sweep_columns(sweep),
    }


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    *,
    executor: Executor | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool | None = None,
    save_dir: str | Path | None = None,
    inputs: Sequence[str | Path] = (),
) -> SweepSummary:
    """Run every point of ``sweep`` not yet in ``out``, appending one row per run.

    Every grid point is validated first (:meth:`Sweep.check`): a bad key or
    value raises before any run. Rows are appended and fsynced as runs
    finish; when all are done the table is rewritten sorted by ``point``.
    An interrupted sweep (Ctrl-C, ``kill -9``, a power cut) continues with
    ``resume=True``: only the missing points run, and the final table equals
    an uninterrupted one's (``wall_time_s`` aside).

    Args:
        sweep: What to run.
        out: The CSV file.
        executor: :class:`~mrms.sweep.executors.LocalExecutor` (default) or
            :class:`~mrms.sweep.executors.DaskExecutor`.
        resume: Continue an existing table of the same sweep.
        overwrite: Replace an existing table (and the runs saved under
            ``save_dir`` by an earlier sweep: the old outputs go).
        progress: Progress bar on stderr (None: only on a terminal).
        save_dir: Also save each run's result to ``save_dir/point-NNNNNN``
            (each folder written as one unit). A ``save_dir`` holding runs
            of an earlier sweep needs ``resume`` or ``overwrite``.
        inputs: Files the sweep reads (its experiment file): never written over.

    Returns:
        A :class:`SweepSummary`.

    Raises:
        ConfigError: Invalid grid, or a table that exists (without
            ``resume``/``overwrite``) or belongs to another sweep.
        OutputError: ``out`` or ``save_dir`` is not a regular file / folder,
            is an input, or ``save_dir`` holds earlier runs (no ``resume`` or
            ``overwrite``).
    """
    from tqdm import tqdm

    from mrms.results._outputs import check_output_dir, check_output_file, remove_output_dir

    sweep.check()
    out = Path(out)
    check_output_file(out, overwrite=overwrite, exists_ok=True, inputs=inputs)
    saved_inputs = [out, *inputs]
    if save_dir is not None:  # refused before anything is written
        check_output_dir(save_dir, overwrite=overwrite or resume, markers=_SAVED_MARKERS,
                         inputs=saved_inputs, option="--save-results", what=_SAVED)
    columns = sweep_columns(sweep)
    table = SweepTable.open(out, columns, sweep_plan(sweep), sweep.n_runs, resume=resume,
                            overwrite=overwrite)
    if save_dir is not None and overwrite and not resume:  # the old outputs go
        remove_output_dir(save_dir, markers=_SAVED_MARKERS, inputs=saved_inputs,
                          option="--save-results", what=_SAVED)
    n_resumed = len(table.done)
    todo = {r.point: r for r in sweep.points() if r.point not in table.done}
    payloads = [{"point": r.point, "experiment": sweep.experiment(r).to_dict(),
                 "save_dir": str(Path(save_dir) / f"point-{r.point:06d}") if save_dir else None}
                for r in todo.values()]
    counts = Counter(row["status"] for row in table.done.values())
    if n_resumed:
        log.info("%s: %d of %d runs already done; running %d", out, n_resumed, sweep.n_runs,
                 len(todo))
    executor = executor or LocalExecutor()
    bar = tqdm(total=sweep.n_runs, initial=n_resumed, unit="run", desc="sweep",
               disable=None if progress is None else not progress, dynamic_ncols=True)
    try:
        for outcome in executor.run(payloads):
            run = todo[outcome["point"]]
            row: dict[str, Any] = {"point": run.point, "replica": run.replica, **run.params,
                                   "seed": run.seed, "initial_seed": run.initial_seed,
                                   "status": outcome["status"],
                                   "synchronized": outcome.get("synchronized"),
                                   **outcome["metrics"],
                                   **outcome.get("network", {}),
                                   "error": outcome["error"],
                                   "wall_time_s": outcome["wall_time_s"]}
            table.append(row)
            counts[outcome["status"]] += 1
            bar.update(1)
            bar.set_postfix({k: counts[k] for k in ("ok", "diverged", "error") if counts[k]},
                            refresh=False)
        table.finish()
        first_error = _first_error(table.done, sweep.keys)
    except KeyboardInterrupt:
        log.warning("interrupted: %d of %d runs are in %s; rerun the same command with "
                    "--resume to finish", len(table.done), sweep.n_runs, out)
        raise
    finally:
        bar.close()
        table.close()
    return SweepSummary(out, sweep.n_runs, n_resumed, dict(counts), first_error)


def _first_error(rows: dict[int, dict[str, str]], keys: tuple[str, ...]) -> str:
    """The lowest-numbered ``error`` row as ``point P (k=v, ..., seed S): reason``."""
    failed = sorted(p for p, row in rows.items() if row.get("status") == "error")
    if not failed:
        return ""
    row = rows[failed[0]]
    where = ", ".join([*(f"{k}={row.get(k, '')}" for k in keys), f"seed {row.get('seed', '')}"])
    return f"point {failed[0]} ({where}): {row.get('error') or 'no reason recorded'}"
