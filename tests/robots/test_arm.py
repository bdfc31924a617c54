"""``Arm``'s batched configuration maps agree with Pinocchio's Lie-group ops.

``Arm.difference`` / ``Arm.integrate`` are vectorised re-implementations of
``pinocchio.difference`` / ``pinocchio.integrate`` for arms made of
revolute, prismatic and continuous joints; Pinocchio is the independent
reference, applied one row at a time.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mrms.robots import load_arm
from tests._tolerances import LIE_ATOL, MASS_ATOL, SEED

N_BATCH = 64
COORD_BOX = 3.0 * math.pi  # [rad] coordinates beyond one turn exercise wrapping
STEP_SCALE = 4.0  # [rad] tangent steps larger than pi exercise wrapping too


@pytest.fixture(scope="module", params=["kinova", "panda"])
def arm(request: pytest.FixtureRequest):
    return load_arm(request.param)


def _batch(arm, rng: np.random.Generator, n: int = N_BATCH) -> np.ndarray:
    return arm.from_coordinates(rng.uniform(-COORD_BOX, COORD_BOX, size=(n, arm.nv)))


def _pin_rows(fn, model, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([fn(model, x, y) for x, y in zip(a, b, strict=True)])


def test_kinova_has_continuous_joints_and_panda_none() -> None:
    kinova, panda = load_arm("kinova"), load_arm("panda")
    assert [j.kind for j in kinova.joints].count("continuous") == 3
    assert kinova.has_continuous_joints and not panda.has_continuous_joints


def test_from_coordinates_gives_normalized_configurations(arm) -> None:
    rng = np.random.default_rng(SEED)
    q = _batch(arm, rng)
    assert q.shape == (N_BATCH, arm.nq)
    assert all(pin.isNormalized(arm.model, row) for row in q)


def test_coordinates_round_trip(arm) -> None:
    rng = np.random.default_rng(SEED + 1)
    s = rng.uniform(-COORD_BOX, COORD_BOX, size=(N_BATCH, arm.nv))
    s_back = arm.to_coordinates(arm.from_coordinates(s))
    assert s_back.shape == s.shape
    # Same angle: the difference is a whole number of turns, and zero for
    # non-continuous joints.
    turns = (s_back - s) / (2 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=LIE_ATOL)
    for j in arm.joints:
        if j.kind != "continuous":
            np.testing.assert_array_equal(s_back[:, j.idx_v], s[:, j.idx_v])
        else:
            assert np.all(np.abs(s_back[:, j.idx_v]) <= math.pi)
    # q -> s -> q is exact up to rounding.
    q = arm.from_coordinates(s)
    np.testing.assert_allclose(arm.from_coordinates(arm.to_coordinates(q)), q, atol=LIE_ATOL)


def test_difference_matches_pinocchio(arm) -> None:
    rng = np.random.default_rng(SEED + 2)
    q0, q1 = _batch(arm, rng), _batch(arm, rng)
    d = arm.difference(q0, q1)
    assert d.shape == (N_BATCH, arm.nv)
    np.testing.assert_allclose(d, _pin_rows(pin.difference, arm.model, q0, q1), atol=LIE_ATOL)
    # Zero on the diagonal, antisymmetric.
    np.testing.assert_allclose(arm.difference(q0, q0), 0.0, atol=LIE_ATOL)
    np.testing.assert_allclose(arm.difference(q1, q0), -d, atol=LIE_ATOL)


def test_integrate_matches_pinocchio(arm) -> None:
    rng = np.random.default_rng(SEED + 3)
    q = _batch(arm, rng)
    v = rng.normal(0.0, STEP_SCALE, size=(N_BATCH, arm.nv))
    out = arm.integrate(q, v)
    assert out.shape == (N_BATCH, arm.nq)
    np.testing.assert_allclose(out, _pin_rows(pin.integrate, arm.model, q, v), atol=LIE_ATOL)


def test_integrate_then_difference_recovers_small_steps(arm) -> None:
    rng = np.random.default_rng(SEED + 4)
    q = _batch(arm, rng)
    v = rng.uniform(-0.9 * math.pi, 0.9 * math.pi, size=(N_BATCH, arm.nv))
    np.testing.assert_allclose(arm.difference(q, arm.integrate(q, v)), v, atol=LIE_ATOL)


def test_integrate_out_may_alias_q(arm) -> None:
    rng = np.random.default_rng(SEED + 5)
    q = _batch(arm, rng)
    v = rng.normal(0.0, STEP_SCALE, size=(N_BATCH, arm.nv))
    expected = arm.integrate(q, v)
    buf = q.copy()
    result = arm.integrate(buf, v, out=buf)
    assert result is buf
    np.testing.assert_array_equal(buf, expected)
    other = np.empty_like(q)
    assert arm.integrate(q, v, out=other) is other
    np.testing.assert_array_equal(other, expected)
    diff_out = np.empty((N_BATCH, arm.nv))
    assert arm.difference(q, expected, out=diff_out) is diff_out


def test_single_vectors_and_broadcasting(arm) -> None:
    rng = np.random.default_rng(SEED + 6)
    q0, q1 = _batch(arm, rng, 5), _batch(arm, rng, 5)
    v = rng.normal(0.0, 1.0, size=(5, arm.nv))
    # Unbatched calls give Pinocchio's shapes.
    assert arm.difference(q0[0], q1[0]).shape == (arm.nv,)
    assert arm.integrate(q0[0], v[0]).shape == (arm.nq,)
    assert arm.to_coordinates(q0[0]).shape == (arm.nv,)
    assert arm.from_coordinates(v[0]).shape == (arm.nq,)
    # One reference configuration against a batch, both ways round.
    np.testing.assert_allclose(
        arm.difference(q0[0], q1), _pin_rows(pin.difference, arm.model, [q0[0]] * 5, q1),
        atol=LIE_ATOL,
    )
    np.testing.assert_allclose(
        arm.integrate(q0[0], v), _pin_rows(pin.integrate, arm.model, [q0[0]] * 5, v),
        atol=LIE_ATOL,
    )
    # Plain lists are accepted like arrays.
    np.testing.assert_allclose(
        arm.difference(list(q0[0]), list(q1[0])), pin.difference(arm.model, q0[0], q1[0]),
        atol=LIE_ATOL,
    )
    np.testing.assert_allclose(
        arm.integrate(list(q0[0]), list(v[0])), pin.integrate(arm.model, q0[0], v[0]),
        atol=LIE_ATOL,
    )


def test_limits_and_properties(arm) -> None:
    assert arm.lower_limits.shape == arm.upper_limits.shape == (arm.nv,)
    assert np.all(arm.lower_limits < arm.upper_limits)
    assert np.all(arm.velocity_limits > 0) and np.all(arm.effort_limits > 0)
    for j in arm.joints:
        if j.kind == "continuous":
            assert j.lower == -math.inf and j.upper == math.inf
        else:
            assert j.lower == arm.model.lowerPositionLimit[j.idx_q]
            assert j.upper == arm.model.upperPositionLimit[j.idx_q]
    assert arm.total_mass == pytest.approx(sum(i.mass for i in arm.model.inertias), abs=MASS_ATOL)
    assert repr(arm) == f"Arm(name={arm.name!r}, nq={arm.nq}, nv={arm.nv}, source={arm.source!r})"


def test_geometry_kind_is_checked() -> None:
    arm = load_arm("paper-2link")
    with pytest.raises(ValueError, match="kind must be 'visual' or 'collision', got 'mesh'"):
        arm.geometry("mesh")
