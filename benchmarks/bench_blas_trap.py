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
and CPU time of each run's loop (from its first recorded sample to its end: without the
set-up, which the two share) and the median of the ratios old / new taken within each
repetition (a load change between repetitions cancels out; ``_interleave.py``). It also
prints the largest difference of the last two runs' positions and weight norms (0
expected: the helpers give the same bits as the BLAS calls on one thread, and the
threaded ``np.vdot`` of more than 10,000 entries, whose bits differ, only feeds gates
with a margin; see ``mrms/control/_serial.py``) and the load average.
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

from _interleave import interleave, load_average, spread  # noqa: E402
from bench_sim import panda_team  # noqa: E402

from mrms.control import _serial  # noqa: E402
from mrms.scenarios.build import build_simulator  # noqa: E402


def _run(followers: int, duration: float, integrator: str, serial: bool
         ) -> tuple[float, float, Any, Any]:
    exp = panda_team(followers).with_overrides(
        [f"sim.duration={duration}", f"sim.integrator={integrator}"])
    sim = build_simulator(exp, progress=False)
    sim.mode, sim.compiled = "fast", False
    # the loop's time: from the first recorded sample (after the set-up) to the end
    start: list[tuple[float, float]] = []

    def first_sample(t: float, q: Any) -> None:
        if not start:
            start.append((time.perf_counter(), time.process_time()))

    sim.observer = first_sample
    _serial.ENABLED = serial          # read when the kernels bind their arrays (in run)
    try:
        res = sim.run()
        wall, cpu = time.perf_counter() - start[0][0], time.process_time() - start[0][1]
    finally:
        _serial.ENABLED = True
    if sim.engine != "python":
        raise SystemExit(f"expected the Python fast loop, ran {sim.engine!r}")
    return wall, cpu, sim, res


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
    print(f"# load average at start: {load_average()}")
    walls: dict[bool, list[float]] = {False: [], True: []}
    last: dict[bool, Any] = {}

    def timed(serial: bool) -> Any:
        def run(d: float) -> tuple[float, Any]:
            wall, cpu, sim, res = _run(n, d, args.integrator, serial)
            walls[serial].append(wall)
            last[serial] = res
            return cpu, sim
        return run

    pairs = interleave(timed(False), timed(True), duration, reps, warm_up=0.01)
    sim, old, new = pairs.last_b, last[False], last[True]
    diff = max(float(np.max(np.abs(old.q - new.q))),       # the same run: the last pair
               float(np.max(np.abs(old.theta_f_norm - new.theta_f_norm))),
               float(np.max(np.abs(old.theta_l_norm - new.theta_l_norm))))
    old_wall, new_wall = walls[False][1:], walls[True][1:]       # without the warm-ups
    wall_ratios = [o / w for o, w in zip(old_wall, new_wall, strict=True)]
    path = f"{sim.engine} ({sim.path.get('kernel')}, {sim.path.get('integrator')})"
    print("| loop (kernel, integrator) | BLAS calls: wall s | CPU s | _serial: wall s | CPU s "
          "| old / new wall (min-max) | old / new CPU (min-max) |")
    print("|---|---|---|---|---|---|---|")
    print(f"| {path} | {statistics.median(old_wall):.2f} | {statistics.median(pairs.a):.2f} | "
          f"{statistics.median(new_wall):.2f} | {statistics.median(pairs.b):.2f} | "
          f"{spread(wall_ratios)} | {spread(pairs.speedups())} |")
    print(f"# load average at end: {load_average()}")
    print(f"# largest difference of q / weight norms between the two runs: {diff:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
