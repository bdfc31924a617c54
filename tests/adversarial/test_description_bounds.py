"""Size bounds of arm descriptions, checked before any parser runs (issue 16, item 1).

Joints, links/bodies and XML elements are counted on the safe parse, before
Pinocchio, urdfdom or xacro see the file; xacro itself runs in a child process
with capped memory and CPU time. Every case is refused with the number, the
limit and the variable that raises it; through the CLI it is one line on
stderr and exit status 2 with the process's address space capped
(``RLIMIT_AS``), which the same inputs with the bounds raised exceed.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from mrms import limits, load_arm
from mrms.errors import URDFSecurityError, URDFStructureError, URDFSyntaxError, XacroError
from mrms.robots.validation import check_description_bounds, parse_urdf
from tests.adversarial._cli import GiB, one_line_exit_2, run_mrms

#: Address-space cap of the CLI processes below. `mrms inspect chain-6` needs about 0.6 GiB
#: of address space; a 300-joint arm needs several (its Pinocchio data alone ~0.8 GB).
CAP = 1 * GiB

_INERTIAL = ('<inertial><mass value="1"/><origin xyz="0 0 0.05"/><inertia ixx="0.01" '
             'iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')
_XACRO_HEAD = '<?xml version="1.0"?>\n<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">'


def _joint(k: int, kind: str = "revolute") -> str:
    limit = '<limit lower="-3" upper="3" effort="100" velocity="2"/>' if kind != "fixed" else ""
    return (f'<joint name="j{k}" type="{kind}"><parent link="l{k - 1}"/><child link="l{k}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>{limit}</joint>')


def chain(n: int, kind: str = "revolute") -> str:
    """A URDF serial chain of ``n`` joints (340 kB for n = 1000)."""
    body = "".join(f'<link name="l{k}">{_INERTIAL}</link>{_joint(k, kind)}'
                   for k in range(1, n + 1))
    return f'<robot name="c"><link name="l0">{_INERTIAL}</link>{body}</robot>'


def _mjcf_body(k: int, inner: str = "") -> str:
    return (f'<body name="b{k}" pos="0 0 0.1"><joint name="j{k}" type="hinge" axis="0 0 1"/>'
            f'<inertial pos="0 0 0.05" mass="1" diaginertia="0.01 0.01 0.01"/>{inner}</body>')


def mjcf_flat(n: int) -> str:
    return ('<mujoco model="m"><worldbody>' + "".join(_mjcf_body(k) for k in range(n))
            + "</worldbody></mujoco>")


def mjcf_nested(n: int) -> str:
    inner = ""
    for k in reversed(range(n)):
        inner = _mjcf_body(k, inner)
    return f'<mujoco model="m"><worldbody>{inner}</worldbody></mujoco>'


def xacro_macro_chain(n: int) -> str:
    """20 kB of xacro that expands to an ``n``-joint chain."""
    seg = ('<xacro:macro name="seg" params="i"><link name="l${i+1}">' + _INERTIAL + '</link>'
           '<joint name="j${i+1}" type="revolute"><parent link="l${i}"/><child link="l${i+1}"/>'
           '<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>'
           '<limit lower="-3" upper="3" effort="100" velocity="2"/></joint></xacro:macro>')
    calls = "".join(f'<xacro:seg i="{k}"/>' for k in range(n))
    return f'{_XACRO_HEAD}{seg}<link name="l0"/>{calls}</robot>'


# name, file name, content, exception, message pattern, extra environment
CASES = [
    ("urdf-1000-joints", "c.urdf", lambda: chain(1000), URDFSecurityError,
     r"c\.urdf: the description has 1000 movable joints \(Pinocchio's data alone would need "
     r"about 65\.2 GiB per arm\), more than the limit of 128 \(MRMS_MAX_JOINTS\); if this is "
     r"intended, raise it: MRMS_MAX_JOINTS=1000", {}),
    ("urdf-2000-fixed-links", "f.urdf", lambda: chain(1999, "fixed").replace(
        '<joint name="j1" type="fixed">', '<joint name="j1" type="revolute">'), URDFSecurityError,
     r"f\.urdf: the description has 2000 links, more than the limit of 1024 \(MRMS_MAX_LINKS\)",
     {}),
    ("urdf-1.9M-elements", "e.urdf",
     lambda: '<robot name="e"><link name="a">' + "<x/>" * 1_900_000 + "</link></robot>",
     URDFSecurityError, r"e\.urdf: file: refused while parsing \(line 1\): the XML has more "
     r"than 100000 elements, the limit \(MRMS_MAX_XML_ELEMENTS\)", {}),
    ("mjcf-1000-joints", "m.xml", lambda: mjcf_flat(1000), URDFSecurityError,
     r"m\.xml: the description has 1000 movable joints .*MRMS_MAX_JOINTS=1000", {}),
    ("mjcf-1000-nested-bodies", "n.xml", lambda: mjcf_nested(1000), URDFSecurityError,
     r"n\.xml: file: refused at line 1: .*nested more than 160 deep", {}),
    ("mjcf-include", "i.xml", lambda: mjcf_flat(1).replace(
        "</worldbody>", '</worldbody><include file="/dev/zero"/>'), URDFStructureError,
     r"i\.xml: <include file='/dev/zero'>: Pinocchio's MJCF parser ignores <include>", {}),
    ("xacro-expands-to-1000-joints", "x.xacro", lambda: xacro_macro_chain(1000),
     URDFSecurityError, r"x\.xacro: the xacro expansion has 1000 movable joints", {}),
    ("xacro-memory-bomb", "mem.xacro",
     lambda: f'{_XACRO_HEAD}<xacro:property name="s" value="${{\'x\' * 10**10}}"/>'
             '<link name="${s}"/></robot>', XacroError,
     r"mem\.xacro: the xacro expansion needs more than 2 GiB of memory, the limit "
     r"\(MRMS_MAX_XACRO_MEMORY\)", {}),
    ("xacro-cpu-bomb", "cpu.xacro",
     lambda: f'{_XACRO_HEAD}<xacro:property name="s" '
             'value="${python.sum(python.range(10**13))}"/><link name="a${s}"/></robot>',
     XacroError,
     r"cpu\.xacro: the xacro expansion used more than 2 s of CPU time, the limit "
     r"\(MRMS_MAX_XACRO_CPU_S\)", {"MRMS_MAX_XACRO_CPU_S": "2"}),
    ("xacro-includes-dev-zero", "z.xacro",
     lambda: f'{_XACRO_HEAD}<xacro:include filename="/dev/zero"/><link name="a"/></robot>',
     URDFSyntaxError, r"z\.xacro: in a file xacro includes: /dev/zero: file: cannot read the "
     r"URDF: the path does not exist or is not a regular file", {}),
    ("xacro-includes-an-entity-bomb", "b.xacro",
     lambda: f'{_XACRO_HEAD}<xacro:include filename="bomb.xml"/><link name="a"/></robot>',
     URDFSecurityError, r"b\.xacro: in a file xacro includes: .*bomb\.xml: file: refused before "
     r"parsing: line 2 starts a DTD", {}),
]
_BOMB = ('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;">]>'
         '<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="&b;"/></robot>')


def _write(tmp_path: Path, name: str, content) -> Path:
    (tmp_path / "bomb.xml").write_text(_BOMB)
    path = tmp_path / name
    path.write_text(content())
    return path


@pytest.mark.parametrize(("case", "name", "content", "exc", "pattern", "env"), CASES,
                         ids=[c[0] for c in CASES])
def test_oversized_descriptions_are_refused_before_any_parser(
        tmp_path: Path, monkeypatch, case, name, content, exc, pattern, env) -> None:
    if "xacro" in case:
        pytest.importorskip("xacro")
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    path = _write(tmp_path, name, content)
    with pytest.raises(exc, match=pattern):
        load_arm(path)


def _inspect(path: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return run_mrms("inspect", str(path), cap=CAP, env=env)


@pytest.mark.parametrize("case", ["urdf-1000-joints", "urdf-1.9M-elements", "mjcf-1000-joints",
                                  "xacro-expands-to-1000-joints", "xacro-memory-bomb"])
def test_cli_refuses_in_one_line_within_a_1_gib_address_space(tmp_path: Path, case: str) -> None:
    _case, name, content, _exc, pattern, env = next(c for c in CASES if c[0] == case)
    if "xacro" in case:
        pytest.importorskip("xacro")
    proc = _inspect(_write(tmp_path, name, content), env)
    one_line_exit_2(proc)
    assert "Traceback" not in proc.stderr


def test_the_cap_is_what_the_bounds_protect(tmp_path: Path) -> None:
    """Positive control: with the joint bound raised, a 300-joint arm does not load under the
    same cap (Pinocchio's data of 300 joints need ~0.8 GB), while a 6-joint one does."""
    path = tmp_path / "c300.urdf"
    path.write_text(chain(300))
    raised = _inspect(path, {"MRMS_MAX_JOINTS": "300"})
    assert raised.returncode != 0
    assert _inspect(Path("chain-6")).returncode == 0


def test_limits_are_overridable_both_ways(monkeypatch) -> None:
    with limits.override(joints=4):
        with pytest.raises(URDFSecurityError, match=r"6 movable joints.*limit of 4 "
                           r"\(MRMS_MAX_JOINTS\).*MRMS_MAX_JOINTS=6"):
            load_arm("chain-6")
    assert os.environ.get("MRMS_MAX_JOINTS") is None  # restored
    monkeypatch.setenv("MRMS_MAX_JOINTS", "6")
    assert load_arm("chain-6").nv == 6
    monkeypatch.setenv("MRMS_MAX_JOINTS", "lots")
    with pytest.raises(Exception, match=r"MRMS_MAX_JOINTS must be an integer >= 1, got 'lots'"):
        load_arm("chain-6")


def test_no_vendor_description_is_refused_by_the_bounds() -> None:
    """Every file of the vendor corpus is within the limits (counted, not loaded)."""
    from tests.corpus import entries, require

    counted = 0
    for entry in entries():
        require(entry)
        root = parse_urdf(entry.file.read_bytes(), source=str(entry.file),
                          root_tags=("robot", "mujoco"))
        check_description_bounds(root, source=str(entry.file))
        counted += 1
    assert counted >= 50


def test_the_largest_description_within_the_limits_loads_within_the_cap(tmp_path: Path) -> None:
    """The bound stated in docs/reliability.md: 128 movable joints, 1023 fixed ones and
    99 000 elements load with `mrms inspect` in a 1 GiB address space."""
    text = chain(1023, "fixed")
    limit = '<limit lower="-3" upper="3" effort="100" velocity="2"/>'
    for k in range(1, 129):
        old = (f'<joint name="j{k}" type="fixed"><parent link="l{k - 1}"/><child link="l{k}"/>'
               '<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>')
        assert old in text
        text = text.replace(old, old.replace('type="fixed"', 'type="revolute"') + limit)
    pad = 99_000 - (text.count("<") - text.count("</"))
    text = text.replace('<link name="l0">', '<link name="l0">' + "<x/>" * pad, 1)
    path = tmp_path / "largest.urdf"
    path.write_text(text)
    proc = _inspect(path)
    assert proc.returncode == 0, proc.stderr
    assert "nq = 128, nv = 128" in proc.stdout


def test_the_documented_table_is_the_one_in_force() -> None:
    doc = (Path(__file__).resolve().parents[2] / "docs" / "reliability.md").read_text()
    assert limits.table() in doc
