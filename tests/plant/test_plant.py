"""The true plant: the paper's uncertainty exactly, and a nominal model left alone.

The paper writes the true dynamics as ``M0 q̈ + C0 q̇ + G0 − f = τ`` with
``f = 0.2 (M0 q̈ + C0 q̇ + G0)`` (Cases 1, 2, 4) or ``f = −0.1 (…)`` (Case 3).
Because M, C and G are linear in the inertial parameters, ``InertialScaling``
by 0.8 (1.1) must give exactly 0.8 (1.1) × the nominal RNEA; the nominal
side is then checked against the paper's closed form, an independent formula.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mrms.errors import ConfigError, DimensionError
from mrms.plant import (
    Disturbance,
    InertialScaling,
    JointFriction,
    Plant,
    RandomInertial,
    TipPayload,
)
from mrms.robots import load_arm
from tests._tolerances import (
    CLOSED_FORM_REL_TOL,
    DYN_ABS_FLOOR,
    DYN_REL_TOL,
    FORMULA_ATOL,
    MASS_ATOL,
    SCALING_REL_TOL,
    SEED,
    TORQUE_ATOL,
)

# The paper's constants (Section 5) for its closed form.
J_, M1, M2, M3, M4, G = 13.33, 8.98, 8.75, 15.0, 8.75, 9.8
N_STATES = 200


def _paper_lhs(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """M0(q) q̈ + C0(q, q̇) q̇ + G0(q), the paper's closed form (M0(2,1) corrected)."""
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    m0 = np.array([[J_ + M1 + 2 * M2 * c2, M1 + M2 * c2], [M1 + M2 * c2, M1]])
    c0 = np.array([[-M2 * dq[1] * s2, -M2 * (dq[0] + dq[1]) * s2], [M2 * dq[0] * s2, 0.0]])
    g0 = np.array([M3 * G * math.cos(q[0]) + M4 * G * math.cos(q[0] + q[1]),
                   M4 * G * math.cos(q[0] + q[1])])
    return m0 @ ddq + c0 @ dq + g0


def _rel(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.linalg.norm(actual - expected) / max(np.linalg.norm(expected), DYN_ABS_FLOOR))


def _states(arm, rng: np.random.Generator, n: int):
    lo = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -math.pi)
    hi = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, math.pi)
    for _ in range(n):
        s = rng.uniform(lo, hi)
        yield (arm.from_coordinates(s), rng.normal(0.0, 2.0, arm.nv),
               rng.normal(0.0, 5.0, arm.nv))


def _inertia_snapshot(model: pin.Model) -> list[np.ndarray]:
    snap = [np.array(i.toDynamicParameters()) for i in model.inertias]
    return [*snap, np.array(model.armature), np.array(model.gravity.linear)]


@pytest.fixture(scope="module")
def paper():
    return load_arm("paper-2link")


# --------------------------------------------------------------------------- the paper's f


@pytest.mark.parametrize(("factor", "f_coeff"), [(0.8, 0.2), (1.1, -0.1)],
                         ids=["cases-1-2-4", "case-3"])
def test_inertial_scaling_reproduces_the_papers_f(paper, factor: float, f_coeff: float) -> None:
    plant = Plant(paper, [InertialScaling(factor)])
    data = paper.model.createData()
    rng = np.random.default_rng(SEED)
    worst_exact = worst_f = 0.0
    for q, dq, ddq in _states(paper, rng, N_STATES):
        nominal = pin.rnea(paper.model, data, q, dq, ddq).copy()
        true = plant.inverse_dynamics(0.0, q, dq, ddq)
        worst_exact = max(worst_exact, _rel(true, factor * nominal))
        # The paper's f is what the nominal model predicts minus what the plant needs.
        worst_f = max(worst_f, _rel(nominal - true, f_coeff * _paper_lhs(q, dq, ddq)))
    assert worst_exact <= SCALING_REL_TOL, worst_exact
    assert worst_f <= CLOSED_FORM_REL_TOL, worst_f


@pytest.mark.parametrize("factor", [0.8, 1.1])
def test_scaled_plant_forward_dynamics(paper, factor: float) -> None:
    """τ = c · RNEA0(q̈)  ⇔  q̈ = ABA0(τ / c), and M = c · M0."""
    plant = Plant(paper, [InertialScaling(factor)])
    data = paper.model.createData()
    rng = np.random.default_rng(SEED + 1)
    for q, dq, tau in _states(paper, rng, 50):
        expected = pin.aba(paper.model, data, q, dq, tau / factor)
        assert _rel(plant.forward_dynamics(0.0, q, dq, tau), expected) <= SCALING_REL_TOL
        m0 = pin.crba(paper.model, data, q).copy()
        m0 = np.triu(m0) + np.triu(m0, 1).T
        assert _rel(plant.mass_matrix(q), factor * m0) <= SCALING_REL_TOL
        np.testing.assert_array_equal(plant.mass_matrix(q), plant.mass_matrix(q).T)


