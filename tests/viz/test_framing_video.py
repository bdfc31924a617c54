"""The replay frames the team, labels it, shows lag and error scale, and makes videos (#19).

Scene-level checks read the recorded meshcat commands; picture checks use
headless Chromium (skipped with the reason when it is absent) and count
pixels of each arm's hue: nothing is compared against stored images, and
nothing depends on timing.
"""

from __future__ import annotations

import colorsys
import io
import stat
from pathlib import Path

import numpy as np
import pytest
import umsgpack

from mrms.cli.main import main
from mrms.palette import LEADER_COLOR, team_colors
from mrms.results.result import Result
from mrms.viz import replay
from mrms.viz._browser import find_chromium
from mrms.viz._scene import GHOST_OPACITY
from tests.viz._helpers import MIN_CHANGED_PIXELS, SATURATION_MIN

needs_chromium = pytest.mark.skipif(
    find_chromium() is None,
    reason="chromium is not on PATH (.ci/run installs Debian's chromium package)")

#: Acceptance of #19: at 1280 x 800, every arm of panda9's default replay is this tall.
MIN_ARM_HEIGHT_PX = 150
#: Hue tolerance for telling the arms apart (panda9's followers are 29° apart).
ARM_HUE_TOL_DEG = 12.0
#: Acceptance of #19: the default replay of 9 Pandas stays below this size.
MAX_PANDA9_HTML_BYTES = 10_000_000


def _commands(rep) -> list[dict]:
    return [umsgpack.unpackb(c) for c in rep._recorder.commands()]


