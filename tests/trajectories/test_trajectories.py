"""Invariants of the leader trajectories (mrms.trajectories)."""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from mrms.errors import ConfigError, DimensionError
from mrms.trajectories import (
    MultiSine,
    Sinusoid,
    Trajectory,
    ViaPoints,
    amplitude_budget,
    around_home,
    trajectory_from_dict,
)

# Named tolerances -----------------------------------------------------------
FD_STEP = 1e-6  # central finite-difference step [s]
FD_RTOL = 1e-6  # relative tolerance of a finite difference vs the analytic value
EXACT = 1e-12  # two evaluations of the same formula
KNOT_EPS = 1e-8  # distance from a knot for left/right limits [s]
KNOT_TOL = 1e-5  # allowed jump across a knot (jerk * 2 * KNOT_EPS is ~1e-7)
LIMIT_SLACK = 1e-12  # rounding slack for "inside the limits"
ALLOC_BUDGET = 4096  # bytes evaluate_into may hold at peak (one (1000,) array is 8000)
SEED = 20240607


def _paper_phase(m: int) -> np.ndarray:
    return np.where(np.arange(m) % 2 == 0, 0.0, -0.5 * np.pi)


def _make(name: str) -> Trajectory:
    rng = np.random.default_rng(SEED)
    if name == "paper":
        return Sinusoid.paper()
    if name == "paper_3pi":
        return Sinusoid.paper(3 * np.pi)
    if name == "sinusoid":
        m = 4
        return Sinusoid(rng.normal(size=m), rng.normal(size=m), rng.uniform(0.1, 5, m),
                        rng.uniform(-np.pi, np.pi, m))
    if name == "sinusoid_scalar":
        return Sinusoid(0.5, 0.3, 2.0, 0.1, dof=3)
    if name == "multisine":
        return MultiSine.random(rng.normal(size=3), 0.5, 6.0, n_terms=5, seed=SEED)
    if name == "multisine_shared_omegas":
        return MultiSine(0.0, rng.normal(size=(2, 3)), [0.5, 1.0, 2.5], 0.3)
    if name == "viapoints":
        times = np.cumsum(rng.uniform(0.3, 2.0, 6)) - 1.0
        return ViaPoints(times, rng.normal(size=(6, 3)))
    if name == "viapoints_two":
        return ViaPoints([0.0, 2.0], [[0.0, 1.0], [1.0, -1.0]])
    if name == "around_home":
        return around_home([0.0, 1.0, 0.5, -0.2], [-1.0, 0.9, -np.inf, -3.0],
                           [1.0, np.nan, np.inf, 3.0], [1.0, 0.1, np.nan, 2.0])
    raise AssertionError(name)


KINDS = ["paper", "paper_3pi", "sinusoid", "sinusoid_scalar", "multisine",
         "multisine_shared_omegas", "viapoints", "viapoints_two", "around_home"]


def _times(traj: Trajectory, n: int = 200, *, knots: bool = True) -> np.ndarray:
    """Random times; for via points they cover the range +-1 s and, if
    ``knots``, include the via-point times themselves."""
    rng = np.random.default_rng(SEED + 1)
    if isinstance(traj, ViaPoints):
        lo, hi = traj.times[0] - 1.0, traj.times[-1] + 1.0
        ts = rng.uniform(lo, hi, n)
        return np.concatenate([ts, traj.times]) if knots else ts
    return rng.uniform(-30.0, 30.0, n)


def _assert_close_scaled(actual: np.ndarray, desired: np.ndarray, rtol: float) -> None:
    scale = max(1.0, float(np.max(np.abs(desired))))
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * scale)


# Every kind ------------------------------------------------------------------
@pytest.mark.parametrize("name", KINDS)
def test_derivatives_match_finite_differences(name: str) -> None:
    # Away from via-point knots: there the jerk jumps (the path is C², not C³)
    # and the central difference of the velocity has an O(step * jerk) error.
    traj = _make(name)
    ts = _times(traj, knots=False)
    pos_p, vel_p, _ = traj.sample(ts + FD_STEP)
    pos_m, vel_m, _ = traj.sample(ts - FD_STEP)
    _, vel, acc = traj.sample(ts)
    _assert_close_scaled((pos_p - pos_m) / (2 * FD_STEP), vel, FD_RTOL)
    _assert_close_scaled((vel_p - vel_m) / (2 * FD_STEP), acc, FD_RTOL)