def test_inertial_scaling_scales_rotor_inertia_too(paper) -> None:
    """The identity holds for a model with armature (rotor inertia) as well."""
    model = pin.Model(paper.model)
    model.armature = np.array([0.3, 0.7])
    scaled = pin.Model(model)
    InertialScaling(0.8).perturb_model(scaled, np.random.default_rng(0))
    rng = np.random.default_rng(SEED + 2)
    for q, dq, ddq in _states(paper, rng, 20):
        expected = 0.8 * pin.rnea(model, model.createData(), q, dq, ddq)
        assert _rel(pin.rnea(scaled, scaled.createData(), q, dq, ddq), expected) <= SCALING_REL_TOL


def test_unperturbed_plant_is_the_nominal_arm(paper) -> None:
    plant = Plant(paper)
    assert not plant.has_torque_models and plant.describe() == []
    rng = np.random.default_rng(SEED + 3)
    data = paper.model.createData()
    for q, dq, tau in _states(paper, rng, 20):
        np.testing.assert_array_equal(plant.forward_dynamics(0.0, q, dq, tau),
                                      pin.aba(paper.model, data, q, dq, tau))


# --------------------------------------------------------------------------- nominal untouched


ALL_KINDS = [
    InertialScaling(1.3),
    RandomInertial(0.2),
    TipPayload(mass=2.0, offset=(0.01, 0.0, 0.05)),
    JointFriction(viscous=0.4, coulomb=0.3, spread=0.5),
    Disturbance("noise", amplitude=1.0, frequency=3.0),
]


@pytest.mark.parametrize("name", ["paper-2link", "panda", "kinova"])
def test_building_plants_never_modifies_the_nominal_model(name: str) -> None:
    arm = load_arm(name)
    before = _inertia_snapshot(arm.model)
    plants = [Plant(arm, ALL_KINDS, seed=s) for s in range(5)]
    plants += [Plant(arm, [u], seed=1) for u in ALL_KINDS]
    after = _inertia_snapshot(arm.model)
    for b, a in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)
    for plant in plants:
        assert plant.model is not arm.model and plant.arm is arm
    # ... while the plants really do differ from it.
    assert not np.array_equal(_inertia_snapshot(plants[0].model)[1], before[1])


# --------------------------------------------------------------------------- payload


