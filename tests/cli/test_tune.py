"""``mrms tune``: a short, budgeted, deterministic search from the derived settings."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mrms.cli.main import EXIT_ERROR, main
from mrms.scenarios.experiment import Experiment
from mrms.scenarios.toml_io import load_experiment_file
from mrms.studies.tune import tune

BARE = """arms = ["ur5"]
[topology]
preset = "paper5"
[trajectory]
kind = "around-home"
[sim]
duration = 4.0
"""


@pytest.fixture()
def exp_file(tmp_path: Path) -> Path:
    path = tmp_path / "bare.toml"
    path.write_text(BARE)
    return path


def test_tune_is_deterministic_and_starts_from_the_derived_settings(exp_file: Path) -> None:
    exp = load_experiment_file(exp_file)
    a = tune(exp, budget=3, duration=1.0, seed=7)
    b = tune(exp, budget=3, duration=1.0, seed=7)
    assert a.candidates == b.candidates and a.best == b.best
    assert a.candidates[0].factor == 1.0 and len(a.candidates) == 3
    assert a.duration == 1.0
    feasible = [c for c in a.candidates if c.feasible]
    assert a.best == min(feasible, key=lambda c: (c.rms, c.index))
    other = tune(exp, budget=3, duration=1.0, seed=8)
    assert other.candidates[1:] != a.candidates[1:]
    # the tuned experiment reproduces the best candidate's run
    from mrms.scenarios.build import run_experiment

    rerun = run_experiment(a.experiment.with_overrides(["sim.duration=1.0"]), progress=False)
    assert rerun.metrics()["sync_error_rms_window"] == pytest.approx(a.best.rms, rel=1e-12)


def test_cli_prints_the_table_and_writes_the_file(exp_file: Path, tmp_path: Path,
                                                   capsys) -> None:
    out = tmp_path / "tuned.toml"
    assert main(["tune", str(exp_file), "--budget", "2", "--duration", "0.5", "--quiet",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert re.search(r"\| 0( \*\*best\*\*)? \| 1 \| 4 \| 0\.2 \|", text), text
    assert f"wrote {out}" in text
    tuned = load_experiment_file(out)
    assert tuned.controller["name"] == "neuro"
    # the outputs policy: refused unless --overwrite, never over the input
    assert main(["tune", str(exp_file), "--budget", "1", "--duration", "0.5", "--quiet",
                 "--out", str(out)]) == EXIT_ERROR
    assert "--overwrite" in capsys.readouterr().err
    assert main(["tune", str(exp_file), "--budget", "1", "--duration", "0.5", "--quiet",
                 "--out", str(exp_file), "--overwrite"]) == EXIT_ERROR


def test_tune_refuses_what_it_cannot_tune() -> None:
    base = {"name": "x", "arms": ["ur5"], "topology": {"preset": "paper5"},
            "trajectory": {"kind": "around-home"}}
    with pytest.raises(Exception, match=r"mrms tune tunes the neuro law; 'x' has controller "
                                        r"'pd'"):
        tune(Experiment.from_dict({**base, "controller": {"name": "pd"}}))
    with pytest.raises(Exception, match=r"sets controller\.kp; remove them to tune"):
        tune(Experiment.from_dict({**base, "controller": {"name": "neuro", "kp": 3.0}}))
    with pytest.raises(Exception, match=r"--budget must be an integer >= 1, got 0"):
        tune(Experiment.from_dict(base), budget=0)
