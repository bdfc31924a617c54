"""Load-time checks of the joint-space dynamics, and the ``armature`` option.

A description can pass every per-link check and still give a mass matrix
that is singular: a joint that moves only massless links (a tool frame on the
last joint), or links whose inertia about the joint axis is zero. Forward
dynamics then divide by zero at the first step. :func:`check_mass_matrix`
evaluates ``M(q)`` (CRBA, with the armature) at the home pose and at seeded
poses inside the limits, and refuses what is singular or not finite, naming
the joint and the two fixes: lock it, or give it rotor inertia.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from mrms import _validate as _v
from mrms.errors import ConfigError, URDFPhysicsError
from mrms.robots.validation import Finding

__all__ = ["MASS_MATRIX_POSES", "apply_armature", "check_mass_matrix", "parse_armature"]

#: Seeded poses (besides home) at which the mass matrix is checked.
MASS_MATRIX_POSES = 8
#: A joint whose diagonal entry is below this fraction of the largest has no inertia.
ZERO_INERTIA_RTOL = 1e-12
#: Smallest/largest eigenvalue below this: numerically singular (refused).
SINGULAR_RTOL = 1e-12
#: Condition number above this: a warning (stiff; armature is the usual physical cure).
ILL_CONDITIONED = 1e8
#: Largest armature accepted [kg m² or kg]; real reflected rotor inertias are < 100.
MAX_ARMATURE = 1e4
#: Seed of the check poses (fixed: the check is deterministic).
_SEED = 20240613


def parse_armature(
    armature: float | Sequence[float] | Mapping[str, float] | None,
    joint_names: Sequence[str],
) -> np.ndarray | None:
    """Rotor inertia per joint [kg m² for revolute, kg for prismatic joints].

    Args:
        armature: One value for every joint, one value per joint (in the
            arm's joint order, after locking), or a mapping joint name ->
            value (joints not named get 0). ``None``: keep the description's
            own (an MJCF ``armature`` attribute; URDF has none).
        joint_names: The arm's joints after locking.

    Raises:
        ConfigError: Wrong length, unknown joint, negative, non-finite or
            absurd value.
    """
    if armature is None:
        return None
    n = len(joint_names)
    if isinstance(armature, Mapping):
        _v.known_names(armature, "armature", joint_names)
        values = [armature.get(j, 0.0) for j in joint_names]
    elif isinstance(armature, (int, float, np.integer, np.floating)) and not isinstance(
            armature, bool):
        values = [armature] * n
    elif isinstance(armature, (Sequence, np.ndarray)) and not isinstance(armature, (str, bytes)):
        values = list(armature)
        if len(values) != n:
            raise ConfigError(f"armature must be one number, {n} numbers (one per joint "
                              f"{list(joint_names)}) or a mapping joint -> number, got "
                              f"{len(values)} numbers")
    else:
        raise ConfigError(f"armature must be a number, a list or a mapping joint -> number "
                          f"[kg m² or kg], got {armature!r}")
    out = np.empty(n)
    for k, (name, value) in enumerate(zip(joint_names, values, strict=True)):
        out[k] = _v.real(value, f"armature of joint {name!r}", 0.0, MAX_ARMATURE,
                         unit="kg m² or kg")
    return out


def apply_armature(model: Any, joints: Sequence[Any], values: np.ndarray) -> None:
    """Set ``model.armature`` (indexed by ``v``) from one value per joint."""
    armature = np.array(model.armature, dtype=float)
    for joint, value in zip(joints, values, strict=True):
        armature[joint.idx_v] = value
    model.armature = armature


def _poses(joints: Sequence[Any], s_home: np.ndarray, count: int) -> list[np.ndarray]:
    """``s_home`` and ``count`` seeded poses inside the (finite) limits."""
    rng = np.random.default_rng(_SEED)
    out = [np.asarray(s_home, dtype=float)]
    for _ in range(count):
        s = np.empty(len(joints))
        for k, j in enumerate(joints):
            lo = j.lower if math.isfinite(j.lower) else -math.pi
            hi = j.upper if math.isfinite(j.upper) else math.pi
            s[k] = rng.uniform(lo, hi)
        out.append(s)
    return out


def check_mass_matrix(
    model: Any,
    joints: Sequence[Any],
    s_home: np.ndarray,
    q_of: Callable[[np.ndarray], np.ndarray],
    *,
    source: str,
    n_poses: int = MASS_MATRIX_POSES,
    hint: str = "",
) -> list[Finding]:
    """Check ``M(q)`` at home and at ``n_poses`` seeded poses.

    Args:
        model: The (reduced) Pinocchio model, with its armature.
        joints: Its :class:`~mrms.robots.arm.JointInfo` in ``v`` order.
        s_home: Home in joint coordinates.
        q_of: Joint coordinates -> Pinocchio configuration.
        source: The description's name, for messages.
        n_poses: Seeded poses besides home.
        hint: Appended to the refusals for missing inertia (the loader's
            ``inertia_from`` suggestion, starting with ``"; "``), or "".

    Returns:
        A ``mass-matrix-ill-conditioned`` warning (worst pose) when the
        condition number exceeds :data:`ILL_CONDITIONED`, else nothing.

    Raises:
        URDFPhysicsError: ``M`` is not finite, a joint has zero inertia, or
            ``M`` is singular, at some pose (named).
    """
    import pinocchio as pin

    names = [j.name for j in joints]
    moving = [float(model.inertias[i].mass) for i in range(1, model.njoints)]
    if not any(m > 0.0 for m in moving) and not np.any(np.asarray(model.armature) > 0.0):
        raise URDFPhysicsError(
            f"{source}: robot: no link that a joint moves has mass (no <inertial>, or mass 0): "
            "the file describes the kinematics only, and dynamics need masses and inertias. "
            "Use a description with <inertial> data" + hint
        )
    data = model.createData()
    worst = (0.0, "")
    for index, s in enumerate(_poses(joints, s_home, n_poses)):
        where = "the home pose" if index == 0 else f"check pose {index} {_fmt(s)}"
        q = q_of(s)
        M = np.array(pin.crba(model, data, q))
        M = np.triu(M) + np.triu(M, 1).T
        if not np.all(np.isfinite(M)):
            raise URDFPhysicsError(f"{source}: robot: the mass matrix has non-finite entries at "
                                   f"{where}; check the masses, inertias and origins")
        diag = np.diag(M)
        scale = float(np.max(np.abs(diag)))
        zero = [k for k in range(len(names)) if diag[k] <= ZERO_INERTIA_RTOL * scale]
        if zero or scale == 0.0:
            k = zero[0] if zero else 0
            raise URDFPhysicsError(
                f"{source}: joint {names[k]!r}: has no inertia about its axis at {where} "
                f"(M[{k},{k}] = {diag[k]:.3g}): the links it moves are massless or have no "
                f"inertia about the axis, so its acceleration is undefined. Lock it "
                f"(lock_joints=[{names[k]!r}], --lock {names[k]}) or give it rotor inertia "
                f"(armature={{{names[k]!r}: ...}}, --armature {names[k]}=VALUE)" + hint
            )
        eig, vec = np.linalg.eigh(M / scale)
        if eig[0] <= SINGULAR_RTOL * eig[-1]:
            order = np.argsort(-np.abs(vec[:, 0]))
            involved = [names[k] for k in order[:3] if abs(vec[order[0], 0]) > 0
                        and abs(vec[k, 0]) > 0.2]
            raise URDFPhysicsError(
                f"{source}: joints {involved}: the mass matrix is singular at {where} "
                f"(eigenvalue ratio {eig[0] / eig[-1]:.2g}): these joints move the same "
                "inertia. Lock one of them or give them rotor inertia (armature)"
            )
        cond = float(eig[-1] / eig[0])
        if cond > worst[0]:
            worst = (cond, where)
    if worst[0] > ILL_CONDITIONED:
        return [Finding(
            "warning", "mass-matrix-ill-conditioned", "robot",
            f"{source}: robot: the mass matrix has condition number {worst[0]:.3g} at "
            f"{worst[1]} (> {ILL_CONDITIONED:g}): a stiff system that needs a small dt; "
            "rotor inertia (armature) on the light joints is the physical cure", None,
        )]
    return []


def _fmt(s: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.3g}" for x in s) + "]"
