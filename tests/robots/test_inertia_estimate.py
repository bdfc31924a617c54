"""``inertia_from``: inertials estimated from a link's geometry, checked against computations
that do not share its code (Pinocchio's closed forms, trimesh on exported meshes, a file
whose inertials were derived from its meshes)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mrms import load_arm
from mrms.errors import ConfigError, MeshNotFoundError, URDFPhysicsError
from mrms.robots import _inertia as est
from tests._tolerances import (
    INERTIA_CLOSED_FORM_RTOL,
    MESH_CAPSULE_RTOL,
    MESH_CYLINDER_RTOL,
    MESH_SPHERE_RTOL,
    MESH_STL_RTOL,
)

trimesh = pytest.importorskip("trimesh")
pin = pytest.importorskip("pinocchio")

LIMIT = '<limit lower="-2" upper="2" effort="50" velocity="3"/>'


def _geom(kind: str, geometry: str, xyz: str = "0 0 0", rpy: str = "0 0 0") -> str:
    return (f'<{kind}><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{geometry}</geometry>'
            f'</{kind}>')


def _arm(upper: str = "", fore: str = "", base: str = "", tool: str = "") -> str:
    """A 2-link arm: base -shoulder-> upper -elbow-> fore -fixed-> tool0."""
    return f"""<robot name="est">
  <link name="base">{base}</link>
  <link name="upper">{upper}</link>
  <link name="fore">{fore}</link>
  <link name="tool0">{tool}</link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>{LIMIT}</joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>{LIMIT}</joint>
  <joint name="tool" type="fixed"><parent link="fore"/><child link="tool0"/>
    <origin xyz="0 0 0.4"/></joint>
</robot>"""


def _write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _export(tmp_path: Path, mesh, name: str) -> str:
    mesh.export(tmp_path / name)
    return name


def _body(arm, joint: str):
    """Pinocchio's body of ``joint`` (fixed children lumped in)."""
    return arm.model.inertias[arm.model.getJointId(joint)]


def _assert_same_inertia(a, b, rtol: float) -> None:
    scale = max(float(np.abs(b.inertia).max()), 1e-300)
    assert a.mass == pytest.approx(b.mass, rel=rtol)
    lever = max(1.0, float(np.abs(b.lever).max()))
    np.testing.assert_allclose(a.lever, b.lever, rtol=0, atol=rtol * lever)
    np.testing.assert_allclose(a.inertia, b.inertia, rtol=0, atol=rtol * scale)


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize(("ours", "theirs"), [
    (lambda: est.box([0.1, 0.2, 0.3]), lambda m: pin.Inertia.FromBox(m, 0.1, 0.2, 0.3)),
    (lambda: est.cylinder(0.05, 0.4), lambda m: pin.Inertia.FromCylinder(m, 0.05, 0.4)),
    (lambda: est.sphere(0.07), lambda m: pin.Inertia.FromSphere(m, 0.07)),
    (lambda: est.capsule(0.05, 0.3), lambda m: pin.Inertia.FromCapsule(m, 0.05, 0.3)),
], ids=["box", "cylinder", "sphere", "capsule"])
def test_closed_forms_agree_with_pinocchio(ours, theirs):
    mine = ours()
    other = theirs(mine.mass)
    np.testing.assert_allclose(mine.inertia, other.inertia, rtol=0,
                               atol=INERTIA_CLOSED_FORM_RTOL * np.abs(other.inertia).max())
    np.testing.assert_array_equal(mine.com, np.zeros(3))


def test_volumes_of_the_closed_forms():
    assert est.box([1, 2, 3]).mass == pytest.approx(6.0, rel=1e-15)
    assert est.cylinder(1, 2).mass == pytest.approx(2 * math.pi, rel=1e-15)
    assert est.sphere(1).mass == pytest.approx(4 / 3 * math.pi, rel=1e-15)
    assert est.capsule(1, 2).mass == pytest.approx(2 * math.pi + 4 / 3 * math.pi, rel=1e-15)


