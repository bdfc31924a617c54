"""The step is checked against the plants' joint friction before a run (mrms.sim._stiffness).

Found by tests/perf/test_random_experiments.py (issue-17r): kinova with 0.5 N·m
Coulomb friction at dt = 5e-4 with RK4 ran to the end and chattered. The check
refuses such a step up front; here the bound it uses is shown to be the real one
(a sharpness check: just below it the run matches a small-step reference, just
above it the error jumps by more than 20x) and its rate is checked against an
independent computation (the generalized eigenvalues of (D, M) by scipy).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from mrms.control import controller_from_dict
from mrms.errors import ConfigError
from mrms.plant.uncertainty import JointFriction
from mrms.robots import load_arm
from mrms.scenarios import get_scenario, scenario_names
from mrms.sim import LeaderConfig, SimConfig, Simulator
from mrms.sim._stiffness import STABLE_STEP
from mrms.team import Team, Topology
from mrms.trajectories import trajectory_from_dict

DURATION = 0.02


@pytest.fixture(scope="module")
def kinova():
    arm = load_arm("kinova")
    team = Team.build(arm, Topology.preset("paper5"),
                      uncertainty=[JointFriction(viscous=0.0, coulomb=0.5)])
    return team, trajectory_from_dict({"kind": "around-home"}, arm=arm)


def _sim(kinova, dt, integrator="rk4", check=True, duration=DURATION, leader=None, law="pd"):
    team, traj = kinova
    return Simulator(team, controller_from_dict({"name": law}), traj, leader=leader,
                     sim=SimConfig(duration=duration, dt=dt, integrator=integrator,
                                   record_every=1, progress=False, check_dt=check))


def test_unstable_step_is_refused_with_the_friction_and_the_largest_stable_dt(kinova):
    with pytest.raises(ConfigError, match=r"sim\.dt = 0\.0005 s is unstable with the joint "
                       r"friction of follower \d \(kinova: joint-friction viscous 0 N·m·s/rad, "
                       r"coulomb 0\.5 N·m, smoothing 0\.05 rad/s\).*joint 'j2s6s200_joint_\d'.*"
                       r"rk4 is stable only for dt x rate <= 2\.79.*use sim\.dt <= "
                       r"0\.000\d+ s.*sim\.check_dt = false") as info:
        _sim(kinova, 5e-4)
    largest = float(str(info.value).split("use sim.dt <= ")[1].split(" s")[0])
    _sim(kinova, 0.99 * largest)  # the dt it names is accepted
    with pytest.raises(ConfigError, match="euler is stable only for dt x rate <= 2 "):
        _sim(kinova, largest, integrator="euler")  # Euler's bound is lower


def test_rate_is_the_generalized_eigenvalue_of_damping_and_true_inertia(kinova):
    sim = _sim(kinova, 1e-5, duration=1e-4)
    worst = sim.friction
    team, _ = kinova
    _, _, Q, _ = sim.initial_state()
    # independent: the largest λ of D x = λ M x over the followers' start poses (the
    # stiffest pose may also be on the trajectory, so the check's rate is at least this)
    rates = []
    for plant, q in zip(team.plants, Q, strict=True):
        d = np.diag(np.full(plant.nv, 0.5 / 0.05))
        rates.append(scipy.linalg.eigh(d, plant.mass_matrix(q), eigvals_only=True)[-1])
    assert worst["rate"] >= max(rates) * (1 - 1e-9)
    assert worst["rate"] == pytest.approx(max(rates), rel=0.2)


@pytest.mark.parametrize(("integrator", "law"), [("rk4", "pd"), ("euler", "pd"),
                                                   ("rk4", "conventional")])
def test_the_bound_is_sharp(kinova, integrator, law):
    """Below the bound the run matches a small-step one; above it the error jumps.

    Measured (final velocities vs dt_max/8): pd rk4 1.5e-5 at 0.95 dt_max, 8.1e-3 at
    1.05 dt_max (550x); pd euler 3.1e-4 and 2.0e-2 (64x); conventional rk4 (its rate is
    (1 - κ_h) = 0.4 of pd's) 1.5e-4 and 6.3e-3 (43x).
    """
    rate = _sim(kinova, 1e-5, integrator, duration=1e-4, law=law).friction["rate"]
    dt_max = STABLE_STEP[integrator] / rate

    def final_dq(factor: float) -> np.ndarray:
        steps = round(DURATION / (factor * dt_max))
        return _sim(kinova, DURATION / steps, integrator, check=False, law=law).run().dq[-1]

    ref = final_dq(1 / 8)
    below = np.abs(final_dq(0.95) - ref).max()
    above = np.abs(final_dq(1.05) - ref).max()
    assert above > 20 * below
    with pytest.raises(ConfigError, match="is unstable"):
        _sim(kinova, DURATION / round(DURATION / (1.05 * dt_max)), integrator, law=law)


def test_laws_that_cancel_friction_scale_the_rate(kinova):
    pd = _sim(kinova, 1e-5, duration=1e-4).friction["rate"]
    conventional = _sim(kinova, 1e-5, duration=1e-4, law="conventional").friction["rate"]
    assert conventional == pytest.approx((1 - 0.6) * pd, rel=1e-12)  # paper κ_h = 0.6
    # the oracle computes with the true plant: no friction stiffness is left, dt 5e-4 runs
    assert _sim(kinova, 5e-4, law="oracle").friction is None


def test_kinematic_leader_is_not_checked_and_no_friction_is_none():
    arm = load_arm("kinova")
    traj = trajectory_from_dict({"kind": "around-home"}, arm=arm)
    team = Team.build(arm, Topology.preset("paper5"))
    sim = Simulator(team, controller_from_dict({"name": "pd"}), traj,
                    sim=SimConfig(duration=0.01, dt=5e-4, progress=False))
    assert sim.friction is None
    # friction on the leader only: checked while the leader is simulated, not when kinematic
    team = Team.build(arm, Topology.preset("paper5"),
                      leader_uncertainty=[JointFriction(viscous=0.0, coulomb=0.5)])
    with pytest.raises(ConfigError, match="joint friction of the leader"):
        Simulator(team, controller_from_dict({"name": "pd"}), traj,
                  sim=SimConfig(duration=0.01, dt=5e-4, progress=False))
    Simulator(team, controller_from_dict({"name": "pd"}), traj,
              leader=LeaderConfig(mode="kinematic"),
              sim=SimConfig(duration=0.01, dt=5e-4, progress=False))


def test_check_dt_key():
    assert "check_dt" not in SimConfig().to_dict()  # the default is not written
    assert SimConfig(check_dt=False).to_dict()["check_dt"] is False
    with pytest.raises(ConfigError, match="sim.check_dt must be true or false, got 'no'"):
        SimConfig(check_dt="no")


def test_no_built_in_scenario_trips_the_check():
    from mrms.scenarios.validate import validate_experiment

    checked = 0
    for name in scenario_names():
        validate_experiment(get_scenario(name))  # builds the Simulator: the check runs
        checked += 1
    assert checked >= 5
