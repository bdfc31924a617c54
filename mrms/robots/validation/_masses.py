"""Cross-check of the masses in the Pinocchio model against the URDF's masses."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import defaultdict
from typing import TYPE_CHECKING

from mrms.robots.validation._findings import Finding, _link, _names, _q, _Report
from mrms.robots.validation._numbers import _parse_float

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["check_model_masses"]


_MASS_RTOL = 1e-9  # relative tolerance comparing Pinocchio body masses with XML masses


def _xml_masses(root: ET.Element) -> dict[str, tuple[float | None, str | None]]:
    """Map each link to ``(mass, text)``.

    The mass is ``0.0`` without ``<inertial>`` or ``<mass>``, and ``None`` if
    its text is not a finite number (Pinocchio then drops it).
    """
    masses: dict[str, tuple[float | None, str | None]] = {}
    for link_el in root.findall("link"):
        name = link_el.get("name") or ""
        if not name or name in masses:
            continue
        mass_el = link_el.find("inertial/mass")
        text = mass_el.get("value") if mass_el is not None else None
        value, status = _parse_float(text)
        masses[name] = (0.0, None) if status == "missing" else (
            value if status == "ok" else None, text
        )
    return masses


def check_model_masses(model: pin.Model, root: ET.Element, *, source: str) -> list[Finding]:
    """Find URDF masses that Pinocchio dropped or changed.

    Pinocchio merges each link attached by a fixed joint into the body of its
    nearest movable ancestor (the root link goes into body 0, the universe).
    For each body, this adds up the XML masses of the links whose body frames
    sit on it and compares the sum with ``model.inertias[i].mass``.

    Args:
        model: The model built from ``root``, e.g. by ``pin.buildModelFromXML``.
        root: The ``<robot>`` element the model was built from.
        source: The name of the URDF file, used in messages.

    Returns:
        ``"mass-zeroed"`` errors for links with a non-zero XML mass whose body
        has mass 0 in Pinocchio, or whose mass text Pinocchio could not parse;
        ``"mass-mismatch"`` and ``"mass-total-mismatch"`` errors for bodies
        (or a total) that differ from the XML sum; ``"mass-unmapped"``
        warnings for links with mass but no body frame in the model.
    """
    report = _Report(source)
    with report.guarded("mass check"):
        _compare_masses(model, root, report)
    return report.findings


def _compare_masses(model: pin.Model, root: ET.Element, report: _Report) -> None:
    import pinocchio as pin

    xml = _xml_masses(root)
    body_links: dict[int, list[str]] = defaultdict(list)
    mapped: set[str] = set()
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.name in xml and frame.name not in mapped:
            body_links[int(frame.parentJoint)].append(frame.name)
            mapped.add(frame.name)
    for joint_id, names in sorted(body_links.items()):
        body_mass = float(model.inertias[joint_id].mass)
        body = f"body of joint {_q(model.names[joint_id])}"
        intended = [n for n in names if xml[n][0] != 0.0]  # None (unparsable) counts as intended
        xml_sum = math.fsum(xml[n][0] or 0.0 for n in names)
        dropped = [n for n in names if xml[n][0] is None]
        if not math.isfinite(body_mass):
            report.physics("mass-mismatch", _link(names[0]),
                           f"Pinocchio gives the {body} a non-finite mass ({body_mass!r})")
        elif body_mass == 0.0 and intended:
            merged = f", which merges the links {_names(names)}," if len(names) > 1 else ""
            for name in intended:
                report.physics("mass-zeroed", _link(name),
                               f"Pinocchio reports mass 0 for the {body}{merged} although the "
                               f"URDF gives this link mass {_q(xml[name][1], 40)}")
        elif dropped:
            for name in dropped:
                report.physics("mass-zeroed", _link(name),
                               f"Pinocchio could not parse the mass {_q(xml[name][1], 40)} and "
                               "treated the link as massless")
        elif abs(body_mass - xml_sum) > _MASS_RTOL * max(1.0, abs(xml_sum), abs(body_mass)):
            report.physics("mass-mismatch", _link(names[0]),
                           f"Pinocchio's {body} has mass {body_mass!r}, but the URDF masses of "
                           f"the links it merges {_names(names)} add up to {xml_sum!r}")
    for name, (value, text) in xml.items():
        if name not in mapped and value != 0.0:
            report.warn("mass-unmapped", _link(name),
                        f"the link has mass {_q(text, 40)} in the URDF but no body frame in the "
                        "Pinocchio model, so its mass was not checked")
    if not report.findings:
        total_model = math.fsum(float(inertia.mass) for inertia in model.inertias)
        total_xml = math.fsum(v for v, _ in xml.values() if v is not None)
        if abs(total_model - total_xml) > _MASS_RTOL * max(1.0, abs(total_xml)):
            report.physics("mass-total-mismatch", "robot",
                           f"Pinocchio's total mass {total_model!r} differs from the URDF's "
                           f"total mass {total_xml!r}")
