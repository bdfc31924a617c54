"""The neuro-agent law: torques and adaptive laws against dense computations,
Lyapunov residual, projection along a run, determinism, execution modes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

from mrms.control.base import TeamState
from mrms.control.neuro import NeuroSyncConfig, NeuroSyncController
from mrms.control.rbf import RBFSpec
from mrms.errors import ConfigError, DimensionError
from mrms.plant import InertialScaling
from mrms.results import ARRAY_KEYS
from mrms.robots import load_arm
from mrms.sim import InitialConditions, SimConfig, Simulator, simulate
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid, around_home
from tests._tolerances import (
    DISTRIBUTED_REL_TOL,
    LYAPUNOV_RESIDUAL_TOL,
    ONE_SWEEP_ERROR_RTOL,
    PROJECTION_RTOL,
    SEED,
)

SHORT = SimConfig(duration=0.5, dt=1e-3, record_every=1, progress=False)


@pytest.fixture(scope="module")
def arm():
    return load_arm("paper-2link")


def _team(arm, preset="paper5", seed=0):
    return Team.build(arm, Topology.preset(preset), uncertainty=[InertialScaling(0.8)], seed=seed)


def _bound(team, **kwargs):
    c = NeuroSyncController(**kwargs)
    Simulator(team, c, Sinusoid.paper())  # binds
    return c


def _random_state(team, rng):
    n, m = team.n_followers, team.nv
    ql = team.leader.from_coordinates(rng.uniform(0.5, 1.5, m))
    Q = team.leader.from_coordinates(rng.uniform(0.5, 1.5, (n, m)))
    vl, V = rng.normal(size=m), rng.normal(size=(n, m))
    H, b = team.topology.H, team.topology.leader_gains
    e_p, e_v = H @ Q - np.outer(b, ql), H @ V - np.outer(b, vl)
    return TeamState(t=0.3, q=Q, v=V, s=Q.copy(), q_leader=ql, v_leader=vl, s_leader=ql.copy(),
                     a_leader=rng.normal(size=m), e_p=e_p, e_v=e_v)


# ------------------------------------------------------------------ the law
@pytest.mark.parametrize("preset", ["paper5", "paper9"])
def test_torque_and_adaptive_laws_match_dense_formulas(arm, preset):
    """τ (29) and θ̂̇ (42)/(44) against the (2nm)-dimensional formulas of the paper."""
    team = _team(arm, preset)
    n, m = team.n_followers, team.nv
    rng = np.random.default_rng(SEED)
    kp, kv = rng.uniform(1, 5, (n, m)), rng.uniform(5, 12, (n, m))
    # dense ("line") layouts: the paper's (2nm)-dimensional formulas are for dense weights
    c = _bound(team, kp=kp, kv=kv, q_p=3.0, q_v=2.0, rate="inverse", gamma_f=4.0, gamma_l=8.0,
               rbf_f=RBFSpec(layout="line"), rbf_l=RBFSpec(layout="line"))
    st = _random_state(team, rng)
    ad = {k: 0.1 * rng.normal(size=v.shape) for k, v in c.initial_state().items()}
    tau = np.zeros((n, m))
    d_ad = {k: np.zeros_like(v) for k, v in ad.items()}
    c.compute(st, ad, tau, d_ad)

    # dense pieces, built here from the paper's definitions
    H, b = team.topology.H, team.topology.leader_gains.astype(float)
    Im = np.eye(m)
    A = np.block([[np.zeros((n * m, n * m)), np.eye(n * m)],
                  [-np.diag(kp.ravel()), -np.diag(kv.ravel())]])
    Q = np.diag(np.r_[np.full(n * m, 3.0), np.full(n * m, 2.0)])
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -Q)           # P A + Aᵀ P = −Q
    B1 = np.vstack([np.zeros((n * m, n * m)), -np.kron(H, Im)])
    B2 = np.vstack([np.zeros((n * m, m)), np.kron(b[:, None], Im)])
    E = np.r_[st.e_p.ravel(), st.e_v.ravel()]
    g = (B1.T @ P @ E).reshape(n, m)
    gl = B2.T @ P @ E
    phi = c.net_f.features(np.hstack([st.e_p, st.e_v]))            # paper input [e_p, e_v]
    phil = c.net_l.features(np.r_[st.s_leader, st.v_leader][None, :])
    np.testing.assert_allclose(d_ad["theta_f"], -(1 / 4.0) * g[:, :, None] * phi[:, None, :],
                               rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(d_ad["theta_l"][0], -(1 / 8.0) * np.outer(gl, phil[0]),
                               rtol=1e-10, atol=1e-13)
    # torque: τ_i = M0 (τ3_i − ĥ_i) + C0 q̇_i + G0 with H τ3 = b ⊗ â_l − Kp E_p − Kv E_v
    h_hat = np.einsum("imk,ik->im", ad["theta_f"], phi)
    a_hat = ad["theta_l"][0] @ phil[0]
    tau3 = np.linalg.solve(H, np.outer(b, a_hat) - kp * st.e_p - kv * st.e_v)
    model, data = team.followers[0].model, team.followers[0].model.createData()
    for i in range(n):
        M0 = pin.crba(model, data, st.q[i])
        M0 = np.triu(M0) + np.triu(M0, 1).T
        nle = pin.nonLinearEffects(model, data, st.q[i], st.v[i])
        np.testing.assert_allclose(tau[i], M0 @ (tau3[i] - h_hat[i]) + nle, rtol=1e-10)


def test_lyapunov_residual_of_the_controller_P(arm):
    team = _team(arm, "paper9")
    n, m = team.n_followers, team.nv
    rng = np.random.default_rng(SEED)
    kp, kv = rng.uniform(0.1, 10, (n, m)), rng.uniform(0.1, 10, (n, m))
    c = _bound(team, kp=kp, kv=kv, q_p=5.0, q_v=0.5)
    B = c.blocks
    # every 2×2 block of P A + Aᵀ P + Q, computed here from the block entries
    worst = 0.0
    for i in range(n):
        for j in range(m):
            P = np.array([[B.p11[i, j], B.p12[i, j]], [B.p12[i, j], B.p22[i, j]]])
            A = np.array([[0.0, 1.0], [-kp[i, j], -kv[i, j]]])
            R = P @ A + A.T @ P + np.diag([5.0, 0.5])
            worst = max(worst, np.abs(R).max() / max(1.0, np.abs(P).max()))
            assert np.all(np.linalg.eigvalsh(P) > 0)
    assert worst < LYAPUNOV_RESIDUAL_TOL
    assert B.residual("dense") < LYAPUNOV_RESIDUAL_TOL * max(1.0, np.abs(B.p11).max())
    assert c.describe()["lambda_max_P"] == pytest.approx(np.linalg.eigvalsh(B.dense_P()).max())


# ---------------------------------------------------------- along a run
@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_projection_bound_holds_along_a_whole_run(arm, integrator):
    radius = 0.05
    c = NeuroSyncController(m_theta_f=radius, m_theta_l=radius)
    r = simulate(_team(arm), c, Sinusoid.paper(),
                 sim=SimConfig(duration=1.0, dt=1e-3, record_every=1, integrator=integrator,
                               progress=False))
    assert r.theta_f_norm.max() <= radius * (1 + PROJECTION_RTOL)
    assert r.theta_l_norm.max() <= radius * (1 + PROJECTION_RTOL)
    # the bound is active (else the test would prove nothing): most samples sit on it
    assert np.mean(r.theta_f_norm >= radius * (1 - 1e-6)) > 0.5
    assert np.mean(r.theta_l_norm >= radius * (1 - 1e-6)) > 0.5


def test_projection_bound_is_needed(arm):
    """Without a small radius the same run leaves the 0.05 ball (so the test above can fail)."""
    r = simulate(_team(arm), NeuroSyncController(), Sinusoid.paper(),
                 sim=SimConfig(duration=1.0, dt=1e-3, progress=False))
    assert r.theta_f_norm.max() > 0.05 and r.theta_l_norm.max() > 0.05


def test_same_seed_bit_identical_different_seed_differs(arm):
    def run(initial_seed, team_seed=0):
        return simulate(_team(arm, seed=team_seed), NeuroSyncController(), Sinusoid.paper(),
                        sim=SimConfig(duration=0.2, dt=1e-3, progress=False),
                        initial=InitialConditions(seed=initial_seed))
    a, b = run(5), run(5)
    for key in ARRAY_KEYS:
        assert np.array_equal(getattr(a, key), getattr(b, key), equal_nan=True), key
    c = run(6)
    assert not np.array_equal(a.q, c.q)
    assert not np.array_equal(a.theta_f_norm, c.theta_f_norm)


# ----------------------------------------------------------- modes
@pytest.mark.parametrize("preset", ["paper5", "paper9"])
def test_distributed_with_many_sweeps_matches_centralized(arm, preset):
    team = _team(arm, preset)
    sim = SimConfig(duration=0.2, dt=1e-3, record_every=1, progress=False)
    cen = simulate(team, NeuroSyncController(mode="centralized"), Sinusoid.paper(), sim=sim)
    dis = simulate(team, NeuroSyncController(mode="distributed", sweeps=300), Sinusoid.paper(),
                   sim=sim)
    for key in ("e_p", "e_v", "tau", "theta_f_norm", "theta_l_norm"):
        a, b = getattr(cen, key), getattr(dis, key)
        assert np.abs(a - b).max() <= DISTRIBUTED_REL_TOL * np.abs(a).max(), key


def test_distributed_one_sweep_runs_and_stays_close(arm):
    team = _team(arm)
    cen = simulate(team, NeuroSyncController(), Sinusoid.paper(), sim=SHORT)
    one = simulate(team, NeuroSyncController(mode="distributed", sweeps=1), Sinusoid.paper(),
                   sim=SHORT)
    assert not np.array_equal(cen.tau, one.tau)  # it is a different (lagged) computation
    assert np.abs(cen.e_p - one.e_p).max() <= ONE_SWEEP_ERROR_RTOL * np.abs(cen.e_p).max()
    m1, m2 = cen.metrics(), one.metrics()
    assert m2["sync_error_rms_window"] == pytest.approx(m1["sync_error_rms_window"],
                                                        rel=ONE_SWEEP_ERROR_RTOL)


def test_distributed_solver_uses_only_neighbour_messages(arm):
    """A single Jacobi sweep from zero gives τ3_i = r_i / (d_i + b_i): only local data."""
    team = _team(arm, "paper9")
    c = _bound(team, mode="distributed", sweeps=1)
    rhs = np.random.default_rng(SEED).normal(size=(team.n_followers, team.nv))
    out = np.zeros_like(rhs)
    c.solver.reset()
    c.solver.solve(rhs, out)
    np.testing.assert_allclose(out, rhs / np.diag(team.topology.H)[:, None], rtol=1e-15)
    # the second sweep adds exactly the in-neighbours' first-sweep values
    first = out.copy()
    c.solver.solve(rhs, out)
    A = team.topology.adjacency
    np.testing.assert_allclose(out, (rhs + A @ first) / np.diag(team.topology.H)[:, None],
                               rtol=1e-13)


# ------------------------------------------------------ options
def test_nn_inputs_all_run_and_differ(arm):
    team = _team(arm)
    sim = SimConfig(duration=0.3, dt=1e-3, progress=False)
    runs = {k: simulate(team, NeuroSyncController(nn_input=k), Sinusoid.paper(), sim=sim)
            for k in ("error", "state", "both")}
    for r in runs.values():
        assert np.all(np.isfinite(r.tau)) and r.theta_f_norm[-1].max() > 0
    keys = list(runs)
    for i in range(3):
        for j in range(i + 1, 3):
            assert not np.allclose(runs[keys[i]].tau, runs[keys[j]].tau, rtol=1e-6), keys[i:j + 1]


def test_state_inputs_are_continuous_across_pi_on_continuous_joints():
    """kinova's joint 4 has its home at π: a 2e-6 rad move across ±π must not change
    the networks' outputs by more than a hair (it zeroed them before the fix)."""
    arm = load_arm("kinova")
    team = Team.build(arm, Topology.chain(2))
    c = NeuroSyncController(nn_input="both")
    Simulator(team, c, around_home(arm.s_home, arm.lower_limits, arm.upper_limits,
                                   arm.velocity_limits))
    rng = np.random.default_rng(SEED)
    ad = {k: rng.normal(size=v.shape) for k, v in c.initial_state().items()}
    joint = next(j.idx_v for j in arm.joints if j.kind == "continuous"
                 and abs(abs(arm.s_home[j.idx_v]) - np.pi) < 0.01)

    def state(delta):
        s = arm.s_home.copy()
        s[joint] = np.pi + delta
        ql = arm.from_coordinates(s)
        Q = np.stack([ql, ql])
        z, Z = np.zeros(arm.nv), np.zeros((2, arm.nv))
        return TeamState(t=0.0, q=Q, v=Z, s=arm.to_coordinates(Q), q_leader=ql, v_leader=z,
                         s_leader=arm.to_coordinates(ql), a_leader=z, e_p=Z.copy(), e_v=Z.copy())

    below, above = state(-1e-6), state(1e-6)
    assert below.s_leader[joint] > 3 and above.s_leader[joint] < -3  # the raw angle wraps
    a1, a2 = (c.leader_acceleration_estimate(s, ad) for s in (below, above))
    h1, h2 = (c.compensation(s, ad) for s in (below, above))
    assert np.abs(a1).max() > 0.1
    np.testing.assert_allclose(a1, a2, atol=1e-4 * np.abs(a1).max())
    np.testing.assert_allclose(h1, h2, atol=1e-4 * np.abs(h1).max())