def test_combine_is_pinocchios_inertia_sum():
    rng = np.random.default_rng(3)
    parts, theirs = [], pin.Inertia.Zero()
    for size in ([0.1, 0.2, 0.3], [0.3, 0.1, 0.1], [0.05, 0.05, 0.4]):
        r, t = pin.rpy.rpyToMatrix(*rng.uniform(-3, 3, 3)), rng.uniform(-1, 1, 3)
        part = est.box(size).moved(r, t)
        parts.append(part)
        theirs += pin.SE3(r, t).act(pin.Inertia.FromBox(part.mass, *size))
    mine = est.combine(parts)
    assert mine.mass == pytest.approx(theirs.mass, rel=1e-14)
    np.testing.assert_allclose(mine.com, theirs.lever, atol=1e-14)
    np.testing.assert_allclose(mine.inertia, theirs.inertia, atol=1e-14)


def test_rpy_matrix_is_urdfs_convention():
    rpy = (0.3, -1.1, 2.4)
    np.testing.assert_allclose(est.rpy_matrix(rpy), pin.rpy.rpyToMatrix(*rpy), atol=1e-15)


# ------------------------------------------------------------------ meshes vs primitives
@pytest.mark.parametrize(("primitive", "mesh", "rtol"), [
    ('<box size="0.1 0.2 0.3"/>', lambda: trimesh.creation.box(extents=[0.1, 0.2, 0.3]),
     MESH_STL_RTOL),
    ('<cylinder radius="0.05" length="0.4"/>',
     lambda: trimesh.creation.cylinder(radius=0.05, height=0.4, sections=1024),
     MESH_CYLINDER_RTOL),
    ('<sphere radius="0.07"/>', lambda: trimesh.creation.icosphere(subdivisions=5, radius=0.07),
     MESH_SPHERE_RTOL),
], ids=["box", "cylinder", "sphere"])
def test_primitive_and_its_exported_mesh_give_the_same_inertial(tmp_path, primitive, mesh, rtol):
    """Closed form vs trimesh's volume integrals over the same shape, both placed by one origin."""
    name = _export(tmp_path, mesh(), "shape.stl")
    place = dict(xyz="0.02 -0.03 0.25", rpy="0.4 -0.2 1.1")
    fore = _geom("collision", '<box size="0.05 0.05 0.3"/>', "0 0 0.15")
    closed = load_arm(_write(tmp_path, _arm(_geom("collision", primitive, **place), fore),
                             "a.urdf"), inertia_from="collision")
    meshed = load_arm(_write(tmp_path, _arm(_geom("collision", f'<mesh filename="{name}"/>',
                                                  **place), fore), "b.urdf"),
                      inertia_from="collision")
    _assert_same_inertia(_body(meshed, "shoulder"), _body(closed, "shoulder"), rtol)


def test_capsule_closed_form_vs_its_mesh():
    """URDF capsules (urdfdom 4) are estimated in closed form; trimesh's capsule as a check."""
    mesh, _ = est.mesh_properties(trimesh.creation.capsule(height=0.3, radius=0.05,
                                                           count=[128, 128]))
    closed = est.capsule(0.05, 0.3)
    assert mesh.mass == pytest.approx(closed.mass, rel=MESH_CAPSULE_RTOL)
    np.testing.assert_allclose(mesh.inertia, closed.inertia, rtol=0,
                               atol=MESH_CAPSULE_RTOL * np.abs(closed.inertia).max())
    assert mesh.mass < closed.mass  # the tessellation is inscribed: a sharp comparison


def test_scaled_mesh_is_the_scaled_shape(tmp_path):
    """``scale`` (non-uniform, and a mirror) applies to the mesh before its mass properties."""
    name = _export(tmp_path, trimesh.creation.box(extents=[1, 1, 1]), "cube.stl")
    place = dict(xyz="0.1 0 0.2", rpy="0 0.5 0")
    fore = _geom("collision", '<sphere radius="0.05"/>')
    closed = load_arm(_write(tmp_path, _arm(_geom("collision", '<box size="0.1 0.2 0.3"/>',
                                                  **place), fore), "a.urdf"),
                      inertia_from="collision")
    for scale in ("0.1 0.2 0.3", "-0.1 0.2 0.3"):
        meshed = load_arm(_write(tmp_path, _arm(_geom(
            "collision", f'<mesh filename="{name}" scale="{scale}"/>', **place), fore), "b.urdf"),
            inertia_from="collision")
        _assert_same_inertia(_body(meshed, "shoulder"), _body(closed, "shoulder"),
                             MESH_STL_RTOL)