@pytest.mark.parametrize("name", KINDS)
def test_sample_equals_loop_and_evaluate_into_equals_evaluate(name: str) -> None:
    traj = _make(name)
    ts = _times(traj, 50)
    pos_s, vel_s, acc_s = traj.sample(ts)
    assert pos_s.shape == vel_s.shape == acc_s.shape == (ts.size, traj.dof)
    pos, vel, acc = (np.full(traj.dof, np.nan) for _ in range(3))
    buffers = (pos, vel, acc)
    for i, t in enumerate(ts):
        p, v, a = traj.evaluate(float(t))
        assert p.shape == v.shape == a.shape == (traj.dof,)
        assert traj.evaluate_into(float(t), pos, vel, acc) is None
        assert all(b is o for b, o in zip(buffers, (pos, vel, acc), strict=True))
        for into, direct, sampled in ((pos, p, pos_s[i]), (vel, v, vel_s[i]),
                                      (acc, a, acc_s[i])):
            np.testing.assert_array_equal(into, direct)
            np.testing.assert_allclose(direct, sampled, rtol=EXACT, atol=EXACT)


@pytest.mark.parametrize("name", KINDS)
def test_dict_round_trip_through_json(name: str) -> None:
    traj = _make(name)
    d = traj.to_dict()
    assert d["kind"] == traj.kind
    rebuilt = trajectory_from_dict(json.loads(json.dumps(d)))
    assert type(rebuilt) is type(traj)
    assert rebuilt.to_dict() == d
    ts = _times(traj, 50)
    for a, b in zip(traj.sample(ts), rebuilt.sample(ts), strict=True):
        np.testing.assert_array_equal(a, b)
    assert type(traj).from_dict(d).to_dict() == d


@pytest.mark.parametrize("name", ["paper", "multisine", "viapoints"])
def test_evaluate_into_allocates_no_arrays(name: str) -> None:
    # A wide trajectory, so any temporary (m,) array would exceed the budget.
    m = 1000
    rng = np.random.default_rng(SEED)
    traj: Trajectory
    if name == "paper":
        traj = Sinusoid.paper_like(np.ones(m), 0.2, 1.0)
    elif name == "multisine":
        traj = MultiSine.random(np.zeros(m), 0.3, 5.0, n_terms=3, seed=SEED)
    else:
        traj = ViaPoints([0.0, 1.0, 2.0, 3.0], rng.normal(size=(4, m)))
    pos, vel, acc = np.empty(m), np.empty(m), np.empty(m)
    traj.evaluate_into(0.5, pos, vel, acc)  # warm up caches
    times = np.linspace(-1.0, 4.0, 200).tolist()
    tracemalloc.start()
    try:
        base, _ = tracemalloc.get_traced_memory()
        for t in times:
            traj.evaluate_into(t, pos, vel, acc)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak - base < ALLOC_BUDGET


def test_trajectories_are_frozen_and_read_only() -> None:
    traj = Sinusoid.paper()
    with pytest.raises(dataclasses.FrozenInstanceError):
        traj.center = np.zeros(2)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        traj.center[0] = 3.0
    via = ViaPoints([0.0, 1.0], [[0.0], [1.0]])
    with pytest.raises(ValueError, match="read-only"):
        via.points[0, 0] = 3.0
    half = dataclasses.replace(traj, amplitude=0.1)  # type: ignore[arg-type]
    np.testing.assert_array_equal(half.amplitude, [0.1, 0.1])
    np.testing.assert_array_equal(half.phase, traj.phase)


def test_kind_names_are_unique() -> None:
    with pytest.raises(TypeError, match="kind 'sinusoid' is already used"):
        class Clash(Sinusoid):  # noqa: F841  (defining it is the test)
            kind = "sinusoid"


# The paper's leader (Section 5, Cases 1 and 4) -----------------------------
# (omega, printed velocity coefficient): q1_dot = c cos(w t), q2_dot = c sin(w t)
PAPER_CASES = [(0.5 * np.pi, 0.1 * np.pi), (0.1 * np.pi, 0.02 * np.pi),
               (3.0 * np.pi, 0.6 * np.pi)]


