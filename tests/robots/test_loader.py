"""``load_arm`` on custom URDF files: locking, home poses, meshes, SRDF homes.

Each check compares the loader's result with an independent computation:
the full model's mass matrix restricted to the kept joints, the SRDF read
with ElementTree, forward kinematics of the unreduced model.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mrms.errors import ArmNotFoundError, ConfigError, MeshNotFoundError
from mrms.robots import builtin_arm_names, chain_urdf, load_arm
from mrms.robots._erd import erd_robots_dir
from mrms.robots.registry import ARM_SPECS
from tests._tolerances import DYN_REL_TOL, LIE_ATOL, MASS_ATOL, SEED

PACKAGE = "mrms_fixture"
MESH_URI = f"package://{PACKAGE}/meshes/tetra.stl"
# A closed tetrahedron, 5 cm, in ASCII STL.
TETRA_STL = """solid tetra
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0.05 0 0
  vertex 0 0.05 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 0 0 0.05
  vertex 0.05 0 0
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0.05 0
  vertex 0 0 0.05
 endloop
endfacet
facet normal 0.577 0.577 0.577
 outer loop
  vertex 0.05 0 0
  vertex 0 0 0.05
  vertex 0 0.05 0
 endloop
endfacet
endsolid tetra
"""


def _mass_matrix(model: pin.Model, q: np.ndarray) -> np.ndarray:
    m = pin.crba(model, model.createData(), q).copy()
    return np.triu(m) + np.triu(m, 1).T


@pytest.fixture
def chain3(tmp_path: Path) -> Path:
    path = tmp_path / "my_chain.urdf"
    path.write_text(chain_urdf(3))
    return path


def _with_mesh(tmp_path: Path) -> Path:
    """chain_urdf(3) whose last link is drawn (and collides) as a package:// mesh."""
    text = chain_urdf(3)
    link3 = text.index('<link name="link3">')
    head, tail = text[:link3], text[link3:]
    tail = re.sub(r"<cylinder [^>]*/>", f'<mesh filename="{MESH_URI}"/>', tail, count=2)
    assert tail.count(MESH_URI) == 2, "fixture: expected link3 to have a visual and a collision"
    urdf_dir = tmp_path / "urdf"
    urdf_dir.mkdir()
    path = urdf_dir / "meshy.urdf"
    path.write_text(head + tail)
    return path


def _package_root(tmp_path: Path) -> Path:
    root = tmp_path / "pkgroot"
    (root / PACKAGE / "meshes").mkdir(parents=True)
    (root / PACKAGE / "meshes" / "tetra.stl").write_text(TETRA_STL)
    return root


# --------------------------------------------------------------------------- custom files


def test_custom_urdf_matches_the_generated_chain(chain3: Path) -> None:
    arm = load_arm(chain3)
    builtin = load_arm("chain-3")
    assert arm.name == "my_chain" and arm.source == str(chain3)
    assert (arm.nq, arm.nv) == (3, 3)
    assert arm.joint_names == ("joint1", "joint2", "joint3")
    assert arm.ee_frame == "tool0"  # the tip frame is found without a registry entry
    assert arm.home_source == "middle of the limits"
    rng = np.random.default_rng(SEED)
    for s in rng.uniform(-math.pi, math.pi, size=(5, 3)):
        m_file, m_gen = _mass_matrix(arm.model, s), _mass_matrix(builtin.model, s)
        assert np.linalg.norm(m_file - m_gen) <= DYN_REL_TOL * np.linalg.norm(m_gen)


def test_file_named_like_a_chain_in_the_working_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "chain-arm.urdf").write_text(chain_urdf(2))
    monkeypatch.chdir(tmp_path)
    assert load_arm("chain-arm.urdf").nv == 2
    assert load_arm("chain-4").nv == 4  # registry names still win
    with pytest.raises(ConfigError, match=r"invalid chain name 'chain-arm'"):
        load_arm("chain-arm")  # neither a chain size nor a file


def test_name_and_gravity_overrides(chain3: Path) -> None:
    arm = load_arm(chain3, name="custom", gravity=0.0)
    assert arm.name == "custom"
    np.testing.assert_array_equal(arm.model.gravity.linear, [0.0, 0.0, 0.0])
    assert load_arm("paper-2link").model.gravity.linear[2] == -9.8  # registry gravity