def test_two_geometries_combine_like_one_merged_mesh(tmp_path):
    """Parallel-axis combination of two placed shapes vs one mesh holding both."""
    r1, t1 = est.rpy_matrix((0.0, 0.0, 0.7)), np.array([0.0, 0.05, 0.1])
    r2, t2 = est.rpy_matrix((0.3, 0.2, 0.0)), np.array([0.02, 0.0, 0.4])
    a = trimesh.creation.box(extents=[0.1, 0.2, 0.05])
    b = trimesh.creation.box(extents=[0.04, 0.04, 0.3])
    for mesh, r, t in ((a, r1, t1), (b, r2, t2)):
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = r, t
        mesh.apply_transform(m)
    name = _export(tmp_path, trimesh.util.concatenate([a, b]), "both.stl")
    fore = _geom("collision", '<sphere radius="0.05"/>')
    two = (_geom("collision", '<box size="0.1 0.2 0.05"/>', "0 0.05 0.1", "0 0 0.7")
           + _geom("collision", '<box size="0.04 0.04 0.3"/>', "0.02 0 0.4", "0.3 0.2 0"))
    separate = load_arm(_write(tmp_path, _arm(two, fore), "a.urdf"), inertia_from="collision")
    merged = load_arm(_write(tmp_path, _arm(_geom("collision", f'<mesh filename="{name}"/>'),
                                            fore), "b.urdf"), inertia_from="collision")
    _assert_same_inertia(_body(separate, "shoulder"), _body(merged, "shoulder"), MESH_STL_RTOL)


