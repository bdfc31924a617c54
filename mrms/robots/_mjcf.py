"""MuJoCo MJCF arms, read with Pinocchio's MJCF parser.

``pinocchio.buildModelFromMJCF`` reads bodies, joints (with their ``range``,
``armature``, ``damping`` and ``frictionloss``) and inertias; it leaves the
effort limits infinite. Real MJCF arms give their torque limits on the
actuators, so :func:`mjcf_effort_limits` reads them: ``forcerange`` (when
force-limited), else for ``motor``/``general`` actuators ``ctrlrange`` times
the gear, and a joint's own ``actuatorfrcrange``. MJCF has no velocity limits.

The file is parsed first with the same refusing XML parser as URDFs (no DTD,
entities or XInclude); its root must be ``<mujoco>``. Physics are checked on
the built model (:func:`check_model_inertias`) since bodies without joints are
merged by Pinocchio; the joint-space mass-matrix check is shared with URDFs.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from mrms.errors import URDFPhysicsError, URDFStructureError
from mrms.robots._conventions import nearest_physical_moments
from mrms.robots.validation import Finding
from mrms.robots.validation._numbers import ABSURD_INERTIA, ABSURD_LENGTH, ABSURD_MASS

__all__ = ["build_mjcf_model", "check_model_inertias", "is_mjcf", "mjcf_effort_limits",
           "mjcf_mimic_groups"]

_FORCE_FROM_CTRL = ("motor", "general")


def is_mjcf(root: ET.Element) -> bool:
    return root.tag == "mujoco"


def build_mjcf_model(path: Path, *, source: str) -> Any:
    import pinocchio as pin

    from mrms.robots import _native_stderr

    try:
        with _native_stderr.captured():
            return pin.buildModelFromMJCF(str(path))
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError/IndexError
        raise URDFStructureError(f"{source}: Pinocchio's MJCF parser could not build a model: "
                                 f"{type(exc).__name__}: "
                                 f"{_native_stderr.exception_reason(exc)}") from exc


def _floats(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.split()]
    except ValueError:
        return None


def mjcf_effort_limits(root: ET.Element) -> dict[str, float]:
    """Joint name -> torque/force limit [N·m or N] from the actuators and joints."""
    limits: dict[str, float] = {}
    for joint in root.iter("joint"):
        rng = _floats(joint.get("actuatorfrcrange"))
        if joint.get("name") and rng and len(rng) == 2 and joint.get("actuatorfrclimited",
                                                                         "true") != "false":
            limits[joint.get("name") or ""] = max(abs(rng[0]), abs(rng[1]))
    actuator_root = root.find("actuator")
    if actuator_root is None:
        return limits
    for act in actuator_root:
        jname = act.get("joint")
        if not jname:
            continue
        force = _floats(act.get("forcerange"))
        ctrl = _floats(act.get("ctrlrange"))
        gear = _floats(act.get("gear")) or [1.0]
        value = None
        if force and len(force) == 2 and act.get("forcelimited", "auto") != "false":
            value = max(abs(force[0]), abs(force[1]))
        elif (act.tag in _FORCE_FROM_CTRL and ctrl and len(ctrl) == 2
              and act.get("ctrllimited", "auto") != "false"):
            value = max(abs(ctrl[0]), abs(ctrl[1])) * abs(gear[0])
        if value is not None and math.isfinite(value) and value > 0:
            limits[jname] = min(value, limits.get(jname, math.inf))
    return limits


def mjcf_mimic_groups(root: ET.Element) -> dict[str, list[str]]:
    """``<equality><joint joint1=A joint2=B>``: B follows A (a mimic pair)."""
    groups: dict[str, list[str]] = {}
    for eq in root.iter("equality"):
        for j in eq.findall("joint"):
            a, b = j.get("joint1"), j.get("joint2")
            if a and b and j.get("active", "true") != "false":
                groups.setdefault(b, []).append(a)
    return groups


def check_model_inertias(model: Any, *, source: str, repair: bool) -> list[Finding]:
    """Per-body physics of a built model: what the URDF validator checks per link.

    Raises:
        URDFPhysicsError: A non-finite, negative or absurd mass, a non-finite,
            absurd or non-positive-definite inertia, or an absurd placement.
    """
    import pinocchio as pin

    findings: list[Finding] = []
    for j in range(1, model.njoints):
        name = model.names[j]
        where = f"{source}: body of joint {name!r}"
        placement = model.jointPlacements[j].translation
        if not np.all(np.isfinite(placement)) or np.max(np.abs(placement)) > ABSURD_LENGTH:
            raise URDFPhysicsError(f"{where}: joint position {placement.tolist()} is not finite "
                                   f"or beyond {ABSURD_LENGTH:g} m")
        inertia = model.inertias[j]
        mass = float(inertia.mass)
        if not math.isfinite(mass) or mass < 0 or mass > ABSURD_MASS:
            raise URDFPhysicsError(f"{where}: mass must be a finite number in "
                                   f"[0, {ABSURD_MASS:g}] [kg], got {mass!r}")
        if mass == 0.0:
            continue
        tensor = np.array(inertia.inertia)
        if not np.all(np.isfinite(tensor)) or np.max(np.abs(tensor)) > ABSURD_INERTIA:
            raise URDFPhysicsError(f"{where}: inertia entries must be finite and below "
                                   f"{ABSURD_INERTIA:g} kg m^2, got {tensor.tolist()}")
        moments, axes = np.linalg.eigh(tensor)
        if moments[0] < -1e-12 * max(abs(moments[2]), 1e-300):
            raise URDFPhysicsError(f"{where}: the inertia tensor must be positive "
                                   f"semi-definite, got principal moments {moments.tolist()}")
        small, middle, large = (float(m) for m in moments)
        if large > small + middle + 1e-9 * (small + middle + large) and small > 0:
            if repair:
                fixed = nearest_physical_moments(moments)
                model.inertias[j] = pin.Inertia(mass, inertia.lever,
                                                axes @ np.diag(fixed) @ axes.T)
                findings.append(Finding(
                    "warning", "inertia-repaired", f"joint {name!r}",
                    f"{where}: principal moments {_fmt(moments)} replaced by the nearest "
                    f"physical ones {_fmt(fixed)} (repair_inertia)", None))
            else:
                findings.append(Finding(
                    "warning", "inertia-triangle", f"joint {name!r}",
                    f"{where}: the principal moments of inertia {_fmt(moments)} break the "
                    "triangle inequality; no rigid body has them. It loads as given; "
                    "repair_inertia=True (--repair-inertia) uses the nearest physical inertia",
                    None))
    return findings


def _fmt(m: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in m) + ")"
