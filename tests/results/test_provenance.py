"""Runs record where their arms came from and what made them; replay/config use it.

Issue #13 item 1: a result made from Python or the CLI records each arm's
description file, its SHA-256 and the loading options; ``mrms config show
DIR`` writes the run back as a re-runnable experiment (checked by re-running
it and comparing every array); a moved or changed description is refused
with its path and hashes; ``--arm`` / ``--package-dir`` override.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

import mrms
import mrms.viz
from mrms.cli.main import EXIT_ERROR, main
from mrms.errors import ArmSourceError, ResultFileError
from mrms.results import ARRAY_KEYS, Result
from mrms.results.provenance import load_run_arms, roles_text
from mrms.robots.origin import ArmOrigin
from mrms.trajectories import Sinusoid

ROBOTS = Path(__file__).resolve().parents[2] / "robots"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture()
def arm_file(tmp_path: Path) -> Path:
    p = tmp_path / "desc" / "my_arm.urdf"
    p.parent.mkdir()
    shutil.copy(ROBOTS / "paper_2link.urdf", p)
    return p


def _python_run(urdf: Path, out: Path, *, seed: int = 3, **load_kwargs) -> Result:
    arm = mrms.load_arm(urdf, home=[1.0, 1.0], **load_kwargs)
    team = mrms.Team.build(arm, mrms.Topology.preset("paper5"),
                           uncertainty=[mrms.RandomInertial(0.1)], seed=seed)
    result = mrms.simulate(team, mrms.NeuroSyncController(kp=3.0), Sinusoid.paper(),
                           sim=mrms.SimConfig(duration=0.3, dt=1e-3, progress=False))
    result.save(out)
    return result


# ------------------------------------------------------------------ recording
def test_load_arm_records_the_file_its_hash_and_every_option(arm_file: Path, monkeypatch):
    monkeypatch.chdir(arm_file.parent)
    arm = mrms.load_arm("my_arm.urdf", home=[0.5, 0.25], package_dirs=".", lock_joints=(),
                        geometry=True)
    o = arm.origin
    assert o.kind == "file" and o.name == "my_arm.urdf"
    assert o.path == str(arm_file.resolve()) and o.sha256 == _sha(arm_file)
    # relative package dir made absolute, a single string as a list; defaults and the
    # eager-geometry flag (not part of which arm it is) are left out
    assert o.options == {"home": [0.5, 0.25], "package_dirs": [str(arm_file.parent.resolve())]}
    assert ArmOrigin.from_dict(json.loads(json.dumps(o.to_dict()))) == o


@pytest.mark.parametrize(("data", "match"), [
    ([], r"an arm source must be a table, got \[\]"),
    ({"kind": "fille", "name": "x"},
     r"arm origin kind must be one of \['builtin', .*got 'fille' \(did you mean 'file'\?\)"),
    ({"kind": "file", "name": ""}, r"arm origin name must not be empty"),
    ({"kind": "file", "name": 3}, r"arm source\.name must be a string, got 3"),
    ({"kind": "file", "name": "a", "options": [1]}, r"arm origin options must be a table"),
    ({"kind": "file", "name": "a", "sha": "0"},
     r"arm source: unknown key 'sha' \(did you mean 'sha256'\?\)"),
])
def test_a_bad_recorded_arm_source_is_refused(data, match):  # type: ignore[no-untyped-def]
    with pytest.raises(ResultFileError, match=match):
        ArmOrigin.from_dict(data)


def test_package_name_mappings_keep_their_name(arm_file, monkeypatch):
    from mrms.robots.origin import _abs_dir as _absolute

    monkeypatch.chdir(arm_file.parent)
    assert _absolute("my_pkg=meshes") == f"my_pkg={arm_file.parent.resolve() / 'meshes'}"
    assert _absolute("meshes") == str(arm_file.parent.resolve() / "meshes")


def test_builtin_and_generated_arms_record_their_name():
    panda = mrms.load_arm("panda")
    assert panda.origin.kind == "builtin" and panda.origin.name == "panda"
    assert panda.origin.path == panda.source and panda.origin.sha256 == _sha(Path(panda.source))
    chain = mrms.load_arm("chain-3", gravity=9.8)
    assert chain.origin.to_dict() == {"kind": "generated", "name": "chain-3", "path": "",
                                      "sha256": "", "options": {"gravity": 9.8}}
    assert chain.origin.arm_table() == {"urdf": "chain-3", "gravity": 9.8}
    assert panda.origin.arm_table() == "panda"


def test_a_python_run_records_sources_versions_and_commit(arm_file: Path, tmp_path: Path):
    result = _python_run(arm_file, tmp_path / "run")
    md = Result.load(tmp_path / "run").metadata
    assert len(md["arm_sources"]) == 5
    assert all(s == md["arm_sources"][0] for s in md["arm_sources"])
    assert md["arm_sources"][0]["path"] == str(arm_file.resolve())
    assert md["arm_sources"][0]["sha256"] == _sha(arm_file)
    import numpy
    import pinocchio

    assert md["versions"]["mrms"] == mrms.__version__
    assert md["versions"]["numpy"] == numpy.__version__
    assert md["versions"]["pinocchio"].split(".")[:2] == pinocchio.__version__.split(".")[:2]
    repo = Path(__file__).resolve().parents[2]
    if (repo / ".git").exists():
        assert len(md["git_commit"].split("-")[0]) == 40, md["git_commit"]
    assert md["team_seed"] == 3 and md["sim"]["dt"] == 1e-3
    assert result.metadata["arms"] == ["my_arm"] * 5  # the public key is unchanged


# ------------------------------------------------------- the run's experiment
def test_config_show_of_a_python_run_reruns_to_the_same_arrays(arm_file, tmp_path, capsys):
    original = _python_run(arm_file, tmp_path / "run")
    assert main(["config", "show", str(tmp_path / "run")]) == 0
    toml = capsys.readouterr().out
    assert f"# leader and followers 1-4: {arm_file.resolve()} (sha256 {_sha(arm_file)[:12]}" in toml
    assert "# made with mrms" in toml
    (tmp_path / "exp.toml").write_text(toml)
    # short runs: saved, not synchronized (exit 5)
    assert main(["run", str(tmp_path / "exp.toml"), "--quiet", "--out",
                 str(tmp_path / "again")]) == 5
    again = Result.load(tmp_path / "again")
    for key in ARRAY_KEYS:  # the same computation: equal to the last bit
        np.testing.assert_array_equal(getattr(again, key), getattr(original, key), err_msg=key)
    # and `mrms run DIR` re-runs a saved run directly
    assert main(["run", str(tmp_path / "run"), "--quiet", "--out", str(tmp_path / "third")]) == 5
    np.testing.assert_array_equal(Result.load(tmp_path / "third").q, original.q)


def test_config_show_of_a_cli_run_is_its_experiment(tmp_path, capsys):
    assert main(["run", "paper-case1", "--duration", "0.2", "--quiet", "--set",
                 "controller.kp=4", "--out", str(tmp_path / "r")]) == 5  # saved, not synchronized
    capsys.readouterr()
    assert main(["config", "show", str(tmp_path / "r")]) == 0
    shown = capsys.readouterr().out
    assert main(["config", "show", "paper-case1", "--set", "controller.kp=4",
                 "--set", "sim.duration=0.2"]) == 0
    direct = capsys.readouterr().out
    assert shown.endswith(direct)  # the run's header comments, then the same experiment


def test_a_team_an_experiment_cannot_describe_is_refused(arm_file, tmp_path, capsys):
    arm = mrms.load_arm(arm_file)
    team = mrms.Team.build(arm, mrms.Topology.preset("paper5"),
                           leader_uncertainty=[mrms.InertialScaling(0.9)])
    mrms.simulate(team, mrms.PDController(), Sinusoid.paper(),
                  sim=mrms.SimConfig(duration=0.05, progress=False)).save(tmp_path / "r")
    assert main(["config", "show", str(tmp_path / "r")]) == EXIT_ERROR
    assert "the leader's plant has uncertainty models" in capsys.readouterr().err


# ------------------------------------------------ moved, changed, overridden
def test_a_changed_description_is_refused_with_path_and_both_hashes(arm_file, tmp_path, capsys):
    _python_run(arm_file, tmp_path / "run")
    old = _sha(arm_file)
    arm_file.write_text(arm_file.read_text() + "<!-- edited -->\n")
    with pytest.raises(ArmSourceError, match=rf"{arm_file.resolve()} of the leader and followers "
                                             rf"1-4 has changed since the run: sha256 was {old}, "
                                             rf"now {_sha(arm_file)}; .*--arm PATH"):
        mrms.viz.replay(tmp_path / "run", serve=False)
    assert main(["replay", str(tmp_path / "run"), "--html", str(tmp_path / "x.html")]) \
        == EXIT_ERROR
    err = capsys.readouterr().err
    assert err.startswith("mrms: error: the arm description") and old in err
    assert not (tmp_path / "x.html").exists()


def test_a_moved_description_is_refused_and_arm_overrides(arm_file, tmp_path, capsys):
    _python_run(arm_file, tmp_path / "run")
    moved = tmp_path / "elsewhere.urdf"
    arm_file.rename(moved)
    with pytest.raises(ArmSourceError, match=rf"{arm_file.resolve()} of the leader .*sha256 "
                                             rf"{_sha(moved)}\) cannot be read"):
        load_run_arms(Result.load(tmp_path / "run"))
    html = tmp_path / "r.html"
    assert main(["replay", str(tmp_path / "run"), "--html", str(html), "--arm", str(moved),
                 "--fps", "5"]) == 0
    assert html.stat().st_size > 100_000
    arms = load_run_arms(Result.load(tmp_path / "run"), arm_files=[moved])
    assert all(a is arms[0] for a in arms) and arms[0].s_home.tolist() == [1.0, 1.0]  # options kept


def test_package_dir_overrides_moved_meshes(tmp_path):
    share = tmp_path / "share"
    (share / "boxpkg" / "meshes").mkdir(parents=True)
    _write_stl_box(share / "boxpkg" / "meshes" / "box.stl")
    text = (ROBOTS / "paper_2link.urdf").read_text()
    visual = ('<visual><geometry><mesh filename="package://boxpkg/meshes/box.stl"/></geometry>'
              '</visual>')
    text = text.replace("</inertial>", "</inertial>" + visual, 1)
    urdf = tmp_path / "meshy.urdf"
    urdf.write_text(text)
    _python_run(urdf, tmp_path / "run", package_dirs=[share])
    new_share = tmp_path / "moved-share"
    share.rename(new_share)
    with pytest.raises(mrms.errors.MeshNotFoundError,
                       match=r"box\.stl' not found.*replay with --package-dir DIR"):
        mrms.viz.replay(tmp_path / "run", serve=False)
    assert main(["replay", str(tmp_path / "run"), "--html", str(tmp_path / "r.html"),
                 "--package-dir", str(new_share), "--fps", "5"]) == 0


def test_two_descriptions_take_one_arm_file_each_in_order(arm_file, tmp_path, capsys):
    other = tmp_path / "other.urdf"
    shutil.copy(ROBOTS / "paper_2link.urdf", other)
    other.write_text(other.read_text().replace('name="paper_2link"', 'name="other"'))
    a, b = mrms.load_arm(arm_file), mrms.load_arm(other)
    team = mrms.Team.build([a, b], mrms.Topology.preset("paper5"), leader=b)
    mrms.simulate(team, mrms.PDController(), Sinusoid.paper(),
                  sim=mrms.SimConfig(duration=0.05, progress=False)).save(tmp_path / "run")
    result = Result.load(tmp_path / "run")
    arms = load_run_arms(result)
    o, m = str(other.resolve()), str(arm_file.resolve())
    assert [x.origin.path for x in arms] == [o, m, o, m, o]
    with pytest.raises(mrms.errors.DimensionError,
                       match=r"3 arm files given, but the run used 2 descriptions: .*other\.urdf"
                             r".* for the leader and followers 2, 4; .*my_arm\.urdf.* for "
                             r"the followers 1, 3"):
        load_run_arms(result, arm_files=[other, arm_file, other])
    swapped = load_run_arms(result, arm_files=[arm_file, other])
    assert [x.name for x in swapped] == ["my_arm", "other", "my_arm", "other", "my_arm"]
    from mrms.scenarios.from_result import experiment_from_result

    exp = experiment_from_result(result)
    assert exp.arms == (m, o) and exp.leader_arm == o


def test_roles_text_compresses_follower_runs():
    assert roles_text([0, 1, 2, 3, 4, 6]) == "leader and followers 1-4, 6"
    assert roles_text([1, 3, 4]) == "followers 1, 3-4"
    assert roles_text([0]) == "leader" and roles_text([2]) == "follower 2"


# ---------------------------------------------------------------- old results
def _strip(run: Path, *keys: str) -> None:
    r = Result.load(run)
    for k in keys:
        r.metadata.pop(k, None)
    r.save(run)


def test_old_results_without_sources_still_replay_built_in_arms(tmp_path):
    assert main(["run", "paper-case1", "--duration", "0.1", "--quiet", "--out",
                 str(tmp_path / "r")]) == 5  # saved, not synchronized
    _strip(tmp_path / "r", "arm_sources", "experiment", "controller_config", "sim")
    arms = load_run_arms(Result.load(tmp_path / "r"))
    assert [a.name for a in arms] == ["paper-2link"] * 5
    assert main(["plot", str(tmp_path / "r")]) == 0


def test_old_results_with_file_arms_say_what_to_pass(arm_file, tmp_path, capsys):
    _python_run(arm_file, tmp_path / "run")
    _strip(tmp_path / "run", "arm_sources")
    with pytest.raises(ResultFileError, match=r"cannot load the leader's arm 'my_arm' named in the "
                                              r"result .*written before mrms recorded where arms "
                                              r"come from .*--arm PATH"):
        load_run_arms(Result.load(tmp_path / "run"))
    assert main(["config", "show", str(tmp_path / "run")]) == EXIT_ERROR
    assert "does not record where the leader's arm 'my_arm' came from" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "run"), "--html", str(tmp_path / "r.html"),
                 "--arm", str(arm_file), "--fps", "5"]) == 0


def _write_stl_box(path: Path, half: float = 0.03) -> None:
    """A binary STL cube (12 triangles)."""
    c = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    out = bytearray(b"\0" * 80 + struct.pack("<I", len(faces)))
    for f in faces:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *c[i]) for i in f)
        out += b"\0\0"
    path.write_bytes(bytes(out))


# ------------------------------------------------ meshes read by an inertia estimate
def _estimated_arm(tmp_path: Path) -> tuple[Path, Path]:
    """A 2-link URDF without inertials and ``package://`` collision cubes: ``inertia_from``
    reads both meshes. Returns ``(urdf, share folder)``."""
    share = tmp_path / "share"
    (share / "cubes").mkdir(parents=True)
    _write_stl_box(share / "cubes" / "upper.stl", half=0.05)
    _write_stl_box(share / "cubes" / "fore.stl", half=0.04)
    limit = '<limit lower="-2" upper="2" effort="50" velocity="3"/>'

    def link(name: str, mesh: str) -> str:
        return (f'<link name="{name}"><collision><origin xyz="0 0 0.2"/><geometry><mesh '
                f'filename="package://cubes/{mesh}"/></geometry></collision></link>')

    urdf = tmp_path / "desc" / "est.urdf"
    urdf.parent.mkdir()
    urdf.write_text(f"""<robot name="est"><link name="base"/>{link("upper", "upper.stl")}
  {link("fore", "fore.stl")}
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 1 0"/>{limit}</joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>{limit}</joint></robot>""")
    return urdf, share


