"""Where the followers start: at the leader's velocity by default, at rest on request."""

from __future__ import annotations

import numpy as np
import pytest

import mrms
from mrms.errors import ConfigError
from mrms.scenarios import get_scenario
from mrms.scenarios.build import build_simulator


def _start(**initial):
    team = mrms.Team.build(mrms.load_arm("paper-2link"), mrms.Topology.preset("paper5"))
    sim = mrms.Simulator(team, mrms.PDController(kp=2.0, kv=10.0), mrms.Sinusoid.paper(),
                         sim=mrms.SimConfig(duration=0.01, progress=False),
                         initial=mrms.InitialConditions(**initial))
    return sim.initial_state()


def test_default_is_the_leaders_velocity_and_at_rest_is_zero() -> None:
    ql, vl, Q, V = _start(offset=0.3, seed=4)
    assert np.abs(vl).max() > 0.1                       # the paper's leader moves at t = 0
    assert np.array_equal(V, np.broadcast_to(vl, V.shape))
    ql2, vl2, Q2, V2 = _start(offset=0.3, seed=4, at_rest=True)
    assert np.array_equal(Q2, Q) and np.array_equal(vl2, vl)
    assert np.array_equal(V2, np.zeros_like(V2))
    # velocity offsets are added to the chosen reference, same signs and magnitudes
    _, _, _, V3 = _start(offset=0.3, seed=4, velocity=0.2)
    _, _, _, V4 = _start(offset=0.3, seed=4, velocity=0.2, at_rest=True)
    assert np.allclose(V3 - vl, V4, rtol=0, atol=1e-15)
    assert np.all((np.abs(V4) >= 0.1 - 1e-12) & (np.abs(V4) <= 0.2 + 1e-12))


def test_at_rest_from_an_experiment_and_its_refusal() -> None:
    exp = get_scenario("paper-case1").with_overrides(["initial.at_rest=true",
                                                      "sim.duration=0.01"])
    _, _, _, V = build_simulator(exp, progress=False).initial_state()
    assert not V.any()
    with pytest.raises(ConfigError, match="initial.at_rest must be true or false, got 'yes'"):
        mrms.InitialConditions(at_rest="yes")
