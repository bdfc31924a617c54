"""URDF validation: every refusal has its exception class and a message naming file and element."""

from __future__ import annotations

import importlib.metadata
import re
import tracemalloc
from pathlib import Path

import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrms.errors import (
    MeshNotFoundError,
    URDFError,
    URDFPhysicsError,
    URDFSecurityError,
    URDFStructureError,
    URDFSyntaxError,
)
from mrms.robots import validation
from mrms.robots.validation import (
    Finding,
    check_model_masses,
    parse_urdf,
    raise_for_errors,
    read_urdf_bytes,
    resolve_mesh_path,
    validate_urdf_tree,
)

DATA = Path(__file__).resolve().parent.parent / "data" / "urdf"

# Named bounds, deliberately generous: the guarantee is the pre-scan (memory, never
# the clock: a test must not depend on how loaded the machine is).
REFUSAL_PEAK_BYTES = 64 * 1024 * 1024
BOMB_BYTES = 1024 * 1024
SECRET = "TOP-SECRET-7f3a9c"


def _validate(
    name: str,
    *,
    check_meshes: bool = True,
    package_dirs: list[Path] | None = None,
) -> list[Finding]:
    path = DATA / name
    root = parse_urdf(read_urdf_bytes(path), source=name)
    return validate_urdf_tree(
        root,
        source=name,
        base_dir=DATA,
        package_dirs=[DATA] if package_dirs is None else package_dirs,
        check_meshes=check_meshes,
    )


def _refuse(name: str, **kwargs: object) -> None:
    """Run the whole pipeline on a data file, raising the first error."""
    raise_for_errors(_validate(name, **kwargs))  # type: ignore[arg-type]


def _codes(findings: list[Finding], severity: str = "error") -> set[str]:
    return {f.code for f in findings if f.severity == severity}


def _tree(xml: str, name: str = "inline.urdf") -> list[Finding]:
    return validate_urdf_tree(
        parse_urdf(xml, source=name),
        source=name,
        base_dir=None,
        package_dirs=[],
        check_meshes=False,
    )


def _arm(
    links: str = "", joints: str = "", elbow: str | None = None, link2: str | None = None
) -> str:
    """A valid 2-link arm, with the elbow joint or link2 optionally replaced."""
    inertial = (
        '<inertial><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
    )
    limit = '<limit lower="-1" upper="1" effort="10" velocity="2"/>'
    elbow = elbow or (
        f'<joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>'
        f'<axis xyz="0 0 1"/>{limit}</joint>'
    )
    link2 = link2 or f'<link name="link2">{inertial}</link>'
    return (
        f'<robot name="arm"><link name="base"/><link name="link1">{inertial}</link>{link2}{links}'
        f'<joint name="shoulder" type="revolute"><parent link="base"/><child link="link1"/>'
        f'<axis xyz="0 0 1"/>{limit}</joint>{elbow}{joints}</robot>'
    )


# --------------------------------------------------------------------------- hostile XML


@pytest.mark.parametrize(
    ("name", "what"),
    [
        ("xxe_external.urdf", r"external entity declaration\(s\) \['xxe'\]"),
        ("entity_bomb.urdf", r"internal entity declaration\(s\) \['lol', 'lol1'"),
        ("parameter_entity.urdf", r"parameter entity declaration\(s\) \['remote'\]"),
        ("external_dtd.urdf", r"an external DTD"),
        ("xinclude.urdf", r"XInclude"),
    ],
)
def test_hostile_xml_is_refused_naming_what_was_found(name: str, what: str) -> None:
    with pytest.raises(URDFSecurityError, match=rf"^{re.escape(name)}: file: .*{what}"):
        parse_urdf(read_urdf_bytes(DATA / name), source=name)


def test_one_megabyte_bomb_is_refused_fast_and_small() -> None:
    head = '<?xml version="1.0"?>\n<!DOCTYPE robot [\n<!ENTITY a "' + "a" * BOMB_BYTES + '">\n'
    levels = "".join(
        f'<!ENTITY a{i} "{("&a" + str(i - 1 if i > 1 else "") + ";") * 10}">\n'
        for i in range(1, 12)
    )
    bomb = head + levels + ']>\n<robot name="b"><link name="&a11;"/></robot>'
    assert len(bomb) > BOMB_BYTES
    tracemalloc.start()
    with pytest.raises(URDFSecurityError, match=r"bomb\.urdf: file: refused before parsing"):
        parse_urdf(bomb.encode(), source="bomb.urdf")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < REFUSAL_PEAK_BYTES


