"""Regenerate the figures shown in examples/README.md (full runs, not the short mode).

    python examples/figures/regenerate.py [NAME ...]

Runs each example (all of them by default, or the named ones, e.g.
``paper_case1``) in its full mode into a temporary folder and copies the PNG
it writes to ``examples/figures/NAME.png``. Prints each example's output.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent
#: example stem -> the PNG it writes into its output folder (shown in the README)
FIGURES = {
    "high_dof_team": "high_dof_team.png",
    "paper_case1": "paper_case1.png",
    "own_urdf_team": "own_urdf_team.png",
    "own_mjcf_team": "own_mjcf_team.png",
    "custom_law": "compare/compare_sync_error.png",
    "sweep_from_python": "plots/sweep_sync_error_rms_window.png",
    "replay_and_video": "replay_and_video.png",
    "delays_and_failures": "delays_and_failures.png",
}


def main(names: list[str]) -> int:
    unknown = sorted(set(names) - set(FIGURES))
    if unknown:
        print(f"unknown example(s) {unknown}; known: {sorted(FIGURES)}", file=sys.stderr)
        return 2
    env = {k: v for k, v in os.environ.items() if k != "MRMS_EXAMPLE_QUICK"}
    env["MPLBACKEND"] = "Agg"
    for stem in names or FIGURES:
        with tempfile.TemporaryDirectory(prefix=f"mrms-{stem}-") as tmp:
            print(f"$ python examples/{stem}.py --out {tmp}", flush=True)
            proc = subprocess.run([sys.executable, str(EXAMPLES / f"{stem}.py"), "--out", tmp],
                                  env=env, check=False)
            if proc.returncode != 0:
                print(f"{stem}.py failed (exit {proc.returncode})", file=sys.stderr)
                return 1
            shutil.copyfile(Path(tmp) / FIGURES[stem], HERE / f"{stem}.png")
            print(f"-> examples/figures/{stem}.png", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
