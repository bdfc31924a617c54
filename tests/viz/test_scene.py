"""The scene mrms sends to Meshcat: coloured meshes for every arm, animation, HTML file.

These tests read the recorded meshcat commands (msgpack) instead of a browser:
every geometry object must arrive as a mesh with the arm's colour (never as a
DAE file, whose colours meshcat 0.3.2 ignores), and the animation must hold
the placements Pinocchio computes for the sampled configurations.
"""

from __future__ import annotations

import os
import stat

import meshcat
import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from mrms.errors import ConfigError, DimensionError, ResultFileError
from mrms.results.result import Result
from mrms.robots import builtin_arm_names, load_arm
from mrms.viz import export_html, replay
from mrms.viz._scene import TeamScene, colored_geometry
from mrms.viz._window import SceneRecorder, pack, pack_transform
from mrms.viz.colors import LEADER_COLOR, rgb_to_int
from mrms.viz.replay import frame_samples, team_colors
from tests._tolerances import SEED
from tests.viz._helpers import FLOAT32_ATOL, synthetic_result

DAE_ARMS = ("panda", "ur5", "kinova", "z1")


def _decoded(recorder: SceneRecorder) -> list[dict]:
    return [umsgpack.unpackb(c) for c in recorder.commands()]


def _mesh_objects(commands: list[dict], root: str) -> dict[str, dict]:
    """set_object commands under ``root``'s visuals, by path."""
    return {c["path"]: c["object"] for c in commands
            if c["type"] == "set_object" and c["path"].startswith(f"/meshcat/{root}/visuals/")}


