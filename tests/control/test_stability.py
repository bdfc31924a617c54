"""Linearized stability of the neuro law (mrms.control.stability) against the
closed-loop matrix, the Routh–Hurwitz bound and the nonlinear simulation."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import mrms
from mrms.control.stability import (
    beta_bound,
    closed_loop_matrix,
    feature_energy,
    linear_stability,
    linear_stability_of,
)
from mrms.errors import ConfigError
from mrms.trajectories import Sinusoid
from tests._tolerances import LINEARIZED_REL_TOL

H5 = mrms.Topology.preset("paper5").H
B5 = mrms.Topology.preset("paper5").leader_gains.astype(float)


def _blocks(kp: float, kv: float, q: float = 5.0) -> tuple[float, float]:
    p12 = q / (2 * kp)
    return p12, (p12 + q / 2) / kv


@pytest.mark.parametrize("kp,beta", [(2.0, 1.25), (0.5, 1.25), (0.5, 0.25), (6.0, 0.9)])
def test_mode_roots_are_the_eigenvalues_of_the_closed_loop(kp: float, beta: float) -> None:
    """Two computations: the per-mode cubics vs the (3n+1) first-order system."""
    kv = 10.0
    p12, p22 = _blocks(kp, kv)
    ls = linear_stability(kp, kv, p12, p22, beta=beta, H=H5, b=B5, rate_f=20.0, c_f=0.7,
                          rate_l=20.0, c_l=1.3)
    A = closed_loop_matrix(kp, kv, p12, p22, beta=beta, H=H5, b=B5, rate_f=20.0, c_f=0.7,
                           rate_l=20.0, c_l=1.3)
    eig = np.linalg.eigvals(A)
    eig = np.delete(eig, np.argmin(np.abs(eig)))            # the weight-sharing direction
    assert np.min(np.abs(np.linalg.eigvals(A))) < 1e-9
    roots = np.sort_complex(ls.roots[0].ravel())
    assert np.allclose(np.sort_complex(eig), roots, rtol=1e-8, atol=1e-9)
    assert ls.hurwitz == bool(np.all(eig.real < 0))


def test_routh_bound_is_sharp() -> None:
    kp, kv, g = 0.5, 10.0, 40.0
    p12, p22 = _blocks(kp, kv)
    bmin = float(beta_bound(kp, kv, g, p12, p22))
    for beta, stable in ((bmin * 1.01, True), (bmin * 0.99, False)):
        r = np.roots([1, beta * kv, beta * (kp + g * p22), beta * g * p12])
        assert bool(np.all(r.real < 0)) is stable
    # any rate: p12 / (kv p22) = q_p / (q_p + kp q_v) for Q = diag(q_p, q_v) = 5 I
    ls = linear_stability(kp, kv, p12, p22, beta=1.0, H=H5, b=B5, rate_f=1e6, c_f=1.0,
                          rate_l=1e6, c_l=1.0)
    assert ls.beta_min_any_rate == pytest.approx(1 / (1 + kp), rel=1e-12)
    assert np.all(ls.beta_min < ls.beta_min_any_rate)
    assert ls.hurwitz                                        # beta = 1 >= every bound


def test_lighter_plant_is_stable_for_every_gain() -> None:
    """β >= 1 (plant no heavier than nominal) is Hurwitz for every kp, kv and rate."""
    for kp in (1e-3, 0.5, 2.0, 100.0):
        for kv in (0.1, 10.0):
            for rate in (0.05, 20.0, 1e4):
                p12, p22 = _blocks(kp, kv)
                ls = linear_stability(kp, kv, p12, p22, beta=1.0, H=H5, b=B5, rate_f=rate,
                                      c_f=1.0, rate_l=rate, c_l=1.0)
                assert ls.hurwitz and ls.max_real < 0


def _resting_run(factor: float, kp: float, duration: float) -> tuple[mrms.Result, object]:
    """Gravity-free paper arm, leader at rest: the linearization's inputs vanish."""
    arm = mrms.load_arm("paper-2link", gravity=0.0)
    team = mrms.Team.build(arm, mrms.Topology.preset("paper5"),
                           uncertainty=[mrms.InertialScaling(factor)])
    # every setting written out (the paper scenarios' values), none derived from the run
    ctrl = mrms.NeuroSyncController(
        kp=kp, kv=10.0, gamma_f=20.0, gamma_l=20.0, rate="direct", q_p=5.0, q_v=5.0,
        m_theta_f=100.0, m_theta_l=100.0, nn_input="error", error_scale=0.5,
        rbf_f=mrms.RBFSpec(layout="line", n_nodes=7, width=1.0, input_scale=(0.5, 0.5, 1.0, 1.0),
                           input_center=(0.0, 0.0, 0.0, 0.0)),
        rbf_l=mrms.RBFSpec(layout="line", n_nodes=7, width=1.0, input_scale=(0.5, 0.5, 1.0, 1.0),
                           input_center=(1.0, 1.0, 0.0, 0.0)))
    traj = Sinusoid(center=[1.0, 1.0], amplitude=[0.0, 0.0], omega=[1.0, 1.0])
    res = mrms.simulate(team, ctrl, traj,
                        sim=mrms.SimConfig(duration=duration, dt=1e-3, progress=False),
                        initial=mrms.InitialConditions(offset=1e-5, seed=3))
    return res, ctrl


