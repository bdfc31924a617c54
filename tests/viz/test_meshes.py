"""Mesh files in the replay: every part, in metres, with the materials' colours (#13 item 7).

Two independent readings are compared: what mrms sends (trimesh) against
Coal's loader (what Pinocchio loads for collisions) and against the numbers
written into the test files; on real vendor files (the corpus fetched by
``.ci/run``) UR5e's two-part base and KR210's 18-part, inch-unit base.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import meshcat
import numpy as np
import pytest
import umsgpack

from mrms.robots import load_arm
from mrms.viz._meshes import LIGHT_TRIANGLES_PER_ARM, arm_meshes, decimate, load_mesh_file
from mrms.viz._scene import TeamScene
from mrms.viz._window import SceneRecorder
from mrms.viz.colors import rgb_to_int
from mrms.viz.replay import team_colors
from tests.viz._mesh_files import (
    urdf_with_visual_mesh,
    write_multimaterial_obj,
    write_multipart_dae,
)

ROBOTS = Path(__file__).resolve().parents[2] / "robots"
PARTS = [(1.0, (0.0, 0.0, 0.0), (0.9, 0.1, 0.1)), (2.0, (10.0, 0.0, 0.0), (0.1, 0.8, 0.1)),
         (1.0, (0.0, 10.0, 0.0), (0.1, 0.1, 0.9))]
INCH = 0.0254


def _corpus() -> Path:
    env = os.environ.get("MRMS_CORPUS_DIR", "").strip()
    return Path(env).expanduser() if env else Path.home() / ".cache" / "mrms" / "corpus"


def _vendor(rel: str) -> Path:
    path = _corpus() / rel
    if not path.is_file():
        pytest.skip(f"vendor corpus file {path} absent (.ci/run fetches it with "
                    "tests/corpus/fetch.py)")
    return path


def _colour_set(colors: np.ndarray) -> set[tuple[float, ...]]:
    """Distinct colours, each channel rounded to 0.01 (materials are stored as bytes)."""
    return {tuple(round(float(x), 2) for x in c) for c in np.unique(colors, axis=0)}


def _coal(path: Path):
    import coal

    return coal.MeshLoader().load(str(path), np.ones(3))


# ------------------------------------------------------------------ loading
def test_a_multipart_collada_file_loads_every_part_in_metres_with_its_colours(tmp_path):
    n = write_multipart_dae(tmp_path / "m.dae", PARTS, meter=INCH)
    mesh = load_mesh_file(tmp_path / "m.dae")
    assert mesh.n_parts == 3 and mesh.n_triangles == n == _coal(tmp_path / "m.dae").num_tris
    assert mesh.unit_scale == INCH
    # the parts' node offsets and sizes, in inches, converted to metres
    np.testing.assert_allclose(mesh.vertices.min(axis=0), np.array([-0.5, -1.0, -1.0]) * INCH,
                               atol=1e-6, rtol=0)
    np.testing.assert_allclose(mesh.vertices.max(axis=0), np.array([11.0, 10.5, 1.0]) * INCH,
                               atol=1e-6)
    assert _colour_set(mesh.colors) == {p[2] for p in PARTS}
    coal_v = _coal(tmp_path / "m.dae").vertices()  # Coal ignores the unit: 39x larger
    assert np.ptp(coal_v[:, 0]) == pytest.approx(np.ptp(mesh.vertices[:, 0]) / INCH, rel=1e-5)


def test_a_multimaterial_obj_keeps_one_colour_per_material(tmp_path):
    n = write_multimaterial_obj(tmp_path / "m.obj", PARTS[:2])
    mesh = load_mesh_file(tmp_path / "m.obj")
    assert mesh.n_parts == 2 and mesh.n_triangles == n == _coal(tmp_path / "m.obj").num_tris
    assert _colour_set(mesh.colors) == {PARTS[0][2], PARTS[1][2]}


def test_decimation_reaches_its_budget_and_keeps_the_shape():
    arm = load_arm("panda")
    full = arm_meshes(arm, "visual")
    light = arm_meshes(arm, "light")
    total_full = sum(m.n_triangles for m in full if m is not None)
    total_light = sum(m.n_triangles for m in light if m is not None)
    assert total_full > 3 * LIGHT_TRIANGLES_PER_ARM
    assert 0.8 * LIGHT_TRIANGLES_PER_ARM <= total_light <= 1.02 * LIGHT_TRIANGLES_PER_ARM
    for a, b in zip(full, light, strict=True):
        if a is None:
            continue
        extent = np.ptp(a.vertices, axis=0).max()
        np.testing.assert_allclose(b.vertices.min(axis=0), a.vertices.min(axis=0),
                                   atol=0.05 * extent)
        np.testing.assert_allclose(b.vertices.max(axis=0), a.vertices.max(axis=0),
                                   atol=0.05 * extent)
    small = decimate(full[0], 10**9)
    assert small is full[0]


# -------------------------------------------------------------- in the scene
def _mesh_arm(tmp_path: Path, mesh_file: str, scale: str = "1 1 1"):
    text = urdf_with_visual_mesh((ROBOTS / "paper_2link.urdf").read_text(), mesh_file, scale)
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text)
    return load_arm(urdf)


def _sent(scene: TeamScene, rec: SceneRecorder, k: int) -> list[dict]:
    """Geometries of arm ``k``'s visual meshes as sent (decoded msgpack)."""
    out = []
    for c in (umsgpack.unpackb(b) for b in rec.commands()):
        if c["type"] == "set_object" and c["path"].startswith(f"/meshcat/{scene.roots[k]}/"):
            obj = c["object"]
            if obj["geometries"] and obj["geometries"][0]["type"] == "BufferGeometry":
                out.append(obj)
    return out


