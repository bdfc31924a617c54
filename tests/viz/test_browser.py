"""The exported HTML in a real browser: headless Chromium, offline, two animation times.

The page is opened from a file with every host name unresolvable (no
network). Each arm's screen region (its base and recorded tip path,
projected with the scene's camera) must hold pixels of the arm's hue: gold
for the leader, each follower its own.

Animation times: headless Chromium's ``--virtual-time-budget`` advances
timers exactly but runs ``requestAnimationFrame`` (which drives three.js's
animation clock) irregularly, so the playback time reached after a budget
varies from run to run. The deterministic frames are therefore taken with
the page's ``#t=SECONDS`` seek (playback time 0 after 500 ms, 3 s after
3000 ms of virtual time) and must differ; a third screenshot, playing freely
for 3000 ms, must differ from t = 0 (the animation plays by itself).
Screenshots stay in the test's temporary folder as artifacts.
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
EARLY_T, LATE_T = 0.0, 3.0  # playback times they are seeked to [s]
from mrms.viz.layout import FOV_DEG  # noqa: E402 - the scene sets it on the camera


def screenshot(html: Path, png: Path, budget_ms: int, seek: float | None = None) -> np.ndarray:
    """Open ``html`` offline in headless Chromium for ``budget_ms`` of virtual time.

    With ``seek``, the page opens paused at that playback time [s].
    """
    from PIL import Image

    profile = png.with_suffix(".profile")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--disable-background-networking", "--host-resolver-rules=MAP * ~NOTFOUND",
           f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}",
           f"--window-size={WIDTH},{HEIGHT}", f"--screenshot={png}",
           html.as_uri() + ("" if seek is None else f"#t={seek:g}")]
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
    """Screen box (x0, y0, x1, y1) around each arm's swept box, base and recorded tip path."""
    scene = rep.scene
    boxes = []
    swept = scene.world_boxes()
    for k, path in enumerate(scene.tip_paths(result.q)):
        world = (scene.bases[k, :3, :3] @ path.T).T + scene.bases[k, :3, 3]
        pts = np.vstack([scene.bases[k, :3, 3], world, swept[k]])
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
    early = screenshot(html, tmp_path / f"t{EARLY_T:g}s_after_{EARLY_MS}ms.png", EARLY_MS,
                       seek=EARLY_T)
    late = screenshot(html, tmp_path / f"t{LATE_T:g}s_after_{LATE_MS}ms.png", LATE_MS,
                      seek=LATE_T)
    playing = screenshot(html, tmp_path / f"playing_{LATE_MS}ms.png", LATE_MS)
    assert early.shape == late.shape == playing.shape == (HEIGHT, WIDTH, 3)
    colors = [np.array(v.visual_model.geometryObjects[0].meshColor[:3]) for v in rep.scene.vizs]
    boxes = arm_boxes(rep, result)
    counts = []
    for k, (box, rgb) in enumerate(zip(boxes, colors, strict=True)):
        n = [hue_pixels(img, box, rgb) for img in (early, late, playing)]
        counts.append(n)
        role = "leader" if k == 0 else f"follower {k}"
        assert min(n) >= MIN_ARM_PIXELS, (
            f"{role} not drawn in its box {box}: {n} pixels of its hue (early, late, playing; "
            f"screenshots in {tmp_path})")

    def changed(a: np.ndarray, b: np.ndarray) -> int:
        moved = np.any(np.abs(a - b) > 30, axis=2)
        return sum(int(moved[y0:y1, x0:x1].sum()) for x0, y0, x1, y1 in boxes)

    assert changed(early, late) >= MIN_CHANGED_PIXELS, f"frames barely differ; see {tmp_path}"
    assert changed(early, playing) >= MIN_CHANGED_PIXELS, (
        f"the animation did not play by itself; see {tmp_path}")
    return {"counts": counts, "changed": changed(early, late), "html": html}


def test_paper_case1_replay_draws_every_arm_and_moves(paper_run, tmp_path):
    info = check_replay_in_browser(paper_run, tmp_path)
    assert len(info["counts"]) == 5


@pytest.mark.slow
def test_panda_team_replay_draws_every_arm_and_moves(panda_run, tmp_path):
    check_replay_in_browser(panda_run, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", __import__("mrms.robots", fromlist=["x"]).builtin_arm_names())
def test_every_registry_arm_draws_with_leader_and_follower_colours(name, tmp_path):
    """A gold leader and a blue follower of each arm, side by side, at home."""
    import meshcat

    from mrms.robots import load_arm
    from mrms.viz._scene import TeamScene
    from mrms.viz._window import SceneRecorder
    from mrms.viz.replay import team_colors

    arm = load_arm(name)
    rec = SceneRecorder()
    colors = team_colors(2)
    scene = TeamScene(meshcat.Visualizer(window=rec), [arm, arm], colors)
    scene.display(np.stack([arm.q_home, arm.q_home]))
    html = rec.save_html(tmp_path / f"{name}.html")
    img = screenshot(html, tmp_path / f"{name}.png", EARLY_MS)
    for k in (0, 1):  # each arm in its half of the screen, in its own colour
        half = (0, 0, WIDTH // 2, HEIGHT) if k == 0 else (WIDTH // 2, 0, WIDTH, HEIGHT)
        mine = hue_pixels(img, half, colors[k])
        other = hue_pixels(img, half, colors[1 - k])
        assert mine >= MIN_ARM_PIXELS, f"{name}: arm {k} not drawn in its colour ({mine} px)"
        assert other < mine / 10, f"{name}: arm {k}'s half shows the other colour ({other} px)"


def test_colour_by_error_turns_a_follower_from_blue_to_red(tmp_path):
    """A follower whose error ramps from 0 to its maximum is drawn blue, then red."""
    from mrms.robots import load_arm
    from tests.viz._helpers import synthetic_result

    arm = load_arm("paper-2link")
    t = np.arange(401) * 0.01  # 4 s
    q = np.tile(arm.q_home, (t.size, 2, 1))
    result = synthetic_result(["paper-2link"] * 2, q, t=t, errors=(t / t[-1])[:, None])
    rep = replay(result, serve=False, color_by="error", trails=False, labels=False)
    html = rep.save_html(tmp_path / "error.html")
    follower = arm_boxes(rep, result)[1]  # the colour bar stands beside it, outside this box
    means = []
    for seek in (0.1, 3.9):
        img = screenshot(html, tmp_path / f"error_t{seek:g}s.png", EARLY_MS, seek=seek)
        x0, y0, x1, y1 = follower
        px = img[y0:y1, x0:x1].reshape(-1, 3)
        px = px[(px.max(axis=1) - px.min(axis=1)) >= SATURATION_MIN]
        assert len(px) >= MIN_ARM_PIXELS, f"follower not drawn at t={seek} s; see {tmp_path}"
        means.append(px.mean(axis=0))
    (r0, _, b0), (r1, _, b1) = means
    assert b0 > r0 + 60, f"small error should look blue, got RGB {means[0].round()}"
    assert r1 > b1 + 60, f"large error should look red, got RGB {means[1].round()}"
