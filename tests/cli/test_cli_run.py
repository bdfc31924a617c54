"""``mrms run``: the files it writes, ``--set`` switches, and one-line errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from mrms.cli.main import EXIT_DIVERGED, EXIT_ERROR, EXIT_NOT_SYNCHRONIZED, main
from mrms.team import Topology

SUMMARY_KEYS = ("scenario", "controller", "n_followers", "dof", "duration_s", "dt_s",
                "sync_error_rms_window", "sync_error_max_window", "wall_time_s", "diverged",
                "learning_rate_reading")


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["run", *args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def case1(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("case1")
    code = main(["run", "paper-case1", "--duration", "0.5", "--out", str(out), "--quiet"])
    assert code == EXIT_NOT_SYNCHRONIZED  # 0.5 s is too short to synchronize: saved all the same
    return out


def test_paper_case1_files(case1: Path):
    with np.load(case1 / "result.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    T = arrays["t"].shape[0]
    n, m = 4, 2  # paper5: a leader and four followers, 2-link arms
    assert {"t": (T,), "q": (T, n + 1, m), "dq": (T, n + 1, m), "tau": (T, n + 1, m),
            "e_p": (T, n, m), "e_v": (T, n, m), "H": (n, n)} == {
        k: arrays[k].shape for k in ("t", "q", "dq", "tau", "e_p", "e_v", "H")}
    np.testing.assert_array_equal(arrays["H"], Topology.preset("paper5").H)
    assert arrays["t"][0] == 0.0 and arrays["t"][-1] == pytest.approx(0.5)

    s = json.loads((case1 / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in s, key
    assert s["scenario"] == "paper-case1" and s["controller"] == "neuro"
    assert (s["n_followers"], s["dof"], s["diverged"]) == (4, 2, False)
    assert s["duration_s"] == pytest.approx(0.5) and s["dt_s"] == 1e-3
    assert s["wall_time_s"] > 0
    assert s["learning_rate_reading"] in ("direct: rate = Γ",
                                          "inverse: rate = 1/Γ (the paper's V read literally)")
    params = s["controller_params"]
    assert (params["kp"], params["kv"], params["gamma_f"], params["gamma_l"]) == (2, 10, 20, 20)
    # the windowed numbers are those of the file: RMS / max of ‖𝔼‖ over t >= 0.25 s
    t = arrays["t"]
    norm = np.sqrt(np.sum(arrays["e_p"] ** 2 + arrays["e_v"] ** 2, axis=(1, 2)))
    w = t >= t[-1] / 2 - 1e-12
    assert s["sync_error_rms_window"] == pytest.approx(np.sqrt(np.mean(norm[w] ** 2)), rel=1e-12)
    assert s["sync_error_max_window"] == pytest.approx(norm[w].max(), rel=1e-12)


def test_paper_case1_prints_a_summary(capsys, tmp_path: Path):
    code, out, err = _run(capsys, "paper-case1", "--duration", "0.05", "--quiet")
    assert code == EXIT_NOT_SYNCHRONIZED
    assert re.fullmatch(r"mrms: the team did not synchronize: windowed RMS ‖𝔼‖ \S+ rad is "
                        r"above the tolerance 0\.0628 rad\n", err), err
    assert "scenario paper-case1: controller neuro, 4 followers, 2 joints" in out
    assert "learning rate: " in out and "over the second half: RMS" in out
    assert "synchronized: NO — windowed RMS" in out
    assert "peak |τ|/effort limit" in out and "peak |q̇|/velocity limit" in out


@pytest.mark.parametrize("name", ["oracle", "pd", "conventional", "neuro"])
def test_set_controller_switches_the_law(capsys, tmp_path: Path, name: str):
    code, out, _ = _run(capsys, "paper-case1", "--duration", "0.03", "--out", str(tmp_path),
                        "--quiet", "--set", f"controller={name}")
    assert code == EXIT_NOT_SYNCHRONIZED
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["controller"] == name and f"controller {name}," in out
    # the gains survive the switch
    assert (s["controller_params"]["kp"], s["controller_params"]["kv"]) == (2, 10)
    assert (s["learning_rate_reading"] is not None) == (name == "neuro")


def test_dt_and_set_overrides_reach_the_run(capsys, tmp_path: Path):
    code, _, _ = _run(capsys, "paper-case1", "--duration", "0.04", "--dt", "0.002", "--quiet",
                      "--out", str(tmp_path), "--set", "sim.integrator=euler",
                      "--set", "sim.record_every=1", "--set", "controller.rate=inverse")
    assert code == EXIT_NOT_SYNCHRONIZED
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["dt_s"] == 0.002 and s["integrator"] == "euler"
    assert s["learning_rate_reading"].startswith("inverse")
    assert s["controller_params"]["rate_f"] == pytest.approx(1 / 20)
    with np.load(tmp_path / "result.npz") as z:
        assert z["t"].shape == (21,)


@pytest.mark.parametrize(("sets", "match"), [
    (["controller.kp=-1"], r"^mrms: error: controller\.kp must be a finite number > 0, got -1\n$"),
    (["controller.kp=\"abc\""], r"^mrms: error: controller\.kp must be a number or a list of "
                                r"numbers, got 'abc'\n$"),
    (["controller.kp=[1, 2, 3]"], r"controller\.kp must be a number, 2 values"),
    (["controller.foo=1"], r"controller: unknown key 'foo' for 'neuro'; valid keys: \['kp', 'kv'"),
    (["controller=oracle", "controller.h_factor=1"],
     r"controller: unknown key 'h_factor' for 'oracle'; valid keys: \['kp', 'kv', 'mode', "
     r"'sweeps'\]"),
    (["controller=bogus"], r"--set controller must be one of \['conventional', 'neuro', 'oracle', "
                           r"'pd'\], got 'bogus'"),
    (["foo=1"], r"--set foo: unknown key 'foo'; valid keys: \['name', 'arms'"),
    (["sim.nope=1"], r"sim: unknown key 'nope'; valid keys: \['duration', 'dt'"),
    (["sim.dt=-0.001"], r"sim\.dt must be a finite number > 0, got -0\.001"),
    (["sim.dt=fast"], r"sim\.dt must be a finite number > 0, got 'fast'"),
    (["sim.integrator=rk45"], r"sim\.integrator must be one of \['rk4', 'euler'\], got 'rk45'"),
    (["topology.preset=paper7"], r"topology\.preset must be one of \['paper5', 'paper9'\], "
                                 r"got 'paper7' \(did you mean 'paper9'\?\)"),
    (["controller.rate=half"], r"controller\.rate must be one of \['direct', 'inverse'\]"),
    (["leader.mode=teleport"], r"leader\.mode must be one of"),
    (["controller.kp=NaN"], r"controller\.kp must be finite, got nan"),
    (["controller.kp"], r"--set expects key=value, got 'controller\.kp'"),
    (['topology={"n_followers": 3, "edges": [[0, 1], [2, 3]]}'],
     r"followers \[2, 3\] cannot be reached from the leader \(node 0\)"),
])
def test_config_errors_are_one_line_exit_2(capsys, sets, match):
    args = ["paper-case1", "--duration", "0.02", "--quiet"]
    for s in sets:
        args += ["--set", s]
    code, out, err = _run(capsys, *args)
    assert code == EXIT_ERROR
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("mrms: error: ")
    assert re.search(match, err), err


def test_unknown_scenario(capsys):
    code, _, err = _run(capsys, "paper-case7")
    assert code == EXIT_ERROR
    from mrms.scenarios import scenario_names

    assert err == (f"mrms: error: unknown scenario 'paper-case7' (did you mean 'paper-case3'?); "
                   f"built-in scenarios: "
                   f"{', '.join(scenario_names())} (or pass an experiment file)\n")
    assert "paper-case1, paper-case2, paper-case3, paper-case4-low, paper-case4-high" in err


@pytest.mark.parametrize(("flag", "value", "match"), [
    ("--dt", "0", r"sim\.dt must be a finite number > 0, got 0\.0"),
    ("--dt", "1.0", r"sim\.dt \(1\.0\) must not exceed sim\.duration \(0\.02\)"),
    ("--duration", "-1", r"sim\.duration must be a finite number > 0, got -1\.0"),
])
def test_bad_flags(capsys, flag, value, match):
    args = ["paper-case1", "--quiet", flag, value]
    if flag == "--dt":
        args += ["--duration", "0.02"]
    code, _, err = _run(capsys, *args)
    assert code == EXIT_ERROR
    assert re.search(match, err), err


def test_out_is_not_a_folder(capsys, tmp_path: Path):
    target = tmp_path / "taken"
    target.write_text("x")
    code, _, err = _run(capsys, "paper-case1", "--duration", "0.02", "--quiet", "--out",
                        str(target))
    assert code == EXIT_ERROR
    assert re.search(r"^mrms: error: --out .*taken is a regular file, not a folder: choose "
                     r"another path\n$", err), err


def test_divergence_exits_4_with_the_reason_and_a_partial_result(capsys, tmp_path: Path):
    code, out, err = _run(capsys, "paper-case1", "--duration", "0.5", "--dt", "0.01", "--quiet",
                          "--out", str(tmp_path), "--set", "controller=pd",
                          "--set", "controller.kp=1e6", "--set", "controller.kv=1e4",
                          "--set", "sim.record_every=1")
    assert code == EXIT_DIVERGED
    assert "partial result (flagged diverged) written to" in err
    assert "mrms: error: simulation diverged at t = " in err and "follower" in err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["diverged"] is True and s["divergence"]["arm"] >= 1
    with np.load(tmp_path / "result.npz") as z:
        assert np.all(np.isfinite(z["q"])) and z["t"][-1] <= s["divergence"]["time_s"]
