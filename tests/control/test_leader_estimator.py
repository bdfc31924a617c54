"""The leader estimator's layout decides whether it can represent the leader (issue 14).

The paper's leader acceleration on its circular orbit is ``q̈_l = −ω² (q_l − c)``.
Centres on one diagonal of the input box ("line", the first round's default) make the
output a function of one direction ``u·x`` only, which cannot represent it; one small
grid per joint over ``(s_j, q̇_j)`` can. Checked twice: the best least-squares fit over
one period, and the adaptive law itself on paper-case1's team (the paper's gains), with
the follower plants equal to the nominal one so that the leader's acceleration is the
only thing common to every follower (with the paper's 0.8 plants the estimator also
learns what the followers' nominal model misses in common: tested in the slow test).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from mrms.control.rbf import RBFNetwork, RBFSpec
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario
from mrms.trajectories import Sinusoid

#: Least-squares fit over one period: the line leaves 0.12 and 0.99 (the audit's figures),
#: the 5 x 5 grid per joint (width 0.7) fits below 1e-6.
LINE_FIT_ERROR = (0.11, 0.98)
GRID_FIT_ERROR = 1e-6
#: The adaptive estimate on paper-case1 without model error, relative RMS error over
#: 35-40 s of a 40 s run (measured: grid 0.12 and 0.06, line 0.30 and 0.78).
GRID_BOUND = 0.2
LINE_FAILS_ABOVE = 0.5
#: ... with the paper's 0.8 plants over 55-60 s, against what it must learn (measured:
#: grid 0.10 and 0.013, line 1.0 and 0.88).
GRID_BOUND_UNCERTAIN = 0.15

GRID = {"layout": "per-joint", "joint_layout": "grid", "n_nodes": 25, "width": 0.7}


def _fit_error(spec: RBFSpec, s: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    net = RBFNetwork.from_spec(spec, 4, 2)
    phi = net.features(np.hstack([s, v]))
    out = np.zeros(2)
    for j in range(2):
        cols = net.mask[j] if net.mask is not None else slice(None)
        theta, *_ = np.linalg.lstsq(phi[:, cols], a[:, j], rcond=None)
        out[j] = np.sqrt(np.mean((phi[:, cols] @ theta - a[:, j]) ** 2) / np.mean(a[:, j] ** 2))
    return out


def test_least_squares_fit_line_cannot_grid_can() -> None:
    traj = Sinusoid.paper()
    t = np.linspace(0.0, 4.0, 2001)                       # one period at ω = π/2
    s, v, a = traj.sample(t)
    lo, hi = np.hstack([s, v]).min(axis=0), np.hstack([s, v]).max(axis=0)
    center, scale = (lo + hi) / 2, (hi - lo) / 2 * 1.1
    line = RBFSpec(layout="line", n_nodes=7, width=1.0, input_scale=(0.5, 0.5, 1.0, 1.0),
                   input_center=(1.0, 1.0, 0.0, 0.0))    # the paper scenarios' estimator
    err_line = _fit_error(line, s, v, a)
    assert np.all(err_line > LINE_FIT_ERROR), err_line
    grid = RBFSpec(**GRID, input_scale=tuple(scale), input_center=tuple(center))
    assert np.all(_fit_error(grid, s, v, a) < GRID_FIT_ERROR)


def _paper_case1(rbf_l: dict, duration: float, uncertainty=()):  # type: ignore[no-untyped-def]
    exp = get_scenario("paper-case1")
    exp = dataclasses.replace(exp, controller={**exp.controller, "rbf_l": rbf_l},
                              uncertainty=tuple(uncertainty), sim={**exp.sim, "duration": duration})
    sim = build_simulator(exp, progress=False)
    return sim, sim.run()


def test_the_grid_estimate_converges_on_paper_case1_and_the_line_does_not() -> None:
    exp = get_scenario("paper-case1")
    _, grid = _paper_case1(GRID, 40.0)
    _, line = _paper_case1(exp.controller["rbf_l"], 40.0)
    err_grid = np.array(grid.leader_estimate_error((35.0, 40.0)))
    err_line = np.array(line.leader_estimate_error((35.0, 40.0)))
    assert np.all(err_grid < GRID_BOUND), err_grid
    assert np.max(err_line) > LINE_FAILS_ABOVE, err_line
    # and the team synchronizes better with the estimator that represents its leader
    assert grid.metrics()["sync_error_rms_window"] < 0.5 * line.metrics()["sync_error_rms_window"]


def test_with_the_papers_plants_the_estimate_learns_what_the_followers_need() -> None:
    """With f = 0.2(M0 q̈ + C0 q̇ + G0) common to every follower, synchronized followers need
    the command u* = M0⁻¹(M_t q̈_l + n_t − n0) = 0.8 q̈_l − 0.2 M0⁻¹ n0(q_l, q̇_l); the
    compensators (error inputs, ~constant at zero error) can only add a constant, so the
    grid estimator converges to u* up to a constant, and the line does not."""
    exp = get_scenario("paper-case1")
    errs = {}
    for name, rbf_l in (("grid", GRID), ("line", exp.controller["rbf_l"])):
        sim, r = _paper_case1(rbf_l, 60.0, exp.uncertainty)
        arm = sim.team.leader
        data = arm.model.createData()
        mask = r.window_mask((55.0, 60.0))
        target = []
        for k in np.flatnonzero(mask):
            q, v = r.q[k, 0], r.dq[k, 0]
            M = pin.crba(arm.model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            n0 = pin.nonLinearEffects(arm.model, data, q, v)
            target.append(0.8 * r.leader_acc[k] - 0.2 * np.linalg.solve(M, n0))
        target = np.array(target)
        d = r.leader_acc_est[mask] - target
        d -= d.mean(axis=0)
        errs[name] = np.sqrt(np.mean(d**2, axis=0) / np.var(target, axis=0))
    assert np.all(errs["grid"] < GRID_BOUND_UNCERTAIN), errs
    assert np.max(errs["line"]) > LINE_FAILS_ABOVE, errs
