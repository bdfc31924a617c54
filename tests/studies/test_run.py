"""studies._run: every study row comes from one run-to-the-end helper; a diverged run
gives its recorded part (flagged), never an exception the table cannot hold."""

from __future__ import annotations

import pytest

from mrms.errors import SimulationDiverged
from mrms.scenarios.experiment import Experiment
from mrms.studies._run import run_recorded, run_timed


def _experiment(**sim: float) -> Experiment:
    return Experiment.from_dict({
        "name": "run", "arms": ["paper-2link"], "topology": {"preset": "paper5"},
        "trajectory": {"kind": "around-home"}, "sim": {"duration": 0.05, **sim}})


def test_a_run_that_ends_gives_its_result_and_wall_time() -> None:
    sim, result, wall = run_timed(_experiment())
    assert not result.diverged and result.t[-1] == pytest.approx(0.05)
    assert wall > 0 and sim.team.n_followers == 4


def test_a_diverged_run_gives_its_recorded_part_flagged() -> None:
    # a bound below the followers' initial offset: divergence at the first check
    _, result, _ = run_timed(_experiment(divergence_bound=1e-3))
    assert result.diverged and result.t.size >= 1
    assert result.t[-1] <= result.metadata["divergence"]["time_s"]


class _DivergesBeforeTheFirstSample:
    def run(self) -> None:
        raise SimulationDiverged("simulation diverged at t = 0.0000 s", time=0.0, arm=1,
                                 joint="joint1", result=None)


def test_nothing_recorded_is_re_raised_unless_empty_is_allowed() -> None:
    with pytest.raises(SimulationDiverged, match="diverged at t = 0.0000 s"):
        run_recorded(_DivergesBeforeTheFirstSample())
    assert run_recorded(_DivergesBeforeTheFirstSample(), empty=True) is None