@pytest.mark.parametrize(("omega", "coefficient"), PAPER_CASES)
def test_paper_sinusoid_matches_printed_formulas(omega: float, coefficient: float) -> None:
    traj = Sinusoid.paper(omega)
    np.testing.assert_allclose(traj.phase, [0.0, -0.5 * np.pi])
    ts = np.linspace(0.0, 40.0, 4001)
    pos, vel, acc = traj.sample(ts)
    wt = omega * ts
    np.testing.assert_allclose(pos[:, 0], 1 + 0.2 * np.sin(wt), rtol=0, atol=EXACT)
    np.testing.assert_allclose(pos[:, 1], 1 - 0.2 * np.cos(wt), rtol=0, atol=EXACT)
    np.testing.assert_allclose(vel[:, 0], coefficient * np.cos(wt), rtol=0, atol=EXACT)
    np.testing.assert_allclose(vel[:, 1], coefficient * np.sin(wt), rtol=0, atol=EXACT)
    np.testing.assert_allclose(acc[:, 0], -0.2 * omega**2 * np.sin(wt), rtol=0, atol=1e-10)
    np.testing.assert_allclose(acc[:, 1], 0.2 * omega**2 * np.cos(wt), rtol=0, atol=1e-10)


def test_paper_default_is_cases_1_to_3() -> None:
    np.testing.assert_array_equal(Sinusoid.paper().omega, [0.5 * np.pi] * 2)


def test_paper_like_alternates_sin_and_minus_cos() -> None:
    traj = Sinusoid.paper_like([1.0, 2.0, 3.0, 4.0, 5.0], 0.3, 2.0)
    np.testing.assert_allclose(traj.phase, _paper_phase(5))
    ts = np.linspace(0.0, 5.0, 101)
    pos, _, _ = traj.sample(ts)
    for k in range(5):
        wave = np.sin(2.0 * ts) if k % 2 == 0 else -np.cos(2.0 * ts)
        np.testing.assert_allclose(pos[:, k], k + 1 + 0.3 * wave, atol=EXACT)
    first_two = Sinusoid.paper_like([1.0, 1.0], 0.2, 0.5 * np.pi)
    np.testing.assert_array_equal(first_two.sample(ts)[0], Sinusoid.paper().sample(ts)[0])


def test_sinusoid_scalars_broadcast() -> None:
    traj = Sinusoid(1.0, 0.2, 3.0, dof=3)
    assert traj.dof == 3
    np.testing.assert_array_equal(traj.phase, np.zeros(3))
    assert Sinusoid(1.0, 0.2, 3.0).dof == 1
    assert Sinusoid(1.0, [0.1, 0.2], 3.0).dof == 2


# Multi-sine ---------------------------------------------------------------
def test_multisine_random_is_seeded_and_bounded() -> None:
    a = MultiSine.random([0.0, 1.0], [0.2, 0.4], 3.0, n_terms=6, seed=7)
    b = MultiSine.random([0.0, 1.0], [0.2, 0.4], 3.0, n_terms=6, seed=7)
    c = MultiSine.random([0.0, 1.0], [0.2, 0.4], 3.0, n_terms=6, seed=8)
    assert a.to_dict() == b.to_dict() != c.to_dict()
    assert a.n_terms == 6 and a.dof == 2
    assert np.all((a.omegas > 0) & (a.omegas <= 3.0))
    pos, vel, _ = a.sample(np.linspace(0.0, 200.0, 20001))
    assert np.all(np.abs(pos - a.center) <= np.array([0.2, 0.4]) + LIMIT_SLACK)
    assert np.all(np.abs(vel) <= np.array([0.2, 0.4]) * 3.0 + LIMIT_SLACK)


def test_multisine_with_one_term_is_a_sinusoid() -> None:
    ms = MultiSine([1.0, 2.0], [[0.3], [0.4]], [1.5], [[0.1], [0.2]])
    sn = Sinusoid([1.0, 2.0], [0.3, 0.4], 1.5, [0.1, 0.2])
    ts = np.linspace(-3.0, 3.0, 61)
    for a, b in zip(ms.sample(ts), sn.sample(ts), strict=True):
        np.testing.assert_allclose(a, b, atol=EXACT)


# Via points -----------------------------------------------------------------
def test_viapoints_passes_through_points_and_rests_at_the_ends() -> None:
    traj = _make("viapoints")
    assert isinstance(traj, ViaPoints)
    for t, p in zip(traj.times, traj.points, strict=True):
        np.testing.assert_allclose(traj.evaluate(float(t))[0], p, atol=EXACT)
    np.testing.assert_allclose(traj.sample(traj.times)[0], traj.points, atol=EXACT)
    for t in (traj.times[0], traj.times[-1]):
        _, vel, acc = traj.evaluate(float(t))
        np.testing.assert_array_equal(vel, 0.0)
        np.testing.assert_array_equal(acc, 0.0)
    # Just inside the ends the motion starts/stops smoothly.
    for t in (traj.times[0] + KNOT_EPS, traj.times[-1] - KNOT_EPS):
        _, vel, acc = traj.evaluate(float(t))
        assert np.max(np.abs(vel)) < KNOT_TOL and np.max(np.abs(acc)) < KNOT_TOL


