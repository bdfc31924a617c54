"""The paper's 2-link arm URDF reproduces the paper's closed-form dynamics.

Two independent computations must agree: Pinocchio's CRBA / RNEA on
``robots/paper_2link.urdf`` against the closed form of the paper's Section 5
(M0 with its (2,1) typo corrected, C0, G0, g = 9.8).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

URDF_PATH = Path(__file__).resolve().parents[2] / "robots" / "paper_2link.urdf"

# Paper constants (Section 5).
J, M1, M2, M3, M4, G = 13.33, 8.98, 8.75, 15.0, 8.75, 9.8

# Named tolerances.
REL_TOL = 1e-10  # relative to the norm of the closed-form value
# Norm floor [N m] for values that are (close to) zero, e.g. C0 dq near sin q2 = 0:
# nle - g cancels |G| ~ 200 N m, so its round-off is ~1e-14 N m absolute; below
# 1 mN m the comparison becomes absolute at REL_TOL * ABS_FLOOR = 1e-13 N m.
ABS_FLOOR = 1e-3
N_SAMPLES = 2000
SEED = 20240521


def closed_form_m(q: np.ndarray) -> np.ndarray:
    """Paper's M0(q), (2,1) entry corrected to m1 + m2 cos q2."""
    c2 = np.cos(q[1])
    return np.array([[J + M1 + 2 * M2 * c2, M1 + M2 * c2], [M1 + M2 * c2, M1]])


def closed_form_m_as_printed(q: np.ndarray) -> np.ndarray:
    """Paper's M0(q) as printed: (2,1) entry reads m1 + q02 cos q2 (q02 = q2)."""
    c2 = np.cos(q[1])
    return np.array([[J + M1 + 2 * M2 * c2, M1 + M2 * c2], [M1 + q[1] * c2, M1]])


def closed_form_c(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Paper's C0(q, dq)."""
    s2 = np.sin(q[1])
    return np.array([[-M2 * dq[1] * s2, -M2 * (dq[0] + dq[1]) * s2], [M2 * dq[0] * s2, 0.0]])


def closed_form_g(q: np.ndarray) -> np.ndarray:
    """Paper's G0(q)."""
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([M3 * G * c1 + M4 * G * c12, M4 * G * c12])


def rel_err(actual: np.ndarray, expected: np.ndarray) -> float:
    """Error relative to the expected value's norm, with a tiny absolute floor."""
    return float(np.linalg.norm(actual - expected) / max(np.linalg.norm(expected), ABS_FLOOR))


@pytest.fixture(scope="module")
def model() -> pin.Model:
    m = pin.buildModelFromUrdf(str(URDF_PATH))
    m.gravity.linear = np.array([0.0, 0.0, -G])
    return m


def _states(n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(SEED)
    return rng.uniform(-np.pi, np.pi, size=(n, 2)), rng.uniform(-5.0, 5.0, size=(n, 2))


def test_structure(model: pin.Model) -> None:
    assert model.nq == 2 and model.nv == 2
    assert [model.names[i] for i in range(1, model.njoints)] == ["joint1", "joint2"]
    for frame in ("base_link", "link1", "link2", "tool0"):
        assert model.existFrame(frame), frame
    np.testing.assert_allclose(model.lowerPositionLimit, [-np.pi, -np.pi])
    np.testing.assert_allclose(model.upperPositionLimit, [np.pi, np.pi])
    np.testing.assert_allclose(model.velocityLimit, [10.0, 10.0])
    np.testing.assert_allclose(model.effortLimit, [2000.0, 2000.0])


def test_matches_closed_form(model: pin.Model) -> None:
    data = model.createData()
    qs, dqs = _states(N_SAMPLES)
    worst = {"M": 0.0, "Cdq": 0.0, "G": 0.0}
    for q, dq in zip(qs, dqs, strict=True):
        m = pin.crba(model, data, q).copy()
        m = np.triu(m) + np.triu(m, 1).T
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        cdq = pin.nonLinearEffects(model, data, q, dq).copy() - g
        worst["M"] = max(worst["M"], rel_err(m, closed_form_m(q)))
        worst["Cdq"] = max(worst["Cdq"], rel_err(cdq, closed_form_c(q, dq) @ dq))
        worst["G"] = max(worst["G"], rel_err(g, closed_form_g(q)))
    assert max(worst.values()) < REL_TOL, worst


def test_rnea_equals_closed_form_inverse_dynamics(model: pin.Model) -> None:
    data = model.createData()
    rng = np.random.default_rng(SEED + 1)
    qs, dqs = _states(200)
    for q, dq in zip(qs, dqs, strict=True):
        ddq = rng.uniform(-10.0, 10.0, size=2)
        expected = closed_form_m(q) @ ddq + closed_form_c(q, dq) @ dq + closed_form_g(q)
        assert rel_err(pin.rnea(model, data, q, dq, ddq), expected) < REL_TOL


def test_q_zero_is_horizontal_along_x_and_q1_raises(model: pin.Model) -> None:
    data = model.createData()
    tool = model.getFrameId("tool0")
    pin.framesForwardKinematics(model, data, np.zeros(2))
    np.testing.assert_allclose(data.oMf[tool].translation, [2.5, 0.0, 0.0], atol=1e-12)
    pin.framesForwardKinematics(model, data, np.array([0.1, 0.0]))
    assert data.oMf[tool].translation[2] > 0.0


def test_link_inertias_physical(model: pin.Model) -> None:
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        assert inertia.mass > 0.0
        moments = np.linalg.eigvalsh(inertia.inertia)
        assert np.all(moments > 0.0), (model.names[i], moments)
        a, b, c = moments
        assert a + b >= c and b + c >= a and a + c >= b, (model.names[i], moments)


def test_printed_m0_typo_is_not_what_pinocchio_gives(model: pin.Model) -> None:
    """The paper prints M0[1, 0] = m1 + q02 cos q2; the physical arm is symmetric."""
    data = model.createData()
    q = np.array([0.3, 1.2])
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    assert rel_err(m, closed_form_m_as_printed(q)) > 1e-2
    assert rel_err(m, closed_form_m(q)) < REL_TOL