def test_xxe_never_reads_the_target_and_leaks_nothing(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text(SECRET)
    xml = (
        f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY s SYSTEM "file://{secret}">]>'
        '<robot name="r"><link name="&s;"/></robot>'
    )
    urdf = tmp_path / "leak.urdf"
    urdf.write_text(xml)
    with pytest.raises(URDFSecurityError, match=r"leak\.urdf: file: .*external entity") as info:
        parse_urdf(read_urdf_bytes(urdf), source=str(urdf))
    assert SECRET not in str(info.value)
    assert SECRET not in repr(info.value.__cause__)


def test_parser_refuses_dtds_even_without_the_prescan() -> None:
    # Defence in depth: the expat parser itself refuses DTDs and entity declarations.
    bomb = (DATA / "entity_bomb.urdf").read_bytes()
    with pytest.raises(
        URDFSecurityError, match=r"direct\.urdf: file: refused at line 2: .*DOCTYPE"
    ):
        validation._expat_parse(bomb, source="direct.urdf")


def test_declared_encoding_cannot_hide_markup_from_the_prescan() -> None:
    # In UTF-7, '+ADw-' is '<'. The parser is forced to UTF-8, so this is just bad XML.
    utf7 = b'<?xml version="1.0" encoding="UTF-7"?>+ADw-!DOCTYPE r+AD4-<robot name="r"/>'
    with pytest.raises(URDFSyntaxError, match=r"utf7\.urdf: file: malformed XML at line 1"):
        parse_urdf(utf7, source="utf7.urdf")


def test_xinclude_namespace_under_another_prefix_is_refused() -> None:
    xml = (
        '<robot name="r" xmlns:inc="http://www.w3.org/2001/XInclude">'
        '<inc:include href="x"/></robot>'
    )
    with pytest.raises(URDFSecurityError, match=r"ns\.urdf: file: .*XInclude"):
        parse_urdf(xml, source="ns.urdf")


def test_deep_nesting_is_refused() -> None:
    xml = '<robot name="r">' + "<a>" * 10_000 + "</a>" * 10_000 + "</robot>"
    with pytest.raises(URDFSecurityError, match=r"deep\.urdf: file: .*nested more than"):
        parse_urdf(xml, source="deep.urdf")


# --------------------------------------------------------------------------- malformed input


def test_empty_file_is_a_syntax_error() -> None:
    with pytest.raises(URDFSyntaxError, match=r"empty\.urdf: file: the URDF is empty"):
        read_urdf_bytes(DATA / "empty.urdf")


def test_whitespace_only_is_a_syntax_error() -> None:
    with pytest.raises(URDFSyntaxError, match=r"blank\.urdf: file: the URDF is empty"):
        parse_urdf(" \n\t\n", source="blank.urdf")


def test_truncated_file_names_the_line() -> None:
    with pytest.raises(URDFSyntaxError, match=r"truncated\.urdf: file: malformed XML at line \d+"):
        parse_urdf(read_urdf_bytes(DATA / "truncated.urdf"), source="truncated.urdf")


def test_binary_file_is_a_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "binary.urdf"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)))
    with pytest.raises(URDFSyntaxError, match=r"binary\.urdf: file: .*NUL byte at offset 8"):
        read_urdf_bytes(path)


def test_non_utf8_bytes_are_a_syntax_error() -> None:
    with pytest.raises(URDFSyntaxError, match=r"latin1\.urdf: file: .*not UTF-8.*0xe9"):
        parse_urdf('<robot name="caf\xe9"/>'.encode("latin-1"), source="latin1.urdf")


def test_not_robot_root_is_a_syntax_error() -> None:
    with pytest.raises(URDFSyntaxError, match=r"not_robot\.urdf: file: the root element is <sdf>"):
        parse_urdf(read_urdf_bytes(DATA / "not_robot.urdf"), source="not_robot.urdf")


def test_missing_file_and_directory_are_syntax_errors(tmp_path: Path) -> None:
    with pytest.raises(URDFSyntaxError, match=r"nowhere\.urdf: file: cannot read the URDF"):
        read_urdf_bytes(tmp_path / "nowhere.urdf")
    with pytest.raises(URDFSyntaxError, match=r"is a directory"):
        read_urdf_bytes(tmp_path)


def test_oversized_file_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(validation, "MAX_URDF_BYTES", 1000)
    path = tmp_path / "huge.urdf"
    path.write_text(_arm() + " " * 2000)
    with pytest.raises(
        URDFSecurityError, match=r"huge\.urdf: file: .*larger than the limit of 1000"
    ):
        read_urdf_bytes(path)
    with pytest.raises(URDFSecurityError, match=r"huge\.urdf: file: .*larger than"):
        parse_urdf(path.read_text(), source="huge.urdf")