def test_viapoints_holds_outside_the_time_range() -> None:
    traj = _make("viapoints")
    assert isinstance(traj, ViaPoints)
    outside = np.array([traj.times[0] - 5.0, traj.times[0] - 1e-3,
                        traj.times[-1] + 1e-3, traj.times[-1] + 50.0])
    pos, vel, acc = traj.sample(outside)
    np.testing.assert_array_equal(pos, traj.points[[0, 0, -1, -1]])
    np.testing.assert_array_equal(vel, 0.0)
    np.testing.assert_array_equal(acc, 0.0)


def test_viapoints_is_c2_at_the_knots() -> None:
    traj = _make("viapoints")
    assert isinstance(traj, ViaPoints)
    for t in traj.times:
        left = traj.evaluate(float(t) - KNOT_EPS)
        right = traj.evaluate(float(t) + KNOT_EPS)
        for lv, rv in zip(left, right, strict=True):
            np.testing.assert_allclose(lv, rv, rtol=0, atol=KNOT_TOL)


def test_viapoints_interior_velocities_come_from_the_clamped_cubic_spline() -> None:
    traj = _make("viapoints")
    assert isinstance(traj, ViaPoints)
    spline = CubicSpline(traj.times, traj.points, axis=0, bc_type="clamped")
    inner = traj.times[1:-1]
    _, vel, acc = traj.sample(inner)
    np.testing.assert_allclose(vel, spline(inner, 1), atol=1e-10)
    np.testing.assert_allclose(acc, spline(inner, 2), atol=1e-9)


def test_two_viapoints_are_the_minimum_jerk_quintic() -> None:
    traj = ViaPoints([1.0, 3.0], [[0.0, 2.0], [1.0, -1.0]])
    ts = np.linspace(1.0, 3.0, 41)
    x = (ts - 1.0) / 2.0
    shape = 10 * x**3 - 15 * x**4 + 6 * x**5
    expected = np.array([0.0, 2.0]) + np.outer(shape, [1.0, -3.0])
    np.testing.assert_allclose(traj.sample(ts)[0], expected, atol=EXACT)


# around_home ---------------------------------------------------------------
@st.composite
def _limit_boxes(draw: st.DrawFn) -> dict[str, Any]:
    m = draw(st.integers(1, 6))
    floats = st.floats
    lower, upper, center, vlim = [], [], [], []
    for _ in range(m):
        lo = draw(floats(-5.0, 5.0))
        width = draw(floats(0.01, 10.0))
        frac = draw(floats(0.05, 0.95))
        center.append(lo + frac * width)
        lower.append(draw(st.sampled_from([lo, lo, -np.inf, np.nan])))
        upper.append(draw(st.sampled_from([lo + width, lo + width, np.inf, np.nan])))
        vlim.append(draw(st.one_of(floats(0.01, 10.0), st.sampled_from([np.inf, np.nan]))))
    amplitude = draw(st.one_of(floats(0.0, 2.0), st.lists(floats(0.0, 2.0), min_size=m,
                                                             max_size=m)))
    return {"center": center, "lower": lower, "upper": upper, "velocity_limit": vlim,
            "omega": draw(floats(0.05, 20.0)), "amplitude": amplitude,
            "margin": draw(floats(0.1, 1.0)), "pattern": draw(st.sampled_from(["paper", "sin"]))}


# Where c + (u - c) rounds one ulp past u (joint 0) and c - (c - l) one ulp
# below l (joint 1): with margin = 1 the extremes must still be inside.
_ROUNDING_EDGE = {"center": [-2.75484499435612, 4.010363500995631],
                  "lower": [-np.inf, -1.0444272689512402],
                  "upper": [1.7192522034355973, np.inf],
                  "velocity_limit": [np.inf, np.inf], "omega": 1.0, "amplitude": 6.0,
                  "margin": 1.0, "pattern": "sin"}


@settings(max_examples=80, deadline=None, derandomize=True)
@given(_limit_boxes())
@example(_ROUNDING_EDGE)
@example({"center": [0.5], "lower": [0.0], "upper": [1.0], "velocity_limit": [np.inf],
          "omega": 1.0, "amplitude": 2.0, "margin": 1.0, "pattern": "paper"})
