"""A run replayed: an offline HTML page with the leader's ghost, a short video, a still frame.

Runs the paper's Case 1 (the leader and 4 two-link followers), then writes
* DIR/replay.html — one self-contained file (open it in any browser, offline):
  every arm side by side, each follower with the leader's pose drawn over it as a
  translucent gold ghost, so you see how far behind it is;
* DIR/replay.gif — the same scene rendered frame by frame in headless Chromium
  (``.mp4`` instead gives H.264 through imageio-ffmpeg);
* DIR/replay_and_video.png — one frame of the video, for a paper or a slide.
``mrms replay DIR --html FILE --ghost`` / ``--gif FILE`` do the same from the shell.

    python examples/replay_and_video.py [--out DIR] [--quick]

``--quick`` (or ``MRMS_EXAMPLE_QUICK=1``): 1 s of motion at 5 video frames per second
and 480 x 300 pixels, instead of 4 s at 10 fps and 960 x 600. Needs Chromium
(``apt-get install chromium``) for the video.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import mrms
from mrms.viz import ViewerError, export_html, render_video


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="output folder (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="1 s, a small and short video")
    args = parser.parse_args()
    quick = args.quick or os.environ.get("MRMS_EXAMPLE_QUICK") == "1"
    out = Path(args.out or os.environ.get("MRMS_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="replay-"))
    duration, fps, size = (1.0, 5, (480, 300)) if quick else (4.0, 10, (960, 600))

    # 1. a run to replay (any saved run works too: mrms.Result.load("runs/case1"))
    experiment = mrms.get_scenario("paper-case1").with_overrides([f"sim.duration={duration}"])
    result = mrms.run_experiment(experiment)
    result.save(out / "run")

    # 2. the offline page: the leader's ghost on every follower, the tip paths as trails
    page = export_html(result, out / "replay.html", ghost=True)
    print(f"wrote {page} ({page.stat().st_size / 1e6:.1f} MB)")

    # 3. the video: one Chromium page, one screenshot per frame
    try:
        video = render_video(result, out / "replay.gif", width=size[0], height=size[1],
                             fps=fps, ghost=True, progress=False)
    except ViewerError as exc:                       # no Chromium: say so and stop
        raise SystemExit(f"no video: {exc}") from exc
    print(f"wrote {video} ({video.stat().st_size / 1e3:.0f} kB)")

    # 4. a still: the middle frame of the GIF, as PNG (Pillow comes with matplotlib)
    from PIL import Image

    with Image.open(video) as gif:
        print(f"{gif.n_frames} frames of {gif.size[0]} x {gif.size[1]} px")
        gif.seek(gif.n_frames // 2)
        gif.convert("RGB").save(out / "replay_and_video.png")
    print(f"wrote {out / 'replay_and_video.png'}")


if __name__ == "__main__":
    main()
