"""``mrms robots`` and ``mrms inspect``: what they print, and how they fail.

Most tests call :func:`mrms.cli.main.main` in-process; one runs the
installed ``mrms`` console script to check the real exit status and streams.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mrms.cli.main import main
from mrms.robots import builtin_arm_names, chain_urdf, load_arm
from tests._tolerances import MASS_ATOL, MASS_SUM_ATOL

DATA = Path(__file__).resolve().parents[1] / "data" / "urdf"
#: Files of tests/data/urdf that load with a warning (issue 13: breaking the triangle inequality
#: leaves the dynamics well defined).
LOAD_WITH_WARNING = {"inertia_triangle.urdf"}
BAD_URDFS = sorted(p for p in DATA.glob("*.urdf")
                   if not p.name.startswith("valid") and p.name not in LOAD_WITH_WARNING) \
    if DATA.is_dir() else []
SUBPROCESS_TIMEOUT = 120  # [s] a safety net against a hung child, not a performance bound


def _strict_json(text: str):
    """Parse with the standard json module, refusing NaN / Infinity literals."""
    def refuse(constant: str):
        raise AssertionError(f"non-standard JSON constant {constant!r}")

    return json.loads(text, parse_constant=refuse)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _assert_one_error_line(err: str, *needles: str) -> None:
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {lines!r}"
    assert lines[0].startswith("mrms: error: "), lines[0]
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


# --------------------------------------------------------------------------- mrms robots


def test_robots_lists_every_builtin_with_its_size(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "robots")
    assert code == 0 and err == ""
    rows = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
    assert set(rows) == {*builtin_arm_names(), "chain-N"}
    for name in builtin_arm_names():
        arm = load_arm(name)
        assert rows[name][1:3] == [str(arm.nq), str(arm.nv)], rows[name]
        assert rows[name][3] in ("mrms", "example-robot-data")
    assert rows["chain-N"][1:4] == ["N", "N", "generated"]


def test_robots_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "robots", "--json")
    assert code == 0
    rows = _strict_json(out)
    by_name = {r["name"]: r for r in rows}
    assert set(by_name) == {*builtin_arm_names(), "chain-N"}
    assert (by_name["kinova"]["nq"], by_name["kinova"]["nv"]) == (9, 6)
    assert (by_name["panda"]["nq"], by_name["panda"]["nv"]) == (7, 7)


# --------------------------------------------------------------------------- mrms inspect


@pytest.mark.parametrize(("name", "sizes"), [("panda", "nq = 7, nv = 7"),
                                             ("kinova", "nq = 9, nv = 6"),
                                             ("paper-2link", "nq = 2, nv = 2")])
def test_inspect_reports_sizes(capsys: pytest.CaptureFixture[str], name: str, sizes: str) -> None:
    code, out, err = _run(capsys, "inspect", name)
    assert code == 0 and err == ""
    assert sizes in out
    arm = load_arm(name)
    for joint in arm.joint_names:
        assert joint in out
    assert f"validation findings: {len(arm.findings) or 'none'}" in out
    assert f"total mass = {arm.total_mass:.4g} kg" in out


def test_inspect_panda_says_nv_7(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = _run(capsys, "inspect", "panda")
    assert "nv = 7" in out


@pytest.mark.parametrize("name", ["kinova", "panda", "double-pendulum", "chain-3"])
def test_inspect_json(capsys: pytest.CaptureFixture[str], name: str) -> None:
    code, out, err = _run(capsys, "inspect", name, "--json")
    assert code == 0 and err == ""
    rep = _strict_json(out)
    arm = load_arm(name)
    assert {"joints", "link_masses", "total_mass_kg", "findings"} <= set(rep)
    assert (rep["nq"], rep["nv"]) == (arm.nq, arm.nv)
    assert [j["name"] for j in rep["joints"]] == list(arm.joint_names)
    for j, info in zip(rep["joints"], arm.joints, strict=True):
        assert j["type"] == info.kind
        for key, value in (("lower", info.lower), ("upper", info.upper),
                           ("velocity_limit", info.velocity_limit),
                           ("effort_limit", info.effort_limit)):
            if value == float("inf"):
                assert j[key] == "inf"
            elif value == float("-inf"):
                assert j[key] == "-inf"
            else:
                assert j[key] == value
    assert rep["total_mass_kg"] == pytest.approx(arm.total_mass, abs=MASS_ATOL)
    link_total = sum(link["mass_kg"] for link in rep["link_masses"])
    base = float(arm.model.inertias[0].mass)  # bodies fixed to the world
    assert link_total + base == pytest.approx(rep["total_mass_kg"], abs=MASS_SUM_ATOL)
    assert [f["code"] for f in rep["findings"]] == [f.code for f in arm.findings]
    assert all(set(f) == {"severity", "code", "element", "message"} for f in rep["findings"])


def test_inspect_json_infinite_limits_are_strings(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = _run(capsys, "inspect", "kinova", "--json")
    rep = _strict_json(out)
    continuous = [j for j in rep["joints"] if j["type"] == "continuous"]
    assert len(continuous) == 3
    assert all(j["lower"] == "-inf" and j["upper"] == "inf" for j in continuous)
    assert "home-wrapped" in [f["code"] for f in rep["findings"]]


def test_inspect_custom_file_with_lock(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "arm3.urdf"
    path.write_text(chain_urdf(3))
    code, out, _ = _run(capsys, "inspect", str(path), "--lock", "joint2", "--json")
    assert code == 0
    rep = _strict_json(out)
    assert rep["name"] == "arm3" and rep["nv"] == 2
    assert [j["name"] for j in rep["joints"]] == ["joint1", "joint3"]


def test_inspect_meshes(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "inspect", "panda", "--meshes")
    assert code == 0 and "nv = 7" in out


# --------------------------------------------------------------------------- failures


def test_inspect_unknown_name(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "inspect", "no-such-arm")
    assert code == 2 and out == ""
    _assert_one_error_line(err, "no-such-arm", "Built-in arms: paper-2link, panda")


def test_inspect_bad_lock(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(capsys, "inspect", "paper-2link", "--lock", "elbow")
    assert code == 2
    _assert_one_error_line(err, "paper_2link.urdf", "cannot lock joint 'elbow'")


def test_inspect_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    missing = tmp_path / "gone.urdf"
    code, _, err = _run(capsys, "inspect", str(missing))
    assert code == 2
    _assert_one_error_line(err, str(missing))


def test_inspect_shows_the_triangle_warning_and_loads(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "inspect", str(DATA / "inertia_triangle.urdf"))
    assert code == 0
    assert "[warning] inertia-triangle" in out and "--repair-inertia" in out
    code, out, _ = _run(capsys, "inspect", str(DATA / "inertia_triangle.urdf"), "--repair-inertia")
    assert code == 0 and "[warning] inertia-repaired" in out


@pytest.mark.skipif(not BAD_URDFS, reason="tests/data/urdf/ holds no invalid URDFs yet")
@pytest.mark.parametrize("path", BAD_URDFS, ids=lambda p: p.name)
def test_inspect_bad_urdf_is_one_line(capsys: pytest.CaptureFixture[str], path: Path) -> None:
    # --meshes: some files are bad only once their meshes are asked for.
    code, out, err = _run(capsys, "inspect", str(path), "--meshes")
    assert code == 2, f"{path.name}: exit {code}, stdout {out[:200]!r}"
    assert out == ""
    _assert_one_error_line(err, path.name)


# --------------------------------------------------------------------------- console script


def _console_script() -> str:
    beside = Path(sys.executable).with_name("mrms")
    found = str(beside) if beside.is_file() else shutil.which("mrms")
    if found is None:
        pytest.fail("the `mrms` console script is not installed (pip install -e .)")
    return found


def test_console_script(tmp_path: Path) -> None:
    script = _console_script()
    ok = subprocess.run([script, "inspect", "kinova", "--json"], capture_output=True, text=True,
                        timeout=SUBPROCESS_TIMEOUT, check=False)
    assert ok.returncode == 0, ok.stderr
    rep = _strict_json(ok.stdout)
    assert (rep["nq"], rep["nv"]) == (9, 6)

    bad = tmp_path / "broken.urdf"
    bad.write_text('<?xml version="1.0"?>\n<robot name="x">\n  <link name="a">\n')
    fail = subprocess.run([script, "inspect", str(bad)], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT, check=False)
    assert fail.returncode == 2
    assert fail.stdout == ""
    _assert_one_error_line(fail.stderr, "broken.urdf")