def test_around_home_stays_inside_position_and_velocity_limits(box: dict[str, Any]) -> None:
    traj = around_home(**box)
    c = np.asarray(box["center"])
    lo, up, vlim = (np.where(np.isnan(x), fill, x) for x, fill in (
        (np.asarray(box["lower"]), -np.inf), (np.asarray(box["upper"]), np.inf),
        (np.asarray(box["velocity_limit"]), np.inf)))
    margin, omega = box["margin"], box["omega"]
    # Independent computation of the documented amplitude.
    expected = np.minimum.reduce([np.broadcast_to(box["amplitude"], c.shape),
                                  margin * (up - c), margin * (c - lo),
                                  margin * vlim / omega])
    np.testing.assert_allclose(traj.amplitude, expected, rtol=1e-12)
    np.testing.assert_array_equal(traj.center, c)
    period = 2 * np.pi / omega
    ts = np.linspace(0.0, 50 * period, 20001)
    pos, vel, _ = traj.sample(ts)
    # The contract is the closed box, exactly: no rounding slack on positions.
    assert np.all(pos >= lo) and np.all(pos <= up)
    assert np.all(np.abs(vel) <= margin * vlim * (1 + 1e-12) + LIMIT_SLACK)
    # The analytic extremes c +- a: inside [lo, up] exactly, and with a gap of
    # (1 - margin) times the distance to each finite limit.
    a = traj.amplitude
    assert np.all(c + a <= up) and np.all(c - a >= lo)
    gap = (1.0 - margin) * np.minimum(up - c, c - lo)
    finite = np.isfinite(gap)
    assert np.all((np.minimum(up - c - a, c - a - lo) >= gap * (1 - 1e-12) - LIMIT_SLACK)[finite])


def test_around_home_pattern_and_defaults() -> None:
    wide = [-10.0, -10.0, -10.0]
    traj = around_home([0.0, 1.0, 2.0], wide, [10.0] * 3, [np.inf] * 3)
    np.testing.assert_array_equal(traj.amplitude, [0.2] * 3)
    np.testing.assert_array_equal(traj.omega, [0.5 * np.pi] * 3)
    np.testing.assert_allclose(traj.phase, _paper_phase(3))
    same_as_paper = around_home([1.0, 1.0], -np.inf, np.inf, np.inf)
    ts = np.linspace(0.0, 10.0, 11)
    np.testing.assert_array_equal(same_as_paper.sample(ts)[0], Sinusoid.paper().sample(ts)[0])
    in_phase = around_home([0.0, 1.0], -5.0, 5.0, 10.0, pattern="sin", amplitude=[0.1, 0.3])
    np.testing.assert_array_equal(in_phase.phase, [0.0, 0.0])
    np.testing.assert_array_equal(in_phase.amplitude, [0.1, 0.3])


def test_amplitude_budget_reports_and_logs_clipping(caplog: pytest.LogCaptureFixture) -> None:
    args = ([0.0, 0.95, 0.0, 0.0], [-1.0, -1.0, -0.1, -1.0], [1.0, 1.0, 1.0, 1.0],
            [10.0, 10.0, 10.0, 0.1])
    names = ["base", "shoulder", "elbow", "wrist"]
    budget = amplitude_budget(*args, joint_names=names)
    assert budget.clipped == (1, 2, 3)
    assert budget.binding == ("requested", "upper", "lower", "velocity")
    np.testing.assert_allclose(budget.amplitude,
                               [0.2, 0.8 * 0.05, 0.8 * 0.1, 0.8 * 0.1 / (0.5 * np.pi)])
    assert budget.describe()[0].startswith("joint[1] ('shoulder'): 0.2 -> 0.04")
    with caplog.at_level(logging.DEBUG, logger="mrms.trajectories.limits"):
        traj = around_home(*args, joint_names=names)
    np.testing.assert_array_equal(traj.amplitude, budget.amplitude)
    messages = [r.getMessage() for r in caplog.records if r.levelno == logging.DEBUG]
    assert len(messages) == 3
    assert "joint[3] ('wrist')" in messages[2] and "velocity limit" in messages[2]
    assert amplitude_budget([0.0], -1.0, 1.0, 1.0).clipped == ()


