"""Cost of the network layer: the same run with and without delays and losses.

Run ``python benchmarks/bench_network.py [--quick] [--reps N] [--duration S]``.

Issue 18's target: with delays and losses on, ``panda9`` costs at most 1.5 x the same
run without them, in the fast mode. For each case the script runs, interleaved in
one process and repeated, the plain run and the run with a network, and prints the
median CPU time (``process_time``) of each and the median of the ratios taken within
each repetition (so that a load change between repetitions cancels out), plus the
loop that ran (``engine``: the compiled loop where it covers the run) and that the
network actually delayed and lost messages (its counts). Times are CPU seconds of
this process; on a shared machine they are less disturbed than wall time.

The scenarios run with their own settings (``panda9``'s derived defaults: a per-joint
leader estimator; the ``engine`` column names the estimator the network run used).
Cases: ``panda9`` (RK4 and Euler) with a constant delay of 5 ms and 10 % Bernoulli
loss; the same with a uniform delay in [2, 8] ms and bursty (Gilbert-Elliott)
losses; with event-triggered sending; and ``paper-case1`` with the first network.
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _interleave import interleave, load_average, spread  # noqa: E402

from mrms.scenarios.build import build_simulator  # noqa: E402
from mrms.scenarios.builtin import get_scenario  # noqa: E402

NETWORKS: dict[str, dict[str, Any]] = {
    "delay 5 ms + loss 10 %": {"delay": 0.005, "loss": 0.1},
    "uniform 2-8 ms + bursty loss": {
        "delay": {"kind": "uniform", "min": 0.002, "max": 0.008},
        "loss": {"kind": "gilbert-elliott", "p_good_bad": 0.02, "p_bad_good": 0.25}},
    "delay 5 ms + loss 10 % + trigger": {"delay": 0.005, "loss": 0.1,
                                         "trigger": {"threshold": 0.002}},
}


def _run(scenario: str, integrator: str, duration: float, network: dict[str, Any] | None
         ) -> tuple[float, tuple[Any, Any]]:
    exp = get_scenario(scenario).with_overrides(
        [f"sim.duration={duration}", f"sim.integrator={integrator}"])
    if network is not None:
        exp = exp.with_overrides([f"network={json.dumps(network)}"])
    sim = build_simulator(exp, progress=False)
    t0 = time.process_time()
    res = sim.run()
    return time.process_time() - t0, (sim, res)


def _estimator(sim: Any) -> str:
    """`` (per-joint)`` / `` (dense)``: the neuro law's leader estimator the network run
    evaluated (the compiled loop's path says it), "" for other laws or loops."""
    est = getattr(sim, "path", {}).get("estimator")
    return f" ({est})" if est else ""


def measure(scenario: str, integrator: str, duration: float, name: str, reps: int
            ) -> dict[str, Any]:
    """Interleaved repetitions of the run without and with the network ``name``."""
    net = NETWORKS[name]
    pairs = interleave(lambda d: _run(scenario, integrator, d, None),
                       lambda d: _run(scenario, integrator, d, net), duration, reps)
    (sim_p, _res), (sim_n, res_n) = pairs.last_a, pairs.last_b
    ratios = pairs.ratios()
    msg = res_n.metadata["network"]["messages"]
    return {"case": scenario, "integrator": integrator, "network": name,
            "engine": f"{sim_p.engine} / {sim_n.engine}"
                      f"{_estimator(sim_n)}", "plain_s": statistics.median(pairs.a),
            "network_s": statistics.median(pairs.b), "ratio": statistics.median(ratios),
            "ratios": ratios, "sent": msg["sent"], "lost": msg["lost"],
            "diverged": res_n.diverged, "reason": sim_n.engine_reason}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.5 s runs, 3 repetitions")
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--duration", type=float, default=2.0)
    args = ap.parse_args(argv)
    reps, duration = (3, 0.5) if args.quick else (args.reps, args.duration)
    cases = [("panda9", "rk4", n) for n in NETWORKS] + [("panda9", "euler", n) for n in NETWORKS]
    cases.append(("paper-case1", "rk4", next(iter(NETWORKS))))
    print(f"# bench_network.py: {reps} repetitions of {duration:g} s runs, CPU time, medians; "
          f"python {platform.python_version()} on {platform.machine()}")
    print(f"# load average at start: {load_average()}")
    print("| case | int. | network | engine (plain / network (leader estimator)) | plain s | "
          "network s | ratio "
          "(min-max) | messages sent | lost | target ≤ 1.5 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for scenario, integ, name in cases:
        r = measure(scenario, integ, duration, name, reps)
        ok = r["ratio"] <= 1.5
        if scenario == "panda9":
            worst = max(worst, r["ratio"])
        print(f"| {r['case']} | {integ} | {name} | {r['engine']} | {r['plain_s']:.3f} | "
              f"{r['network_s']:.3f} | {spread(r['ratios'])}"
              f" | {r['sent']} | {r['lost']} | {'yes' if ok else 'no'}"
              f"{' (diverged)' if r['diverged'] else ''} |", flush=True)
        if r["reason"]:
            print(f"|  | | reason | {r['reason']} | | | | | | |")
    print(f"# load average at end: {load_average()}")
    print(f"# panda9: worst median ratio {worst:.2f} (target <= 1.5): "
          f"{'met' if worst <= 1.5 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
