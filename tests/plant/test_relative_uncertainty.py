"""Arm-relative uncertainty options: RandomInertial(link_relative), JointFriction(relative_to).

Invariants, not stored numbers: the link-relative perturbation stays physical and
moves each COM by a fraction of the link's own size; relative friction equals the
absolute friction with the coefficients multiplied by M0_kk(home) or the effort limit.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mrms.errors import ConfigError
from mrms.plant import JointFriction, Plant, RandomInertial, uncertainty_from_dict
from mrms.robots import load_arm
from tests._tolerances import SEED, TORQUE_ATOL

ARMS = ["panda", "kinova", "ur5"]
N_SEEDS = 20


def _link_size(inertia: pin.Inertia) -> float:
    return float(np.sqrt(np.trace(inertia.inertia) / (2.0 * inertia.mass)))


@pytest.mark.parametrize("arm_name", ARMS)
def test_link_relative_com_shift_scales_with_link_size(arm_name: str) -> None:
    arm = load_arm(arm_name)
    scale = 0.05
    rel, metric = [], []
    for seed in range(N_SEEDS):
        for flag, out in ((True, rel), (False, metric)):
            model = Plant(arm, [RandomInertial(scale, link_relative=flag)], seed=seed).model
            for i in range(1, arm.model.njoints):
                old, new = arm.model.inertias[i], model.inertias[i]
                if old.mass <= 0:
                    continue
                shift = float(np.linalg.norm(new.lever - old.lever))
                # the congruence moves the COM by ~scale · (link size + |COM|) in that unit
                out.append(shift / float(np.hypot(_link_size(old), np.linalg.norm(old.lever))))
                # physical: positive mass, triangle inequality on principal moments
                assert new.mass > 0
                eig = np.linalg.eigvalsh(new.inertia)
                assert eig.min() > 0
                assert eig.max() <= eig.sum() - eig.max() + 1e-12 * eig.sum()
    # COM moves by about `scale` link extents (RMS over links and seeds), not `scale` metres
    rms_rel = float(np.sqrt(np.mean(np.square(rel))))
    assert 0.5 * scale < rms_rel < 4.0 * scale
    assert rms_rel < float(np.sqrt(np.mean(np.square(metric))))


def test_link_relative_is_seeded_and_zero_scale_is_identity() -> None:
    arm = load_arm("panda")
    a = Plant(arm, [RandomInertial(0.1, link_relative=True)], seed=SEED).model
    b = Plant(arm, [RandomInertial(0.1, link_relative=True)], seed=SEED).model
    assert all(a.inertias[i] == b.inertias[i] for i in range(arm.model.njoints))
    same = Plant(arm, [RandomInertial(0.0, link_relative=True)], seed=SEED).model
    for i in range(1, arm.model.njoints):
        assert np.allclose(same.inertias[i].toDynamicParameters(),
                           arm.model.inertias[i].toDynamicParameters(), atol=1e-12)


def test_link_relative_round_trip_and_errors() -> None:
    u = RandomInertial(0.05, link_relative=True)
    assert uncertainty_from_dict(u.to_dict()) == u
    with pytest.raises(ConfigError, match=r"random-inertial\.link_relative must be true or false"):
        RandomInertial(0.05, link_relative="yes")  # type: ignore[arg-type]


def _home_mass_matrix(arm) -> np.ndarray:  # type: ignore[no-untyped-def]
    data = arm.model.createData()
    M = pin.crba(arm.model, data, arm.from_coordinates(arm.s_home))
    return np.triu(M) + np.triu(M, 1).T


def _home_inertia(arm) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Effective joint inertias 1 / (M0⁻¹)_kk at home (computed by inversion here)."""
    return 1.0 / np.diag(np.linalg.inv(_home_mass_matrix(arm)))


@pytest.mark.parametrize("arm_name", ["panda", "kinova"])
@pytest.mark.parametrize("relative_to", ["inertia", "effort"])
def test_relative_friction_equals_scaled_absolute(arm_name: str, relative_to: str) -> None:
    arm = load_arm(arm_name)
    unit = _home_inertia(arm) if relative_to == "inertia" else np.asarray(arm.effort_limits)
    b, c = 0.7, 0.4
    rel = JointFriction(viscous=b, coulomb=c, spread=0.3, relative_to=relative_to)
    ab = JointFriction(viscous=tuple(b * unit), coulomb=tuple(c * unit), spread=0.3)
    p_rel = Plant(arm, [rel], seed=SEED)
    p_abs = Plant(arm, [ab], seed=SEED)
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        q = arm.from_coordinates(arm.s_home + rng.uniform(-0.2, 0.2, arm.nv))
        v = rng.uniform(-1, 1, arm.nv)
        np.testing.assert_allclose(p_rel.extra_torque(0.0, q, v), p_abs.extra_torque(0.0, q, v),
                                   atol=TORQUE_ATOL, rtol=1e-12)


@pytest.mark.parametrize("arm_name", ["panda", "chain-32"])
def test_inertia_relative_friction_is_acceleration_level(arm_name: str) -> None:
    """coulomb = 1 [rad/s²]: joint k's own friction torque alone accelerates it by -1 rad/s²
    at home, and the friction matrix is never stiffer than nv times that."""
    arm = load_arm(arm_name)
    plant = Plant(arm, [JointFriction(viscous=1.0, coulomb=0.0, relative_to="inertia")],
                  seed=SEED)
    q = arm.from_coordinates(arm.s_home)
    Minv = np.linalg.inv(_home_mass_matrix(arm))
    for k in (0, arm.nv // 2, arm.nv - 1):
        v = np.zeros(arm.nv)
        v[k] = 1.0
        tau_f = plant.extra_torque(0.0, q, v)
        assert abs((Minv @ tau_f)[k] + 1.0) < 1e-9
    # viscous matrix D = diag(1/(M⁻¹)_kk): eigenvalues of M⁻¹ D lie in (0, nv]
    D = np.diag(1.0 / np.diag(Minv))
    lam = np.linalg.eigvals(Minv @ D).real
    assert lam.min() > 0 and lam.max() <= arm.nv * (1 + 1e-9)


def test_relative_friction_round_trip_and_errors() -> None:
    u = JointFriction(viscous=0.5, coulomb=0.5, spread=0.3, relative_to="inertia")
    assert uncertainty_from_dict(u.to_dict()) == u
    with pytest.raises(ConfigError, match=r"joint-friction\.relative_to must be one of "
                                          r"\['absolute', 'inertia', 'effort'\], got 'mass'"):
        JointFriction(relative_to="mass")
    with pytest.raises(ConfigError, match=r"uncertainty\[0\]\.relative_to"):
        uncertainty_from_dict({"kind": "joint-friction", "relative_to": 3}, key="uncertainty[0]")
