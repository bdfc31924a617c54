"""The exported HTML in a real browser: headless Chromium, offline, two animation times.

The page is opened from a file with every host name unresolvable (no
network), screenshots are taken at two virtual times, and each arm's screen
region (its base and recorded tip path, projected with the scene's camera)
must hold pixels of the arm's hue: gold for the leader, each follower its
own. The two frames must differ where the arms are. Screenshots stay in the
test's temporary folder as artifacts.
"""

from __future__ import annotations

import colorsys
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mrms.results.result import Result
from mrms.viz import replay
from tests.viz._helpers import (
    HUE_TOL_DEG,
    MIN_ARM_PIXELS,
    MIN_CHANGED_PIXELS,
    SATURATION_MIN,
    SUBPROCESS_TIMEOUT_S,
)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium is not on PATH (.ci/run installs Debian's chromium package); "
           "the headless-browser replay test needs it")

WIDTH, HEIGHT = 800, 600
EARLY_MS, LATE_MS = 500, 3000  # virtual time of the two screenshots [ms]
FOV_DEG = 75.0  # meshcat's default camera


def screenshot(html: Path, png: Path, budget_ms: int) -> np.ndarray:
    """Open ``html`` offline in headless Chromium for ``budget_ms`` of virtual time."""
    from PIL import Image

    profile = png.with_suffix(".profile")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--disable-background-networking", "--host-resolver-rules=MAP * ~NOTFOUND",
           f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}",
           f"--window-size={WIDTH},{HEIGHT}", f"--screenshot={png}", html.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    shutil.rmtree(profile, ignore_errors=True)
    assert png.is_file(), f"no screenshot (exit {proc.returncode}): {proc.stderr[-2000:]}"
    return np.asarray(Image.open(png).convert("RGB"), dtype=np.int16)


def project(points: np.ndarray, target: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """Pixel coordinates (x right, y down) of world points for meshcat's camera."""
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    rel = points - eye
    tan_v = math.tan(math.radians(FOV_DEG) / 2)
    depth = rel @ f
    ndc_x = (rel @ r) / (depth * tan_v * WIDTH / HEIGHT)
    ndc_y = (rel @ u) / (depth * tan_v)
    return np.stack([(ndc_x + 1) / 2 * WIDTH, (1 - ndc_y) / 2 * HEIGHT], axis=1)


def arm_boxes(rep, result) -> list[tuple[int, int, int, int]]:
    """Screen box (x0, y0, x1, y1) around each arm's base and recorded tip path."""
    scene = rep.scene
    boxes = []
    for k, path in enumerate(scene.tip_paths(result.q)):
        world = (scene.bases[k, :3, :3] @ path.T).T + scene.bases[k, :3, 3]
        pts = np.vstack([scene.bases[k, :3, 3], world])
        px = project(pts, *scene.camera)
        pad = 12
        x0, y0 = np.floor(px.min(axis=0)).astype(int) - pad
        x1, y1 = np.ceil(px.max(axis=0)).astype(int) + pad
        boxes.append((max(x0, 0), max(y0, 0), min(x1, WIDTH), min(y1, HEIGHT)))
    return boxes


def hue_pixels(img: np.ndarray, box, rgb) -> int:
    """Pixels in ``box`` whose hue is that of ``rgb`` (and that are clearly coloured)."""
    x0, y0, x1, y1 = box
    region = img[y0:y1, x0:x1].reshape(-1, 3) / 255.0
    sat = (region.max(axis=1) - region.min(axis=1)) * 255
    coloured = region[sat >= SATURATION_MIN]
    if coloured.size == 0:
        return 0
    hues = np.array([colorsys.rgb_to_hsv(*c)[0] * 360 for c in coloured])
    want = colorsys.rgb_to_hsv(*rgb)[0] * 360
    gap = np.abs((hues - want + 180) % 360 - 180)
    return int(np.sum(gap <= HUE_TOL_DEG))


def check_replay_in_browser(run: Path, tmp_path: Path, **options) -> dict[str, object]:
    result = Result.load(run)
    rep = replay(result, serve=False, trails=False, **options)
    html = rep.save_html(tmp_path / "replay.html")
    early = screenshot(html, tmp_path / f"frame_{EARLY_MS}ms.png", EARLY_MS)
    late = screenshot(html, tmp_path / f"frame_{LATE_MS}ms.png", LATE_MS)
    assert early.shape == late.shape == (HEIGHT, WIDTH, 3)
    colors = rep.scene.vizs and [np.array(v.visual_model.geometryObjects[0].meshColor[:3])
                                  for v in rep.scene.vizs]
    boxes = arm_boxes(rep, result)
    counts = []
    for k, (box, rgb) in enumerate(zip(boxes, colors, strict=True)):
        n_early, n_late = hue_pixels(early, box, rgb), hue_pixels(late, box, rgb)
        counts.append((n_early, n_late))
        role = "leader" if k == 0 else f"follower {k}"
        assert min(n_early, n_late) >= MIN_ARM_PIXELS, (
            f"{role} not drawn in its box {box}: {n_early} / {n_late} pixels of its hue "
            f"(screenshots in {tmp_path})")
    changed = np.any(np.abs(early - late) > 30, axis=2)
    in_boxes = sum(int(changed[y0:y1, x0:x1].sum()) for x0, y0, x1, y1 in boxes)
    assert in_boxes >= MIN_CHANGED_PIXELS, f"frames barely differ ({in_boxes} px); see {tmp_path}"
    return {"counts": counts, "changed": in_boxes, "html": html}


def test_paper_case1_replay_draws_every_arm_and_moves(paper_run, tmp_path):
    info = check_replay_in_browser(paper_run, tmp_path)
    assert len(info["counts"]) == 5


@pytest.mark.slow
def test_panda_team_replay_draws_every_arm_and_moves(panda_run, tmp_path):
    check_replay_in_browser(panda_run, tmp_path)