# --------------------------------------------------------------------------- structure


@pytest.mark.parametrize(
    ("name", "match"),
    [
        ("no_movable_joint.urdf", r"no_movable_joint\.urdf: robot: the URDF has no movable joint"),
        ("zero_axis.urdf", r"zero_axis\.urdf: joint 'elbow': the joint axis must be non-zero"),
        (
            "cycle.urdf",
            r"cycle\.urdf: link 'link1': the joints form a cycle through the links "
            r"\['link1', 'link2', 'link3'\]",
        ),
        ("duplicate_link.urdf", r"duplicate_link\.urdf: link 'link2': the link name is defined 2"),
        (
            "several_roots.urdf",
            r"several_roots\.urdf: robot: the URDF has 2 root links "
            r".*\['base_link', 'camera_mount'\]",
        ),
    ],
)
def test_structure_errors(name: str, match: str) -> None:
    with pytest.raises(URDFStructureError, match=match):
        _refuse(name)


@pytest.mark.parametrize(
    ("elbow", "code", "match"),
    [
        (
            '<joint name="elbow" type="floating"><parent link="link1"/><child link="link2"/>'
            "</joint>",
            "joint-type-unsupported",
            r"joint 'elbow': joint type 'floating' is not supported",
        ),
        (
            '<joint name="elbow" type="planar"><parent link="link1"/><child link="link2"/></joint>',
            "joint-type-unsupported",
            r"joint 'elbow': joint type 'planar' is not supported",
        ),
        (
            '<joint name="elbow" type="ball"><parent link="link1"/><child link="link2"/></joint>',
            "joint-type-unknown",
            r"joint 'elbow': unknown joint type 'ball'; expected one of \['continuous', 'fixed', "
            r"'prismatic', 'revolute'\]$",
        ),
        (
            '<joint name="elbow" type="revolut"><parent link="link1"/><child link="link2"/>'
            '</joint>',
            "joint-type-unknown",
            r"joint 'elbow': unknown joint type 'revolut'; expected one of \[.*\] \(did you mean "
            r"'revolute'\?\)$",
        ),
        (
            '<joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>'
            '<axis xyz="0 0 1"/></joint>',
            "limit-missing",
            r"joint 'elbow': a revolute joint needs <limit",
        ),
        (
            '<joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>'
            '<limit lower="2" upper="1" effort="1" velocity="1"/></joint>',
            "limit-inverted",
            r"joint 'elbow': limit lower must be <= upper, got lower=2\.0 > upper=1\.0",
        ),
        (
            '<joint name="elbow" type="prismatic"><parent link="link1"/><child link="link2"/>'
            '<limit lower="0" upper="1" effort="-1" velocity="1"/></joint>',
            "limit-negative",
            r"joint 'elbow': limit effort must be >= 0, got -1\.0",
        ),
        (
            '<joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>'
            '<limit lower="abc" upper="1" effort="1" velocity="1"/></joint>',
            "limit-malformed",
            r"joint 'elbow': limit lower must be a number, got 'abc'",
        ),
        (
            '<joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>'
            '<limit lower="-inf" upper="1" effort="1" velocity="1"/></joint>',
            "limit-nonfinite",
            r"joint 'elbow': limit lower must be finite, got '-inf'",
        ),
        (
            '<joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>'
            '<limit lower="0" upper="1" velocity="1"/></joint>',
            "limit-incomplete",
            r"joint 'elbow': the <limit> has no effort",
        ),
        (
            '<joint name="elbow" type="continuous"><parent link="link1"/><child link="link2"/>'
            '<origin xyz="0 nan 0"/></joint>',
            "origin-nonfinite",
            r"joint 'elbow': origin xyz must be finite, got '0 nan 0'",
        ),
        (
            '<joint name="elbow" type="continuous"><parent link="link1"/><child link="link2"/>'
            '<origin rpy="0 0"/></joint>',
            "origin-malformed",
            r"joint 'elbow': origin rpy must be three numbers, got '0 0'",
        ),
        (
            '<joint name="elbow" type="continuous"><parent link="link1"/><child link="link2"/>'
            '<axis xyz="1 inf 0"/></joint>',
            "axis-nonfinite",
            r"joint 'elbow': axis xyz must be finite",
        ),
        (
            '<joint name="elbow" type="continuous"><parent link="link1"/><child link="link2"/>'
            "<axis/></joint>",
            "axis-zero",
            r"joint 'elbow': the <axis> has no xyz",
        ),
        (
            '<joint name="elbow" type="continuous"><parent link="link1"/><child link="ghost"/>'
            "</joint>",
            "joint-child-missing",
            r"joint 'elbow': child link 'ghost' does not exist; "
            r"links: \['base', 'link1', 'link2'\]",
        ),
    ],
)
def test_joint_errors(elbow: str, code: str, match: str) -> None:
    findings = _tree(_arm(elbow=elbow))
    assert code in _codes(findings)
    with pytest.raises(URDFStructureError, match=r"inline\.urdf: " + match):
        raise_for_errors([f for f in findings if f.code == code])


