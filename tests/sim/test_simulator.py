"""The simulator: integrators, divergence handling, the leader, recording."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from mrms.control.baselines import OracleController, PDController
from mrms.errors import ConfigError, DimensionError, SimulationDiverged
from mrms.plant import InertialScaling
from mrms.robots import load_arm
from mrms.sim import InitialConditions, LeaderConfig, SimConfig, Simulator, simulate
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid
from tests._tolerances import LEADER_TRACKING_ATOL, ORACLE_REL_TOL


@pytest.fixture(scope="module")
def team() -> Team:
    return Team.build(load_arm("paper-2link"), Topology.preset("paper5"),
                      uncertainty=[InertialScaling(0.8)])


def _final_oracle_error(team: Team, integrator: str, dt: float, duration: float = 0.2) -> float:
    """‖𝔼(T) − expm(𝔸T)𝔼(0)‖ / ‖𝔼(0)‖ under the oracle law (linear error dynamics)."""
    r = simulate(team, OracleController(kp=2.0, kv=10.0), Sinusoid.paper(),
                 sim=SimConfig(duration=duration, dt=dt, integrator=integrator,
                               record_every=1, progress=False),
                 initial=InitialConditions(offset=0.2, velocity=0.3))
    F = scipy.linalg.expm(np.array([[0.0, 1.0], [-2.0, -10.0]]) * r.t[-1])
    ref_p = F[0, 0] * r.e_p[0] + F[0, 1] * r.e_v[0]
    ref_v = F[1, 0] * r.e_p[0] + F[1, 1] * r.e_v[0]
    err = math.sqrt(np.sum((r.e_p[-1] - ref_p) ** 2 + (r.e_v[-1] - ref_v) ** 2))
    return err / math.sqrt(np.sum(r.e_p[0] ** 2 + r.e_v[0] ** 2))


def test_euler_is_first_order_and_rk4_is_exact_to_rounding(team):
    e1 = _final_oracle_error(team, "euler", 2e-3)
    e2 = _final_oracle_error(team, "euler", 1e-3)
    assert 1.7 < e1 / e2 < 2.3  # halving dt halves the semi-implicit Euler error
    assert e2 > 1e-5  # Euler really is the less accurate scheme
    assert _final_oracle_error(team, "rk4", 2e-3) < ORACLE_REL_TOL


def test_record_grid_and_final_state(team):
    # 105 steps, one sample every 10: 0, 10, ..., 100 and the final step 105
    r = simulate(team, PDController(), Sinusoid.paper(),
                 sim=SimConfig(duration=0.105, dt=1e-3, record_every=10, progress=False))
    assert r.t.shape == (12,)
    np.testing.assert_allclose(r.t[:-1], np.arange(11) * 0.01, rtol=0, atol=1e-15)
    assert r.t[-1] == pytest.approx(0.105, abs=1e-15)
    assert r.summary()["duration_s"] == pytest.approx(0.105)


def test_observer_sees_every_sample(team):
    seen = []
    sim = Simulator(team, PDController(), Sinusoid.paper(),
                    sim=SimConfig(duration=0.05, dt=1e-3, record_every=5, progress=False),
                    observer=lambda t, q: seen.append((t, q.copy())))
    r = sim.run()
    assert [t for t, _ in seen] == list(r.t)
    np.testing.assert_array_equal(np.stack([q for _, q in seen]), r.q)


def test_kinematic_leader_plays_the_trajectory_exactly(team):
    traj = Sinusoid.paper()
    r = simulate(team, PDController(), traj, leader=LeaderConfig(mode="kinematic"),
                 sim=SimConfig(duration=0.5, dt=1e-3, progress=False))
    s, v, a = traj.sample(r.t)
    np.testing.assert_array_equal(r.q[:, 0], r.q_desired)
    np.testing.assert_allclose(r.q[:, 0], s, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.dq[:, 0], v, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.leader_acc, a, rtol=0, atol=1e-15)


def test_computed_torque_leader_tracks_closely(team):
    traj = Sinusoid.paper()
    r = simulate(team, PDController(), traj, leader=LeaderConfig(mode="computed-torque"),
                 sim=SimConfig(duration=1.0, dt=1e-3, progress=False))
    s, v, _ = traj.sample(r.t)
    assert np.abs(r.q[:, 0] - s).max() < LEADER_TRACKING_ATOL
    assert np.abs(r.dq[:, 0] - v).max() < LEADER_TRACKING_ATOL
    # and it is a simulated arm, not a playback: the leader's torque is recorded
    assert np.all(np.abs(r.tau[:, 0]).max(axis=0) > 1.0)


def test_computed_torque_leader_with_a_wrong_model_lags():
    """A leader whose plant differs from its nominal model tracks with a visible error."""
    arm = load_arm("paper-2link")
    team = Team.build(arm, Topology.chain(2), leader_uncertainty=[InertialScaling(0.5)])
    traj = Sinusoid.paper()
    r = simulate(team, PDController(), traj, sim=SimConfig(duration=0.5, dt=1e-3, progress=False))
    s, _, _ = traj.sample(r.t)
    err = np.abs(r.q[:, 0] - s).max()
    assert 1e-6 < err < 0.05


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_divergence_raises_with_a_partial_result(team, integrator):
    # absurd gains with a big step: the follower states explode within a few steps
    with pytest.raises(SimulationDiverged, match=r"diverged at t = [0-9.]+ s: follower \d+, "
                       r"joint 'joint[12]': velocity") as info:
        simulate(team, PDController(kp=1e6, kv=1e4), Sinusoid.paper(),
                 sim=SimConfig(duration=1.0, dt=1e-2, integrator=integrator, record_every=1,
                               progress=False))
    exc = info.value
    assert 0 < exc.time < 1.0
    assert 1 <= exc.arm <= team.n_followers
    assert exc.joint in ("joint1", "joint2")
    r = exc.result
    assert r is not None and r.diverged
    assert r.metadata["divergence"]["time_s"] == exc.time
    assert r.t.size >= 1 and r.t[-1] <= exc.time
    for key in ("t", "q", "dq", "tau", "e_p", "e_v", "leader_acc", "theta_f_norm"):
        assert np.all(np.isfinite(getattr(r, key))), key
    assert r.summary()["diverged"] is True


def test_divergence_bound_names_the_position(team):
    # leader q starts at (1, 0.8); followers at ±0.1: a bound of 1.05 is exceeded at t = 0
    with pytest.raises(SimulationDiverged, match=r"t = 0\.0000 s: follower \d, joint 'joint1': "
                       r"position coordinate 1\.0\d+ \(bound 1\.05\)") as info:
        simulate(team, PDController(), Sinusoid.paper(),
                 sim=SimConfig(duration=0.1, dt=1e-3, divergence_bound=1.05, progress=False))
    assert info.value.time == 0.0
    assert info.value.result.t.shape == (1,)


def test_same_inputs_give_bit_identical_runs(team):
    def run():
        return simulate(team, PDController(), Sinusoid.paper(),
                        sim=SimConfig(duration=0.1, dt=1e-3, progress=False),
                        initial=InitialConditions(seed=7))
    a, b = run(), run()
    for key in ("t", "q", "dq", "tau", "e_p", "e_v"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key


def test_rerunning_a_simulator_is_bit_identical(team):
    """A second run() starts from fresh controller state (the distributed mode's
    warm-started Jacobi values used to leak into it)."""
    from mrms.control.neuro import NeuroSyncController

    sim = Simulator(team, NeuroSyncController(mode="distributed", sweeps=1), Sinusoid.paper(),
                    sim=SimConfig(duration=0.05, dt=1e-3, progress=False))
    a, b = sim.run(), sim.run()
    for key in ("q", "dq", "tau", "e_p", "theta_f_norm"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"duration": 0.0}, r"sim\.duration must be a finite number > 0, got 0"),
    ({"dt": -1e-3}, r"sim\.dt must be a finite number > 0"),
    ({"dt": float("nan")}, r"sim\.dt must be a finite number"),
    ({"dt": "1e-3"}, r"sim\.dt must be a finite number > 0, got '1e-3'"),
    ({"duration": 0.1, "dt": 0.2}, r"sim\.dt \(0\.2\) must not exceed sim\.duration \(0\.1\)"),
    ({"integrator": "rk45"}, r"sim\.integrator must be one of \['rk4', 'euler'\], got 'rk45'"),
    ({"record_every": 0}, r"sim\.record_every must be an integer >= 1, got 0"),
    ({"record_every": 2.0}, r"sim\.record_every must be an integer >= 1, got 2\.0"),
    ({"divergence_bound": 0}, r"sim\.divergence_bound must be a finite number > 0"),
    ({"duration": 1e5, "dt": 1e-6}, r"more than 5e7"),
])
def test_sim_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        SimConfig(**kwargs)


@pytest.mark.parametrize(("cls", "kwargs", "match"), [
    (LeaderConfig, {"mode": "teleport"}, r"leader\.mode must be one of \['computed-torque', "
                                         r"'kinematic'\], got 'teleport'"),
    (LeaderConfig, {"kp": -1.0}, r"leader\.kp must be a finite number > 0"),
    (LeaderConfig, {"kv": True}, r"leader\.kv must be a finite number"),
    (InitialConditions, {"offset": -0.1}, r"initial\.offset must be a finite number >= 0"),
    (InitialConditions, {"seed": -1}, r"initial\.seed must be an integer >= 0"),
    (InitialConditions, {"velocity": float("inf")}, r"initial\.velocity must be a finite"),
])
def test_leader_and_initial_config_errors(cls, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        cls(**kwargs)


def test_trajectory_dof_mismatch(team):
    three = Sinusoid(center=[0, 0, 0], amplitude=[0.1, 0.1, 0.1], omega=1.0)
    with pytest.raises(DimensionError, match=r"trajectory has 3 joints but the arms have 2"):
        Simulator(team, PDController(), three)


def test_initial_conditions_are_seeded_inside_the_limits(team):
    sim = Simulator(team, PDController(), Sinusoid.paper(),
                    initial=InitialConditions(offset=0.1, seed=3))
    ql, vl, Q, V = sim.initial_state()
    d = Q - ql[None, :]
    assert np.all((np.abs(d) >= 0.05 - 1e-15) & (np.abs(d) <= 0.1 + 1e-15))
    np.testing.assert_array_equal(V, np.broadcast_to(vl, V.shape))
    _, _, Q2, _ = Simulator(team, PDController(), Sinusoid.paper(),
                            initial=InitialConditions(offset=0.1, seed=4)).initial_state()
    assert not np.array_equal(Q, Q2)