def _png_rgb(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def hue_mask(img: np.ndarray, rgb, tol: float = ARM_HUE_TOL_DEG) -> np.ndarray:
    """Pixels that are clearly coloured and of ``rgb``'s hue."""
    from matplotlib.colors import rgb_to_hsv

    x = img / 255.0
    sat = (x.max(axis=2) - x.min(axis=2)) * 255
    hue = rgb_to_hsv(x)[..., 0] * 360
    want = colorsys.rgb_to_hsv(*rgb)[0] * 360
    return (sat >= SATURATION_MIN) & (np.abs((hue - want + 180) % 360 - 180) <= tol)


def arm_heights(img: np.ndarray, n_arms: int) -> list[int]:
    """Vertical pixel extent of each arm's hue (labels excluded: they are drawn thin)."""
    out = []
    for rgb in team_colors(n_arms):
        rows = np.flatnonzero(hue_mask(img, rgb).sum(axis=1) >= 3)
        out.append(int(rows.max() - rows.min()) if rows.size else 0)
    return out


# ------------------------------------------------------------ the scene itself
def test_labels_name_every_arm_and_the_colour_bar_comes_with_error_colours(paper_run):
    rep = replay(paper_run, serve=False, fps=5)
    cmds = _commands(rep)
    labels = [c for c in cmds if c["type"] == "set_object" and "/labels/" in c["path"]]
    assert len(labels) == 5
    for c in labels:
        (material,) = c["object"]["materials"]
        assert material["transparent"] and material["map"]  # a text image on a quad
    assert not any(c["path"].endswith("/colorbar") for c in cmds)
    err = _commands(replay(paper_run, serve=False, fps=5, color_by="error"))
    assert sum(c["path"].endswith("/colorbar") and c["type"] == "set_object" for c in err) == 1
    bare = _commands(replay(paper_run, serve=False, fps=5, labels=False))
    assert not any("/labels/" in c["path"] for c in bare)


def test_arm_labels_say_the_role_and_the_arm_when_the_team_mixes_arms():
    from mrms.robots import load_arm
    from mrms.viz.replay import arm_labels

    a, b = load_arm("paper-2link"), load_arm("chain-2")
    assert arm_labels([a, a, a]) == ["leader", "follower 1", "follower 2"]
    assert arm_labels([a, b]) == ["leader (paper-2link)", "follower 1 (chain-2)"]


def test_the_ghost_is_the_leader_drawn_translucent_on_every_follower(paper_run):
    rep = replay(paper_run, serve=False, fps=5, ghost=True)
    scene = rep.scene
    assert len(scene.ghost_vizs) == 4
    cmds = _commands(rep)
    ghosts = [c for c in cmds if c["type"] == "set_object" and "_ghost_leader_on_follower" in
              c["path"] and c["object"]["geometries"]]
    assert ghosts
    for c in ghosts:
        (material,) = c["object"]["materials"]
        assert material["opacity"] == pytest.approx(GHOST_OPACITY) and material["transparent"]
    # each ghost stands on its follower's base and moves exactly like the leader
    anim = next(c for c in cmds if c["type"] == "set_animation")
    tracks = {a["path"]: a["clip"]["tracks"] for a in anim["animations"]}
    leader_paths = sorted(p for p in tracks if "/00_leader_" in p)
    for k in range(1, 5):
        ghost_paths = sorted(p for p in tracks if f"_ghost_leader_on_follower{k}/" in p)
        assert len(ghost_paths) == len(leader_paths) > 0
        for lp, gp in zip(leader_paths, ghost_paths, strict=True):
            assert tracks[lp][0]["values"].data == tracks[gp][0]["values"].data
        base = [c for c in cmds if c["type"] == "set_transform"
                and c["path"].endswith(f"_ghost_leader_on_follower{k}")]
        np.testing.assert_allclose(np.array(base[-1]["matrix"]).reshape(4, 4).T,
                                   scene.bases[k], atol=1e-6)


def test_spacing_follows_the_motion_and_the_camera_sees_every_point(paper_run):
    from mrms.viz.layout import FOV_DEG, FRAME_BORDER

    rep = replay(paper_run, serve=False, fps=5, layout="row")
    scene = rep.scene
    boxes = scene.world_boxes()
    # neighbouring swept boxes do not overlap along the row
    for a, b in zip(boxes[:-1], boxes[1:], strict=True):
        assert a[:, 0].max() < b[:, 0].min()
    # every framed point projects inside the frame for the design aspect (4:3)
    target, eye = scene.camera
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0, 0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    pts = np.array(scene.camera_fit["points"]) + target
    rel = pts - eye
    depth = rel @ f
    tan_v = np.tan(np.radians(FOV_DEG) / 2)
    limit = 1 - FRAME_BORDER + 1e-3  # the page's points are rounded to 0.1 mm
    assert np.all(np.abs(rel @ r) / (depth * tan_v * 4 / 3) <= limit)
    assert np.all(np.abs(rel @ u) / (depth * tan_v) <= limit)


# ------------------------------------------------------------------ pictures
@pytest.fixture(scope="module")
def panda9_short(tmp_path_factory) -> Path:
    """panda9 for 2 s (the layout and framing follow the recorded motion)."""
    out = tmp_path_factory.mktemp("panda9")
    assert main(["run", "panda9", "--duration", "2", "--quiet", "--out", str(out)]) in (0, 5)
    return out


def _panda9_check(run: Path, tmp_path: Path) -> list[list[int]]:
    from mrms.viz._browser import HeadlessBrowser

    html = tmp_path / "panda9.html"
    assert main(["replay", str(run), "--html", str(html)]) == 0  # the default replay, CLI
    assert html.stat().st_size < MAX_PANDA9_HTML_BYTES
    duration = float(Result.load(run).t[-1])
    heights = []
    with HeadlessBrowser(1280, 800) as browser:
        browser.load(html)
        for t in (0.0, 0.5 * duration, duration):
            browser.evaluate(f"mrms_seek({t!r})")
            png = browser.screenshot()
            (tmp_path / f"panda9_t{t:g}.png").write_bytes(png)
            heights.append(arm_heights(_png_rgb(png), 9))
    for h in heights:
        assert min(h) >= MIN_ARM_HEIGHT_PX, (
            f"arm heights {h} px (leader first); need >= {MIN_ARM_HEIGHT_PX}; screenshots in "
            f"{tmp_path}")
    return heights


@pytest.mark.slow  # 87 s in headless Chromium; the corpus replays check arms whole by default
@needs_chromium
def test_panda9_default_replay_draws_each_arm_at_least_150_px_tall(panda9_short, tmp_path):
    _panda9_check(panda9_short, tmp_path)


@pytest.mark.slow
@needs_chromium
def test_panda9_full_run_default_replay_draws_each_arm_at_least_150_px_tall(tmp_path):
    run = tmp_path / "run"
    assert main(["run", "panda9", "--quiet", "--out", str(run)]) == 0
    _panda9_check(run, tmp_path)


@pytest.mark.slow  # 64 s; test_the_ghost_is_the_leader_drawn_translucent_on_every_follower is fast
@needs_chromium
def test_the_ghost_shows_gold_over_each_follower(paper_run, tmp_path):
    from mrms.viz._browser import HeadlessBrowser

    rep = replay(paper_run, serve=False, fps=10, ghost=True, labels=False, trails=False)
    html = rep.save_html(tmp_path / "ghost.html")
    with HeadlessBrowser(800, 600) as browser:
        browser.load(html)
        browser.evaluate("mrms_seek(1.0)")
        img = _png_rgb(browser.screenshot())
    gold = hue_mask(img, LEADER_COLOR, tol=25)
    from tests.viz.test_browser import arm_boxes

    boxes = arm_boxes(rep, Result.load(paper_run))
    for k, (x0, y0, x1, y1) in enumerate(boxes[1:], start=1):
        assert gold[y0:y1, x0:x1].sum() >= 40, f"no ghost over follower {k}; see {tmp_path}"


# ---------------------------------------------------------------------- video
def _mp4_frames(path: Path) -> list[np.ndarray]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3).astype(np.int16) for f in reader]


