"""An experiment with nothing but the arm, a topology and the trajectory kind; the derived
settings printed by ``mrms config show --defaults`` run to the same bits; the paper
scenarios keep the paper's numbers; sweeps get the verdict as a column."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mrms.cli.main import main
from mrms.results import ARRAY_KEYS, Result
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario
from mrms.scenarios.toml_io import load_experiment_file, load_experiment_text
from mrms.scenarios.toml_write import dump_experiment
from mrms.sweep import read_table

BARE = """arms = ["panda"]
[topology]
preset = "paper5"
[trajectory]
kind = "around-home"
[sim]
duration = 0.3
"""


def test_nothing_but_the_arm(tmp_path: Path) -> None:
    path = tmp_path / "bare.toml"
    path.write_text(BARE)
    exp = load_experiment_file(path)
    assert exp.name == "bare" and exp.controller == {"name": "neuro"}
    assert load_experiment_text(BARE).name == "experiment"


def test_config_show_defaults_prints_the_derived_values_and_runs_the_same(
        tmp_path: Path, capsys) -> None:
    path = tmp_path / "bare.toml"
    path.write_text(BARE)
    assert main(["config", "show", str(path), "--defaults"]) == 0
    text = capsys.readouterr().out
    full = load_experiment_text(text)
    ctrl = full.controller
    for key in ("kp", "kv", "gamma_f", "gamma_l", "q_p", "q_v", "m_theta_f", "m_theta_l",
                "rbf_f", "rbf_l"):
        assert key in ctrl, key
    assert len(ctrl["kp"]) == 7 and ctrl["rbf_l"]["joint_layout"] == "grid"
    assert full.sim["torque_limits"] == "report"
    # how they came about, as comments: one bandwidth and one binding limit per joint
    comments = [ln for ln in text.splitlines() if ln.startswith("#   ")]
    bw = next(ln for ln in comments if "bandwidth" in ln).split(":", 1)[1].split(",")
    assert len(bw) == 7 and all(float(w) > 0 for w in bw)
    by = next(ln for ln in comments if "set by" in ln).split(":", 1)[1].split(",")
    assert {b.strip() for b in by} <= {"step", "effort", "velocity", "target"}, by
    (tmp_path / "full.toml").write_text(text)
    for name, target in (("a", path), ("b", tmp_path / "full.toml")):
        main(["run", str(target), "--quiet", "--out", str(tmp_path / name)])
    capsys.readouterr()
    a, b = Result.load(tmp_path / "a"), Result.load(tmp_path / "b")
    for key in ARRAY_KEYS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


def test_the_paper_scenarios_write_the_papers_numbers() -> None:
    for name in ("paper-case1", "paper-case2", "paper-case4-low", "paper-case4-high"):
        ctrl = get_scenario(name).controller
        assert (ctrl["kp"], ctrl["kv"], ctrl["gamma_f"], ctrl["gamma_l"], ctrl["q_p"],
                ctrl["q_v"]) == (2.0, 10.0, 20.0, 20.0, 5.0, 5.0)
        assert ctrl["rbf_f"]["layout"] == ctrl["rbf_l"]["layout"] == "line"
        # nothing is left to the derivation: the derived defaults cannot change them
        sim = build_simulator(get_scenario(name).with_overrides(["sim.duration=0.01"]),
                              progress=False)
        assert sim.controller.settings.unset == () and sim.controller.derivation is None
        assert sim.controller.describe()["derived"] == []
    assert "tuning" not in dump_experiment(get_scenario("paper-case1"))


def test_sweep_rows_carry_the_verdict(tmp_path: Path, capsys) -> None:
    out = tmp_path / "s.csv"
    code = main(["sweep", "paper-case1", "--set", "sim.duration=0.1", "--set", "sim.dt=0.005",
                 "--grid", "controller.kp=1,2", "--workers", "1", "--quiet", "--out", str(out)])
    assert code == 0
    columns, rows = read_table(out)
    assert columns.index("synchronized") == columns.index("status") + 1
    assert [r["synchronized"] for r in rows] == ["false", "false"]   # 0.1 s: not yet
