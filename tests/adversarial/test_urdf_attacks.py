"""Hostile and broken URDFs through the public loader and the CLI (issue 9).

Every case asserts the exact exception class and the part of the message
that names the file and the offending element. Resource guarantees are
checked by construction (refused *before parsing*, by the pre-scan) and by
peak Python allocation, not by wall-clock assertions.
"""

from __future__ import annotations

import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from mrms.errors import (
    MeshNotFoundError,
    MrmsError,
    URDFPhysicsError,
    URDFSecurityError,
    URDFStructureError,
    URDFSyntaxError,
)
from mrms.robots import chain_urdf, load_arm

DATA = Path(__file__).resolve().parents[1] / "data" / "urdf"
MiB = 1024 * 1024

CASES = [
    # file, exception, phrase that must appear (besides the file name)
    ("xxe_external.urdf", URDFSecurityError, r"refused before parsing.*external entity"),
    ("external_dtd.urdf", URDFSecurityError, r"refused before parsing.*external DTD"),
    ("parameter_entity.urdf", URDFSecurityError, r"refused before parsing.*parameter entity"),
    ("xinclude.urdf", URDFSecurityError, r"XInclude"),
    ("entity_bomb.urdf", URDFSecurityError, r"refused before parsing.*entity"),
    ("mesh_escape.urdf", URDFSecurityError, r"link 'link2'.*leaves the allowed package roots"),
    ("mesh_absolute_outside.urdf", URDFSecurityError, r"link 'link2'.*file:///etc/passwd.*leaves"),
    ("cycle.urdf", URDFStructureError, r"cycle through the links"),
    ("duplicate_link.urdf", URDFStructureError, r"link 'link2'.*defined 2 times"),
    ("several_roots.urdf", URDFStructureError, r"2 root links.*camera_mount"),
    ("zero_axis.urdf", URDFStructureError, r"joint 'elbow'.*axis must be non-zero"),
    ("no_movable_joint.urdf", URDFStructureError, r"no movable joint"),
    ("nan_mass.urdf", URDFPhysicsError, r"link 'link2'.*mass must be a finite number >= 0, got "
                                        r"nan"),
    ("negative_mass.urdf", URDFPhysicsError, r"link 'link2'.*got -1\.0"),
    # link2 (mass 0, so massless) is all the elbow moves: refused by the mass-matrix check
    ("zero_mass.urdf", URDFPhysicsError, r"joint 'elbow'.*no inertia.*armature"),
    ("inertia_not_pd.urdf", URDFPhysicsError, r"link 'link2'.*positive definite"),
    ("empty.urdf", URDFSyntaxError, r"empty"),
    ("truncated.urdf", URDFSyntaxError, r"malformed XML at line \d+"),
    ("not_robot.urdf", URDFSyntaxError, r"root element is <sdf>"),
]


@pytest.mark.parametrize(("name", "exc", "phrase"), CASES, ids=[c[0] for c in CASES])
def test_bad_urdf_is_refused_with_a_named_error(name: str, exc: type, phrase: str) -> None:
    with pytest.raises(exc, match=rf"{name}: .*{phrase}") as info:
        load_arm(DATA / name)
    assert isinstance(info.value, MrmsError) and isinstance(info.value, ValueError)


def test_missing_mesh_when_geometry_is_asked_for() -> None:
    with pytest.raises(MeshNotFoundError,
                       match=r"mesh_missing.urdf: link 'link2': mesh .*not found"):
        load_arm(DATA / "mesh_missing.urdf", geometry=True)


def test_binary_and_non_utf8_files(tmp_path: Path) -> None:
    binary = tmp_path / "binary.urdf"
    binary.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(URDFSyntaxError, match="binary.urdf"):
        load_arm(binary)
    latin = tmp_path / "latin.urdf"
    latin.write_bytes(chain_urdf(2).encode().replace(b"<robot", b"<!-- \xe9 --><robot", 1))
    with pytest.raises(URDFSyntaxError, match="latin.urdf"):
        load_arm(latin)


def test_xxe_does_not_leak_file_contents(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-4711")
    evil = tmp_path / "evil.urdf"
    evil.write_text(f'<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY x SYSTEM "file://{secret}">]>\n'
                    '<robot name="r"><link name="&x;"/></robot>\n')
    with pytest.raises(URDFSecurityError) as info:
        load_arm(evil)
    assert "TOP-SECRET" not in str(info.value)


def _bomb(tmp_path: Path, depth: int = 12) -> Path:
    lines = ['<?xml version="1.0"?>', "<!DOCTYPE robot [", '  <!ENTITY e0 "' + "x" * 1000 + '">']
    for k in range(1, depth):
        lines.append(f'  <!ENTITY e{k} "' + f"&e{k - 1};" * 10 + '">')
    lines += ["]>", f'<robot name="b"><link name="&e{depth - 1};"/></robot>']
    path = tmp_path / "bomb.urdf"
    path.write_text("\n".join(lines))
    return path


def test_entity_bomb_is_refused_before_expansion_with_bounded_memory(tmp_path: Path) -> None:
    bomb = _bomb(tmp_path)  # would expand to 1e14 bytes
    tracemalloc.start()
    try:
        with pytest.raises(URDFSecurityError, match="refused before parsing"):
            load_arm(bomb)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 100 * MiB


def test_quadratic_blowup_is_refused(tmp_path: Path) -> None:
    body = "&a;" * 20000
    path = tmp_path / "quad.urdf"
    path.write_text(f'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "{"y" * 50000}">]>'
                    f'<robot name="q"><link name="{body}"/></robot>')
    with pytest.raises(URDFSecurityError, match="quad.urdf"):
        load_arm(path)


def test_oversized_file_is_refused(tmp_path: Path) -> None:
    from mrms.robots.validation import MAX_URDF_BYTES

    big = tmp_path / "big.urdf"
    with big.open("wb") as fh:
        fh.write(b'<robot name="x">')
        fh.write(b" " * (MAX_URDF_BYTES + 10))
        fh.write(b"</robot>")
    with pytest.raises(URDFSecurityError, match="big.urdf"):
        load_arm(big)


@pytest.mark.parametrize("name", ["entity_bomb.urdf", "cycle.urdf", "truncated.urdf",
                                  "mesh_escape.urdf", "nan_mass.urdf"])
def test_cli_prints_one_line_and_exits_2(name: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "mrms.cli.main", "inspect", str(DATA / name)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrms: error: ") and name in lines[0]
    assert "Traceback" not in proc.stderr