def _changed(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.sum(np.any(np.abs(a - b) > 30, axis=2)))


@needs_chromium
def test_mp4_of_a_short_clip_has_every_frame_and_they_differ(paper_run, tmp_path, capsys):
    out = tmp_path / "clip.mp4"
    assert main(["replay", str(paper_run), "--mp4", str(out), "--speed", "2", "--video-fps",
                 "4", "--video-size", "320x240", "--quiet"]) == 0
    assert "wrote" in capsys.readouterr().out
    from mrms.results._atomic import usual_mode

    assert stat.S_IMODE(out.stat().st_mode) == usual_mode()  # not mkstemp's 0600
    frames = _mp4_frames(out)
    assert len(frames) == int(3.5 * 4 / 2) + 1  # floor(duration * fps / speed) + 1
    assert all(f.shape == (240, 320, 3) for f in frames)
    for f in frames:  # every frame shows the team: plenty of saturated pixels
        sat = f.max(axis=2) - f.min(axis=2)
        assert np.sum(sat >= SATURATION_MIN) > 500
    assert _changed(frames[0], frames[-1]) >= MIN_CHANGED_PIXELS / 4
    assert sum(_changed(a, b) > 0 for a, b in zip(frames[:-1], frames[1:], strict=True)) >= \
        len(frames) - 2


@pytest.mark.slow  # 62 s; the MP4 test above renders a clip by default
@needs_chromium
def test_gif_frames_differ(paper_run, tmp_path):
    from PIL import Image, ImageSequence

    from mrms.viz import render_video  # the public name (examples use it)

    out = render_video(paper_run, tmp_path / "clip.gif", width=240, height=180, fps=2,
                       speed=2.0, progress=False)
    with Image.open(out) as gif:
        frames = [np.asarray(f.convert("RGB"), dtype=np.int16) for f in ImageSequence.Iterator(gif)]
    assert len(frames) == int(3.5 * 2 / 2) + 1
    assert _changed(frames[0], frames[-1]) > 50


@needs_chromium
def test_bad_video_options_are_refused(paper_run, tmp_path):
    from mrms.errors import ConfigError
    from mrms.viz import render_video

    with pytest.raises(ConfigError, match=r"video file must end in one of \['.mp4', '.gif'\]"):
        render_video(paper_run, tmp_path / "x.avi")
    with pytest.raises(ConfigError, match=r"video width must be an even number"):
        render_video(paper_run, tmp_path / "x.mp4", width=321)
    with pytest.raises(ConfigError, match=r"remove option 'port'"):
        render_video(paper_run, tmp_path / "x.mp4", port=7000)