def test_link_with_two_parents_and_duplicate_joint() -> None:
    extra = '<joint name="elbow" type="fixed"><parent link="base"/><child link="link2"/></joint>'
    findings = _tree(_arm(joints=extra))
    assert {"link-multiple-parents", "duplicate-joint"} <= _codes(findings)
    with pytest.raises(
        URDFStructureError,
        match=r"inline\.urdf: link 'link2': the link is the "
        r"child of 2 joints \['elbow', 'elbow'\]",
    ):
        raise_for_errors([f for f in findings if f.code == "link-multiple-parents"])


def test_all_problems_are_reported_not_just_the_first() -> None:
    link2 = (
        '<link name="link2"><inertial><mass value="-2"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="5"/></inertial></link>'
    )
    elbow = (
        '<joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>'
        '<axis xyz="0 0 0"/><limit lower="1" upper="0" effort="1" velocity="1"/></joint>'
    )
    findings = _tree(_arm(elbow=elbow, link2=link2, links='<link name="orphan"/>'))
    assert _codes(findings) == {
        "mass-nonpositive",
        "axis-zero",
        "limit-inverted",
        "several-roots",
    }
    with pytest.raises(URDFStructureError, match=r"\[3 more error\(s\): "):
        raise_for_errors(findings)


def test_gripper_branch_is_a_warning_not_an_error() -> None:
    fingers = (
        '<link name="finger_a"><inertial><mass value="0.1"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>'
        '<link name="finger_b"><inertial><mass value="0.1"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>'
        '<link name="tcp"/>'
    )
    joints = (
        "".join(
            f'<joint name="{j}" type="prismatic"><parent link="link2"/><child link="{c}"/>'
            '<limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>'
            for j, c in (("finger_joint_a", "finger_a"), ("finger_joint_b", "finger_b"))
        )
        + '<joint name="tcp_joint" type="fixed"><parent link="link2"/><child link="tcp"/></joint>'
    )
    findings = _tree(_arm(links=fingers, joints=joints))
    assert _codes(findings) == set()
    branch = [f for f in findings if f.code == "tree-branch"]
    assert len(branch) == 1
    assert branch[0].severity == "warning" and branch[0].error_type is None
    assert "link 'link2'" in branch[0].message
    assert "['finger_joint_a', 'finger_joint_b']" in branch[0].message  # not the fixed tcp_joint
    raise_for_errors(findings)  # warnings do not raise


def test_movable_joint_moving_only_massless_links_is_a_warning() -> None:
    findings = _tree(_arm(link2='<link name="link2"/>'))
    assert _codes(findings) == set()
    assert _codes(findings, "warning") == {"massless-subtree"}
    (warning,) = findings
    assert warning.message.startswith("inline.urdf: joint 'elbow': the revolute joint moves only")


# --------------------------------------------------------------------------- physics


@pytest.mark.parametrize(
    ("name", "match"),
    [
        (
            "negative_mass.urdf",
            r"negative_mass\.urdf: link 'link2': mass must be a finite number >= 0, got -1\.0",
        ),
        ("nan_mass.urdf", r"nan_mass\.urdf: link 'link2': mass must be a finite number >= 0, got "
                          r"nan"),
        (
            "inertia_not_pd.urdf",
            r"inertia_not_pd\.urdf: link 'link2': the inertia tensor must be positive definite, "
            r"got principal moments \(-0\.01, 0\.01, 0\.01\)",
        ),
    ],
)
def test_physics_errors(name: str, match: str) -> None:
    with pytest.raises(URDFPhysicsError, match=match):
        _refuse(name)


