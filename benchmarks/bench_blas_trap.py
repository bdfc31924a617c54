"""The multi-threaded BLAS trap: the Python fast loop of a large team with the weights'
norms and row sums on the calling thread (``mrms.control._serial``) against the plain
``np.vdot``/``np.dot`` calls it replaced.

Run ``python benchmarks/bench_blas_trap.py [--quick] [--reps N] [--duration S]
[--followers N] [--integrator euler|rk4]``.

OpenBLAS runs ``np.vdot`` of more than 10,000 entries (and ``np.dot(A, x)`` of 9,216
or more) on all its threads; with 64 Panda followers the compact weights of the team
and the leader estimator have 11,375 entries, so the fast loop's gate norm and the
per-joint row sums of (25) cross the limit at every evaluation. The script builds the
same experiment (``n`` Panda followers on a seeded random tree, the high-DOF recipe of
``bench_sim.py``, neuro law, ``mode="fast"``, ``compiled=False``) twice per repetition,
interleaved: once with ``mrms.control._serial.ENABLED = False`` (the helpers hand back
the plain BLAS calls: the old code path) and once as shipped, and prints the median wall
and CPU time of each and the median of the ratios old / new taken within each
repetition (a load change between repetitions cancels out). It also prints the largest
difference of the two runs' positions and weight norms (0 expected: the helpers give
the same bits as the BLAS calls on one thread; the old ``np.vdot`` over 10,000 entries
sums one part per thread, see ``mrms/control/_serial.py``) and the load average.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sim import panda_team  # noqa: E402

from mrms.control import _serial  # noqa: E402
from mrms.scenarios.build import build_simulator  # noqa: E402


def _run(followers: int, duration: float, integrator: str, serial: bool
         ) -> tuple[float, float, Any, Any]:
    exp = panda_team(followers).with_overrides(
        [f"sim.duration={duration}", f"sim.integrator={integrator}"])
    sim = build_simulator(exp, progress=False)
    sim.mode, sim.compiled = "fast", False
    _serial.ENABLED = serial          # read when the kernels bind their arrays (in run)
    try:
        w0, c0 = time.perf_counter(), time.process_time()
        res = sim.run()
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    finally:
        _serial.ENABLED = True
    if sim.engine != "python":
        raise SystemExit(f"expected the Python fast loop, ran {sim.engine!r}")
    return wall, cpu, sim, res


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not on every platform
        return "?"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.1 s runs, 3 repetitions")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--duration", type=float, default=0.3, help="simulated time [s]")
    ap.add_argument("--followers", type=int, default=64)
    ap.add_argument("--integrator", choices=("euler", "rk4"), default="euler")
    args = ap.parse_args(argv)
    reps, duration = (3, 0.1) if args.quick else (args.reps, args.duration)
    n = args.followers
    print(f"# bench_blas_trap.py: panda x{n} (random tree), neuro law, {args.integrator}, "
          f"Python fast loop (compiled=False), {reps} repetitions of {duration:g} s "
          f"(dt 1 ms), interleaved; python {platform.python_version()} on "
          f"{platform.machine()}, {os.cpu_count()} CPUs, OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}")
    print(f"# load average at start: {_load()}")
    _run(n, 0.01, args.integrator, True)                 # warm-up (imports, caches)
    _run(n, 0.01, args.integrator, False)
    rows: dict[str, list[float]] = {k: [] for k in
                                    ("old_wall", "new_wall", "old_cpu", "new_cpu",
                                     "ratio_wall", "ratio_cpu")}
    diff, path = 0.0, ""
    for _ in range(reps):
        ow, oc, _sim, old = _run(n, duration, args.integrator, False)
        nw, nc, sim, new = _run(n, duration, args.integrator, True)
        for key, value in (("old_wall", ow), ("new_wall", nw), ("old_cpu", oc),
                           ("new_cpu", nc), ("ratio_wall", ow / nw), ("ratio_cpu", oc / nc)):
            rows[key].append(value)
        diff = max(diff, float(np.max(np.abs(old.q - new.q))),
                   float(np.max(np.abs(old.theta_f_norm - new.theta_f_norm))),
                   float(np.max(np.abs(old.theta_l_norm - new.theta_l_norm))))
        path = f"{sim.engine} ({sim.path.get('kernel')}, {sim.path.get('integrator')})"
    med = {k: statistics.median(v) for k, v in rows.items()}
    print("| loop (kernel, integrator) | BLAS calls: wall s | CPU s | _serial: wall s | CPU s "
          "| old / new wall (min-max) | old / new CPU (min-max) |")
    print("|---|---|---|---|---|---|---|")
    print(f"| {path} | {med['old_wall']:.2f} | {med['old_cpu']:.2f} | {med['new_wall']:.2f} | "
          f"{med['new_cpu']:.2f} | {med['ratio_wall']:.2f} ({min(rows['ratio_wall']):.2f}-"
          f"{max(rows['ratio_wall']):.2f}) | {med['ratio_cpu']:.2f} "
          f"({min(rows['ratio_cpu']):.2f}-{max(rows['ratio_cpu']):.2f}) |")
    print(f"# load average at end: {_load()}")
    print(f"# largest difference of q / weight norms between the two runs: {diff:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