@pytest.mark.parametrize("gravity", [-1.0, math.nan, math.inf])
def test_bad_gravity_is_a_config_error(chain3: Path, gravity: float) -> None:
    with pytest.raises(ConfigError, match=r"gravity must be a finite number >= 0 \[m/s²\]"):
        load_arm(chain3, gravity=gravity)


def test_lock_joints_restricts_the_dynamics(chain3: Path) -> None:
    full = load_arm(chain3)
    arm = load_arm(chain3, lock_joints=["joint2"])
    assert arm.joint_names == ("joint1", "joint3")
    assert (arm.nq, arm.nv) == (2, 2)
    keep = [0, 2]
    rng = np.random.default_rng(SEED + 1)
    for s in rng.uniform(-math.pi, math.pi, size=(5, 2)):
        q_full = np.array([s[0], 0.0, s[1]])  # joint2 locked at its neutral value 0
        expected_m = _mass_matrix(full.model, q_full)[np.ix_(keep, keep)]
        m = _mass_matrix(arm.model, s)
        assert np.linalg.norm(m - expected_m) <= DYN_REL_TOL * np.linalg.norm(expected_m)
        g_full = pin.computeGeneralizedGravity(full.model, full.model.createData(), q_full)
        g = pin.computeGeneralizedGravity(arm.model, arm.model.createData(), s)
        np.testing.assert_allclose(g, g_full[keep], rtol=DYN_REL_TOL, atol=LIE_ATOL)
    assert arm.total_mass == pytest.approx(full.total_mass, abs=MASS_ATOL)


def test_single_names_are_accepted_as_lists(chain3: Path, tmp_path: Path) -> None:
    arm = load_arm(chain3, lock_joints="joint2", package_dirs=tmp_path)
    assert arm.joint_names == ("joint1", "joint3")
    assert arm.package_dirs == (tmp_path,)


def test_lock_unknown_joint_lists_the_joints(chain3: Path) -> None:
    with pytest.raises(
        ConfigError,
        match=r"my_chain\.urdf: cannot lock joint 'elbow': no such joint; "
        r"joints are \['joint1', 'joint2', 'joint3'\]",
    ):
        load_arm(chain3, lock_joints=["elbow"])


def test_lock_every_joint_is_refused(chain3: Path) -> None:
    with pytest.raises(ValueError, match=r"no movable joint left after locking"):
        load_arm(chain3, lock_joints=["joint1", "joint2", "joint3"])


def test_locking_a_joint_twice_is_harmless() -> None:
    # The registry already locks the panda's fingers; naming one again is not an error.
    arm = load_arm("panda", lock_joints=["panda_finger_joint1"])
    assert (arm.nq, arm.nv) == (7, 7)


def test_locking_extra_joint_of_registry_home_arm_keeps_its_home() -> None:
    """ur5's home is a registry tuple; locking a joint fixes it at that home value."""
    full = load_arm("ur5")
    arm = load_arm("ur5", lock_joints=["shoulder_lift_joint"])
    assert arm.nv == 5 and "shoulder_lift_joint" not in arm.joint_names
    kept = [full.joint_names.index(n) for n in arm.joint_names]
    np.testing.assert_allclose(arm.s_home, full.s_home[kept], atol=0)
    # Same pose of the tool: the locked joint sits at its home value, not at 0.
    fid_full, fid = full.model.getFrameId("tool0"), arm.model.getFrameId("tool0")
    d_full, d = full.model.createData(), arm.model.createData()
    pin.framesForwardKinematics(full.model, d_full, full.q_home)
    pin.framesForwardKinematics(arm.model, d, arm.q_home)
    np.testing.assert_allclose(d.oMf[fid].homogeneous, d_full.oMf[fid_full].homogeneous,
                               atol=LIE_ATOL)


# --------------------------------------------------------------------------- home poses


def test_home_as_list(chain3: Path) -> None:
    arm = load_arm(chain3, home=[0.1, -0.2, 0.3])
    np.testing.assert_array_equal(arm.s_home, [0.1, -0.2, 0.3])
    assert arm.home_source == "user"


def test_home_as_mapping_keeps_the_default_for_other_joints(chain3: Path) -> None:
    arm = load_arm(chain3, home={"joint2": 0.5})
    np.testing.assert_array_equal(arm.s_home, [0.0, 0.5, 0.0])
    # On an arm whose default home is not the neutral configuration (panda's
    # joint 4 range excludes 0), unnamed joints keep the SRDF home.
    panda = load_arm("panda")
    moved = load_arm("panda", home={"panda_joint1": 0.5})
    expected = panda.s_home.copy()
    expected[0] = 0.5
    np.testing.assert_allclose(moved.s_home, expected, atol=0)
    # Continuous joints take angles too.
    kinova = load_arm("kinova", home={"j2s6s200_joint_1": 7.0})
    assert kinova.s_home[0] == pytest.approx(7.0 - 2 * math.pi, abs=LIE_ATOL)
    np.testing.assert_allclose(kinova.s_home[1:], load_arm("kinova").s_home[1:], atol=0)