@pytest.mark.parametrize("name", ["paper-2link", "ur5", "panda"])
def test_tip_payload_adds_its_mass_at_the_end_effector(name: str) -> None:
    arm = load_arm(name)
    payload = TipPayload(mass=1.7, offset=(0.02, -0.01, 0.06), radius=0.04)
    plant = Plant(arm, [payload])
    total = float(sum(i.mass for i in plant.model.inertias))
    assert total == pytest.approx(arm.total_mass + payload.mass, abs=MASS_ATOL)
    # Independent check: the payload's gravity torque is J_p(q)ᵀ m g, with J_p
    # the translational Jacobian of its centre, a point fixed in the ee frame.
    fid = arm.model.getFrameId(arm.ee_frame)
    g = np.array(arm.model.gravity.linear)
    rng = np.random.default_rng(SEED + 4)
    data = arm.model.createData()
    for q, _, _ in _states(arm, rng, 10):
        pin.computeJointJacobians(arm.model, data, q)
        pin.updateFramePlacements(arm.model, data)
        jac = pin.getFrameJacobian(arm.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        r = data.oMf[fid].rotation @ np.array(payload.offset)
        j_point = jac[:3] - pin.skew(r) @ jac[3:]
        expected = -j_point.T @ (payload.mass * g)
        g_plant = pin.computeGeneralizedGravity(plant.model, plant.model.createData(), q)
        g_nominal = pin.computeGeneralizedGravity(arm.model, data, q)
        np.testing.assert_allclose(g_plant - g_nominal, expected, atol=TORQUE_ATOL)


def test_tip_payload_on_a_named_frame(paper) -> None:
    plant = Plant(paper, [TipPayload(mass=1.0, offset=(0.0, 0.0, 0.0), frame="link1")])
    # link1 is on joint 1: the second body is unchanged, the first got heavier.
    assert plant.model.inertias[2].mass == paper.model.inertias[2].mass
    assert plant.model.inertias[1].mass == pytest.approx(paper.model.inertias[1].mass + 1.0)


def test_tip_payload_unknown_frame(paper) -> None:
    with pytest.raises(ConfigError, match=r"tip-payload\.frame 'gripper' does not exist; "
                                          r"frames: \['universe', 'base_link'"):
        Plant(paper, [TipPayload(frame="gripper")])


# --------------------------------------------------------------------------- torque models


def test_friction_and_disturbance_enter_forward_and_inverse_dynamics(paper) -> None:
    friction = JointFriction(viscous=(0.5, 0.3), coulomb=(0.2, 0.1), smoothing=0.1)
    disturbance = Disturbance("sinusoid", amplitude=0.7, frequency=0.5)
    plant = Plant(paper, [InertialScaling(0.8), friction, disturbance])
    assert plant.has_torque_models
    scaled = Plant(paper, [InertialScaling(0.8)])
    rng = np.random.default_rng(SEED + 5)
    for t, (q, dq, tau) in zip(rng.uniform(0, 10, 20), _states(paper, rng, 20), strict=True):
        tau_f = -(np.array([0.5, 0.3]) * dq + np.array([0.2, 0.1]) * np.tanh(dq / 0.1))
        tau_d = 0.7 * np.sin(2 * math.pi * 0.5 * t + np.array([0.0, math.pi]))
        np.testing.assert_allclose(plant.extra_torque(t, q, dq), tau_f + tau_d, atol=FORMULA_ATOL)
        ddq = plant.forward_dynamics(t, q, dq, tau)
        np.testing.assert_allclose(ddq, scaled.forward_dynamics(t, q, dq, tau + tau_f + tau_d),
                                   rtol=DYN_REL_TOL, atol=TORQUE_ATOL)
        # inverse_dynamics undoes forward_dynamics.
        assert _rel(plant.inverse_dynamics(t, q, dq, ddq), tau) <= DYN_REL_TOL
    out = np.full(2, 99.0)
    assert plant.extra_torque(1.0, q, dq, out=out) is out  # overwritten, not accumulated
    np.testing.assert_allclose(out, plant.extra_torque(1.0, q, dq), atol=0)


def test_friction_length_must_match_the_arm(paper) -> None:
    with pytest.raises(ConfigError, match=r"joint-friction\.viscous must be a number or 2 numbers "
                                          r"\(one per joint\), got \(0\.1, 0\.2, 0\.3\)"):
        Plant(paper, [JointFriction(viscous=(0.1, 0.2, 0.3))])


# --------------------------------------------------------------------------- plant API


def test_seeded_plants_are_reproducible(paper) -> None:
    models = [RandomInertial(0.2), Disturbance("noise")]
    a, b, c = (Plant(paper, models, seed=s) for s in (4, 4, 5))
    q, dq, tau = paper.q_home, np.array([0.3, -0.2]), np.array([1.0, 2.0])
    np.testing.assert_array_equal(a.forward_dynamics(0.3, q, dq, tau),
                                  b.forward_dynamics(0.3, q, dq, tau))
    assert not np.allclose(a.forward_dynamics(0.3, q, dq, tau), c.forward_dynamics(0.3, q, dq, tau))
    seq = np.random.SeedSequence(4)
    d = Plant(paper, models, seed=seq)
    assert d.nq == d.nv == 2


def test_describe_lists_the_models(paper) -> None:
    plant = Plant(paper, ALL_KINDS)
    assert plant.describe() == [u.to_dict() for u in ALL_KINDS]
    assert [d["kind"] for d in plant.describe()] == [
        "inertial-scaling", "random-inertial", "tip-payload", "joint-friction", "disturbance"]


def test_non_uncertainty_is_refused(paper) -> None:
    with pytest.raises(TypeError, match=r"uncertainties must be Uncertainty models, got dict"):
        Plant(paper, [{"kind": "inertial-scaling"}])  # type: ignore[list-item]


def test_check_state(paper) -> None:
    plant = Plant(paper)
    plant.check_state(np.zeros(2), np.zeros(2))
    with pytest.raises(DimensionError, match=r"plant of arm 'paper-2link' needs q of shape \(2,\) "
                                             r"and v of shape \(2,\), got \(3,\) and \(2,\)"):
        plant.check_state(np.zeros(3), np.zeros(2))
