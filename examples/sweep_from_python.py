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
DIR/sweep_from_python.png.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

import mrms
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

    # 3. the table as columns (pandas.read_csv(out / "local.csv") gives a DataFrame)
    _, rows = read_table(out / "local.csv")
    metric = "sync_error_rms_window"
    table = {k: np.array([float(r[metric]) for r in rows if float(r["controller.kp"]) == k])
             for k in kp.values}
    print(f"{'controller.kp':>14} {'runs':>5} {'mean ' + metric:>30} {'min':>9} {'max':>9}")
    for k, vals in table.items():
        print(f"{k:>14g} {vals.size:>5} {vals.mean():>30.4g} {vals.min():>9.4g} {vals.max():>9.4g}")

    # 4. the sweep plot: every run as a dot, the mean over seeds as a line
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for k, vals in table.items():
        ax.semilogy(np.full(vals.size, k), vals, "o", color="0.6", ms=4)
    ax.semilogy(list(table), [v.mean() for v in table.values()], "-", lw=2, label="mean over seeds")
    ax.set(xlabel="controller.kp", ylabel="RMS ‖𝔼‖, second half")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "sweep_from_python.png", dpi=110)
    print(f"wrote {out / 'local.csv'} and {out / 'sweep_from_python.png'}")


if __name__ == "__main__":
    main()
