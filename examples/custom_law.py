"""A control law of your own, written against the public ``mrms.Controller`` interface.

The law here is a saturated PD through the nominal model: each follower asks for
the acceleration a_i = −kp·δ·tanh(e_i^p/δ) − kv·e_i^v (its position error is
clipped smoothly at δ rad, so a far-away follower does not command huge torques)
and gets it from the nominal inverse dynamics, τ_i = RNEA0(q_i, q̇_i, a_i). It has
no networks, so it does not learn the model error nor the leader's acceleration;
the neuro-agent law on the same team (the paper's Case 1) does, and the
comparison shows what that buys.

    python examples/custom_law.py [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``) simulates 2 s instead of 20 s. Writes
DIR/neuro/, DIR/saturated_pd/ (saved runs) and DIR/compare/ (figures and tables).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

import mrms
from mrms.analysis.compare import compare_runs
from mrms.control import controller_from_dict


class SaturatedPD(mrms.Controller):
    """τ_i = RNEA0(q_i, q̇_i, −kp·δ·tanh(e_i^p/δ) − kv·e_i^v)."""

    name = "saturated_pd"       # registered: describe() and saved results use this name

    def __init__(self, kp: float = 2.0, kv: float = 10.0, delta: float = 0.5) -> None:
        super().__init__()
        if not (kp > 0 and kv > 0 and delta > 0):
            raise mrms.ConfigError(f"kp, kv and delta must be > 0, got {kp}, {kv}, {delta}")
        self.kp, self.kv, self.delta = float(kp), float(kv), float(delta)

    def compute(self, state: mrms.TeamState, adaptive: dict, tau: np.ndarray,
                d_adaptive: dict) -> None:
        # state.e_p, state.e_v: the synchronization errors (11), shape (n followers, m joints)
        acc = -self.kp * self.delta * np.tanh(state.e_p / self.delta) - self.kv * state.e_v
        for i, arm in enumerate(self.team.followers):       # the nominal model of follower i
            tau[i] = pin.rnea(arm.model, arm.data, state.q[i], state.v[i], acc[i])

    def describe(self) -> dict:
        return {"name": self.name, "kp": self.kp, "kv": self.kv, "delta": self.delta}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="output folder (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="2 s instead of 20 s")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    out = Path(args.out or os.environ.get("MRMS_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="law-"))

    # the paper's Case 1 team (examples/paper_case1.py explains each piece)
    team = mrms.Team.build(mrms.load_arm("paper-2link"), mrms.Topology.preset("paper5"),
                           uncertainty=[mrms.InertialScaling(0.8)], seed=0)
    sim = mrms.SimConfig(duration=2.0 if quick else 20.0, dt=1e-3, record_every=10)
    # the neuro-agent law exactly as `mrms run paper-case1` sets it up (kp = 2, kv = 10)
    neuro = controller_from_dict(mrms.get_scenario("paper-case1").controller)
    laws = {"neuro": neuro, "saturated_pd": SaturatedPD(kp=2.0, kv=10.0, delta=0.5)}
    results = {}
    for label, law in laws.items():
        results[label] = mrms.simulate(team, law, mrms.Sinusoid.paper(), sim=sim)
        results[label].save(out / label)

    # side by side, as `mrms compare DIR/neuro DIR/saturated_pd --out DIR/compare` does:
    # ‖𝔼(t)‖ of both runs, their per-joint errors, and every summary metric with ratios
    compare_runs(list(results.values()), out / "compare", labels=list(results))
    table = (out / "compare" / "compare.md").read_text(encoding="utf-8")
    print(table[table.index("| metric"):])
    print(f"wrote {out / 'compare'}: compare_sync_error.png, compare_joint_errors.png, "
          "compare.md, compare.csv")

if __name__ == "__main__":
    main()