# Error messages --------------------------------------------------------------
def _sin(**kw: Any) -> Callable[[], object]:
    args: dict[str, Any] = {"center": [1.0, 1.0], "amplitude": 0.2, "omega": 1.0, "phase": 0.0}
    args.update(kw)
    return lambda: Sinusoid(**args)


def _ms(**kw: Any) -> Callable[[], object]:
    args: dict[str, Any] = {"center": [0.0, 0.0], "amplitudes": np.ones((2, 3)),
                            "omegas": [1.0, 2.0, 3.0]}
    args.update(kw)
    return lambda: MultiSine(**args)


def _msr(**kw: Any) -> Callable[[], object]:
    args: dict[str, Any] = {"center": [0.0, 0.0], "amplitude_bound": 0.2, "omega_max": 2.0,
                            "n_terms": 3}
    args.update(kw)
    return lambda: MultiSine.random(**args)


def _vp(**kw: Any) -> Callable[[], object]:
    args: dict[str, Any] = {"times": [0.0, 1.0, 2.0], "points": np.zeros((3, 2))}
    args.update(kw)
    return lambda: ViaPoints(**args)


def _home(**kw: Any) -> Callable[[], object]:
    args: dict[str, Any] = {"center": [0.0, 0.0], "lower": [-1.0, -1.0], "upper": [1.0, 1.0],
            "velocity_limit": [1.0, 1.0]}
    args.update(kw)
    return lambda: around_home(**args)


def _into(pos: int = 2, vel: int = 2, acc: int = 2) -> Callable[[], object]:
    return lambda: Sinusoid.paper().evaluate_into(0.0, np.empty(pos), np.empty(vel),
                                                  np.empty(acc))


