"""The paper's Case 1 built piece by piece from Python objects.

`mrms run paper-case1` builds the same run from the scenario's name; here every
piece is an object you can swap for your own: the arm, the communication graph,
the followers' model uncertainty, the control law, the leader's trajectory and
the simulation settings. The numbers printed equal `mrms run paper-case1`'s
(tests/test_examples.py checks that the saved arrays are identical).

    python examples/paper_case1.py [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``) simulates 2 s instead of the paper's 20 s.
Writes DIR/case1/ (result.npz, summary.json) and DIR/paper_case1.png.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import mrms
from mrms.analysis.plots import figure_sync_error


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="output folder (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="2 s instead of 20 s")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    out = Path(args.out or os.environ.get("MRMS_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="case1-"))

    # 1. the arm: the paper's planar 2-link manipulator (leader and followers alike)
    arm = mrms.load_arm("paper-2link")

    # 2. who hears whom: the paper's Figure 2 (the leader and 4 followers)
    topology = mrms.Topology.preset("paper5")
    print(f"followers: {topology.n_followers}, leader gains b = {topology.leader_gains}")

    # 3. each follower's true plant: the nominal model scaled by 0.8, i.e. an
    #    uncertainty f = 0.2 (M0 q'' + C0 q' + G0) that the networks must learn
    team = mrms.Team.build(arm, topology, uncertainty=[mrms.InertialScaling(0.8)], seed=0)

    # 4. the neuro-agent law with the paper's gains (Kp = 2, Kv = 10, Γ_f = Γ_l = 20) and
    #    every choice the paper leaves open written out (docs/paper-reproduction.md): Q = 5 I,
    #    projection radii 100, and 7-node networks along a line through the input box:
    #    the compensator over errors (±0.5 rad, ±1 rad/s), the leader estimator around
    #    the leader's centre q = (1, 1); inputs are [e_p, e_v] resp. [q_l, q̇_l]
    config = mrms.NeuroSyncConfig(
        kp=2.0, kv=10.0, gamma_f=20.0, gamma_l=20.0, rate="direct", q_p=5.0, q_v=5.0,
        m_theta_f=100.0, m_theta_l=100.0, nn_input="error",
        rbf_f=mrms.RBFSpec(layout="line", n_nodes=7, width=1.0,
                           input_scale=(0.5, 0.5, 1.0, 1.0), input_center=(0.0, 0.0, 0.0, 0.0)),
        rbf_l=mrms.RBFSpec(layout="line", n_nodes=7, width=1.0,
                           input_scale=(0.5, 0.5, 1.0, 1.0), input_center=(1.0, 1.0, 0.0, 0.0)),
    )
    law = mrms.NeuroSyncController(config)

    # 5. the leader's path: q1 = 1 + 0.2 sin(ωt), q2 = 1 − 0.2 cos(ωt), ω = π/2
    trajectory = mrms.Sinusoid.paper()

    # 6. how to simulate: RK4 at dt = 1 ms, every 10th step recorded
    sim = mrms.SimConfig(duration=2.0 if quick else 20.0, dt=1e-3, integrator="rk4",
                         record_every=10)
    result = mrms.simulate(team, law, trajectory, sim=sim,
                           initial=mrms.InitialConditions(offset=0.1, seed=1))

    # 7. the numbers `mrms run paper-case1` prints, then the run saved and plotted
    m = result.metrics()
    print(f"‖𝔼‖ over the second half: RMS {m['sync_error_rms_window']:.4g}, "
          f"max {m['sync_error_max_window']:.4g}, L2 {m['sync_error_l2_window']:.4g}")
    print(f"diverged: {result.diverged}")
    result.save(out / "case1")              # reload with mrms.Result.load(...)
    fig = figure_sync_error(result)         # the same figure as `mrms plot`
    fig.savefig(out / "paper_case1.png", dpi=110)
    print(f"wrote {out / 'case1'} and {out / 'paper_case1.png'}")


if __name__ == "__main__":
    main()
