"""Shared runs of the viz tests (session-scoped: each is simulated once)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.viz._helpers import PAPER_DURATION_S


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short paper-case1 run written by the CLI (5 paper-2link arms)."""
    from mrms.cli.main import main

    out = tmp_path_factory.mktemp("paper-run")
    # a short run: saved, and reported as not synchronized (exit 5)
    assert main(["run", "paper-case1", "--duration", str(PAPER_DURATION_S), "--quiet",
                 "--out", str(out)]) == 5
    return out


@pytest.fixture(scope="session")
def panda_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2 s run of five Pandas (PD law, paper5 topology)."""
    from mrms.scenarios import Experiment, run_experiment

    exp = Experiment(name="panda-test", arms=("panda",), topology={"preset": "paper5"},
                     controller={"name": "pd"}, trajectory={"kind": "around-home"},
                     sim={"duration": 2.0, "dt": 2e-3})
    out = tmp_path_factory.mktemp("panda-run")
    run_experiment(exp, progress=False).save(out)
    return out