def test_meshes_of_an_inertia_estimate_are_hashed_in_the_origin(tmp_path):
    urdf, share = _estimated_arm(tmp_path)
    arm = mrms.load_arm(urdf, package_dirs=[share], inertia_from="collision")
    meshes = [share.resolve() / "cubes" / n for n in ("upper.stl", "fore.stl")]
    assert arm.origin.inertia_meshes == {str(p): _sha(p) for p in meshes}
    back = ArmOrigin.from_dict(json.loads(json.dumps(arm.origin.to_dict())))
    assert back == arm.origin
    plain = mrms.load_arm(ROBOTS / "paper_2link.urdf")
    assert plain.origin.inertia_meshes == {} and "inertia_meshes" not in plain.origin.to_dict()
    with pytest.raises(ResultFileError, match=r"inertia_meshes must be a table of mesh path"):
        ArmOrigin.from_dict({**arm.origin.to_dict(), "inertia_meshes": {"a.stl": 3}})


def test_a_changed_estimate_mesh_is_refused_like_a_changed_description(tmp_path, capsys):
    urdf, share = _estimated_arm(tmp_path)
    _python_run(urdf, tmp_path / "run", package_dirs=[share], inertia_from="collision")
    run = str(tmp_path / "run")
    # Positive control: the unchanged files replay and re-run.
    assert main(["replay", run, "--html", str(tmp_path / "ok.html"), "--fps", "5"]) == 0
    assert main(["run", run, "--quiet", "--out", str(tmp_path / "again")]) in (0, 5)
    mesh = share / "cubes" / "fore.stl"
    old = _sha(mesh)
    _write_stl_box(mesh, half=0.06)  # a larger cube: a heavier forearm
    new = _sha(mesh)
    what = (rf"the mesh {mesh.resolve()} of the leader and followers 1-4, from which its "
            rf"inertials were estimated \(inertia_from='collision'\), has changed since the run: "
            rf"sha256 was {old}, now {new}; the arm's masses and inertias would differ")
    with pytest.raises(ArmSourceError, match=what + r".*--arm PATH"):
        load_run_arms(Result.load(tmp_path / "run"))
    capsys.readouterr()
    assert main(["replay", run, "--html", str(tmp_path / "x.html")]) == EXIT_ERROR
    assert old in capsys.readouterr().err and not (tmp_path / "x.html").exists()
    assert main(["run", run, "--quiet", "--out", str(tmp_path / "third")]) == EXIT_ERROR
    err = capsys.readouterr().err
    assert new in err and "mrms config show" in err and not (tmp_path / "third").exists()
    # Re-running on the files as they are now is what config show is for.
    assert main(["config", "show", run]) == 0


