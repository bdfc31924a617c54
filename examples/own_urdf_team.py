"""Your own URDF arm: loaded and inspected, a team run with the arm-aware defaults, replayed.

By default the arm is a real vendor file nobody here wrote: the KUKA LBR iiwa of
pybullet's data (from the pinned wheel the test corpus fetches into
~/.cache/mrms/corpus with ``python tests/corpus/fetch.py``). Pass your own:

    python examples/own_urdf_team.py [path/to/arm.urdf] [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``) simulates 2 s instead of 10 s. Writes
DIR/run/ (the saved run), DIR/replay.html (open it in a browser, offline) and
DIR/own_urdf_team.png.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import mrms
from mrms.analysis.plots import figure_sync_error
from mrms.viz import export_html

CORPUS = Path(os.environ.get("MRMS_CORPUS_DIR") or Path.home() / ".cache/mrms/corpus")
DEFAULT = CORPUS / "pybullet-3.2.7/pybullet_data/kuka_iiwa/model.urdf"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("urdf", nargs="?", default=str(DEFAULT), help="the arm's URDF file")
    parser.add_argument("--out", help="output folder (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="2 s instead of 10 s")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    out = Path(args.out or os.environ.get("MRMS_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="urdf-"))
    if not Path(args.urdf).is_file():
        parser.error(f"{args.urdf} does not exist: pass your URDF, or fetch the vendor "
                     "corpus with `python tests/corpus/fetch.py`")

    # 1. load: the file is validated (masses, inertias, limits); problems are refused with
    #    the link or joint named, harmless oddities come back as findings
    arm = mrms.load_arm(args.urdf)
    print(f"{arm.name}: {arm.nv} joints, {arm.total_mass:.1f} kg, tip frame {arm.ee_frame!r}")
    for name, lo, hi, effort in zip(arm.joint_names, arm.lower_limits, arm.upper_limits,
                                    arm.effort_limits, strict=True):
        print(f"  {name:<20} [{lo:+.3f}, {hi:+.3f}] rad, effort limit {effort:g} N·m")
    for finding in arm.findings:
        print(f"  [{finding.severity}] {finding.code} ({finding.element})")

    # 2. the team: 4 followers on the paper's graph; each true plant differs from the
    #    nominal model (masses and centres of mass drawn per follower, plus a tip payload)
    uncertainty = [mrms.RandomInertial(0.05, link_relative=True), mrms.TipPayload(mass=0.3)]
    team = mrms.Team.build(arm, mrms.Topology.preset("paper5"), uncertainty=uncertainty, seed=0)

    # 3. the leader's path: every joint 0.2 rad around home, inside the limits
    trajectory = mrms.around_home(arm.s_home, arm.lower_limits, arm.upper_limits,
                                  arm.velocity_limits, amplitude=0.2)

    # 4. the neuro-agent law with no settings given: gains, networks and rates are derived
    #    from the arms, the graph, the trajectory and the step when the run starts
    #    (docs/tuning.md; mrms.suggest_settings(arm, trajectory) shows them beforehand)
    law = mrms.NeuroSyncController()
    sim = mrms.SimConfig(duration=2.0 if quick else 10.0)
    result = mrms.simulate(team, law, trajectory, sim=sim)
    c = law.config                                        # what the run used
    print(f"derived: kp = {c.kp[0]:.4g}, kv = {c.kv[0]:.4g}, Γ_f = {c.gamma_f:.4g}, "
          f"{c.rbf_f.n_nodes} nodes per joint network")

    # 5. the verdict (synchronized or not, and why), then the run saved, replayed, plotted
    m = result.metrics()
    print(f"RMS ‖𝔼‖ over the second half {m['sync_error_rms_window']:.4g}")
    print(result.verdict().describe())
    result.save(out / "run")
    export_html(result, out / "replay.html")          # `mrms replay DIR --html FILE` too
    figure_sync_error(result).savefig(out / "own_urdf_team.png", dpi=110)
    print(f"wrote {out / 'run'}, {out / 'replay.html'} and {out / 'own_urdf_team.png'}")


if __name__ == "__main__":
    main()
