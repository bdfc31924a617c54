"""High-DOF scenarios (issue 5): they build, follow the documented recipe, keep the
leader's path inside every team arm's limits, and run end to end (kinova's
continuous joints, the heterogeneous mixed6 team) for a short time."""

from __future__ import annotations

import numpy as np
import pytest

from mrms.scenarios import SCENARIOS, build_simulator, run_experiment
from mrms.scenarios.build import build_team, load_arm_spec
from mrms.scenarios.high_dof import HIGH_DOF_CONTROLLER
from mrms.scenarios.high_dof import SCENARIOS as HIGH_DOF
from tests._tolerances import UNIT_CIRCLE_ATOL

NAMES = ["panda9", "ur5x5", "kinova5", "xarm7-ring", "mixed6"]
FOLLOWERS = {"panda9": 8, "ur5x5": 4, "kinova5": 4, "xarm7-ring": 6, "mixed6": 5}
# Samples per second when checking the leader path against the limits.
PATH_RATE = 200


def test_all_registered_in_builtin() -> None:
    assert set(HIGH_DOF) == set(NAMES)
    for name in NAMES:
        assert SCENARIOS[name] is HIGH_DOF[name]


@pytest.mark.parametrize("name", NAMES)
def test_recipe(name: str) -> None:
    exp = HIGH_DOF[name]
    # every setting derived (docs/tuning.md); kinova5 declares that its bandwidths are not
    # capped by the Kinova's speed limits (its verdict then says they are exceeded)
    extra = {"tuning": {"velocity_limits": False}} if name == "kinova5" else {}
    assert exp.controller == {**HIGH_DOF_CONTROLLER, **extra}
    assert exp.sim["duration"] == 20.0 and exp.sim["dt"] == 1e-3
    kinds = [u["kind"] for u in exp.uncertainty]
    assert kinds == ["random-inertial", "tip-payload", "joint-friction"]
    inertial, payload, friction = exp.uncertainty
    assert inertial["link_relative"] is True
    assert friction["relative_to"] == "inertia" and friction["spread"] > 0
    # the payload is 1-3 % of the follower arm's own mass
    for spec in set(exp.arms):
        ratio = payload["mass"] / load_arm_spec(spec).total_mass
        assert 0.009 <= ratio <= 0.03, (spec, ratio)


@pytest.mark.parametrize("name", NAMES)
def test_team_builds_and_followers_differ(name: str) -> None:
    exp = HIGH_DOF[name]
    team = build_team(exp)
    assert team.n_followers == FOLLOWERS[name]
    H = team.topology.H
    assert np.linalg.matrix_rank(H) == team.n_followers      # leader reaches everyone
    masses = [sum(i.mass for i in p.model.inertias) for p in team.plants]
    assert len(set(np.round(masses, 9))) == team.n_followers  # seeded, different plants


@pytest.mark.parametrize("name", NAMES)
def test_leader_path_inside_every_arm_limits(name: str) -> None:
    sim = build_simulator(HIGH_DOF[name], progress=False)
    team = sim.team
    ts = np.arange(0.0, HIGH_DOF[name].sim["duration"], 1.0 / PATH_RATE)
    s, v, _ = sim.trajectory.sample(ts)
    for arm in {team.leader, *team.followers}:
        lo, hi = arm.lower_limits, arm.upper_limits
        assert np.all(s >= lo - 1e-12) and np.all(s <= hi + 1e-12), arm.name
        assert np.all(np.abs(v) <= arm.velocity_limits + 1e-12), arm.name
    # every joint moves
    assert np.all(np.ptp(s, axis=0) > 0.1)


@pytest.mark.parametrize("name", NAMES)
def test_initial_offsets(name: str) -> None:
    sim = build_simulator(HIGH_DOF[name], progress=False)
    arm = sim.team.leader
    ql, vl, Q, V = sim.initial_state()
    d = np.abs(arm.difference(np.broadcast_to(ql, Q.shape), Q))
    offset = HIGH_DOF[name].initial["offset"]
    assert np.all(d <= offset + 1e-12)
    assert np.mean(d >= 0.5 * offset - 1e-12) > 0.9     # a few joints may clip at a limit
    np.testing.assert_array_equal(V, np.broadcast_to(vl, V.shape))   # the leader's velocity


def _short(name: str, duration: float):  # type: ignore[no-untyped-def]
    exp = HIGH_DOF[name].with_overrides([f"sim.duration={duration}"])
    return run_experiment(exp, progress=False)


def test_kinova_continuous_joints_end_to_end() -> None:
    res = _short("kinova5", 2.0)
    assert not res.diverged
    assert np.all(np.isfinite(res.e_p)) and np.all(np.isfinite(res.tau))
    team = build_team(HIGH_DOF["kinova5"])
    arm = team.leader
    assert arm.has_continuous_joints and arm.nq > arm.nv
    # (cos, sin) pairs stay on the unit circle along the whole run
    for idx_cos, idx_sin in _circle_pairs(arm):
        r = np.hypot(res.q[..., idx_cos], res.q[..., idx_sin])
        np.testing.assert_allclose(r, 1.0, atol=1e-9 + UNIT_CIRCLE_ATOL)
    norm = res.sync_error_norm()
    assert norm[-1] < 0.2 * norm[0]


def _circle_pairs(arm):  # type: ignore[no-untyped-def]
    model = arm.model
    pairs = []
    for j in range(1, model.njoints):
        if model.nqs[j] == 2 and model.nvs[j] == 1:
            pairs.append((model.idx_qs[j], model.idx_qs[j] + 1))
    assert pairs, "kinova should have continuous joints"
    return pairs


def test_mixed6_heterogeneous_end_to_end() -> None:
    team = build_team(HIGH_DOF["mixed6"])
    names = [a.name for a in team.followers]
    assert len(set(names)) == 3 and team.leader.name not in {"ur3", "ur10"}
    assert len({a.nv for a in (team.leader, *team.followers)}) == 1
    res = _short("mixed6", 1.0)
    assert not res.diverged and np.all(np.isfinite(res.e_p))
    norm = res.sync_error_norm()
    assert norm[-1] < 0.2 * norm[0]
