"""Physics checks of a link's ``<inertial>``: mass and inertia tensor."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from mrms.errors import URDFPhysicsError
from mrms.robots.validation._findings import _link, _q, _Report
from mrms.robots.validation._numbers import ABSURD_INERTIA, ABSURD_MASS, _parse_float
from mrms.robots.validation._structure import _check_origin

_TRIANGLE_RTOL = 1e-9  # relative tolerance of the triangle inequality on principal moments
_PD_RTOL = 1e-12  # smallest principal moment must exceed this fraction of the largest
#: The start of the mass findings (the message catalogue of mrms._validate).
_MASS_RANGE = "mass must be a finite number >= 0"


def _check_inertial(link_el: ET.Element, report: _Report, parent_type: str | None = "") -> None:
    """Check one link's ``<inertial>``: its origin, mass and inertia tensor.

    ``parent_type`` is the type of the joint whose child the link is (``None``
    for the root link, ``""`` if unknown). A mass of exactly 0 is a massless
    link: on the root link pybullet's "static base" (the fixed base carries no
    dynamics), on a fixed joint a frame, on a movable joint a link whose
    joint's inertia the load-time mass-matrix check judges. The loader drops
    such an ``<inertial>`` (a tensor without mass is no rigid body).
    """
    element = _link(link_el.get("name") or "?")
    inertials = link_el.findall("inertial")
    if len(inertials) > 1:
        report.physics("inertial-duplicate", element, "the link has more than one <inertial>")
    if not inertials:
        return  # massless (e.g. a tool frame); fine
    inertial = inertials[0]
    _check_origin(inertial.find("origin"), element, "inertial ", URDFPhysicsError, report)
    mass_el = inertial.find("mass")
    text = mass_el.get("value") if mass_el is not None else None
    mass, status = _parse_float(text)
    zero_tensor = _is_zero_inertia(inertial.find("inertia"))
    if mass == 0.0 and status == "ok":
        _massless(report, element, parent_type, zero_tensor)
        return
    if status == "missing":
        report.physics("mass-missing", element,
                       "the <inertial> has no <mass value=...> (Pinocchio would silently make "
                       "the link massless)")
    elif status == "malformed":
        report.physics("mass-malformed", element, f"{_MASS_RANGE}, got {_q(text)}")
    elif status == "nonfinite":
        report.physics("mass-nonfinite", element, f"{_MASS_RANGE}, got {mass!r}")
    elif mass is not None and mass < 0.0:
        report.physics("mass-nonpositive", element, f"{_MASS_RANGE}, got {mass!r}")
    elif mass is not None and mass > ABSURD_MASS:
        report.physics("mass-absurd", element,
                       f"mass {mass!r} kg is beyond {ABSURD_MASS:g} kg; no arm link weighs that "
                       "(a typo or a unit error?)")
    if zero_tensor and status == "ok" and mass is not None and mass > 0.0:
        report.warn("inertia-point-mass", element,
                    f"the inertia tensor is zero, so the link is a point mass ({mass!r} kg); "
                    "Pinocchio accepts this, but check that it is intended")
        return
    _check_inertia(inertial.find("inertia"), element, report)


def _massless(report: _Report, element: str, parent_type: str | None, zero_tensor: bool) -> None:
    tensor = ("" if zero_tensor else
              " and a non-zero inertia tensor, which no massless body can have; the tensor is "
              "ignored")
    if parent_type is None:
        report.info("static-base", element,
                    f"the root link has mass 0{tensor}: pybullet's static base. A fixed base "
                    "carries no dynamics, so the arm is unaffected")
    elif parent_type == "fixed" or parent_type == "":
        if not zero_tensor:  # mass 0 and a zero tensor is a plain tool frame (UR's tool0): silent
            report.info("massless-frame", element,
                        f"mass 0{tensor}; treated as a massless frame on its fixed joint")
    else:
        report.warn("massless-link", element,
                    f"mass 0{tensor}; the link is massless. The load-time mass-matrix check "
                    "refuses the arm if a joint is left with no inertia")


def _is_zero_inertia(inertia_el: ET.Element | None) -> bool:
    if inertia_el is None:
        return False
    attrs = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    return all(_parse_float(inertia_el.get(a)) == (0.0, "ok") for a in attrs)


def _check_inertia(inertia_el: ET.Element | None, element: str, report: _Report) -> None:
    if inertia_el is None:
        report.physics("inertia-missing", element,
                       "the <inertial> has no <inertia ixx=... ixy=... ixz=... iyy=... iyz=... "
                       "izz=...>")
        return
    values: dict[str, float] = {}
    malformed: list[str] = []
    nonfinite: list[str] = []
    for attr in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        text = inertia_el.get(attr)
        value, status = _parse_float(text)
        if status == "ok" and value is not None:
            values[attr] = value
        elif status == "nonfinite":
            nonfinite.append(f"{attr}={value!r}")
        else:
            malformed.append(f"{attr}={_q(text, 30) if text is not None else 'missing'}")
    if malformed:
        report.physics("inertia-malformed", element,
                       f"inertia entries must be numbers, got {', '.join(malformed)}")
    if nonfinite:
        report.physics("inertia-nonfinite", element,
                       f"inertia entries must be finite, got {', '.join(nonfinite)}")
    if malformed or nonfinite:
        return
    big = [f"{a}={v!r}" for a, v in values.items() if abs(v) > ABSURD_INERTIA]
    if big:
        report.physics("inertia-absurd", element,
                       f"inertia entries beyond {ABSURD_INERTIA:g} kg m^2: {', '.join(big)} (a "
                       "typo or a unit error?)")
        return
    ixx, ixy, ixz, iyy, iyz, izz = (values[k] for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    scale = float(np.max(np.abs(matrix)))
    # Scaling first keeps eigvalsh from overflowing on entries near 1e308.
    moments = np.linalg.eigvalsh(matrix / scale) * scale if scale > 0.0 else np.zeros(3)
    shown = "(" + ", ".join(f"{m:.6g}" for m in moments) + ")"
    if not np.all(np.isfinite(moments)) or moments[0] <= _PD_RTOL * abs(moments[2]):
        report.physics("inertia-not-pd", element,
                       f"the inertia tensor must be positive definite, got principal moments "
                       f"{shown}; repair_inertia=True (--repair-inertia) replaces it by the "
                       "nearest physical inertia")
        return
    small, middle, large = (float(m) for m in moments)
    if large > small + middle + _TRIANGLE_RTOL * (small + middle + large):
        report.warn("inertia-triangle", element,
                    f"the principal moments of inertia {shown} break the triangle inequality "
                    f"({large:.6g} > {small:.6g} + {middle:.6g}); no rigid body has them. The "
                    "mass matrix stays positive definite, so it loads as given; "
                    "repair_inertia=True (--repair-inertia) uses the nearest physical inertia")