def test_home_wrong_length(chain3: Path) -> None:
    with pytest.raises(ConfigError, match=r"home must have 3 values \(one per joint "
                                          r"\['joint1', 'joint2', 'joint3'\]\), got shape \(2,\)"):
        load_arm(chain3, home=[0.0, 0.0])


def test_home_unknown_joint(chain3: Path) -> None:
    with pytest.raises(ConfigError, match=r"home: unknown joints \['wrist'\]; "
                                          r"the arm's joints are \['joint1', 'joint2', 'joint3'\]"):
        load_arm(chain3, home={"joint1": 0.0, "wrist": 1.0})


@pytest.mark.parametrize(
    "home",
    [[4.0, 0.0, 0.0], [0.0, math.nan, 0.0], {"joint3": -3.5}],
    ids=["list", "nan", "mapping"],
)
def test_home_outside_limits(chain3: Path, home) -> None:
    with pytest.raises(ConfigError, match=r"home: joints \['joint\d'\] are outside their position "
                                          r"limits"):
        load_arm(chain3, home=home)


def test_home_not_numbers(chain3: Path) -> None:
    with pytest.raises(ConfigError, match=r"home: the value for joint 'joint1' must be a number "
                                          r"\[rad or m\], got 'up'"):
        load_arm(chain3, home=["up", 0.0, 0.0])
    with pytest.raises(ConfigError, match=r"home: the value for joint 'joint2' must be a number"):
        load_arm(chain3, home={"joint2": None})
    with pytest.raises(ConfigError, match=r"home must be 3 numbers .* or a mapping"):
        load_arm(chain3, home="0 0 0")


def test_home_from_custom_srdf(chain3: Path, tmp_path: Path) -> None:
    srdf = tmp_path / "my_chain.srdf"
    srdf.write_text(
        '<?xml version="1.0"?>\n<robot name="chain-3">\n'
        '  <group_state name="ready" group="arm">\n'
        '    <joint name="joint1" value="0.25"/>\n'
        '    <joint name="joint3" value="-0.75"/>\n'
        "  </group_state>\n</robot>\n"
    )
    arm = load_arm(chain3, srdf=srdf)
    np.testing.assert_array_equal(arm.s_home, [0.25, 0.0, -0.75])
    assert arm.home_source == "SRDF state 'ready'"
    # A first state about other joints (a gripper's) is skipped, not used as all-neutral.
    srdf.write_text(srdf.read_text().replace(
        "  <group_state", '  <group_state name="open" group="hand">\n'
        '    <joint name="finger" value="0.04"/>\n  </group_state>\n  <group_state', 1))
    assert srdf.read_text().index('"open"') < srdf.read_text().index('"ready"')
    arm = load_arm(chain3, srdf=srdf)
    np.testing.assert_array_equal(arm.s_home, [0.25, 0.0, -0.75])
    assert arm.home_source == "SRDF state 'ready'"
    # An explicit home beats the SRDF.
    assert load_arm(chain3, srdf=srdf, home=[0.0, 0.0, 0.0]).home_source == "user"


def test_missing_srdf(chain3: Path, tmp_path: Path) -> None:
    missing = tmp_path / "nope.srdf"
    with pytest.raises(ArmNotFoundError, match=rf"SRDF file {missing} does not exist"):
        load_arm(chain3, srdf=missing)


# --------------------------------------------------------------------------- not found


def test_unknown_name_or_missing_file(tmp_path: Path) -> None:
    names = ", ".join(builtin_arm_names())
    with pytest.raises(ArmNotFoundError, match=rf"not a built-in name and no such file\. "
                                               rf"Built-in arms: {names}, chain-N"):
        load_arm(tmp_path / "missing.urdf")


def test_directory_is_not_an_arm(tmp_path: Path) -> None:
    with pytest.raises(ArmNotFoundError, match=r"is not a file \(expected a URDF, xacro or MJCF "
                                               r"file\)"):
        load_arm(tmp_path)


# --------------------------------------------------------------------------- geometry