def test_a_file_whose_inertials_come_from_its_meshes_is_reproduced(tmp_path):
    """The inertials of this file were computed from its meshes with Pinocchio's closed forms
    (placed with SE3, summed), at 2700 kg/m³; without them, the estimate gives them back."""
    rho = 2700.0
    parts = {  # link -> [(mesh file, extents, xyz, rpy)]
        "upper": [("u1.stl", (0.08, 0.08, 0.5), (0.0, 0.0, 0.25), (0.0, 0.0, 0.0)),
                  ("u2.stl", (0.15, 0.1, 0.1), (0.03, 0.0, 0.0), (0.0, 0.0, 0.6))],
        "fore": [("f1.stl", (0.06, 0.05, 0.4), (0.0, 0.01, 0.2), (0.1, 0.0, 0.0))],
    }
    with_inertials, without = {}, {}
    for link, shapes in parts.items():
        total = pin.Inertia.Zero()
        geoms = ""
        for name, extents, xyz, rpy in shapes:
            _export(tmp_path, trimesh.creation.box(extents=extents), name)
            mass = rho * float(np.prod(extents))
            total += pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)).act(
                pin.Inertia.FromBox(mass, *extents))
            geoms += _geom("collision", f'<mesh filename="{name}"/>', " ".join(map(str, xyz)),
                           " ".join(map(str, rpy)))
        i = total.inertia
        ixx, ixy, ixz, iyy, iyz, izz = (repr(float(i[a, b])) for a, b in (
            (0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))
        inertial = (f'<inertial><origin xyz="{" ".join(repr(float(v)) for v in total.lever)}"/>'
                    f'<mass value="{float(total.mass)!r}"/><inertia ixx="{ixx}" ixy="{ixy}" '
                    f'ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>')
        with_inertials[link], without[link] = geoms + inertial, geoms
    vendor = load_arm(_write(tmp_path, _arm(**with_inertials), "vendor.urdf"))
    estimated = load_arm(_write(tmp_path, _arm(**without), "kinematic.urdf"),
                         inertia_from="collision", density=rho)
    for joint in ("shoulder", "elbow"):
        _assert_same_inertia(_body(estimated, joint), _body(vendor, joint), MESH_STL_RTOL)
    q, v, a = estimated.q_home, np.full(2, 0.3), np.full(2, -0.7)
    np.testing.assert_allclose(
        pin.rnea(estimated.model, estimated.data, q, v, a),
        pin.rnea(vendor.model, vendor.data, q, v, a), rtol=MESH_STL_RTOL, atol=0)
    assert [f.code for f in vendor.findings if f.code.startswith("inertia-")] == []
    assert {f.element for f in estimated.findings if f.code == "inertia-estimated"} == {
        "link 'upper'", "link 'fore'"}


def test_collada_units_are_honoured(tmp_path):
    from tests.viz._mesh_files import write_multipart_dae

    inch = 0.0254
    parts = [(1.0, (0.0, 0.0, 0.0), (1, 0, 0)), (2.0, (10.0, 0.0, 0.0), (0, 1, 0))]
    write_multipart_dae(tmp_path / "parts.dae", parts, meter=inch)
    arm = load_arm(_write(tmp_path, _arm(_geom("visual", '<mesh filename="parts.dae"/>'),
                                         _geom("visual", '<sphere radius="0.05"/>'))),
                   inertia_from="visual", density=1000.0)
    volume = sum((edge * inch) ** 3 for edge, _, _ in parts)
    assert _body(arm, "shoulder").mass == pytest.approx(1000.0 * volume, rel=1e-12)


# ------------------------------------------------------------------ open meshes
def test_an_open_mesh_uses_its_convex_hull_with_a_finding(tmp_path):
    cube = trimesh.creation.box(extents=[0.1, 0.2, 0.3])
    open_cube = trimesh.Trimesh(cube.vertices, cube.faces[2:], process=False)
    assert not open_cube.is_watertight
    name = _export(tmp_path, open_cube, "open.stl")
    fore = _geom("collision", '<sphere radius="0.05"/>')
    arm = load_arm(_write(tmp_path, _arm(_geom("collision", f'<mesh filename="{name}"/>'),
                                         fore)), inertia_from="collision")
    hull = [f for f in arm.findings if f.code == "inertia-convex-hull"]
    assert len(hull) == 1 and hull[0].severity == "warning"
    assert "link 'upper'" in hull[0].message and "'open.stl'" in hull[0].message
    assert _body(arm, "shoulder").mass == pytest.approx(1000.0 * 0.006, rel=MESH_STL_RTOL)


def test_a_closed_mesh_wound_inside_out_is_repaired_not_hulled(tmp_path):
    """An L-shaped closed solid (not convex) with inverted faces: its own volume, not the hull's."""
    a = trimesh.creation.box(extents=[0.3, 0.1, 0.1])
    b = trimesh.creation.box(extents=[0.1, 0.1, 0.3])
    b.apply_translation([-0.1, 0.0, 0.2])
    solid = trimesh.boolean.union([a, b], check_volume=False) if trimesh.boolean \
        .engines_available else None
    if solid is None or not solid.is_volume:
        pytest.skip("no trimesh boolean engine to build the L-shaped solid")
    inverted = trimesh.Trimesh(solid.vertices, solid.faces[:, ::-1], process=False)
    name = _export(tmp_path, inverted, "inverted.stl")
    arm = load_arm(_write(tmp_path, _arm(_geom("collision", f'<mesh filename="{name}"/>'),
                                         _geom("collision", '<sphere radius="0.05"/>'))),
                   inertia_from="collision")
    assert not [f for f in arm.findings if f.code == "inertia-convex-hull"]
    assert _body(arm, "shoulder").mass == pytest.approx(1000.0 * solid.volume, rel=MESH_STL_RTOL)


def test_a_flat_mesh_adds_no_mass_with_a_finding(tmp_path):
    plane = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    name = _export(tmp_path, plane, "plane.stl")
    upper = (_geom("collision", f'<mesh filename="{name}"/>')
             + _geom("collision", '<box size="0.1 0.1 0.1"/>'))
    arm = load_arm(_write(tmp_path, _arm(upper, _geom("collision", '<sphere radius="0.05"/>'))),
                   inertia_from="collision")
    assert any(f.code == "inertia-geometry-flat" for f in arm.findings)
    assert _body(arm, "shoulder").mass == pytest.approx(1.0, rel=1e-12)


# ------------------------------------------------------------------ which links, which masses
def _inertial(mass: float, xyz: str = "0 0 0.1") -> str:
    return (f'<inertial><origin xyz="{xyz}"/><mass value="{mass}"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial>')


def test_links_with_an_inertial_are_untouched_and_frames_stay_massless(tmp_path):
    upper = _geom("collision", '<box size="0.1 0.1 0.5"/>', "0 0 0.25") + _inertial(2.0)
    fore = _geom("collision", '<box size="0.1 0.1 0.4"/>', "0 0 0.2")
    tool = '<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" ' \
           'izz="0"/></inertial>' + _geom("collision", '<sphere radius="0.02"/>')
    path = _write(tmp_path, _arm(upper, fore, tool=tool))
    arm = load_arm(path, inertia_from="collision")
    own = load_arm(path, inertia_from="collision", link_masses={"fore": 1.0})
    upper_body = _body(arm, "shoulder")
    assert upper_body.mass == 2.0
    np.testing.assert_allclose(upper_body.lever, [0, 0, 0.1])
    np.testing.assert_allclose(np.diag(upper_body.inertia), [0.01, 0.02, 0.015])
    estimated = {f.element for f in arm.findings if f.code == "inertia-estimated"}
    assert estimated == {"link 'fore'"}  # not upper (own inertial), not tool0 (mass 0: a frame)
    assert _body(arm, "elbow").mass == pytest.approx(1000.0 * 0.1 * 0.1 * 0.4, rel=1e-12)
    assert _body(own, "elbow").mass == pytest.approx(1.0, rel=1e-12)
    info = [f for f in arm.findings if f.code == "inertia-not-estimated"]
    assert info and "'base'" in info[0].message and info[0].severity == "info"


def _three_shapes() -> str:
    return _arm(_geom("collision", '<box size="0.1 0.1 0.5"/>', "0 0 0.25"),
                _geom("collision", '<box size="0.1 0.1 0.4"/>', "0 0 0.2"),
                base=_geom("collision", '<box size="0.2 0.2 0.1"/>'))


def test_density_total_mass_and_link_masses(tmp_path):
    path = _write(tmp_path, _three_shapes())
    volumes = {"base": 0.004, "upper": 0.005, "fore": 0.004}

    def masses(arm):
        return {j: _body(arm, j).mass for j in ("shoulder", "elbow")}

    dense = load_arm(path, inertia_from="collision", density=2700.0)
    assert masses(dense) == pytest.approx({"shoulder": 2700 * 0.005, "elbow": 2700 * 0.004},
                                          rel=1e-12)
    total = load_arm(path, inertia_from="collision", total_mass=26.0)
    per_m3 = 26.0 / sum(volumes.values())
    assert masses(total) == pytest.approx({"shoulder": per_m3 * 0.005, "elbow": per_m3 * 0.004},
                                          rel=1e-12)
    assert sum(float(i.mass) for i in total.model.inertias) == pytest.approx(26.0, rel=1e-12)
    fixed = load_arm(path, inertia_from="collision", total_mass=26.0, link_masses={"fore": 3.0})
    assert masses(fixed)["elbow"] == pytest.approx(3.0, rel=1e-12)
    assert masses(fixed)["shoulder"] == pytest.approx(23.0 * 0.005 / 0.009, rel=1e-12)
    # the mass scales the inertia, the centre of mass stays
    np.testing.assert_allclose(_body(dense, "elbow").inertia / (2700 * 0.004),
                               _body(fixed, "elbow").inertia / 3.0, rtol=1e-12)
    text = [f.message for f in fixed.findings if f.element == "link 'fore'"][0]
    assert "mass from link_masses" in text and "mass 3 kg" in text


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"inertia_from": "colision"}, r"inertia_from must be one of \['collision', 'visual'\], "
                                   r"got 'colision' \(did you mean 'collision'\?\)"),
    ({"density": 1000.0}, r"density only apply with inertia_from='collision' or 'visual'"),
    ({"inertia_from": "collision", "density": 1.0, "total_mass": 2.0},
     r"give density \[kg/m³\] or total_mass \[kg\], not both"),
    ({"inertia_from": "collision", "density": -1.0}, r"density must be a finite number in "
                                                     r"\(0, 100000\] \[kg/m³\], got -1.0"),
    ({"inertia_from": "collision", "total_mass": math.nan}, r"total_mass must be a finite"),
    ({"inertia_from": "collision", "link_masses": {"forearm": 1.0}},
     r"link_masses: unknown links \['forearm'\] \(did you mean 'fore'\?\); the arm's links "
     r"are \['base', 'upper', 'fore', 'tool0'\]"),
    ({"inertia_from": "collision", "link_masses": {"tool0": 1.0}},
     r"link 'tool0' has no collision geometry"),
    ({"inertia_from": "collision", "link_masses": {"fore": True}},
     r"link_masses\['fore'\] must be a finite number in \(0, 1000000\] \[kg\], got True"),
    ({"inertia_from": "collision", "total_mass": 5.0, "link_masses": {"fore": 6.0}},
     r"total_mass 5 kg leaves nothing for the 2 estimated links"),
])
def test_bad_estimate_options_are_refused(tmp_path, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        load_arm(_write(tmp_path, _three_shapes()), **kwargs)


def test_link_masses_of_a_link_with_its_own_inertial(tmp_path):
    path = _write(tmp_path, _arm(_geom("collision", '<box size="0.1 0.1 0.5"/>') + _inertial(1.0),
                                 _geom("collision", '<box size="0.1 0.1 0.4"/>')))
    with pytest.raises(ConfigError, match=r"link 'upper' has its own <inertial>"):
        load_arm(path, inertia_from="collision", link_masses={"upper": 2.0})


def test_kinematics_only_refusal_names_the_option(tmp_path):
    path = _write(tmp_path, _three_shapes())
    with pytest.raises(URDFPhysicsError, match=r"kinematics only.*inertia_from='collision' or "
                                               r"'visual' \(--inertia-from collision\)"):
        load_arm(path)


def test_a_joint_left_without_inertia_names_the_other_geometry(tmp_path):
    """fore has only visual geometry: a collision estimate leaves it massless, so the elbow moves
    nothing; the refusal names the joint, the usual fixes, and inertia_from='visual'."""
    path = _write(tmp_path, _arm(_geom("collision", '<box size="0.1 0.1 0.5"/>', "0 0 0.25"),
                                 _geom("visual", '<box size="0.1 0.1 0.4"/>', "0 0 0.2")))
    with pytest.raises(URDFPhysicsError, match=r"joint 'elbow': has no inertia.*--lock elbow.*"
                                               r"armature.*'fore' have no collision geometry.*"
                                               r"inertia_from='visual'"):
        load_arm(path, inertia_from="collision")
    arm = load_arm(path, inertia_from="visual")
    assert _body(arm, "elbow").mass == pytest.approx(4.0, rel=1e-12)


def test_nothing_to_estimate_is_a_warning(tmp_path):
    box = _geom("collision", '<box size="0.1 0.1 0.1"/>')
    path = _write(tmp_path, _arm(box + _inertial(1.0), box + _inertial(1.0), base=_inertial(1.0)))
    arm = load_arm(path, inertia_from="collision")
    unused = [f for f in arm.findings if f.code == "inertia-not-estimated"]
    assert len(unused) == 1 and unused[0].severity == "warning"
    assert "nothing to estimate: the links without <inertial> ('tool0') have no collision " \
           "geometry" in unused[0].message
    assert _body(arm, "elbow").mass == 1.0


def test_a_missing_mesh_is_named_with_the_usual_hint(tmp_path):
    path = _write(tmp_path, _arm(_geom("collision", '<mesh filename="package://pkg/a.stl"/>'),
                                 _geom("collision", '<box size="0.1 0.1 0.4"/>')))
    with pytest.raises(MeshNotFoundError, match=r"link 'upper': mesh 'package://pkg/a.stl' not "
                                                r"found"):
        load_arm(path, inertia_from="collision")


def test_mjcf_files_refuse_the_option(tmp_path):
    path = _write(tmp_path, """<mujoco><worldbody><body name="a"><joint name="j" type="hinge"/>
        <geom type="box" size="0.1 0.1 0.1"/></body></worldbody></mujoco>""", "m.xml")
    with pytest.raises(ConfigError, match=r"inertia_from applies to URDF and xacro files"):
        load_arm(path, inertia_from="collision")


def test_the_options_are_recorded_and_reload_the_same_arm(tmp_path):
    path = _write(tmp_path, _three_shapes())
    arm = load_arm(path, inertia_from="collision", total_mass=26.0, link_masses={"fore": 3.0})
    assert arm.origin.options == {"inertia_from": "collision", "total_mass": 26.0,
                                  "link_masses": {"fore": 3.0}}
    again = arm.origin.load()
    for j in ("shoulder", "elbow"):
        _assert_same_inertia(_body(again, j), _body(arm, j), 0.0)
    assert "<inertial>" in arm.urdf_text  # the model's URDF holds the estimates


# ------------------------------------------------------------------ CLI and experiment files
def test_cli_options_reach_the_loader(tmp_path, capsys):
    from mrms.cli.main import main

    path = _write(tmp_path, _three_shapes())
    assert main(["inspect", str(path), "--inertia-from", "collision", "--total-mass", "26",
                 "--link-mass", "fore=3"]) == 0
    out = capsys.readouterr().out
    assert "inertia-estimated" in out and "mass from link_masses" in out
    assert main(["inspect", str(path), "--inertia-from", "collision", "--link-mass", "fore"]) == 2
    assert "--link-mass 'fore': expected LINK=KG" in capsys.readouterr().err
    assert main(["inspect", str(path)]) == 2
    assert "--inertia-from collision" in capsys.readouterr().err


def test_experiment_arm_table_keys(tmp_path):
    from mrms.scenarios.build import run_experiment
    from mrms.scenarios.toml_io import load_experiment_text

    _write(tmp_path, _three_shapes())
    text = """name = "estimated"
[[arms]]
urdf = "arm.urdf"
inertia_from = "collision"
total_mass = 26.0
link_masses = { fore = 3.0 }
[topology]
preset = "paper5"
[trajectory]
kind = "around-home"
[controller]
name = "neuro"
[sim]
duration = 0.05
dt = 0.005
"""
    exp = load_experiment_text(text, source="exp.toml", base_dir=tmp_path)
    result = run_experiment(exp, progress=False)
    assert np.all(np.isfinite(result.q)) and not result.diverged
    for bad, match in (('density = "heavy"', r"arms\[0\]\.density must be a number \[kg/m³\]"),
                       ("link_masses = [1.0]", r"arms\[0\]\.link_masses must be a table"),
                       ("inertia_from = 1", r"arms\[0\]\.inertia_from must be 'collision' or")):
        key = bad.split(" = ")[0]
        lines = [ln for ln in text.splitlines() if not ln.startswith(key)]
        lines.insert(lines.index('urdf = "arm.urdf"') + 1, bad)
        with pytest.raises(ConfigError, match=match):
            load_experiment_text("\n".join(lines), source="exp.toml", base_dir=tmp_path)
    no_option = text.replace('inertia_from = "collision"\n', "")
    with pytest.raises(ConfigError, match=r"total_mass, link_masses only apply with "
                                          r"inertia_from"):
        load_experiment_text(no_option, source="exp.toml", base_dir=tmp_path)