@pytest.mark.parametrize(
    ("inertial", "code", "match"),
    [
        (
            '<inertial><mass value="abc"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>',
            "mass-malformed",
            r"mass must be a finite number >= 0, got 'abc'",
        ),
        (
            '<inertial><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>',
            "mass-missing",
            r"the <inertial> has no <mass value=\.\.\.>",
        ),
        (
            '<inertial><mass value="1"/></inertial>',
            "inertia-missing",
            r"the <inertial> has no <inertia",
        ),
        (
            '<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="inf" iyz="0" '
            'izz="1"/></inertial>',
            "inertia-nonfinite",
            r"inertia entries must be finite, got iyy=inf",
        ),
        (
            '<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" izz="x"/>'
            "</inertial>",
            "inertia-malformed",
            r"inertia entries must be numbers, got iyz=missing, izz='x'",
        ),
        (
            '<inertial><origin xyz="0 0 1e999"/><mass value="1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>',
            "origin-nonfinite",
            r"inertial origin xyz must be finite",
        ),
        (
            '<inertial><mass value="1"/>'
            '<inertia ixx="1" ixy="1" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>',
            "inertia-not-pd",
            r"the inertia tensor must be positive definite, got principal moments \(.*, 1, 2\)",
        ),
    ],
)
def test_inertial_errors(inertial: str, code: str, match: str) -> None:
    findings = _tree(_arm(link2=f'<link name="link2">{inertial}</link>'))
    assert code in _codes(findings)
    with pytest.raises(URDFPhysicsError, match=r"inline\.urdf: link 'link2': " + match):
        raise_for_errors([f for f in findings if f.code == code])


def test_triangle_inequality_is_a_warning_with_the_repair_option_named() -> None:
    (finding,) = [f for f in _validate("inertia_triangle.urdf") if f.code == "inertia-triangle"]
    assert finding.severity == "warning"
    assert re.search(r"inertia_triangle\.urdf: link 'link2': the principal moments of inertia "
                     r"\(0\.01, 0\.01, 0\.03\) break the triangle inequality.*--repair-inertia",
                     finding.message)


def test_zero_mass_on_a_moving_link_is_a_warning_at_the_tree_level() -> None:
    # Whether the dynamics survive is the load-time mass-matrix check's call (test_dynamics).
    findings = _validate("zero_mass.urdf")
    assert _codes(findings) == set()
    assert "massless-link" in _codes(findings, "warning")


def test_zero_mass_with_zero_tensor_is_a_massless_frame() -> None:
    # Panda, UR and Kinova mark tool frames this way; it is the same as no <inertial>.
    tool = (
        '<link name="tool0"><inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
    )
    joint = (
        '<joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool0"/></joint>'
    )
    assert _tree(_arm(links=tool, joints=joint)) == []


def test_point_mass_is_a_warning() -> None:
    # TALOS's force-torque sensor links: mass 0.1 kg, zero tensor.
    link2 = (
        '<link name="link2"><inertial><mass value="0.1"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
    )
    findings = _tree(_arm(link2=link2))
    assert _codes(findings) == set()
    assert _codes(findings, "warning") == {"inertia-point-mass"}


def test_triangle_inequality_tolerates_rounding() -> None:
    # A thin rod or disc sits exactly on the bound (izz = ixx + iyy); rounding must not refuse it.
    link2 = (
        '<link name="link2"><inertial><mass value="1"/>'
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.30000000000000004"/>'
        "</inertial></link>"
    )
    assert _codes(_tree(_arm(link2=link2))) == set()


def test_bad_shape_sizes_are_structure_errors() -> None:
    link2 = (
        '<link name="link2"><visual><geometry><box size="0.0.5 1 1"/></geometry></visual>'
        '<collision><geometry><cylinder radius="-1" length="1"/></geometry></collision></link>'
    )
    findings = _tree(_arm(link2=link2))
    messages = [f.message for f in findings if f.code == "geometry-malformed"]
    assert messages == [
        "inline.urdf: link 'link2': visual box size must be three numbers, got '0.0.5 1 1'",
        "inline.urdf: link 'link2': collision cylinder radius must be >= 0, got '-1'",
    ]
    with pytest.raises(URDFStructureError, match=r"inline\.urdf: link 'link2': visual box size"):
        raise_for_errors(findings)


# --------------------------------------------------------------------------- meshes


def test_mesh_escaping_the_package_root_is_refused() -> None:
    with pytest.raises(
        URDFSecurityError,
        match=r"mesh_escape\.urdf: link 'link2': mesh path 'package://mrms_test/\.\./.*passwd' "
        r"leaves the allowed package roots \[",
    ):
        _refuse("mesh_escape.urdf")


