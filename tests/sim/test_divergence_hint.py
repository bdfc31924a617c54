"""The divergence message says "a smaller dt helps" only when a smaller dt was run and helped."""

from __future__ import annotations

import pytest

from mrms.control.baselines import PDController
from mrms.errors import SimulationDiverged
from mrms.plant import InertialScaling
from mrms.robots import load_arm
from mrms.sim import SimConfig, _divergence, simulate
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid


@pytest.fixture(scope="module")
def team() -> Team:
    return Team.build(load_arm("paper-2link"), Topology.preset("paper5"),
                      uncertainty=[InertialScaling(0.8)])


def _run(team, kp, kv, dt, duration=2.0):
    with pytest.raises(SimulationDiverged) as info:
        simulate(team, PDController(kp=kp, kv=kv), Sinusoid.paper(),
                 sim=SimConfig(duration=duration, dt=dt, integrator="rk4", progress=False))
    return info.value


def test_step_too_large_for_the_gains_says_a_smaller_dt_helps(team):
    # error poles at -20 (double): RK4 is unstable at dt = 0.2 (z = -4), stable at dt / 4
    exc = _run(team, kp=400.0, kv=40.0, dt=0.2)
    assert "A smaller dt helps: with dt = 0.05 s the same run passes" in str(exc)
    assert "\n" not in str(exc)
    # and that is true: the run at the suggested dt does not diverge
    simulate(team, PDController(kp=400.0, kv=40.0), Sinusoid.paper(),
             sim=SimConfig(duration=2.0, dt=0.05, integrator="rk4", progress=False))


def test_when_smaller_steps_diverge_too_the_message_says_so(team):
    # poles near -1e4: dt / 4 and dt / 16 are still far outside RK4's stability region
    exc = _run(team, kp=1e6, kv=1e4, dt=1e-2, duration=1.0)
    message = str(exc)
    assert "A smaller dt was tried and did not help (dt = 0.0025 s diverges too" in message
    assert "dt = 0.000625 s diverges too" in message and "mrms inspect" in message
    assert "A smaller dt helps" not in message


def test_an_expensive_probe_is_not_run_and_the_message_does_not_guess(team, monkeypatch):
    monkeypatch.setattr(_divergence, "PROBE_MAX_STEPS", 1)
    message = str(_run(team, kp=400.0, kv=40.0, dt=0.2))
    assert "Whether a smaller dt helps was not checked" in message
    assert "smaller dt helps:" not in message
