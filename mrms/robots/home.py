"""Home poses of an arm: SRDF group states, the registry's default, the limits.

:func:`choose_home` picks the home configuration :func:`mrms.load_arm` gives
an arm, in this order: the user's ``home`` (a full list of joint values, or a
mapping that overrides named joints of the default), else the first usable
SRDF group state, else the registry's home, else the middle of the limits.
A default outside a joint's limits is wrapped by whole turns when that lands
inside (revolute joints), else moved to the middle of the limits, and every
such change is reported as a finding.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from mrms import _validate as _v
from mrms.errors import ArmNotFoundError, ConfigError
from mrms.robots import validation as _val
from mrms.robots.arm import JointInfo

__all__ = [
    "HOME_MARGIN",
    "apply_state",
    "choose_home",
    "coordinates_of_q",
    "finding",
    "kept_reference",
    "q_of_coordinates",
    "read_srdf_states",
]

#: A home pose must sit at least this fraction of the range inside the limits.
HOME_MARGIN = 0.02


def finding(severity: Literal["warning", "info"], code: str, element: str,
            message: str) -> _val.Finding:
    """A warning or info :class:`~mrms.robots.validation.Finding` of the loader."""
    return _val.Finding(severity=severity, code=code, element=element, message=message,
                        error_type=None)


def read_srdf_states(path: Path) -> dict[str, dict[str, list[float]]]:
    """Group states of an SRDF, parsed with the same safe parser as URDFs."""
    if not path.is_file():
        raise ArmNotFoundError(f"SRDF file {path} does not exist")
    root = _val.parse_urdf(_val.read_urdf_bytes(path), source=str(path))
    states: dict[str, dict[str, list[float]]] = {}
    for gs in root.iter("group_state"):
        values: dict[str, list[float]] = {}
        for j in gs.iter("joint"):
            try:
                values[j.get("name", "")] = [float(x) for x in j.get("value", "").split()]
            except ValueError:
                continue
        states.setdefault(gs.get("name", ""), values)
    return states


def apply_state(model: Any, q: np.ndarray, values: dict[str, list[float]]) -> None:
    for jname, vals in values.items():
        if not model.existJointName(jname):
            continue
        joint = model.joints[model.getJointId(jname)]
        if len(vals) == 1 and joint.nq == 2 and joint.nv == 1:  # continuous joint as angle
            q[joint.idx_q:joint.idx_q + 2] = (math.cos(vals[0]), math.sin(vals[0]))
        elif len(vals) == joint.nq:
            q[joint.idx_q:joint.idx_q + joint.nq] = vals


def kept_reference(full: Any, model: Any, q_ref: np.ndarray) -> np.ndarray:
    q = np.zeros(model.nq)
    for jid in range(1, model.njoints):
        fj = full.joints[full.getJointId(model.names[jid])]
        mj = model.joints[jid]
        q[mj.idx_q:mj.idx_q + mj.nq] = q_ref[fj.idx_q:fj.idx_q + fj.nq]
    return q


def choose_home(
    joints: tuple[JointInfo, ...],
    nq: int,
    *,
    source: str,
    home: Sequence[float] | Mapping[str, float] | None,
    default_q: np.ndarray | None,
    default_origin: str,
    findings: list[Any],
) -> tuple[np.ndarray, str]:
    """The home configuration and where it came from.

    Without ``home``, the default is ``default_q`` (an SRDF state or the
    registry's home, applied before locking) with out-of-range angles wrapped
    by whole turns or else moved to the middle of the limits, or the middle of
    the limits. A ``home`` sequence replaces it; a mapping overrides the named
    joints of the default.
    """
    nv = len(joints)
    names = [j.name for j in joints]

    if home is None:
        s, origin = _default_home(joints, source, default_q, default_origin, findings)
        return q_of_coordinates(joints, nq, s), origin

    if isinstance(home, Mapping):
        _v.known_names(home, "home", names)
        scratch: list[Any] = []
        s, _ = _default_home(joints, source, default_q, default_origin, scratch)
        # Keep the default's findings only for the joints the mapping leaves alone.
        findings.extend(f for f in scratch if f.element not in {f"joint {n!r}" for n in home})
        for k, n in enumerate(names):
            if n in home:
                s[k] = _home_number(home[n], n)
    else:
        if isinstance(home, (str, bytes)) or not isinstance(home, Sequence | np.ndarray):
            raise ConfigError(f"home must be {nv} numbers (one per joint {names}) or a mapping "
                              f"joint name -> value, got {home!r}")
        s = np.array([_home_number(x, names[k] if k < nv else str(k))
                      for k, x in enumerate(home)], dtype=float)
        if s.shape != (nv,):
            raise ConfigError(f"home must have {nv} values (one per joint {names}), "
                              f"got shape {s.shape}")
    bad = [k for k in range(nv) if not _inside(joints[k], s[k], margin=0.0)]
    if bad:
        raise ConfigError(
            f"home: joints {[names[k] for k in bad]} are outside their position limits "
            f"{[(joints[k].lower, joints[k].upper) for k in bad]}, got {[float(s[k]) for k in bad]}"
        )
    return q_of_coordinates(joints, nq, s), "user"


def _home_number(value: Any, joint: str) -> float:
    return _v.real(value, f"home: the value for joint {joint!r}", unit="rad or m",
                   finite=False)


def _default_home(
    joints: tuple[JointInfo, ...],
    source: str,
    default_q: np.ndarray | None,
    origin: str,
    findings: list[Any],
) -> tuple[np.ndarray, str]:
    if default_q is None:
        return np.array([_midpoint(j) for j in joints]), "middle of the limits"
    s = np.empty(len(joints))
    for k, j in enumerate(joints):
        if j.kind == "continuous":
            s[k] = math.atan2(default_q[j.idx_q + 1], default_q[j.idx_q])
        else:
            s[k] = default_q[j.idx_q]
    fixed = []
    for k, j in enumerate(joints):
        if _inside(j, s[k], HOME_MARGIN):
            continue
        wrapped = _wrap_into(j, s[k])
        if wrapped is not None:
            findings.append(finding(
                "info", "home-wrapped", f"joint {j.name!r}",
                f"{source}: joint {j.name!r}: home value {s[k]:.6g} from {origin} is outside "
                f"[{j.lower:.6g}, {j.upper:.6g}]; using the same angle {wrapped:.6g}",
            ))
            s[k] = wrapped
        else:
            mid = _midpoint(j)
            findings.append(finding(
                "warning", "home-outside-limits", f"joint {j.name!r}",
                f"{source}: joint {j.name!r}: home value {s[k]:.6g} from {origin} is not inside "
                f"[{j.lower:.6g}, {j.upper:.6g}]; using the middle of the limits {mid:.6g}",
            ))
            s[k] = mid
            fixed.append(j.name)
    if fixed:
        origin += f" (joints {fixed} moved to the middle of their limits)"
    return s, origin


def _inside(j: JointInfo, value: float, margin: float) -> bool:
    if not math.isfinite(value):
        return False
    if not (math.isfinite(j.lower) and math.isfinite(j.upper)):
        return j.lower <= value <= j.upper
    pad = margin * (j.upper - j.lower)
    return j.lower + pad <= value <= j.upper - pad


def _wrap_into(j: JointInfo, value: float) -> float | None:
    if j.kind != "revolute":
        return None
    for k in (-2, -1, 1, 2):
        candidate = value + 2 * math.pi * k
        if _inside(j, candidate, HOME_MARGIN):
            return candidate
    return None


def _midpoint(j: JointInfo) -> float:
    if math.isfinite(j.lower) and math.isfinite(j.upper):
        return 0.5 * (j.lower + j.upper)
    if math.isfinite(j.lower):
        return j.lower + 1.0
    if math.isfinite(j.upper):
        return j.upper - 1.0
    return 0.0


def q_of_coordinates(joints: Sequence[JointInfo], nq: int, s: np.ndarray) -> np.ndarray:
    """Joint coordinates ``s`` (one per DOF) -> a Pinocchio configuration of size ``nq``."""
    q = np.zeros(nq)
    for k, j in enumerate(joints):
        if j.kind == "continuous":
            q[j.idx_q], q[j.idx_q + 1] = math.cos(s[k]), math.sin(s[k])
        else:
            q[j.idx_q] = s[k]
    return q


def coordinates_of_q(joints: Sequence[JointInfo], q: np.ndarray) -> np.ndarray:
    """A Pinocchio configuration -> joint coordinates (continuous joints as angles)."""
    return np.array([math.atan2(q[j.idx_q + 1], q[j.idx_q]) if j.kind == "continuous"
                     else q[j.idx_q] for j in joints])