def test_moved_estimate_meshes_need_package_dir_and_are_compared_by_content(tmp_path, capsys):
    urdf, share = _estimated_arm(tmp_path)
    _python_run(urdf, tmp_path / "run", package_dirs=[share], inertia_from="collision")
    moved = tmp_path / "moved-share"
    share.rename(moved)
    with pytest.raises(ArmSourceError, match=rf"the mesh {share.resolve()}/cubes/upper\.stl of "
                                             r"the leader .*cannot be read: No such file.*"
                                             r"pass --package-dir DIR"):
        load_run_arms(Result.load(tmp_path / "run"))
    arms = load_run_arms(Result.load(tmp_path / "run"), package_dirs=[moved])  # same bytes
    assert arms[0].inertia_meshes == (str(moved.resolve() / "cubes" / "upper.stl"),
                                      str(moved.resolve() / "cubes" / "fore.stl"))
    other = tmp_path / "other-share"
    shutil.copytree(moved, other)
    _write_stl_box(other / "cubes" / "upper.stl", half=0.07)
    with pytest.raises(ArmSourceError, match=rf"the mesh {other.resolve()}/cubes/upper\.stl of "
                                             rf"the leader .*\(the run read {share.resolve()}"
                                             r"/cubes/upper\.stl\), from which .* differs from "
                                             r"the run's"):
        load_run_arms(Result.load(tmp_path / "run"), package_dirs=[other])
    assert main(["replay", str(tmp_path / "run"), "--html", str(tmp_path / "r.html"),
                 "--package-dir", str(moved), "--fps", "5"]) == 0