ERROR_CASES: list[tuple[str, Callable[[], object], type[Exception], str]] = [
    # Sinusoid
    ("sin-nonnumeric", _sin(center="abc"), ConfigError,
     r"\.center must be a number or an array of numbers"),
    ("sin-nonnumeric-list", _sin(amplitude=["a", "b"]), ConfigError,
     r"\.amplitude must be a number or an array of numbers"),
    ("sin-2d", _sin(center=np.ones((2, 2))), DimensionError,
     r"Sinusoid\.center must be a number or a 1-D array of shape \(m,\), got shape \(2, 2\)"),
    ("sin-shape", _sin(amplitude=[0.1, 0.2, 0.3]), DimensionError,
     r"\.amplitude must be a number or an array of shape \(2,\), got shape \(3,\)"),
    ("sin-dof-shape", _sin(dof=3), DimensionError,
     r"\.center must be a number or an array of shape \(3,\), got shape \(2,\)"),
    ("sin-empty", _sin(center=[], amplitude=[]), DimensionError,
     r"Sinusoid: the array arguments must have shape \(m,\) with m >= 1 joints"),
    ("sin-dof-zero", _sin(dof=0), ConfigError, r"\.dof must be an integer >= 1, got 0"),
    ("sin-dof-float", _sin(dof=2.0), ConfigError, r"\.dof must be an integer >= 1"),
    ("sin-nan", _sin(center=[1.0, np.nan]), ConfigError,
     r"\.center must be finite numbers, got [\w.]*center\[1\] = nan"),
    ("sin-omega-neg", _sin(omega=[-1.0, 1.0]), ConfigError,
     r"\.omega must be finite numbers > 0, got [\w.]*omega\[0\] = -1.0"),
    ("sin-omega-zero", lambda: Sinusoid.paper(0.0), ConfigError,
     r"\.omega must be finite numbers > 0"),
    ("sin-omega-inf", _sin(omega=np.inf), ConfigError, r"\.omega must be finite numbers > 0"),
    ("sin-phase-inf", _sin(phase=np.inf), ConfigError, r"\.phase must be finite numbers"),
    ("paper-like-shape", lambda: Sinusoid.paper_like([1.0, 1.0], [0.1, 0.2, 0.3]),
     DimensionError, r"\.amplitude must be a number or an array of shape \(2,\)"),
    # MultiSine
    ("ms-amp-1d", _ms(amplitudes=[1.0, 2.0]), DimensionError,
     r"MultiSine\.amplitudes must have shape \(m, K\).*got shape \(2,\)"),
    ("ms-amp-empty", _ms(amplitudes=np.ones((2, 0)), omegas=[]), DimensionError,
     r"\.amplitudes must have shape \(m, K\) with m >= 1 joints and K >= 1 terms"),
    ("ms-amp-nan", _ms(amplitudes=[[1.0, np.nan, 1.0], [1.0, 1.0, 1.0]]), ConfigError,
     r"\.amplitudes must be finite numbers, got [\w.]*amplitudes\[0, 1\] = nan"),
    ("ms-omegas-shape", _ms(omegas=[1.0, 2.0]), DimensionError,
     r"\.omegas must have shape \(3,\) or \(2, 3\) to match the amplitudes, got shape \(2,\)"),
    ("ms-omegas-neg", _ms(omegas=[1.0, 0.0, 3.0]), ConfigError,
     r"\.omegas must be finite numbers > 0.*omegas\[0, 1\] = 0.0"),
    ("ms-phases-shape", _ms(phases=[0.0, 1.0]), DimensionError,
     r"\.phases must be a number or an array of shape \(2, 3\), got shape \(2,\)"),
    ("ms-center-shape", _ms(center=[0.0, 0.0, 0.0]), DimensionError,
     r"\.center must be a number or an array of shape \(2,\), got shape \(3,\)"),
    ("msr-terms", _msr(n_terms=0), ConfigError, r"\.n_terms must be an integer >= 1, got 0"),
    ("msr-omega", _msr(omega_max=-1.0), ConfigError, r"\.omega_max must be a finite number > 0"),
    ("msr-bound", _msr(amplitude_bound=[0.1, -0.1]), ConfigError,
     r"\.amplitude_bound must be finite numbers >= 0.*amplitude_bound\[1\] = -0.1"),
    ("msr-center", _msr(center=1.0), DimensionError,
     r"MultiSine.random\.center must have shape \(m,\)"),
    # ViaPoints
    ("vp-one-point", _vp(times=[0.0], points=[[0.0, 0.0]]), DimensionError,
     r"\.times must have shape \(K,\) with K >= 2 via points, got shape \(1,\)"),
    ("vp-points-shape", _vp(points=np.zeros((2, 2))), DimensionError,
     r"\.points must have shape \(3, m\).*got shape \(2, 2\)"),
    ("vp-points-1d", _vp(points=[0.0, 1.0, 2.0]), DimensionError,
     r"\.points must have shape \(3, m\)"),
    ("vp-not-increasing", _vp(times=[0.0, 1.0, 1.0]), ConfigError,
     r"\.times must be strictly increasing, got ViaPoints\.times\[1\] = 1.0 >= "
     r"ViaPoints\.times\[2\] = 1.0"),
    ("vp-times-nan", _vp(times=[0.0, np.nan, 2.0]), ConfigError,
     r"\.times must be finite numbers, got [\w.]*times\[1\] = nan"),
    ("vp-points-inf", _vp(points=[[0.0, 0.0], [0.0, np.inf], [0.0, 0.0]]), ConfigError,
     r"\.points must be finite numbers, got [\w.]*points\[1, 1\] = inf"),
    # Evaluation
    ("eval-nan", lambda: Sinusoid.paper().evaluate(float("nan")), ConfigError,
     r"Sinusoid: time t must be a finite number, got nan"),
    ("eval-str", lambda: ViaPoints([0, 1], [[0], [1]]).evaluate("x"),  # type: ignore[arg-type]
     ConfigError, r"ViaPoints: time t must be a finite number, got 'x'"),
    ("eval-ms-inf", lambda: _make("multisine").evaluate(np.inf), ConfigError,
     r"MultiSine: time t must be a finite number"),
    ("into-shape", _into(vel=3), DimensionError,
     r"Sinusoid.evaluate_into: vel must have shape \(2,\), got \(3,\)"),
    ("sample-2d", lambda: Sinusoid.paper().sample(np.zeros((2, 2))), DimensionError,
     r"\.ts must be a 1-D array of times, shape \(T,\), got shape \(2, 2\)"),
    ("sample-inf", lambda: _make("viapoints").sample([0.0, np.inf]), ConfigError,
     r"\.ts must be finite numbers, got [\w.]*ts\[1\] = inf"),
    # Dictionaries
    ("dict-kind", lambda: trajectory_from_dict({"kind": "spline"}), ConfigError,
     r"trajectory\.kind must be one of \['around-home', 'multisine', 'paper', "
     r"'sinusoid', 'viapoints'\], got 'spline'"),
    ("dict-no-kind", lambda: trajectory_from_dict({"center": 1.0}), ConfigError,
     r"missing key 'kind'; valid kinds: \['around-home', 'multisine', 'paper', "
     r"'sinusoid', 'viapoints'\]"),
    ("dict-unknown-key", lambda: trajectory_from_dict({**Sinusoid.paper().to_dict(), "f": 1}),
     ConfigError, r"trajectory: unknown key 'f' for kind 'sinusoid'; valid keys: \['kind', "
                  r"'center'"),
    ("dict-missing-key", lambda: trajectory_from_dict({"kind": "viapoints", "times": [0, 1]}),
     ConfigError, r"trajectory: missing key 'points' for kind 'viapoints'"),
    ("dict-not-mapping", lambda: trajectory_from_dict([1, 2]),  # type: ignore[arg-type]
     ConfigError, r"trajectory must be a table with a 'kind' key, got list"),
    ("dict-wrong-class", lambda: Sinusoid.from_dict(_make("viapoints").to_dict()), ConfigError,
     r"Sinusoid\.kind must be 'sinusoid', got 'viapoints'"),
    ("dict-bad-value", lambda: trajectory_from_dict({**Sinusoid.paper().to_dict(),
                                                     "omega": -1.0}),
     ConfigError, r"\.omega must be finite numbers > 0"),
    # around_home
    ("home-outside", _home(center=[0.0, 1.5], joint_names=["shoulder", "elbow"]), ConfigError,
     r"around_home: joint\[1\] \('elbow'\) centre 1.5 is not strictly inside its limits "
     r"\[lower=-1.0, upper=1.0\]"),
    ("home-at-limit", _home(center=[-1.0, 0.0]), ConfigError,
     r"joint\[0\] centre -1.0 is not strictly inside its limits \[lower=-1.0, upper=1.0\]"),
    ("home-outside-one-sided", _home(center=[0.0, -2.0], upper=[1.0, np.inf]), ConfigError,
     r"joint\[1\] centre -2.0 is not strictly inside its limits \[lower=-1.0, upper=inf\]"),
    ("home-lower-above-upper", _home(lower=[-1.0, 2.0]), ConfigError,
     r"joint\[1\] has lower > upper: \[lower=2.0, upper=1.0\]"),
    ("home-zero-speed", _home(velocity_limit=[1.0, 0.0], joint_names=["a", "b"]), ConfigError,
     r"joint\[1\] \('b'\) admits amplitude ~0.*velocity_limit=0.0"),
    ("home-tiny-room", _home(upper=[1.0, 1e-12]), ConfigError,
     r"joint\[1\] admits amplitude ~0.*limits \[lower=-1.0, upper=1e-12\]"),
    ("home-neg-speed", _home(velocity_limit=[1.0, -1.0]), ConfigError,
     r"\.velocity_limit must be >= 0 \(inf or NaN for unbounded\), got "
     r"around_home\.velocity_limit\[1\] = -1.0"),
    ("home-margin-zero", _home(margin=0.0), ConfigError,
     r"\.margin must be a finite number in \(0, 1\], got 0.0"),
    ("home-margin-big", _home(margin=1.5), ConfigError,
     r"\.margin must be a finite number in \(0, 1\], got 1.5"),
    ("home-omega", _home(omega=0.0), ConfigError, r"\.omega must be finite numbers > 0"),
    ("home-amplitude", _home(amplitude=[0.1, -0.1]), ConfigError,
     r"\.amplitude must be finite numbers >= 0.*amplitude\[1\] = -0.1"),
    ("home-pattern", _home(pattern="cos"), ConfigError,
     r"pattern must be one of \['paper', 'sin'\], got 'cos'"),
    ("home-names", _home(joint_names=["a"]), DimensionError,
     r"\.joint_names must have 2 entries \(one per joint of the centre\), got 1"),
    ("home-lower-shape", _home(lower=[-1.0, -1.0, -1.0]), DimensionError,
     r"\.lower must be a number or an array of shape \(2,\), got shape \(3,\)"),
    ("home-center-2d", _home(center=[[0.0, 0.0]]), DimensionError,
     r"around_home\.center must have shape \(m,\) with m >= 1, got shape \(1, 2\)"),
    ("home-center-nan", _home(center=[0.0, np.nan]), ConfigError,
     r"\.center must be finite numbers, got [\w.]*center\[1\] = nan"),
]


@pytest.mark.parametrize(("make", "error", "match"), [c[1:] for c in ERROR_CASES],
                         ids=[c[0] for c in ERROR_CASES])
def test_error_messages(make: Callable[[], object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        make()


def test_errors_are_value_errors() -> None:
    with pytest.raises(ValueError, match="must be finite"):
        Sinusoid(math.nan, 0.1, 1.0)
