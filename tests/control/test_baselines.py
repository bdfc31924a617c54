"""Baseline laws: ``pd``, ``conventional`` (paper Case 3) and ``oracle``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mrms.control.base import TeamState
from mrms.control.baselines import ConventionalController, OracleController, PDController
from mrms.errors import ConfigError
from mrms.plant import Disturbance, InertialScaling, JointFriction, RandomInertial, TipPayload
from mrms.robots import load_arm
from mrms.sim import InitialConditions, SimConfig, Simulator, simulate
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid
from tests._tolerances import SAME_LAW_ATOL, SEED

HEAVY = (RandomInertial(scale=0.2), JointFriction(spread=0.5), TipPayload(mass=1.0),
         Disturbance(amplitude=1.0))


@pytest.fixture(scope="module", params=["scaling", "heavy"])
def team(request):
    unc = [InertialScaling(0.8)] if request.param == "scaling" else list(HEAVY)
    return Team.build(load_arm("paper-2link"), Topology.preset("paper5"), uncertainty=unc,
                      seed=SEED)


def _bind(team, controller):
    Simulator(team, controller, Sinusoid.paper())
    return controller


def _state(team, rng):
    n, m = team.n_followers, team.nv
    ql, Q = rng.uniform(0.5, 1.5, m), rng.uniform(0.5, 1.5, (n, m))
    vl, V = rng.normal(size=m), rng.normal(size=(n, m))
    H, b = team.topology.H, team.topology.leader_gains
    return TeamState(t=0.37, q=Q, v=V, s=Q, q_leader=ql, v_leader=vl, s_leader=ql,
                     a_leader=rng.normal(size=m), e_p=H @ Q - np.outer(b, ql),
                     e_v=H @ V - np.outer(b, vl))


def _tau3(team, st, kp, kv, leader_acc):
    H, b = team.topology.H, team.topology.leader_gains
    return np.linalg.solve(H, np.outer(b, leader_acc) - kp * st.e_p - kv * st.e_v)


def _nominal(team, i, q, v):
    model = team.followers[i].model
    data = model.createData()
    M0 = pin.crba(model, data, q)
    return np.triu(M0) + np.triu(M0, 1).T, np.array(pin.nonLinearEffects(model, data, q, v))


def _compute(controller, st, n, m):
    tau = np.zeros((n, m))
    controller.compute(st, {}, tau, {})
    return tau


def test_oracle_gives_the_commanded_acceleration_on_the_true_plant(team):
    rng = np.random.default_rng(SEED)
    st = _state(team, rng)
    c = _bind(team, OracleController(kp=3.0, kv=7.0))
    tau = _compute(c, st, team.n_followers, team.nv)
    tau3 = _tau3(team, st, 3.0, 7.0, st.a_leader)
    for i, plant in enumerate(team.plants):
        acc = plant.forward_dynamics(st.t, st.q[i], st.v[i], tau[i])
        np.testing.assert_allclose(acc, tau3[i], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(("kh", "ka"), [(0.6, 0.8), (0.0, 0.0), (1.0, 1.0), (0.3, 1.2)])
def test_conventional_compensates_the_stated_fraction_of_h(team, kh, ka):
    """h_i is defined by q̈_i = τ1_i + h_i with τ_i = C0 q̇ + G0 + M0 τ1_i; the law must
    satisfy τ1 = τ3 − κ_h h with τ3 built from κ_a q̈_l. Checked on the true plant."""
    rng = np.random.default_rng(SEED + 1)
    st = _state(team, rng)
    c = _bind(team, ConventionalController(kp=2.0, kv=10.0, h_factor=kh, leader_acc_factor=ka))
    tau = _compute(c, st, team.n_followers, team.nv)
    tau3 = _tau3(team, st, 2.0, 10.0, ka * st.a_leader)
    for i, plant in enumerate(team.plants):
        M0, n0 = _nominal(team, i, st.q[i], st.v[i])
        tau1 = np.linalg.solve(M0, tau[i] - n0)
        h = plant.forward_dynamics(st.t, st.q[i], st.v[i], tau[i]) - tau1
        np.testing.assert_allclose(tau1, tau3[i] - kh * h, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(c.leader_acceleration_estimate(st, {}), ka * st.a_leader)


def test_conventional_with_unit_factors_is_the_oracle(team):
    """With ĥ = h and the true leader acceleration the Case 3 law *is* the oracle:
    same trajectories, a strong check of the h computation."""
    sim = SimConfig(duration=0.5, dt=1e-3, progress=False)
    init = InitialConditions(offset=0.2, velocity=0.2)
    ro = simulate(team, OracleController(), Sinusoid.paper(), sim=sim, initial=init)
    rc = simulate(team, ConventionalController(h_factor=1.0, leader_acc_factor=1.0),
                  Sinusoid.paper(), sim=sim, initial=init)
    for key in ("q", "dq", "e_p", "e_v", "tau"):
        scale = max(1.0, np.abs(getattr(ro, key)).max())
        assert np.abs(getattr(ro, key) - getattr(rc, key)).max() <= SAME_LAW_ATOL * scale, key
    # ... while the paper's factors (0.6, 0.8) give a different closed loop
    r6 = simulate(team, ConventionalController(), Sinusoid.paper(), sim=sim, initial=init)
    assert np.abs(r6.e_p - ro.e_p).max() > 1e-3


def test_pd_law_and_no_network_state(team):
    rng = np.random.default_rng(SEED + 2)
    st = _state(team, rng)
    c = _bind(team, PDController(kp=[2.0, 4.0], kv=[6.0, 9.0]))
    assert c.initial_state() == {}
    assert np.all(np.isnan(c.leader_acceleration_estimate(st, {})))
    tau = _compute(c, st, team.n_followers, team.nv)
    kp, kv = np.array([2.0, 4.0]), np.array([6.0, 9.0])
    tau3 = _tau3(team, st, kp, kv, np.zeros(team.nv))  # no leader acceleration
    for i in range(team.n_followers):
        M0, n0 = _nominal(team, i, st.q[i], st.v[i])
        np.testing.assert_allclose(tau[i], M0 @ tau3[i] + n0, rtol=1e-10)
    r = simulate(team, c, Sinusoid.paper(), sim=SimConfig(duration=0.05, dt=1e-3,
                                                          progress=False))
    assert np.all(r.theta_f_norm == 0) and np.all(r.theta_l_norm == 0)
    assert np.all(np.isnan(r.leader_acc_est))


def test_distributed_mode_for_baselines(team):
    sim = SimConfig(duration=0.1, dt=1e-3, progress=False)
    a = simulate(team, OracleController(), Sinusoid.paper(), sim=sim)
    b = simulate(team, OracleController(mode="distributed", sweeps=200), Sinusoid.paper(),
                 sim=sim)
    assert np.abs(a.tau - b.tau).max() <= 1e-9 * np.abs(a.tau).max()


def test_describe():
    d = ConventionalController(kp=3.0, kv=10.0, h_factor=0.5).describe()
    assert d == {"name": "conventional", "kp": 3.0, "kv": 10.0, "mode": "centralized",
                 "sweeps": 50, "h_factor": 0.5, "leader_acc_factor": 0.8, "derived": []}
    # unset gains are derived at bind (docs/tuning.md), the same as the neuro law's
    d = ConventionalController(kp=3.0).describe()
    assert d["kv"] is None and d["derived"] == ["kv"]
    assert PDController().describe()["name"] == "pd"
    assert OracleController().describe()["name"] == "oracle"


@pytest.mark.parametrize(("make", "match"), [
    (lambda: PDController(kp=-2.0), r"controller\.kp must be a finite number > 0, got -2\.0"),
    (lambda: OracleController(kv=0.0), r"controller\.kv must be a finite number > 0, got 0\.0"),
    (lambda: PDController(kp="2"), r"controller\.kp must be a number or a list of numbers"),
    (lambda: OracleController(kp=[1.0, float("inf")]),
        r"controller\.kp must be finite numbers > 0, "
        r"got controller\.kp\[1\] = inf"),
    (lambda: ConventionalController(h_factor=-0.1),
     r"controller\.h_factor must be a finite number >= 0, got -0\.1"),
    (lambda: ConventionalController(leader_acc_factor=True),
     r"controller\.leader_acc_factor must be a finite number >= 0, got True"),
    (lambda: ConventionalController(h_factor=float("nan")), r"controller\.h_factor"),
])
def test_construction_errors(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"mode": "mesh"}, r"controller\.mode must be one of \['centralized', 'distributed'\], "
                       r"got 'mesh'"),
    ({"sweeps": 0}, r"controller\.sweeps must be an integer >= 1, got 0"),
])
def test_bind_errors(team, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        _bind(team, OracleController(**kwargs))