def test_package_dirs_resolve_meshes(tmp_path: Path) -> None:
    path = _with_mesh(tmp_path)
    root = _package_root(tmp_path)
    arm = load_arm(path, package_dirs=[root], geometry=True)
    for kind in ("visual", "collision"):
        geom = arm.geometry(kind)
        assert geom.ngeoms > 0
        meshes = [g.meshPath for g in geom.geometryObjects if g.meshPath.endswith(".stl")]
        assert meshes, f"{kind}: the package:// mesh did not load"
        for mesh in meshes:
            assert Path(mesh).resolve() == (root / PACKAGE / "meshes" / "tetra.stl").resolve()
        assert all(g.parentJoint < arm.model.njoints for g in geom.geometryObjects)
    assert arm.geometry("visual") is arm.visual_model  # loaded once, cached


def test_missing_mesh_raises_when_geometry_is_asked(tmp_path: Path) -> None:
    path = _with_mesh(tmp_path)
    arm = load_arm(path)  # dynamics need no meshes
    assert arm.nv == 3
    with pytest.raises(MeshNotFoundError, match=rf"meshy\.urdf: link 'link3': mesh "
                                                rf"'{MESH_URI}' not found"):
        arm.geometry("visual")
    with pytest.raises(MeshNotFoundError, match=r"meshy\.urdf: link 'link3'"):
        _ = arm.collision_model
    with pytest.raises(MeshNotFoundError, match=r"meshy\.urdf: link 'link3'"):
        load_arm(path, geometry=True)
    # A package root that lacks the file is no better.
    empty = tmp_path / "empty_root"
    empty.mkdir()
    with pytest.raises(MeshNotFoundError, match=r"not found; searched"):
        load_arm(path, package_dirs=[empty]).geometry("collision")


def test_panda_geometry_loads() -> None:
    arm = load_arm("panda")
    for kind in ("visual", "collision"):
        geom = arm.geometry(kind)
        assert geom.ngeoms > 0
        assert all(g.parentJoint < arm.model.njoints for g in geom.geometryObjects)
        meshes = [Path(g.meshPath) for g in geom.geometryObjects if "/" in g.meshPath]
        assert meshes and all(m.is_file() for m in meshes)
    # Geometry follows the reduced model: placements computable at home.
    data = arm.model.createData()
    gdata = pin.GeometryData(arm.collision_model)
    pin.updateGeometryPlacements(arm.model, data, arm.collision_model, gdata, arm.q_home)
    assert len(gdata.oMg) == arm.collision_model.ngeoms


# --------------------------------------------------------------------------- SRDF homes


def _srdf_state(srdf: Path, state: str) -> dict[str, float]:
    root = ET.parse(srdf).getroot()
    for gs in root.iter("group_state"):
        if gs.get("name") == state:
            return {j.get("name"): float(j.get("value")) for j in gs.iter("joint")}
    raise AssertionError(f"{srdf} has no group_state {state!r}")


def test_panda_home_is_the_srdf_default_state() -> None:
    spec = ARM_SPECS["panda"]
    values = _srdf_state(erd_robots_dir() / spec.srdf, "default")
    arm = load_arm("panda")
    assert arm.home_source == "SRDF state 'default'"
    expected = [values[name] for name in arm.joint_names]
    np.testing.assert_array_equal(arm.s_home, expected)


def test_kinova_out_of_range_srdf_joint_is_wrapped() -> None:
    spec = ARM_SPECS["kinova"]
    values = _srdf_state(erd_robots_dir() / spec.srdf, "arm_up")
    arm = load_arm("kinova")
    joint = "j2s6s200_joint_3"
    k = arm.joint_names.index(joint)
    raw = values[joint]
    info = arm.joints[k]
    assert not info.lower <= raw <= info.upper  # the SRDF value really is out of range
    assert arm.s_home[k] == pytest.approx(raw + 2 * math.pi, abs=LIE_ATOL)
    wrapped = [f for f in arm.findings if f.code == "home-wrapped"]
    assert [f.element for f in wrapped] == [f"joint {joint!r}"]
    assert wrapped[0].severity == "info"
    assert joint in wrapped[0].message and "kinova.urdf" in wrapped[0].message
    # Every other joint takes its SRDF value (continuous ones as the same angle).
    for j, s in zip(arm.joints, arm.s_home, strict=True):
        if j.name != joint:
            assert math.remainder(s - values[j.name], 2 * math.pi) == pytest.approx(0, abs=LIE_ATOL)