def _predicted(res: mrms.Result, ctrl: object, beta: float) -> np.ndarray:
    n = res.n_followers
    c_f = feature_energy(ctrl.net_f, np.zeros((1, 4)))
    c_l = feature_energy(ctrl.net_l, np.array([[1.0, 1.0, 0.0, 0.0]]))
    pred = np.zeros_like(res.e_p)
    for j in range(res.dof):
        A = closed_loop_matrix(ctrl.kp[:, j], ctrl.kv[:, j], ctrl.blocks.p12[:, j],
                               ctrl.blocks.p22[:, j], beta=beta, H=res.H, b=res.b,
                               rate_f=ctrl.rate_f, c_f=float(c_f[j]), rate_l=ctrl.rate_l,
                               c_l=float(c_l[j]))
        x0 = np.r_[res.e_p[0, :, j], res.e_v[0, :, j], np.zeros(n + 1)]
        for k, t in enumerate(res.t):
            pred[k, :, j] = (scipy.linalg.expm(A * t) @ x0)[:n]
    return pred


@pytest.mark.parametrize("factor,kp,stable", [(0.8, 2.0, True), (2.0, 0.5, False)])
def test_linearization_predicts_the_simulation(factor: float, kp: float, stable: bool) -> None:
    """The nonlinear run (Pinocchio plant, RBF networks) follows ẋ = A x while small;
    the paper's plant (β = 1.25) decays, a 2× heavier one at kp = 0.5 grows, as the
    roots say; a model with the wrong β (1 instead of 1/factor) misses by 20x the
    tolerance or more."""
    res, ctrl = _resting_run(factor, kp, duration=2.0)
    ls = linear_stability_of(ctrl, beta=1 / factor)
    assert ls.hurwitz is stable
    scale = np.max(np.abs(res.e_p))
    err = np.max(np.abs(_predicted(res, ctrl, 1 / factor) - res.e_p)) / scale
    assert err < LINEARIZED_REL_TOL
    wrong = np.max(np.abs(_predicted(res, ctrl, 1.0) - res.e_p)) / scale
    assert wrong > 20 * LINEARIZED_REL_TOL
    grew = np.max(np.abs(res.e_p[-1])) > np.max(np.abs(res.e_p[0]))
    assert grew is not stable


def test_errors() -> None:
    p12, p22 = _blocks(2.0, 10.0)
    with pytest.raises(ConfigError, match="kp differs between followers"):
        linear_stability(np.array([[1.0, 1.0], [2.0, 1.0]]), 10.0, p12, p22, beta=1.0,
                         H=np.eye(2), b=np.ones(2), rate_f=1.0, c_f=1.0, rate_l=1.0, c_l=1.0)
    with pytest.raises(ConfigError, match="beta"):
        linear_stability(2.0, 10.0, p12, p22, beta=-1.0, H=H5, b=B5, rate_f=1.0, c_f=1.0,
                         rate_l=1.0, c_l=1.0)
    # gains and feature energies in the catalogue's wording, naming the bad entry
    with pytest.raises(ConfigError, match=r"^kv must be finite numbers > 0, got kv\[1\] = -1\.0$"):
        linear_stability(2.0, [10.0, -1.0], p12, p22, beta=1.0, H=H5, b=B5, rate_f=1.0,
                         c_f=1.0, rate_l=1.0, c_l=1.0)
    with pytest.raises(ConfigError, match=r"^p12 must be a finite number > 0, got nan$"):
        linear_stability(2.0, 10.0, np.nan, p22, beta=1.0, H=H5, b=B5, rate_f=1.0,
                         c_f=1.0, rate_l=1.0, c_l=1.0)
    with pytest.raises(ConfigError, match=r"^kp must be a number or a list of numbers, got 'x'$"):
        linear_stability("x", 10.0, p12, p22, beta=1.0, H=H5, b=B5, rate_f=1.0,
                         c_f=1.0, rate_l=1.0, c_l=1.0)
    with pytest.raises(ConfigError, match=r"^c_l must be a finite number >= 0, got -0\.5$"):
        linear_stability(2.0, 10.0, p12, p22, beta=1.0, H=H5, b=B5, rate_f=1.0,
                         c_f=1.0, rate_l=1.0, c_l=-0.5)
    with pytest.raises(ConfigError, match=r"^c_f must be finite numbers >= 0, got c_f\[0\] = inf$"):
        linear_stability(2.0, 10.0, p12, p22, beta=1.0, H=H5, b=B5, rate_f=1.0,
                         c_f=[np.inf, 1.0], c_l=1.0, rate_l=1.0)
    with pytest.raises(ConfigError, match="after bind"):
        linear_stability_of(mrms.NeuroSyncController(), beta=1.0)
    with pytest.raises(mrms.MrmsError, match="H must be"):
        linear_stability(2.0, 10.0, p12, p22, beta=1.0, H=np.eye(3), b=B5, rate_f=1.0,
                         c_f=1.0, rate_l=1.0, c_l=1.0)
