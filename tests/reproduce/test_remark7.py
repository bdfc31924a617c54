"""Remark 7 as the paper states it (χ at least-squares ideal weights) and the
a-posteriori radius, on short runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrms.control.rbf import RBFNetwork, RBFSpec
from mrms.reproduce.paper import remark7_as_stated, remark7_bound
from mrms.scenarios import get_scenario
from mrms.scenarios.build import run_experiment

SHORT = ["sim.duration=2", "sim.dt=0.002", "sim.record_every=5"]


@pytest.fixture(scope="module")
def exact_plant():
    """No uncertainty: the compensators' ideal output is 0, only the estimator's error is left."""
    return run_experiment(get_scenario("paper-case1").with_overrides([*SHORT, "uncertainty=[]"]),
                          progress=False)


def test_exact_plant_leaves_only_the_estimator_residual(exact_plant) -> None:
    res = exact_plant
    got = remark7_as_stated(res)
    # independent: the line estimator's least-squares residual on the leader's acceleration
    net = RBFNetwork.from_spec(RBFSpec(layout="line", n_nodes=7, width=1.0,
                                       input_scale=(0.5, 0.5, 1.0, 1.0),
                                       input_center=(1.0, 1.0, 0.0, 0.0)), 4, 2)
    mask = res.window_mask()
    phi = net.features(np.concatenate([res.q[mask, 0], res.dq[mask, 0]], axis=1)).copy()
    acc = res.leader_acc[mask]
    w, *_ = np.linalg.lstsq(phi, acc, rcond=None)
    eta_l = acc - phi @ w
    expect = float(np.linalg.norm(res.b) * np.max(np.linalg.norm(eta_l, axis=1)))
    # the follower part is only the finite-difference error of q̈ (no uncertainty):
    # measured 5e-4 relative; with the paper's plant (× 0.8) χ0 doubles (0.26 vs 0.12)
    assert got["chi0_as_stated"] == pytest.approx(expect, rel=0.01)
    paper = run_experiment(get_scenario("paper-case1").with_overrides(SHORT), progress=False)
    assert remark7_as_stated(paper)["chi0_as_stated"] > 1.5 * expect
    lam = res.metadata["controller"]["lambda_max_P"]
    assert got["radius_as_stated"] == pytest.approx(2 * lam * got["chi0_as_stated"] / 5.0)


def test_a_posteriori_radius_has_the_condition_factor(exact_plant) -> None:
    b = remark7_bound(exact_plant)
    assert b["radius"] == pytest.approx(2 * b["lambda_max_P"] * b["chi0"] / b["lambda_min_Q"])
    assert b["radius_a_posteriori"] == pytest.approx(b["radius"] * math.sqrt(b["cond_P"]))
    # Kp = 2, Kv = 10, Q = 5 I: P's eigenvalues in closed form
    p12, p22 = 5 / 4, (5 / 4 + 5 / 2) / 10
    p11 = (5 * (100 + 2) + 4 * 5) / 40
    eig = np.linalg.eigvalsh(np.array([[p11, p12], [p12, p22]]))
    assert b["cond_P"] == pytest.approx(eig[1] / eig[0], rel=1e-12)


def test_laws_without_networks_have_no_stated_radius() -> None:
    res = run_experiment(get_scenario("paper-case3").with_overrides(SHORT), progress=False)
    assert remark7_as_stated(res) == {}
