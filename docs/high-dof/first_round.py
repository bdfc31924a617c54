"""The "first round" figures of docs/high-dof.md: a scenario under issue 5's hand-tuned law.

Before issue 14 derived every setting from the arm, the high-DOF scenarios ran
``FIRST_ROUND_CONTROLLER`` (``mrms/scenarios/high_dof.py``) with the leader estimator
that was then the default: 7 centres on a line over the leader's home ± 0.5 rad and
± 1 rad/s, width 1 (``rbf_l`` below). This script runs a scenario with that law and
prints its windowed RMS and maximum of ‖𝔼‖ and its verdict, like ``mrms run``::

    python docs/high-dof/first_round.py panda9 ur5x5 kinova5 xarm7-ring mixed6
    python docs/high-dof/first_round.py kinova5 panda9 --duration 10

``--set KEY=VALUE`` applies to the experiment after the law is replaced (as in ``mrms run``),
so ``controller.*`` keys change the first-round law and ``uncertainty=[...]`` the plants.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from mrms.results.verdict import verdict
from mrms.scenarios import get_scenario
from mrms.scenarios.build import build_simulator
from mrms.scenarios.high_dof import FIRST_ROUND_CONTROLLER


def first_round_experiment(name: str, overrides: list[str], duration: float | None):  # type: ignore[no-untyped-def]
    """Scenario ``name`` with the first round's law (and its leader estimator) and ``overrides``."""
    exp = get_scenario(name)
    home = np.asarray(build_simulator(exp, progress=False).team.leader.s_home, dtype=float)
    m = home.size
    rbf_l = {"layout": "line", "n_nodes": 7, "width": 1.0,
             "input_scale": [0.5] * m + [1.0] * m,
             "input_center": [float(x) for x in home] + [0.0] * m}
    exp = dataclasses.replace(exp, controller={**FIRST_ROUND_CONTROLLER, "rbf_l": rbf_l})
    if duration is not None:
        overrides = [*overrides, f"sim.duration={duration}"]
    return exp.with_overrides(overrides)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenarios", nargs="+", help="built-in scenario names")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    args = p.parse_args(argv)
    for name in args.scenarios:
        result = build_simulator(first_round_experiment(name, args.overrides, args.duration),
                                 progress=False).run()
        metrics = result.metrics()
        v = verdict(result)
        print(f"{name}: first round, RMS ‖𝔼‖ {metrics['sync_error_rms_window']:.4g}, "
              f"max {metrics['sync_error_max_window']:.4g}, "
              f"synchronized: {'yes' if v.synchronized else 'no'}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
