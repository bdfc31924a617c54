"""How closely the three loops agree: simple, Python fast and compiled, pair by pair.

``tests/perf/test_fast_equals_simple.py`` asserts the tolerances (trajectories to 1e-12,
torques, leader accelerations and weight norms to 1e-10 relative); this script prints
what the loops actually differ by, on the cases whose figures the docs quote: the four
built-in scenarios the test runs and the 16-joint chain, both integrators, 0.2 s recorded
every step. Per case and pair, the largest difference over the recorded arrays:

* ``traj``: q, q̇, e_p, e_v, q_desired, absolute up to magnitudes of 1 and relative to the
  array's largest magnitude above (the test's ``TRAJ_ATOL`` scale);
* ``values``: τ, the leader's acceleration and its estimate, the weight norms, relative to
  the array's largest magnitude (at least 1; the test's ``VALUE_RTOL`` scale).

Usage (from the repository root; the compiled columns need the built extension)::

    python benchmarks/loop_agreement.py
    python benchmarks/loop_agreement.py --only panda9,chain-16 --integrators rk4
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mrms.scenarios import Experiment  # noqa: E402
from mrms.scenarios.build import build_simulator  # noqa: E402
from mrms.scenarios.builtin import get_scenario  # noqa: E402
from mrms.scenarios.high_dof import (  # noqa: E402
    HIGH_DOF_CONTROLLER,
    HIGH_DOF_INITIAL,
    HIGH_DOF_SIM,
    HIGH_DOF_TRAJECTORY,
    high_dof_uncertainty,
)
from mrms.sim._native import available  # noqa: E402

CASES = ("paper-case1", "panda9", "mixed6", "kinova5", "chain-16")
TRAJ = ("q", "dq", "e_p", "e_v", "q_desired")
VALUES = ("tau", "leader_acc", "leader_acc_est", "theta_f_norm", "theta_l_norm")
PAIRS = (("python", "simple"), ("compiled", "simple"), ("compiled", "python"))


def experiment(name: str, integrator: str, duration: float = 0.2) -> Experiment:
    """The case as ``tests/perf/test_fast_equals_simple.py`` runs it."""
    if name == "chain-16":
        return Experiment(
            name="chain16x4", arms=("chain-16",), topology={"preset": "paper5"},
            controller=dict(HIGH_DOF_CONTROLLER), trajectory=dict(HIGH_DOF_TRAJECTORY),
            uncertainty=high_dof_uncertainty(0.2),
            sim={**HIGH_DOF_SIM, "duration": duration, "integrator": integrator,
                 "record_every": 1},
            initial=dict(HIGH_DOF_INITIAL))
    exp = get_scenario(name)
    sim = {**exp.sim, "duration": duration, "integrator": integrator, "record_every": 1}
    return dataclasses.replace(exp, sim=sim)


def run(exp: Experiment, loop: str) -> Any:
    """One run in ``loop`` ("simple", "python" or "compiled"); checks that it ran there."""
    sim = build_simulator(exp, progress=False)
    sim.mode = "simple" if loop == "simple" else "fast"
    sim.threads = 1
    sim.compiled = {"simple": False, "python": False, "compiled": None}[loop]
    result = sim.run()
    if sim.engine != loop:
        raise SystemExit(f"{exp.name}: expected the {loop} loop, ran {sim.engine} "
                         f"({sim.engine_reason})")
    return result


def largest(a: Any, b: Any, keys: tuple[str, ...]) -> float:
    """Largest difference of ``a`` from ``b`` over ``keys``, scaled as the module says."""
    worst = 0.0
    for key in keys:
        x, y = getattr(a, key), getattr(b, key)
        finite = np.isfinite(y)
        if not finite.any():
            continue
        scale = max(float(np.abs(y[finite]).max()), 1.0)
        worst = max(worst, float(np.abs(x[finite] - y[finite]).max()) / scale)
    return worst


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", default="", help=f"comma-separated cases of {', '.join(CASES)}")
    p.add_argument("--integrators", default="euler,rk4")
    p.add_argument("--duration", type=float, default=0.2, help="simulated s per run")
    args = p.parse_args(argv)
    cases = [c for c in args.only.split(",") if c] or list(CASES)
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        p.error(f"unknown case(s) {unknown}; valid: {', '.join(CASES)}")
    integrators = [i for i in args.integrators.split(",") if i]
    bad = sorted(set(integrators) - {"euler", "rk4"})
    if bad:
        p.error(f"unknown integrator(s) {bad}; valid: euler, rk4")
    if not args.duration > 0:
        p.error("--duration must be > 0")
    compiled, why = available()
    pairs = PAIRS if compiled else PAIRS[:1]
    if not compiled:
        print(f"compiled loop not built ({why}): only Python fast vs simple", file=sys.stderr)
    head = " | ".join(f"{a} vs {b} {kind}" for kind in ("traj", "values") for a, b in pairs)
    print(f"| case | integrator | {head} |")
    print("|---|---|" + "---|" * (2 * len(pairs)))
    for name in cases:
        for integrator in integrators:
            exp = experiment(name, integrator, args.duration)
            res = {loop: run(exp, loop) for loop in ("simple", "python", *(
                ("compiled",) if compiled else ()))}
            cells = [f"{largest(res[a], res[b], keys):.1e}" for keys in (TRAJ, VALUES)
                     for a, b in pairs]
            print(f"| {name} | {integrator} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
