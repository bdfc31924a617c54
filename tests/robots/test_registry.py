"""Every built-in arm loads, has the expected size, a home inside its limits,
and dynamics on which two independent Pinocchio algorithms agree.

ABA (articulated-body, O(n)) and CRBA + nonLinearEffects (mass matrix and
bias, solved densely) are different algorithms; RNEA is the inverse of ABA.
States are drawn in joint coordinates (one angle per DoF, finite box even
for unbounded joints) and mapped to ``q`` with ``Arm.from_coordinates``,
because ``pinocchio.randomConfiguration`` is undefined for infinite limits.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mrms.errors import ArmNotFoundError, ConfigError
from mrms.robots import ARM_SPECS, ArmSpec, builtin_arm_names, load_arm
from mrms.robots.loader import HOME_MARGIN
from tests._tolerances import (
    DYN_ABS_FLOOR,
    DYN_REL_TOL,
    LIE_ATOL,
    N_RANDOM_STATES,
    SEED,
    UNIT_CIRCLE_ATOL,
)

# (nq, nv) each built-in must have; the issue fixes these.
EXPECTED_SIZES = {
    "paper-2link": (2, 2),
    "panda": (7, 7),  # finger joints locked
    "ur3": (6, 6),
    "ur5": (6, 6),
    "ur10": (6, 6),
    "kinova": (9, 6),  # three continuous joints use (cos, sin)
    "xarm7": (7, 7),
    "z1": (6, 6),
    "so100": (5, 5),
    "talos-arm": (6, 6),
    "double-pendulum": (2, 2),
    "chain-8": (8, 8),
    "chain-5-planar": (5, 5),
}
ALL_ARMS = (*builtin_arm_names(), "chain-8", "chain-5-planar")

# Unbounded joints are sampled in this box [rad]: a full turn and then some.
UNBOUNDED_BOX = 1.5 * math.pi
VELOCITY_SCALE = 2.0  # [rad/s] standard deviation of the random velocities
TORQUE_SCALE = 10.0  # [N·m] standard deviation of the random torques


def _rel(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.linalg.norm(actual - expected) / max(np.linalg.norm(expected), DYN_ABS_FLOOR))


def _random_coordinates(arm, rng: np.random.Generator, n: int) -> np.ndarray:
    lo = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -UNBOUNDED_BOX)
    hi = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, UNBOUNDED_BOX)
    return rng.uniform(lo, hi, size=(n, arm.nv))


def test_registry_names_match_the_issue() -> None:
    wanted = set(EXPECTED_SIZES) - {"chain-8", "chain-5-planar"}
    assert set(builtin_arm_names()) == wanted
    assert tuple(ARM_SPECS) == builtin_arm_names()
    for name, spec in ARM_SPECS.items():
        assert isinstance(spec, ArmSpec)
        assert spec.name == name
        assert spec.source in ("mrms", "example-robot-data")


@pytest.mark.parametrize("name", ALL_ARMS)
def test_builtin_loads_with_expected_size(name: str) -> None:
    arm = load_arm(name)
    assert (arm.nq, arm.nv) == EXPECTED_SIZES[name]
    assert arm.name == name
    assert arm.dof == arm.nv == len(arm.joints) == len(arm.joint_names)
    assert arm.has_continuous_joints == (arm.nq != arm.nv)
    # Joint indices tile q and v exactly once, in order.
    assert [j.idx_v for j in arm.joints] == list(range(arm.nv))
    widths = [2 if j.kind == "continuous" else 1 for j in arm.joints]
    assert [j.idx_q for j in arm.joints] == list(np.cumsum([0, *widths[:-1]]))
    assert sum(widths) == arm.nq
    # The arm's model is a fixed-base chain: gravity along -z.
    g = np.asarray(arm.model.gravity.linear)
    assert g[0] == g[1] == 0.0 and g[2] < 0
    assert arm.model.existFrame(arm.ee_frame)


@pytest.mark.parametrize("name", ALL_ARMS)
def test_home_is_inside_the_limits(name: str) -> None:
    arm = load_arm(name)
    q = arm.q_home
    assert q.shape == (arm.nq,) and np.all(np.isfinite(q))
    s = arm.s_home
    lo, hi = arm.lower_limits, arm.upper_limits
    assert np.all(lo <= s) and np.all(s <= hi), (s, lo, hi)
    # Built-in homes keep the loader's margin from every finite limit.
    finite = np.isfinite(lo) & np.isfinite(hi)
    pad = HOME_MARGIN * (hi[finite] - lo[finite])
    assert np.all(s[finite] >= lo[finite] + pad - LIE_ATOL)
    assert np.all(s[finite] <= hi[finite] - pad + LIE_ATOL)
    # Continuous joints sit on the unit circle.
    for j in arm.joints:
        if j.kind == "continuous":
            radius = math.hypot(q[j.idx_q], q[j.idx_q + 1])
            assert radius == pytest.approx(1.0, abs=UNIT_CIRCLE_ATOL)
    # Pinocchio agrees that q is a valid configuration of the model.
    assert pin.isNormalized(arm.model, q)


@pytest.mark.parametrize("name", ALL_ARMS)
def test_aba_matches_mass_matrix_solve_and_rnea_inverts_it(name: str) -> None:
    arm = load_arm(name)
    model, data = arm.model, arm.model.createData()
    rng = np.random.default_rng([SEED, len(name), *name.encode()])
    worst_aba = worst_rnea = 0.0
    for s in _random_coordinates(arm, rng, N_RANDOM_STATES):
        q = arm.from_coordinates(s)
        v = rng.normal(0.0, VELOCITY_SCALE, arm.nv)
        tau = rng.normal(0.0, TORQUE_SCALE, arm.nv)
        ddq = pin.aba(model, data, q, v, tau).copy()
        mass = pin.crba(model, data, q).copy()
        mass = np.triu(mass) + np.triu(mass, 1).T  # CRBA fills the upper triangle
        h = pin.nonLinearEffects(model, data, q, v).copy()
        expected = np.linalg.solve(mass, tau - h)
        worst_aba = max(worst_aba, _rel(ddq, expected))
        worst_rnea = max(worst_rnea, _rel(pin.rnea(model, data, q, v, ddq), tau))
    assert worst_aba <= DYN_REL_TOL, f"{name}: ABA vs M^-1(tau - h): {worst_aba:.3e}"
    assert worst_rnea <= DYN_REL_TOL, f"{name}: RNEA(ABA(tau)) vs tau: {worst_rnea:.3e}"


def test_dynamics_check_detects_a_wrong_model() -> None:
    """The comparison above is sensitive: a 1e-6 change of one inertia shows."""
    arm = load_arm("paper-2link")
    model = pin.Model(arm.model)
    old = model.inertias[2]
    model.inertias[2] = pin.Inertia(old.mass * (1 + 1e-6), old.lever, old.inertia)
    q, v, tau = arm.q_home, np.ones(2), np.ones(2)
    ddq_perturbed = pin.aba(model, model.createData(), q, v, tau)
    mass = pin.crba(arm.model, arm.model.createData(), q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    h = pin.nonLinearEffects(arm.model, arm.model.createData(), q, v)
    assert _rel(ddq_perturbed, np.linalg.solve(mass, tau - h)) > DYN_REL_TOL


def test_unknown_name_lists_the_builtins() -> None:
    with pytest.raises(ArmNotFoundError, match=r"unknown arm 'no-such-arm'.*panda.*kinova"):
        load_arm("no-such-arm")
    # ArmNotFoundError is also a LookupError.
    with pytest.raises(LookupError, match="chain-N-planar"):
        load_arm("no-such-arm")


@pytest.mark.parametrize("name", ["chain-0", "chain-65", "chain-65-planar", "chain-x"])
def test_bad_chain_sizes_are_config_errors(name: str) -> None:
    with pytest.raises(ConfigError, match=rf"invalid chain name '{name}'.*1\.\.64"):
        load_arm(name)