def _track(track: dict, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of a packed animation track (float32 msgpack extensions)."""
    assert track["times"].type == track["values"].type == 0x17
    times = np.frombuffer(track["times"].data, dtype="<f4")
    return times, np.frombuffer(track["values"].data, dtype="<f4").reshape(times.size, width)


def _scene(arms, colors, geometry="visual"):
    rec = SceneRecorder()
    vis = meshcat.Visualizer(window=rec)
    return TeamScene(vis, arms, colors, geometry=geometry), rec


@pytest.mark.parametrize("name", builtin_arm_names())
@pytest.mark.parametrize("geometry", ["visual", "collision"])
def test_every_registry_arm_arrives_as_meshes_in_its_team_colour(name, geometry):
    arm = load_arm(name)
    colors = team_colors(2)
    scene, rec = _scene([arm, arm], colors, geometry)
    cmds = _decoded(rec)
    n_geoms = len(arm.geometry(geometry).geometryObjects)
    for k in (0, 1):
        objs = _mesh_objects(cmds, scene.roots[k])
        assert len(objs) == n_geoms, f"{name} {geometry}: {len(objs)} of {n_geoms} objects sent"
        for path, obj in objs.items():
            inner = obj["object"]
            assert inner["type"] != "_meshfile_object", f"{path} sent as a mesh file"
            (material,) = obj["materials"]
            assert material["color"] == rgb_to_int(colors[k]), path
    # the arm's own (cached) geometry is untouched
    assert all(o.meshColor[3] >= 0 for o in arm.geometry(geometry).geometryObjects)


@pytest.mark.parametrize("name", DAE_ARMS)
def test_colored_geometry_sends_vertices_and_leaves_the_arm_alone(name):
    arm = load_arm(name)
    original = arm.geometry("visual")
    paths = [o.meshPath for o in original.geometryObjects]
    copy = colored_geometry(original, (0.1, 0.2, 0.3))
    assert [o.meshPath for o in original.geometryObjects] == paths
    assert any(p.lower().endswith(".dae") for p in paths)
    for obj in copy.geometryObjects:
        assert obj.meshPath == "" or obj.meshPath.isupper()  # primitives keep "CYLINDER" etc.
        np.testing.assert_allclose(obj.meshColor, [0.1, 0.2, 0.3, 1.0])
        np.testing.assert_allclose(obj.meshScale, 1.0)


def test_pack_transform_is_byte_identical_to_meshcat_lowering():
    from meshcat.commands import SetTransform
    from meshcat.path import Path

    M = np.random.default_rng(SEED).normal(size=(4, 4))
    for name in ("a", "x" * 40, "y" * 300):
        path = f"/meshcat/{name}"
        assert pack_transform(path, M) == pack(SetTransform(M, Path(("meshcat", name))).lower())


def test_display_places_each_mesh_where_pinocchio_puts_it():
    arm = load_arm("panda")
    scene, rec = _scene([arm, arm], team_colors(2))
    rng = np.random.default_rng(SEED)
    q = np.stack([arm.q_home, arm.from_coordinates(arm.s_home + rng.uniform(-0.3, 0.3, arm.nv))])
    scene.display(q)
    cmds = {c["path"]: c for c in _decoded(rec) if c["type"] == "set_transform"}
    geom = arm.geometry("visual")
    data, gdata = arm.model.createData(), geom.createData()
    for k in (0, 1):
        pin.forwardKinematics(arm.model, data, q[k])
        pin.updateGeometryPlacements(arm.model, data, geom, gdata)
        for obj, M in zip(geom.geometryObjects, gdata.oMg, strict=True):
            path = f"/meshcat/{scene.roots[k]}/visuals/{obj.name}"
            sent = np.array(cmds[path]["matrix"]).reshape(4, 4).T
            np.testing.assert_allclose(sent, M.homogeneous, atol=FLOAT32_ATOL)
        base = np.array(cmds[f"/meshcat/{scene.roots[k]}"]["matrix"]).reshape(4, 4).T
        np.testing.assert_allclose(base, scene.bases[k], atol=FLOAT32_ATOL)


def test_replay_animation_holds_pinocchio_placements_of_the_sampled_frames(panda_run):
    result = Result.load(panda_run)
    rep = replay(result, serve=False, fps=10, speed=2.0, geometry="collision")
    idx = frame_samples(result.t, speed=2.0, fps=10)
    assert rep.n_frames == idx.size and rep.url is None
    anim = umsgpack.unpackb(rep._recorder.commands()[-1])
    assert anim["type"] == "set_animation"
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    arm = load_arm("panda")
    geom = arm.geometry("collision")
    data, gdata = arm.model.createData(), geom.createData()
    k, j = 3, idx.size // 2  # follower 3, middle frame
    pin.forwardKinematics(arm.model, data, result.q[idx[j], k])
    pin.updateGeometryPlacements(arm.model, data, geom, gdata)
    root = rep.scene.roots[k]
    checked = 0
    for obj, M in zip(geom.geometryObjects, gdata.oMg, strict=True):
        clip = clips.get(f"/meshcat/{root}/visuals/{obj.name}")
        if obj.parentJoint == 0:
            assert clip is None  # the fixed base is not animated
            continue
        assert clip["fps"] == 10
        tracks = {tr["name"]: tr for tr in clip["tracks"]}
        times, position = _track(tracks[".position"], 3)
        np.testing.assert_array_equal(times, np.arange(idx.size))
        np.testing.assert_allclose(position[j], M.translation, atol=FLOAT32_ATOL)
        x, y, z, w = map(float, _track(tracks[".quaternion"], 4)[1][j])
        R = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        np.testing.assert_allclose(R, M.rotation, atol=FLOAT32_ATOL)
        checked += 1
    assert checked >= 10
    assert not any(p.endswith("<object>") for p in clips)  # no colour tracks by index


def test_colour_by_error_animates_followers_only(paper_run):
    result = Result.load(paper_run)
    rep = replay(result, serve=False, color_by="error", fps=5)
    anim = umsgpack.unpackb(rep._recorder.commands()[-1])
    colour = {a["path"]: a["clip"]["tracks"][0] for a in anim["animations"]
              if a["path"].endswith("/<object>")}
    n_geoms = len(load_arm("paper-2link").geometry("visual").geometryObjects)
    assert len(colour) == 4 * n_geoms  # followers 1..4, every mesh
    assert not any(rep.scene.roots[0] in p for p in colour)  # the leader stays gold
    follower1 = [tr for p, tr in colour.items() if rep.scene.roots[1] in p][0]
    assert follower1["name"] == ".material.color" and follower1["type"] == "color"
    times, values = _track(follower1, 3)
    assert values.shape == (rep.n_frames, 3) and times.size == rep.n_frames
    assert np.ptp(values, axis=0).max() > 0.05  # the colour changes as the error decays
    leader_objs = _mesh_objects(_decoded(rep._recorder), rep.scene.roots[0])
    assert {o["materials"][0]["color"] for o in leader_objs.values()} == {rgb_to_int(LEADER_COLOR)}


def test_trails_follow_the_tip_frame(paper_run):
    result = Result.load(paper_run)
    rep = replay(result, serve=False)
    cmds = {c["path"]: c for c in _decoded(rep._recorder) if c["type"] == "set_object"}
    arm = load_arm("paper-2link")
    data = arm.model.createData()
    fid = arm.model.getFrameId(arm.ee_frame)
    for k, root in enumerate(rep.scene.roots):
        line = cmds[f"/meshcat/{root}/trail"]["object"]
        assert line["object"]["type"] == "Line"
        pos = line["geometries"][0]["data"]["attributes"]["position"]
        pts = np.frombuffer(pos["array"].data, dtype=np.float32).reshape(-1, 3)
        pin.framesForwardKinematics(arm.model, data, result.q[-1, k])
        np.testing.assert_allclose(pts[-1], data.oMf[fid].translation, atol=FLOAT32_ATOL)
    no_trails = replay(result, serve=False, trails=False)
    assert not any(c["path"].endswith("/trail") for c in _decoded(no_trails._recorder))


def test_html_is_self_contained_and_written_atomically(paper_run, tmp_path):
    out = tmp_path / "sub" / "replay.html"
    path = export_html(paper_run, out, fps=10, geometry="collision")
    assert path == out and out.is_file()
    assert sorted(p.name for p in out.parent.iterdir()) == ["replay.html"]  # no temp left
    text = out.read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in text and "handle_command_bytearray" in text
    assert "<script src" not in text and "<link" not in text  # nothing loaded from elsewhere
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask
    # overwrite in place: a second export replaces the first atomically
    export_html(paper_run, out, fps=5, geometry="collision")
    assert out.stat().st_size < len(text.encode())
    assert sorted(p.name for p in out.parent.iterdir()) == ["replay.html"]


def test_html_size_scales_with_frames_not_with_samples(paper_run):
    small = len(replay(paper_run, serve=False, fps=5).html())
    large = len(replay(paper_run, serve=False, fps=30).html())
    faster = len(replay(paper_run, serve=False, fps=30, speed=6.0).html())
    assert small < large
    assert abs(faster - small) < 0.05 * small  # speed 6 at 30 fps = the frames of 5 fps


# -------------------------------------------------------------------- errors
def test_bad_options_name_the_valid_choices(paper_run):
    cases = [
        ({"color_by": "speed"}, r"color_by must be one of \['index', 'error', 'material'\]"),
        ({"layout": "grid"}, r"layout must be one of \['auto', 'row', 'rows', 'circle'\]"),
        ({"geometry": "mesh"}, r"geometry must be one of \['light', 'visual', 'collision'\]"),
        ({"geometry": "visul"}, r"got 'visul' \(did you mean 'visual'\?\)"),
        ({"speed": 0}, r"speed \(1 = real time\) must be a finite number > 0, got 0"),
        ({"speed": float("inf")}, r"speed \(1 = real time\) must be a finite number > 0"),
        ({"fps": 0}, r"fps must be a finite number in \(0, 240\], got 0"),
        ({"fps": 1000}, r"fps must be a finite number in \(0, 240\], got 1000"),
        ({"trails": "yes"}, r"trails must be true or false, got 'yes'"),
        ({"spacing": -1.0}, r"spacing must be a finite number > 0 \[m\], got -1\.0"),
    ]
    for options, message in cases:
        with pytest.raises(ConfigError, match=message):
            replay(paper_run, serve=False, **options)
    with pytest.raises(ConfigError, match="export_html does not start a server; remove option"):
        export_html(paper_run, "x.html", port=7000)


def test_results_without_usable_arms_say_what_to_do(tmp_path):
    q = np.zeros((3, 2, 2))
    with pytest.raises(ResultFileError, match=r"no 'arms' list .* pass arms="):
        replay(synthetic_result([], q), serve=False)
    with pytest.raises(ResultFileError, match=r"follower 1's arm 'no-such-arm'.*pass arms="):
        replay(synthetic_result(["paper-2link", "no-such-arm"], q), serve=False)
    with pytest.raises(DimensionError, match=r"holds 2 arms .* but 3 arm names"):
        replay(synthetic_result(["paper-2link"] * 3, q), serve=False)
    with pytest.raises(DimensionError, match=r"panda has nq=7 but the result's configurations"):
        replay(synthetic_result(["paper-2link", "panda"], q), serve=False)
    with pytest.raises(ResultFileError, match="no such result file"):
        replay(tmp_path / "missing", serve=False)
    # arms= rescues a result whose names cannot be loaded
    arm = load_arm("paper-2link")
    rep = replay(synthetic_result(["a", "b"], q), serve=False, arms=[arm, "paper-2link"])
    assert rep.n_frames == frame_samples(np.arange(3) * 0.01).size
