"""A gain sweep over seeds from Python: on a local process pool, then on Dask.

The paper's Case 1 with the position gain kp swept over a few values, each
value run on several seed replicas (different initial displacements; replica r
gets the same seeds at every kp, so gains are compared on the same draws). The
same sweep runs twice, on a local pool and on a Dask ``LocalCluster`` (the code
for a real cluster is the same with ``Client("tcp://scheduler:8786")``); both
tables hold the same numbers. ``mrms sweep`` does the same from the shell.

    python examples/sweep_from_python.py [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``): 2 gains x 2 seeds of 1 s runs instead
of 4 gains x 4 seeds of 10 s. Dask is the optional extra ``pip install 'mrms[cluster]'``;
without it the Dask half is skipped. Writes DIR/local.csv, DIR/dask.csv and
DIR/plots/ (the sweep plot and its table).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import mrms
from mrms.analysis.sweep_plots import plot_sweep
from mrms.sweep import DaskExecutor, LocalExecutor, Sweep, parse_grid, read_table, run_sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="output folder (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="a 2 x 2 grid of 1 s runs")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    out = Path(args.out or os.environ.get("MRMS_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="sweep-"))
    out.mkdir(parents=True, exist_ok=True)

    # the base experiment, the swept axis (the same syntax as `mrms sweep --grid`) and seeds
    base = mrms.get_scenario("paper-case1").with_overrides([f"sim.duration={1 if quick else 10}"])
    kp = parse_grid("controller.kp=1,4" if quick else "controller.kp=1:4:1")
    sweep = Sweep(base, (kp,), seeds=2 if quick else 4)
    print(f"{sweep.n_runs} runs: controller.kp in {list(kp.values)}, {sweep.n_replicas} seeds each")

    # 1. a local process pool (one row per run appended to the CSV as runs finish)
    summary = run_sweep(sweep, out / "local.csv", executor=LocalExecutor(workers=2),
                        overwrite=True, progress=False)
    print(f"local pool: {summary.counts}")

    # 2. the same sweep on Dask
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        print("dask[distributed] is not installed: Dask part skipped")
    else:
        with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                          dashboard_address=":0") as cluster, Client(cluster) as client:
            summary = run_sweep(sweep, out / "dask.csv", executor=DaskExecutor(client=client),
                                overwrite=True, progress=False)
        print(f"dask: {summary.counts}")

    # 3. one row per run: read_table gives the columns and the rows as text (or load the
    #    CSV with pandas.read_csv for a DataFrame)
    columns, rows = read_table(out / "local.csv")
    print(f"{len(rows)} rows; columns: {', '.join(columns[:7])}, ...")

    # 4. the sweep plot and its table, as `mrms plot DIR/local.csv` draws them: each run a
    #    dot, the mean over seeds a line, its 95 % confidence interval a band
    plot_sweep(out / "local.csv", out / "plots")
    table = (out / "plots" / "sweep_sync_error_rms_window.md").read_text(encoding="utf-8")
    print(table[table.index("|"):])
    print(f"wrote {out / 'local.csv'} and {out / 'plots'}")

if __name__ == "__main__":
    main()
