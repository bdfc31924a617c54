"""The same team over an imperfect network: a delay, packet loss, switching graphs, a failure.

The paper's Case 1 team and law (examples/paper_case1.py) with a
:class:`mrms.network.NetworkConfig` between the arms and the law: the law only
sees what arrives over each directed edge of the topology (leader → follower
edges included), holding the last message it got. Five runs: the ideal network,
a constant 50 ms delay on every edge, 30 % of the messages lost, the topology
split into two graphs that take turns every 0.5 s (neither reaches every
follower alone, their union does), and the leader → follower 3 link down for a
while. Their ‖𝔼(t)‖ in one figure.

    python examples/delays_and_failures.py [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``) simulates 2 s instead of 20 s. Writes one
saved run per case (DIR/ideal, DIR/delay, DIR/loss, DIR/switching, DIR/failure) and
DIR/delays_and_failures.png.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

import mrms
from mrms.control import controller_from_dict
from mrms.network import Failure, NetworkConfig, Schedule


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="output folder (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="2 s instead of 20 s")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    out = Path(args.out or os.environ.get("MRMS_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="net-"))
    duration = 2.0 if quick else 20.0

    team = mrms.Team.build(mrms.load_arm("paper-2link"), mrms.Topology.preset("paper5"),
                           uncertainty=[mrms.InertialScaling(0.8)], seed=0)
    print("edges (sender → receiver, 0 = the leader):", [e[:2] for e in team.topology.edges])
    # graph A: leader → 3 → {1, 2}; graph B: leader → 4 → 1, 2 → {1, 3}
    graphs = [[(0, 3), (3, 2), (3, 1)], [(0, 4), (4, 1), (2, 1), (2, 3)]]
    networks = {
        "ideal": NetworkConfig(),
        "delay": NetworkConfig(delay=0.05),                       # [s], every edge
        "loss": NetworkConfig(loss=0.3, seed=1),                  # Bernoulli, seeded
        "switching": NetworkConfig(schedule=Schedule(graphs=graphs, dwell=0.5)),
        "failure": NetworkConfig(schedule=Schedule(
            failures=[Failure(edge=(0, 3), at=duration / 4, until=duration / 2)])),
    }
    results = {}
    print(f"{'network':<10} {'RMS ‖𝔼‖':>9} {'max ‖𝔼‖':>9} {'lost':>6} {'mean age [s]':>13}")
    for name, network in networks.items():
        law = controller_from_dict(mrms.get_scenario("paper-case1").controller)
        sim = mrms.Simulator(team, law, mrms.Sinusoid.paper(),
                             sim=mrms.SimConfig(duration=duration), network=network)
        result = results[name] = sim.run()
        result.save(out / name)
        # what the network did: summary.json's "network" (none for the ideal one)
        m, net = result.metrics(), result.summary().get("network") or {}
        print(f"{name:<10} {m['sync_error_rms_window']:>9.4g} {m['sync_error_max_window']:>9.4g} "
              f"{net.get('lost_fraction') or 0.0:>6.1%} {net.get('age_mean_s') or 0.0:>13.3g}")

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    for name, result in results.items():      # the ideal run on top, dashed: loss hides it
        style = {"color": "k", "ls": "--", "lw": 1, "zorder": 3} if name == "ideal" else {}
        ax.semilogy(result.t, np.maximum(result.sync_error_norm(), 1e-12), label=name, **style)
    ax.axvspan(duration / 4, duration / 2, color="0.9", label="failure: link 0 → 3 down")
    ax.set(xlabel="t [s]", ylabel="‖𝔼(t)‖", title="Case 1 over five networks")
    ax.legend(fontsize=8, ncols=2)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "delays_and_failures.png", dpi=110)
    print(f"wrote {out / 'delays_and_failures.png'}")


if __name__ == "__main__":
    main()
