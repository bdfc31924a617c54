"""The verdict and the limits report: each condition decides, with its reason in words.

Starts from one real run (a UR5 team, nothing but the arm, a topology and the
around-home path) and changes one recorded array at a time, so each test shows one
condition deciding; the report's numbers are checked against direct computations.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re

import numpy as np
import pytest

from mrms.results import Result
from mrms.results.limits import limit_report
from mrms.results.verdict import FULL_RANGE, RANGE_FRACTION, sync_tolerance, verdict
from mrms.scenarios.build import run_experiment
from mrms.scenarios.experiment import Experiment


@pytest.fixture(scope="module")
def run() -> Result:
    exp = Experiment.from_dict({"name": "ur5-bare", "arms": ["ur5"],
                                "topology": {"preset": "paper5"},
                                "trajectory": {"kind": "around-home"},
                                "sim": {"duration": 2.0}})
    return run_experiment(exp, progress=False)


def _copy(result: Result, **arrays) -> Result:
    md = copy.deepcopy(result.metadata)
    return dataclasses.replace(result, metadata=md,
                               **{k: v.copy() for k, v in arrays.items()})


def test_a_bare_team_synchronizes_and_says_so(run: Result) -> None:
    v = verdict(run)
    assert v.synchronized and v.reasons == () and v.warnings == ()
    assert v.rms == pytest.approx(run.metrics()["sync_error_rms_window"])
    assert v.describe().startswith("synchronized: windowed RMS ‖𝔼‖ ")
    s = run.summary()
    assert s["synchronized"] is True and s["verdict"]["reasons"] == []
    json.dumps(s, allow_nan=False)                        # strict JSON
    assert run.metadata["controller"]["derived"]          # everything was derived


def test_tolerance_is_one_percent_of_the_smallest_range(run: Result) -> None:
    # UR5: every joint spans 4π, so the range counted is 2π
    assert sync_tolerance(run) == pytest.approx(RANGE_FRACTION * FULL_RANGE)
    r = _copy(run)
    r.metadata["limits"]["upper"][2][3] = r.metadata["limits"]["lower"][2][3] + 0.5
    assert sync_tolerance(r) == pytest.approx(0.005)
    r.metadata["sync_tolerance"] = 0.2                     # sim.sync_tolerance wins
    assert sync_tolerance(r) == 0.2


def test_the_error_decides(run: Result) -> None:
    r = _copy(run, e_p=run.e_p * 1e3, e_v=run.e_v * 1e3)
    v = verdict(r)
    assert not v.synchronized
    assert re.fullmatch(r"windowed RMS ‖𝔼‖ \S+ rad is above the tolerance 0\.0628 rad",
                        v.reasons[0]), v.reasons


def test_effort_decides_unless_saturated_or_none(run: Result) -> None:
    eff = np.array(run.metadata["limits"]["effort"], dtype=float)
    tau = run.tau.copy()
    tau[5, 3, 1] = 1.5 * eff[2, 1]                          # follower 3, joint 2, one sample
    r = _copy(run, tau=tau)
    rep = limit_report(r)
    assert rep["effort"]["exceeded"] and rep["effort"]["worst"] == {
        "follower": 3, "joint": "shoulder_lift_joint", "value": pytest.approx(1.5)}
    assert rep["effort"]["fraction"][2][1] == pytest.approx(1 / run.t.size)
    v = verdict(r)
    assert not v.synchronized
    assert re.match(r"follower 3, joint 'shoulder_lift_joint' needed 1\.5 × its effort limit "
                    r"\(\d\.\d% of the time at worst\); .*sim\.torque_limits = 'urdf'",
                    v.reasons[0]), v.reasons
    r.metadata["limits"]["torque_limits"] = "none"
    v = verdict(r)
    assert v.synchronized and any("effort limit" in w for w in v.warnings)
    r.metadata["limits"].update(torque_limits="urdf", saturated=True)
    tau[5, 3, 1] = eff[2, 1]                                # saturated: exactly at the limit
    r = dataclasses.replace(r, tau=tau)
    v = verdict(r)
    assert v.synchronized
    assert re.match(r"torques saturated at the effort limits \d\.\d% of the time at worst "
                    r"\(follower 3, joint 'shoulder_lift_joint'\)", v.warnings[0]), v.warnings


def test_velocity_and_position_decide(run: Result) -> None:
    vmax = np.array(run.metadata["limits"]["velocity"], dtype=float)
    dq = run.dq.copy()
    dq[7, 2, 5] = -2.0 * vmax[1, 5]
    v = verdict(_copy(run, dq=dq))
    assert not v.synchronized
    assert v.reasons[0].startswith("follower 2, joint 'wrist_3_joint' reached 2 × its velocity "
                                   "limit"), v.reasons
    q = run.q.copy()
    upper = run.metadata["limits"]["upper"][0][0]
    q[9, 1, 0] = upper + 0.25
    v = verdict(_copy(run, q=q))
    assert not v.synchronized
    assert v.reasons[0].startswith("follower 1, joint 'shoulder_pan_joint' left its position "
                                   "limits by 0.25"), v.reasons


def test_divergence_decides(run: Result) -> None:
    r = _copy(run)
    r.metadata["diverged"] = True
    r.metadata["divergence"] = {"message": "simulation diverged at t = 1 s"}
    v = verdict(r)
    assert not v.synchronized and v.reasons[0] == ("the simulation diverged (simulation "
                                                   "diverged at t = 1 s)")


def test_limit_report_against_a_direct_computation(run: Result) -> None:
    rep = limit_report(run)
    assert rep is not None
    eff = np.array(run.metadata["limits"]["effort"], dtype=float)
    vel = np.array(run.metadata["limits"]["velocity"], dtype=float)
    peak_e = np.max(np.abs(run.tau[:, 1:]), axis=0) / eff
    peak_v = np.max(np.abs(run.dq[:, 1:]), axis=0) / vel
    np.testing.assert_allclose(np.array(rep["effort"]["peak_ratio"], dtype=float), peak_e)
    np.testing.assert_allclose(np.array(rep["velocity"]["peak_ratio"], dtype=float), peak_v)
    i, j = np.unravel_index(np.argmax(peak_e), peak_e.shape)
    assert rep["effort"]["worst"]["value"] == pytest.approx(peak_e[i, j])
    assert rep["effort"]["worst"]["follower"] == i + 1
    assert rep["position"]["exceeded"] is False
    assert all(x == 0.0 for row in rep["position"]["fraction"] for x in row if x is not None)


def test_an_old_result_is_judged_on_the_error_alone(run: Result) -> None:
    r = _copy(run)
    del r.metadata["limits"]
    v = verdict(r)
    assert v.synchronized and "records no limits" in v.warnings[0]
    assert limit_report(r) is None and r.summary()["limits"] is None


def test_the_leader_estimate_error_against_a_direct_computation(run: Result) -> None:
    mask = run.window_mask()
    d = run.leader_acc_est[mask] - run.leader_acc[mask]
    scale = np.sqrt(np.mean(run.leader_acc[mask] ** 2, axis=0))
    np.testing.assert_allclose(run.leader_estimate_error(),
                               np.sqrt(np.mean(d**2, axis=0)) / scale)
    np.testing.assert_allclose(run.leader_estimate_error(unbiased=True),
                               np.std(d, axis=0) / scale)
    assert run.summary()["leader_acc_rel_error_window"] == pytest.approx(
        run.leader_estimate_error())
    nan = _copy(run, leader_acc_est=np.full_like(run.leader_acc_est, math.nan))
    assert nan.leader_estimate_error() == [None] * run.dof