def test_mesh_escape_is_an_error_even_without_mesh_checks() -> None:
    with pytest.raises(URDFSecurityError, match=r"mesh_escape\.urdf: link 'link2': .*leaves"):
        _refuse("mesh_escape.urdf", check_meshes=False)


def test_package_path_climbing_out_is_refused_even_without_package_dirs() -> None:
    with pytest.raises(URDFSecurityError, match=r"mesh_escape\.urdf: link 'link2': .*climbs above"):
        _refuse("mesh_escape.urdf", check_meshes=False, package_dirs=[])


def test_absolute_mesh_outside_the_roots_is_refused() -> None:
    with pytest.raises(
        URDFSecurityError,
        match=r"mesh_absolute_outside\.urdf: link 'link2': mesh path 'file:///etc/passwd' leaves",
    ):
        _refuse("mesh_absolute_outside.urdf", check_meshes=False)


def test_missing_mesh_names_file_link_and_roots() -> None:
    with pytest.raises(
        MeshNotFoundError,
        match=r"mesh_missing\.urdf: link 'link2': mesh 'package://mrms_test/meshes/forearm\.stl' "
        rf"not found; searched .* under the roots \['{re.escape(str(DATA))}'\]",
    ):
        _refuse("mesh_missing.urdf")


def test_missing_mesh_is_not_checked_when_meshes_are_off() -> None:
    assert _validate("mesh_missing.urdf", check_meshes=False) == []


def test_package_mesh_resolves_in_the_first_package_dir_that_has_it(tmp_path: Path) -> None:
    first, second = tmp_path / "a", tmp_path / "b"
    (second / "pkg" / "meshes").mkdir(parents=True)
    (first / "pkg").mkdir(parents=True)
    mesh = second / "pkg" / "meshes" / "arm.stl"
    mesh.write_bytes(b"solid arm\nendsolid arm\n")
    found = resolve_mesh_path(
        "package://pkg/meshes/arm.stl", source="x.urdf", base_dir=None, package_dirs=[first, second]
    )
    assert found == mesh.resolve()
    relative = resolve_mesh_path(
        "meshes/arm.stl", source="x.urdf", base_dir=second / "pkg", package_dirs=[]
    )
    assert relative == mesh.resolve()


def test_absolute_mesh_paths_must_stay_inside_the_roots(tmp_path: Path) -> None:
    mesh = tmp_path / "meshes" / "arm.stl"
    mesh.parent.mkdir()
    mesh.write_bytes(b"solid arm\nendsolid arm\n")
    for filename in (str(mesh), f"file://{mesh}"):
        found = resolve_mesh_path(filename, source="x.urdf", base_dir=tmp_path, package_dirs=[])
        assert found == mesh.resolve()
    with pytest.raises(URDFSecurityError, match=r"x\.urdf: mesh: mesh path '/etc/passwd' leaves"):
        resolve_mesh_path("/etc/passwd", source="x.urdf", base_dir=tmp_path, package_dirs=[])


def test_relative_mesh_is_also_checked_where_pinocchio_would_look(tmp_path: Path) -> None:
    # Pinocchio tries a relative path in every package directory too: '<pkgs>/../meshes/x.stl'.
    pkgs = tmp_path / "pkgs"
    base = pkgs / "robot" / "urdf"
    base.mkdir(parents=True)
    (pkgs / "robot" / "meshes").mkdir()
    mesh = pkgs / "robot" / "meshes" / "x.stl"
    mesh.write_bytes(b"solid x\nendsolid x\n")
    found = resolve_mesh_path(
        "../meshes/x.stl", source="a.urdf", base_dir=base, package_dirs=[pkgs]
    )
    assert found == mesh.resolve()
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "x.stl").write_text(SECRET)  # now Pinocchio would load this one first
    with pytest.raises(URDFSecurityError, match=r"a\.urdf: mesh: mesh path '\.\./meshes/x\.stl' "):
        resolve_mesh_path("../meshes/x.stl", source="a.urdf", base_dir=base, package_dirs=[pkgs])


def test_symlink_out_of_the_root_is_refused(tmp_path: Path) -> None:
    outside = tmp_path / "outside.stl"
    outside.write_text(SECRET)
    root = tmp_path / "root"
    (root / "pkg").mkdir(parents=True)
    (root / "pkg" / "arm.stl").symlink_to(outside)
    with pytest.raises(
        URDFSecurityError,
        match=r"x\.urdf: link 'l': mesh path 'package://pkg/arm\.stl' "
        r"leaves the allowed package roots",
    ):
        resolve_mesh_path(
            "package://pkg/arm.stl",
            source="x.urdf",
            base_dir=None,
            package_dirs=[root],
            element="link 'l'",
        )


