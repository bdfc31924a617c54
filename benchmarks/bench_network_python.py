"""The network layer in the Python fast loop against the simple loop, for runs the
compiled loop does not cover.

Run ``python benchmarks/bench_network_python.py [--quick] [--reps N] [--duration S]``.

Laws without a compiled kernel (``oracle``, ``conventional``) and every run with
``compiled=False`` run a network in the Python fast loop (``mrms.sim._fast``); before
it ran the layer they fell back to the simple loop. For each case the script runs,
interleaved in one process and repeated, the simple loop and the Python fast loop on
the same experiment with the same network (a constant delay of 10 ms and 10 %
Bernoulli loss on every edge), and prints the median CPU time (``process_time``) of
each, the median of the speed-ups taken within each repetition (simple / Python: a
load change between repetitions cancels out), the loop that ran and its kernel, and
the largest difference of the two runs' positions (the loops must agree to 1e-12).

Cases: ``paper-case1`` with the ``oracle`` and ``conventional`` laws (the studies'
oracle runs), ``mixed6`` (six UR arms) with ``oracle``, and ``panda9`` with its own
neuro law (per-joint networks, through ``compute`` under a network) and ``compiled=False``.
"""

from __future__ import annotations

import argparse
import json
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

from mrms.scenarios.build import build_simulator  # noqa: E402
from mrms.scenarios.builtin import get_scenario  # noqa: E402

NETWORK: dict[str, Any] = {"delay": 0.01, "loss": 0.1}
#: (scenario, law or None for the scenario's own)
CASES: tuple[tuple[str, str | None], ...] = (
    ("paper-case1", "oracle"), ("paper-case1", "conventional"), ("mixed6", "oracle"),
    ("panda9", None),
)


def _run(scenario: str, law: str | None, duration: float, mode: str
         ) -> tuple[float, tuple[Any, Any]]:
    overrides = [f"sim.duration={duration}", f"network={json.dumps(NETWORK)}"]
    if law is not None:
        overrides.append(f"controller={law}")
    exp = get_scenario(scenario).with_overrides(overrides)
    sim = build_simulator(exp, progress=False)
    sim.mode = mode
    sim.compiled = False
    t0 = time.process_time()
    res = sim.run()
    return time.process_time() - t0, (sim, res)


def measure(scenario: str, law: str | None, duration: float, reps: int) -> dict[str, Any]:
    """Interleaved repetitions of the simple and the Python fast loop."""
    pairs = interleave(lambda d: _run(scenario, law, d, "simple"),
                       lambda d: _run(scenario, law, d, "fast"), duration, reps)
    (_sim, res_s), (sim_p, res_p) = pairs.last_a, pairs.last_b
    msg = res_p.metadata["network"]["messages"]
    return {"case": scenario, "law": law or sim_p.controller.name,
            "loop": f"{sim_p.engine} ({sim_p.path.get('kernel')}, "
                    f"network: {sim_p.path.get('network')})",
            "simple_s": statistics.median(pairs.a), "python_s": statistics.median(pairs.b),
            "speedups": pairs.speedups(), "dq_max": float(np.max(np.abs(res_p.q - res_s.q))),
            "sent": msg["sent"], "lost": msg["lost"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.2 s runs, 2 repetitions")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--duration", type=float, default=2.0)
    args = ap.parse_args(argv)
    reps, duration = (2, 0.2) if args.quick else (args.reps, args.duration)
    print(f"# bench_network_python.py: {reps} repetitions of {duration:g} s runs, CPU time, "
          f"medians; network {json.dumps(NETWORK)}; python {platform.python_version()} on "
          f"{platform.machine()}")
    print(f"# load average at start: {load_average()}")
    print("| case | law | loop (kernel) | simple s | Python s | speed-up (min-max) | "
          "max abs dq [rad] | messages sent | lost |")
    print("|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for scenario, law in CASES:
        r = measure(scenario, law, duration, reps)
        worst = max(worst, r["dq_max"])
        print(f"| {r['case']} | {r['law']} | {r['loop']} | {r['simple_s']:.2f} | "
              f"{r['python_s']:.2f} | {spread(r['speedups'])} | {r['dq_max']:.1e} | "
              f"{r['sent']} | {r['lost']} |",
              flush=True)
    print(f"# load average at end: {load_average()}")
    print(f"# largest position difference between the loops: {worst:.1e} rad "
          f"(bound 1e-12: {'met' if worst <= 1e-12 else 'NOT met'})")
    return 0 if worst <= 1e-12 else 1


if __name__ == "__main__":
    raise SystemExit(main())