def _triangles(obj: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    g = obj["geometries"][0]["data"]
    index = g["index"]
    dtype = {0x14: "<u2", 0x16: "<u4"}[index["array"].type]
    faces = np.frombuffer(index["array"].data, dtype=dtype).reshape(-1, 3)
    pos = np.frombuffer(g["attributes"]["position"]["array"].data, dtype="<f4").reshape(-1, 3)
    col = g["attributes"].get("color")
    colors = None if col is None else np.frombuffer(col["array"].data, "<f4").reshape(-1, 3)
    return faces, pos, colors


@pytest.mark.parametrize("color_by_material", [False, True])
def test_the_scene_sends_every_triangle_scaled_and_coloured(tmp_path, color_by_material):
    n = write_multipart_dae(tmp_path / "m.dae", PARTS, meter=INCH)
    arm = _mesh_arm(tmp_path, "m.dae", scale="2 2 2")
    rec = SceneRecorder()
    colors = team_colors(2)
    scene = TeamScene(meshcat.Visualizer(window=rec), [arm, arm], colors, geometry="visual",
                      material_colors=color_by_material)
    for k in (0, 1):
        (obj,) = _sent(scene, rec, k)
        faces, pos, vcol = _triangles(obj)
        assert faces.shape[0] == n and faces.max() < pos.shape[0]
        np.testing.assert_allclose(pos.max(axis=0), 2 * INCH * np.array([11.0, 10.5, 1.0]),
                                   atol=1e-6)
        (material,) = obj["materials"]
        if color_by_material:
            assert material["vertexColors"] and material["color"] == 0xFFFFFF
            assert _colour_set(vcol) == {p[2] for p in PARTS}
        else:
            assert vcol is None and material["color"] == rgb_to_int(colors[k])


def test_a_mesh_trimesh_cannot_read_falls_back_to_coal(tmp_path, monkeypatch):
    write_multipart_dae(tmp_path / "m.dae", PARTS)
    arm = _mesh_arm(tmp_path, "m.dae")
    monkeypatch.setattr("mrms.viz._meshes._load", lambda path: None)
    (mesh,) = [m for m in arm_meshes(arm, "visual") if m is not None]
    assert mesh.n_triangles == 36 and mesh.colors is None


# ------------------------------------------------------------ vendor meshes
def test_ur5e_two_part_base_arrives_whole():
    base = _vendor("robosuite-1.5.2/robosuite/models/assets/robots/ur5e/meshes/base.dae")
    mesh = load_mesh_file(base)
    assert mesh.n_parts == 2 and mesh.n_triangles == _coal(base).num_tris
    assert mesh.colors is not None and len(np.unique(mesh.colors, axis=0)) == 2


def test_kr210_base_arrives_whole_and_in_metres():
    root = "rtb-data-2.0.0/rtbdata/xacro/kuka_description/kuka_kr210/meshes/kr210l150/"
    visual = _vendor(root + "visual/base_link.dae")
    collision = _vendor(root + "collision/base_link.stl")
    mesh = load_mesh_file(visual)
    assert mesh.n_parts == 18 and mesh.unit_scale == INCH
    assert mesh.n_triangles == _coal(visual).num_tris
    # the vendor's collision mesh is in metres: the converted visual mesh covers the same box
    import trimesh

    box = trimesh.load(collision).bounds
    np.testing.assert_allclose([mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)], box,
                               atol=0.02)


def test_kr210_replay_spacing_comes_from_metres(tmp_path):
    from mrms.viz.layout import reach

    root = _corpus() / "rtb-data-2.0.0/rtbdata/xacro/kuka_description/kuka_kr210"
    urdf = root / "urdf/kr210l150.urdf"
    if not urdf.is_file():
        pytest.skip(f"vendor corpus file {urdf} absent")
    share = tmp_path / "share"  # the URDF says package://kuka_kr210_support/...
    share.mkdir()
    shutil.copytree(root / "meshes", share / "kuka_kr210_support" / "meshes")
    arm = load_arm(urdf, package_dirs=[share])
    r = reach(arm, "visual")
    assert 2.5 < r < 4.5, f"KR210 (about 3.1 m of reach) got {r:.2f} m"