@pytest.mark.parametrize(
    ("filename", "error", "match"),
    [
        ("http://example.invalid/arm.stl", URDFSecurityError, r"uses the URL scheme 'http'"),
        ("ftp://example.invalid/arm.stl", URDFSecurityError, r"uses the URL scheme 'ftp'"),
        ("file://server/arm.stl", URDFSecurityError, r"file:// URL without an absolute path"),
        ("../../etc/passwd", URDFSecurityError, r"climbs with '\.\.' but there is no base"),
        ("meshes/arm.stl", MeshNotFoundError, r"no base or package directory"),
        ("package://pkg/arm.stl", MeshNotFoundError, r"no package directories were given"),
    ],
)
def test_unanchored_or_remote_mesh_paths(filename: str, error: type[URDFError], match: str) -> None:
    with pytest.raises(error, match=r"gen\.urdf: mesh: mesh .*" + match):
        resolve_mesh_path(filename, source="gen.urdf", base_dir=None, package_dirs=[])


# --------------------------------------------------------------------------- Pinocchio cross-check


def test_valid_file_has_no_findings_and_matches_pinocchio() -> None:
    assert _validate("valid_2link.urdf") == []
    root = parse_urdf(read_urdf_bytes(DATA / "valid_2link.urdf"), source="valid_2link.urdf")
    model = pin.buildModelFromXML((DATA / "valid_2link.urdf").read_text())
    assert check_model_masses(model, root, source="valid_2link.urdf") == []


@pytest.mark.parametrize(("module", "function", "check"), [
    ("_tree", "_check_links", "validator"), ("_masses", "_compare_masses", "mass check")])
def test_a_crash_in_a_check_is_an_error_finding_never_a_pass(monkeypatch, caplog, module,
                                                              function, check) -> None:
    import importlib

    def crash(*args: object, **kwargs: object) -> None:
        raise KeyError("boom")

    monkeypatch.setattr(importlib.import_module(f"mrms.robots.validation.{module}"), function,
                        crash)
    root = parse_urdf(read_urdf_bytes(DATA / "valid_2link.urdf"), source="valid_2link.urdf")
    if module == "_tree":
        findings = validate_urdf_tree(root, source="valid_2link.urdf", base_dir=DATA,
                                      package_dirs=[DATA], check_meshes=False)
    else:
        model = pin.buildModelFromXML((DATA / "valid_2link.urdf").read_text())
        findings = check_model_masses(model, root, source="valid_2link.urdf")
    assert _codes(findings) == {"internal-error"}
    with pytest.raises(URDFError, match=rf"^valid_2link\.urdf: file: the {check} failed "
                                        r"\(KeyError\); this is a bug in mrms$"):
        raise_for_errors(findings)
    assert f"internal error in the {check} of valid_2link.urdf" in caplog.text
    assert caplog.records[-1].name == "mrms.robots.validation"


def test_check_model_masses_flags_a_mass_pinocchio_dropped() -> None:
    # Pinocchio 4.1 cannot parse mass="nan": it prints to stderr and makes the link massless.
    text = (DATA / "nan_mass.urdf").read_text()
    model = pin.buildModelFromXML(text)
    assert model.inertias[model.getJointId("elbow")].mass == 0.0  # the behaviour we guard against
    findings = check_model_masses(
        model, parse_urdf(text, source="nan_mass.urdf"), source="nan_mass.urdf"
    )
    assert _codes(findings) == {"mass-zeroed"}
    with pytest.raises(
        URDFPhysicsError,
        match=r"nan_mass\.urdf: link 'link2': Pinocchio reports "
        r"mass 0 for the body of joint 'elbow'",
    ):
        raise_for_errors(findings)


def test_check_model_masses_flags_masses_that_cancel_through_a_fixed_joint() -> None:
    # Pinocchio keeps negative masses and sums merged links: 1 kg + (-1 kg) = 0 kg.
    tool = (
        '<link name="tool"><inertial><mass value="-1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
    )
    joint = (
        '<joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool"/></joint>'
    )
    text = _arm(links=tool, joints=joint)
    model = pin.buildModelFromXML(text)
    findings = check_model_masses(
        model, parse_urdf(text, source="cancel.urdf"), source="cancel.urdf"
    )
    assert {f.element for f in findings if f.code == "mass-zeroed"} == {
        "link 'link2'",
        "link 'tool'",
    }
    with pytest.raises(
        URDFPhysicsError,
        match=r"cancel\.urdf: link 'link2': Pinocchio reports mass 0 "
        r"for the body of joint 'elbow', which merges",
    ):
        raise_for_errors(findings)