@pytest.mark.parametrize(("rate", "expected"), [("inverse", 1 / 20.0), ("direct", 20.0)])
def test_learning_rate_reading_in_describe(arm, rate, expected):
    c = _bound(_team(arm), rate=rate, gamma_f=20.0, gamma_l=20.0)
    d = c.describe()
    assert d["rate"] == rate
    assert d["rate_f"] == pytest.approx(expected) and d["rate_l"] == pytest.approx(expected)
    assert d["rate_reading"].startswith(rate)
    assert ("1/Γ" in d["rate_reading"]) == (rate == "inverse")


def test_inverse_rate_adapts_slower(arm):
    team = _team(arm)
    sim = SimConfig(duration=0.3, dt=1e-3, progress=False)
    inv = simulate(team, NeuroSyncController(rate="inverse"), Sinusoid.paper(), sim=sim)
    dire = simulate(team, NeuroSyncController(rate="direct"), Sinusoid.paper(), sim=sim)
    # early on θ̂ grows about linearly with the rate: the ratio is ~ 20 / (1/20) = 400
    assert dire.theta_f_norm[5:].max() > 50 * inv.theta_f_norm[5:].max()


def test_config_from_kwargs_and_replace():
    c = NeuroSyncController(NeuroSyncConfig(kp=3.0), kv=7.0)
    assert c.config.kp == 3.0 and c.config.kv == 7.0
    assert NeuroSyncConfig().with_(mode="distributed").mode == "distributed"


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"kp": -1.0}, r"controller\.kp must be a finite number > 0, got -1\.0"),
    ({"kv": 0}, r"controller\.kv must be a finite number > 0, got 0"),
    ({"kp": "abc"}, r"controller\.kp must be a number or a list of numbers, got 'abc'"),
    ({"kp": True}, r"controller\.kp must be a number or a list of numbers, got True"),
    ({"kp": [1.0, float("nan")]},
        r"controller\.kp must be finite numbers > 0, "
        r"got controller\.kp\[1\] = nan"),
    ({"gamma_f": 0.0}, r"controller\.gamma_f must be a finite number > 0, got 0\.0"),
    ({"gamma_l": "20"}, r"controller\.gamma_l must be a finite number > 0, got '20'"),
    ({"m_theta_f": -1.0}, r"controller\.m_theta_f must be a finite number > 0"),
    ({"q_p": float("inf")}, r"controller\.q_p must be a finite number"),
    ({"q_v": [1.0, -2.0]}, r"controller\.q_v must be finite numbers > 0"),
    ({"rbf_f": {"layout": "ring"}}, r"controller\.rbf_f\.layout must be one of"),
    ({"rbf_l": {"n_node": 5}}, r"controller\.rbf_l: unknown key 'n_node'"),
    ({"rbf_f": 3}, r"controller\.rbf_f must be an RBFSpec, a table of its fields or None"),
    ({"tuning": {"bandwith": 3}}, r"controller\.tuning: unknown key 'bandwith'"),
    ({"tuning": {"bandwidth": -1.0}}, r"tuning\.bandwidth must be a finite number > 0"),
    ({"rate": "half"}, r"controller\.rate must be one of \['direct', 'inverse'\], got 'half'"),
    ({"nn_input": "x"}, r"controller\.nn_input must be one of \['error', 'state', 'both'\]"),
    ({"mode": "p2p"}, r"controller\.mode must be one of \['centralized', 'distributed'\]"),
    ({"sweeps": 0}, r"controller\.sweeps must be an integer >= 1, got 0"),
    ({"sweeps": 2.5}, r"controller\.sweeps must be an integer >= 1, got 2\.5"),
])
def test_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        NeuroSyncConfig(**kwargs)


def test_gain_shape_error(arm):
    with pytest.raises(DimensionError, match=r"controller\.kp must be a number, 2 values \(one "
                       r"per joint\) or an \(4, 2\) array, got shape \(3,\)"):
        _bound(_team(arm), kp=[1.0, 2.0, 3.0])
