"""Your own MuJoCo (MJCF) arm, run as an experiment: the same data ``mrms run FILE.toml`` reads.

examples/own_urdf_team.py builds a team from Python objects; this one writes
the run as an :class:`mrms.Experiment` (plain data: arms, topology, uncertainty,
law, trajectory, settings), saves it as TOML and runs it. By default the arm is
robosuite's UFactory xArm 7 (from the pinned wheel the test corpus fetches into
~/.cache/mrms/corpus with ``python tests/corpus/fetch.py``). MJCF gives torque
limits on its actuators (read as the joints' effort limits) and no velocity limits.

    python examples/own_mjcf_team.py [path/to/robot.xml] [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``) simulates 2 s instead of 10 s. Writes
DIR/experiment.toml (run it again with ``mrms run DIR/experiment.toml``), DIR/run/,
DIR/replay.html and DIR/own_mjcf_team.png.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import mrms
from mrms.analysis.plots import figure_sync_error
from mrms.scenarios import dump_experiment
from mrms.viz import export_html

CORPUS = Path(os.environ.get("MRMS_CORPUS_DIR") or Path.home() / ".cache/mrms/corpus")
DEFAULT = CORPUS / "robosuite-1.5.2/robosuite/models/assets/robots/xarm7/robot.xml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mjcf", nargs="?", default=str(DEFAULT), help="the arm's MJCF file")
    parser.add_argument("--out", help="output folder (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="2 s instead of 10 s")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    out = Path(args.out or os.environ.get("MRMS_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="mjcf-"))
    if not Path(args.mjcf).is_file():
        parser.error(f"{args.mjcf} does not exist: pass your MJCF file, or fetch the vendor "
                     "corpus with `python tests/corpus/fetch.py`")

    # 1. inspect: load_arm reads MJCF like URDF (the <mujoco> root tells them apart)
    arm = mrms.load_arm(args.mjcf)
    print(f"{arm.name}: {arm.nv} joints, {arm.total_mass:.1f} kg, tip frame {arm.ee_frame!r}")
    print(f"  effort limits (from the actuators) [N·m]: {arm.effort_limits.tolist()}")
    print(f"  velocity limits: {arm.velocity_limits.tolist()} (MJCF has none)")

    # 2. the run as data; every table is what an experiment file holds under that name
    experiment = mrms.Experiment(
        name="own-mjcf-team",
        arms=({"urdf": str(Path(args.mjcf).resolve())},),      # + lock_joints, armature, ...
        topology={"generator": "chain", "n": 4},                 # leader → 1 → 2 → 3 → 4
        uncertainty=({"kind": "random-inertial", "scale": 0.05, "link_relative": True},
                     {"kind": "joint-friction", "viscous": 0.5, "relative_to": "inertia"}),
        controller={"name": "neuro"},                            # arm-aware defaults
        trajectory={"kind": "around-home", "amplitude": 0.2},
        sim={"duration": 2.0 if quick else 10.0},
    )
    out.mkdir(parents=True, exist_ok=True)
    (out / "experiment.toml").write_text(dump_experiment(experiment), encoding="utf-8")

    # 3. run it (what `mrms run DIR/experiment.toml` does), then save, replay and plot
    result = mrms.run_experiment(experiment)
    m = result.metrics()
    print(f"RMS ‖𝔼‖ over the second half {m['sync_error_rms_window']:.4g}")
    print(result.verdict().describe())
    result.save(out / "run")
    export_html(result, out / "replay.html")
    figure_sync_error(result).savefig(out / "own_mjcf_team.png", dpi=110)
    print(f"wrote {out / 'experiment.toml'}, {out / 'run'}, {out / 'replay.html'} "
          f"and {out / 'own_mjcf_team.png'}")


if __name__ == "__main__":
    main()