def test_check_model_masses_flags_a_changed_body_mass() -> None:
    text = (DATA / "valid_2link.urdf").read_text()
    model = pin.buildModelFromXML(text)
    elbow = model.getJointId("elbow")
    inertia = model.inertias[elbow]
    model.inertias[elbow] = pin.Inertia(0.5, inertia.lever, inertia.inertia)
    findings = check_model_masses(model, parse_urdf(text, source="v.urdf"), source="v.urdf")
    assert _codes(findings) == {"mass-mismatch"}
    with pytest.raises(
        URDFPhysicsError,
        match=r"v\.urdf: link 'link2': Pinocchio's body of joint "
        r"'elbow' has mass 0\.5, but .*add up to 1\.0",
    ):
        raise_for_errors(findings)


ERD_ARMS = [
    "panda_description/urdf/panda.urdf",
    "ur_description/urdf/ur5_robot.urdf",
    "kinova_description/robots/kinova.urdf",
]


@pytest.mark.parametrize("relative", ERD_ARMS)
def test_example_robot_data_arms_validate(relative: str) -> None:
    share = Path(
        str(importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share"))
    )
    path = share / "example-robot-data" / "robots" / relative
    root = parse_urdf(read_urdf_bytes(path), source=str(path))
    findings = validate_urdf_tree(
        root, source=str(path), base_dir=path.parent, package_dirs=[share], check_meshes=True
    )
    findings += check_model_masses(pin.buildModelFromXML(path.read_text()), root, source=str(path))
    assert [f.message for f in findings if f.severity == "error"] == []


# --------------------------------------------------------------------------- findings, robustness


def test_raise_for_errors_ignores_warnings_and_picks_the_first_error() -> None:
    warning = Finding("warning", "w", "file", "a.urdf: file: w", None)
    raise_for_errors([])
    raise_for_errors([warning])
    first = Finding("error", "a", "link 'x'", "a.urdf: link 'x': first", URDFPhysicsError)
    second = Finding("error", "b", "file", "a.urdf: file: second", URDFSecurityError)
    with pytest.raises(
        URDFPhysicsError, match=r"^a\.urdf: link 'x': first \[1 more error\(s\): b at file\]$"
    ):
        raise_for_errors([warning, first, second])


def test_finding_checks_severity_and_error_type() -> None:
    with pytest.raises(ValueError, match="error_type must be set"):
        Finding("error", "c", "file", "m", None)
    with pytest.raises(ValueError, match="error_type must be set"):
        Finding("warning", "c", "file", "m", URDFError)
    with pytest.raises(ValueError, match="severity"):
        Finding("fatal", "c", "file", "m", URDFError)  # type: ignore[arg-type]


_VALUE = st.one_of(
    st.sampled_from(
        [
            "",
            " ",
            "abc",
            "nan",
            "-inf",
            "1e999",
            "-1",
            "0",
            "1 2",
            "1 2 3 4",
            "0x10",
            "1_0",
            "package://../../x",
            "/etc/passwd",
            "\u00e9",
            "&amp;",
            "&lt;",
        ]
    ),
    st.text(alphabet=st.characters(blacklist_categories=("Cs", "Cc")), max_size=12),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    attribute=st.sampled_from(
        [
            "value",
            "ixx",
            "izz",
            "xyz",
            "rpy",
            "lower",
            "upper",
            "effort",
            "velocity",
            "type",
            "link",
            "name",
            "filename",
        ]
    ),
    index=st.integers(min_value=0, max_value=40),
    value=_VALUE,
)
def test_garbage_attribute_values_never_crash(attribute: str, index: int, value: str) -> None:
    text = (DATA / "mesh_missing.urdf").read_text()
    spans = [m.span(1) for m in re.finditer(rf'\b{attribute}="([^"]*)"', text)]
    start, end = spans[index % len(spans)]
    escaped = value.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
    mutated = text[:start] + escaped + text[end:]
    try:
        root = parse_urdf(mutated, source="fuzz.urdf")
    except URDFError as exc:
        assert str(exc).startswith("fuzz.urdf: ")
        return
    for check_meshes in (False, True):
        findings = validate_urdf_tree(
            root, source="fuzz.urdf", base_dir=DATA, package_dirs=[DATA], check_meshes=check_meshes
        )
        assert "internal-error" not in _codes(findings)
        assert all(f.message.startswith("fuzz.urdf: ") for f in findings)
        try:
            raise_for_errors(findings)
        except URDFError:
            pass
