"""A high-DOF team in code: six 7-DOF Panda followers on a random spanning tree.

Loads the arm, builds the team and its topology, runs the neuro-agent law and
the PD baseline with the high-DOF defaults (docs/high-dof.md), prints the
metrics and saves a plot of ‖𝔼(t)‖ and of each follower's error.

    python examples/high_dof_team.py [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``) simulates 1 s instead of 8 s.
Without ``--out`` (or ``MRMS_EXAMPLE_OUT``) the PNG goes to a temporary
folder. Runs headless.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import mrms
from mrms.control import controller_from_dict
from mrms.plant import JointFriction, RandomInertial, TipPayload
from mrms.scenarios.high_dof import HIGH_DOF_CONTROLLER
from mrms.sim import InitialConditions, SimConfig
from mrms.trajectories import around_home


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="folder for the PNG (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="1 s instead of 8 s")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    duration = 1.0 if quick else 8.0

    # 1. arms: the leader and the followers are the same URDF arm here
    arm = mrms.load_arm("panda")
    print(f"{arm.name}: nq = {arm.nq}, nv = {arm.nv}, {arm.total_mass:.1f} kg")

    # 2. topology: a seeded random spanning tree rooted at the leader
    topology = mrms.Topology.random_spanning_tree(6, seed=3)

    # 3. team: each follower's plant is perturbed differently (seeded)
    uncertainty = [
        RandomInertial(0.05, link_relative=True),             # ±10 % mass, COM ±5 % of link size
        TipPayload(mass=0.35, offset=(0.0, 0.0, 0.05), radius=0.03),   # ~2 % of the arm
        JointFriction(viscous=0.5, coulomb=0.5, spread=0.3, relative_to="inertia"),
    ]
    team = mrms.Team.build(arm, topology, uncertainty=uncertainty, seed=0)

    # 4. the leader's path: every joint 0.2 rad around home, inside the limits
    trajectory = around_home(arm.s_home, arm.lower_limits, arm.upper_limits,
                             arm.velocity_limits, amplitude=0.2)

    # 5. controllers: the high-DOF settings of the built-in high-DOF scenarios (a table, as
    #    in an experiment file), then the PD law with the gains the neuro law ran with
    neuro = controller_from_dict(HIGH_DOF_CONTROLLER)
    laws = {"neuro": lambda: neuro,
            "pd": lambda: mrms.PDController(kp=neuro.config.kp, kv=neuro.config.kv)}
    sim = SimConfig(duration=duration, dt=1e-3)
    results = {}
    for name, make_law in laws.items():
        law = make_law()
        t0 = time.perf_counter()
        res = mrms.simulate(team, law, trajectory, sim=sim,
                            initial=InitialConditions(offset=0.1))
        m = res.metrics()
        print(f"{name:>5}: RMS ‖𝔼‖ over the second half {m['sync_error_rms_window']:.4g}, "
              f"max {m['sync_error_max_window']:.4g}, diverged {res.diverged}, "
              f"wall {time.perf_counter() - t0:.1f} s")
        results[name] = res

    # 6. plot (Agg: no display needed)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8))
    for name, res in results.items():
        ax1.semilogy(res.t, np.maximum(res.sync_error_norm(), 1e-12), label=name)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("‖𝔼(t)‖")
    ax1.legend()
    ax1.grid(True, which="both", alpha=0.3)
    res = results["neuro"]
    per = np.sqrt(np.sum(res.e_p**2 + res.e_v**2, axis=2))        # (T, n)
    for i in range(per.shape[1]):
        ax2.semilogy(res.t, np.maximum(per[:, i], 1e-12), label=f"follower {i + 1}")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("‖[e_i^p, e_i^v]‖ (neuro)")
    ax2.legend(fontsize=7)
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    out_dir = args.out or os.environ.get("MRMS_EXAMPLE_OUT")
    out = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="mrms-high-dof-"))
    out.mkdir(parents=True, exist_ok=True)
    png = out / "high_dof_team.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
