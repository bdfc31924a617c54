"""Structure checks of links, joints, origins, axes, limits and shape sizes."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass

from mrms import _validate as _v
from mrms.errors import URDFError, URDFStructureError
from mrms.robots.validation._findings import _joint, _link, _names, _q, _Report
from mrms.robots.validation._numbers import (
    ABSURD_ANGLE,
    ABSURD_LENGTH,
    AXIS_NORM_RANGE,
    _parse_float,
    _parse_vector,
)

_MOVABLE = frozenset({"revolute", "continuous", "prismatic"})
_LIMITED = frozenset({"revolute", "prismatic"})
_SERIAL_TYPES = ["continuous", "fixed", "prismatic", "revolute"]


@dataclass
class _JointInfo:
    name: str
    element: str
    type: str
    parent: str | None
    child: str | None


def _check_links(root: ET.Element, report: _Report) -> list[str]:
    """Check link names; return the unique names in document order."""
    names: list[str] = []
    link_elements = root.findall("link")
    if not link_elements:
        report.structure("no-links", "robot", "the URDF defines no <link>")
    for index, link_el in enumerate(link_elements, start=1):
        name = link_el.get("name") or ""
        if name:
            names.append(name)
        else:
            report.structure("link-name-missing", f"link #{index}", "the <link> has no name")
    for name, count in Counter(names).items():
        if count > 1:
            report.structure("duplicate-link", _link(name),
                             f"the link name is defined {count} times; link names must be unique")
    return list(dict.fromkeys(names))


def _check_joints(root: ET.Element, links: list[str], report: _Report) -> list[_JointInfo]:
    """Check joint names, types, endpoints, origins, axes and limits."""
    link_set = set(links)
    joints: list[_JointInfo] = []
    names: list[str] = []
    for index, joint_el in enumerate(root.findall("joint"), start=1):
        name = joint_el.get("name") or ""
        element = _joint(name) if name else f"joint #{index}"
        if name:
            names.append(name)
        else:
            report.structure("joint-name-missing", element, "the <joint> has no name")
        jtype = joint_el.get("type") or ""
        if not jtype:
            report.structure("joint-type-missing", element, "the <joint> has no type attribute")
        elif jtype in ("floating", "planar"):
            report.structure("joint-type-unsupported", element,
                             f"joint type {_q(jtype)} is not supported; an arm is a fixed-base "
                             f"serial chain of joints of type {_SERIAL_TYPES}")
        elif jtype not in _MOVABLE and jtype != "fixed":
            report.structure("joint-type-unknown", element,
                             f"unknown joint type {_q(jtype)}; expected one of {_SERIAL_TYPES}"
                             f"{_v.suggest(jtype, _SERIAL_TYPES)}")
        ends: list[str | None] = []
        for role in ("parent", "child"):
            end_el = joint_el.find(role)
            link = (end_el.get("link") or "") if end_el is not None else ""
            if not link:
                report.structure(f"joint-{role}-missing", element,
                                 f"the joint has no <{role} link=...>")
            elif link not in link_set:
                report.structure(f"joint-{role}-missing", element,
                                 f"{role} link {_q(link)} does not exist; links: {_names(links)}")
            ends.append(link if link in link_set else None)
        joints.append(_JointInfo(name or f"#{index}", element, jtype, ends[0], ends[1]))
        _check_origin(joint_el.find("origin"), element, "", URDFStructureError, report)
        _check_axis(joint_el, jtype, element, report)
        _check_limits(joint_el, jtype, element, report)
    for name, count in Counter(names).items():
        if count > 1:
            report.structure("duplicate-joint", _joint(name),
                             f"the joint name is defined {count} times; joint names must be unique")
    if not any(j.type in _MOVABLE for j in joints):
        report.structure("no-movable-joint", "robot",
                         "the URDF has no movable joint (revolute, continuous or prismatic)")
    return joints


def _check_origin(
    origin_el: ET.Element | None,
    element: str,
    where: str,
    cls: type[URDFError],
    report: _Report,
) -> None:
    """Check the xyz and rpy of an ``<origin>``; ``where`` prefixes the message."""
    if origin_el is None:
        return
    for attr in ("xyz", "rpy"):
        text = origin_el.get(attr)
        if text is None:
            continue
        values, status = _parse_vector(text)
        bound, unit = (ABSURD_LENGTH, "m") if attr == "xyz" else (ABSURD_ANGLE, "rad")
        if status == "malformed":
            report.error(cls, "origin-malformed", element,
                         f"{where}origin {attr} must be three numbers, got {_q(text, 60)}")
        elif status == "nonfinite":
            report.error(cls, "origin-nonfinite", element,
                         f"{where}origin {attr} must be finite, got {_q(text, 60)}")
        elif values is not None and max(abs(v) for v in values) > bound:
            report.error(cls, "origin-absurd", element,
                         f"{where}origin {attr} {_q(text, 60)} is beyond {bound:g} {unit}; no "
                         "real arm has such an offset (a typo?)")


def _check_axis(joint_el: ET.Element, jtype: str, element: str, report: _Report) -> None:
    axis_el = joint_el.find("axis")
    if axis_el is None:
        return  # the URDF default, (1, 0, 0)
    text = axis_el.get("xyz")
    if text is None:
        if jtype in _MOVABLE:
            report.structure("axis-zero", element,
                             "the <axis> has no xyz, which Pinocchio reads as the zero axis")
        return
    values, status = _parse_vector(text)
    if status == "malformed":
        report.structure("axis-malformed", element,
                         f"axis xyz must be three numbers, got {_q(text, 60)}")
    elif status == "nonfinite":
        report.structure("axis-nonfinite", element, f"axis xyz must be finite, got {_q(text, 60)}")
    elif values is not None and jtype in _MOVABLE and not any(values):
        report.structure("axis-zero", element, f"the joint axis must be non-zero, got {_q(text)}")
    elif values is not None and jtype in _MOVABLE:
        size = max(abs(v) for v in values)  # not the 2-norm: squaring 1e-300 underflows to 0
        low, high = AXIS_NORM_RANGE
        if not low <= size <= high:
            report.structure("axis-absurd", element,
                             f"the joint axis {_q(text)} has components of size {size:.3g}, "
                             f"outside [{low:g}, {high:g}]; normalizing it is not reliable "
                             "(write a unit vector)")


def _check_limits(joint_el: ET.Element, jtype: str, element: str, report: _Report) -> None:
    limit_el = joint_el.find("limit")
    if limit_el is None:
        if jtype in _LIMITED:
            report.structure("limit-missing", element,
                             f"a {jtype} joint needs <limit effort=... velocity=... lower=... "
                             "upper=...>; Pinocchio refuses the URDF without it")
        return
    values: dict[str, float] = {}
    for attr in ("lower", "upper", "effort", "velocity"):
        text = limit_el.get(attr)
        value, status = _parse_float(text)
        if status == "missing" and attr in ("effort", "velocity"):
            report.structure("limit-incomplete", element,
                             f"the <limit> has no {attr}; Pinocchio refuses the URDF without it")
        elif status == "missing":
            values[attr] = 0.0  # the URDF default
        elif status == "malformed":
            report.structure("limit-malformed", element,
                             f"limit {attr} must be a number, got {_q(text, 60)}")
        elif status == "nonfinite":
            report.structure("limit-nonfinite", element,
                             f"limit {attr} must be finite, got {_q(text, 60)}")
        elif value is not None:
            values[attr] = value
    for attr in ("effort", "velocity"):
        if values.get(attr, 0.0) < 0.0:
            report.structure("limit-negative", element,
                             f"limit {attr} must be >= 0, got {values[attr]!r}")
    if jtype in _LIMITED and "lower" in values and "upper" in values:
        lower, upper = values["lower"], values["upper"]
        if lower > upper:
            report.structure("limit-inverted", element,
                             f"limit lower must be <= upper, got lower={lower!r} > upper={upper!r}")


_SHAPE_SIZES = (  # (shape, attribute, is a 3-vector); mesh scale is optional
    ("box", "size", True),
    ("cylinder", "radius", False),
    ("cylinder", "length", False),
    ("sphere", "radius", False),
    ("mesh", "scale", True),
)


def _check_size_attr(
    text: str | None, what: str, vector: bool, element: str, report: _Report
) -> None:
    """Check a shape size: numbers (three for a vector), finite, and >= 0 except scales."""
    if text is None:
        if not what.endswith("scale"):
            report.structure("geometry-malformed", element, f"the {what} is missing")
        return
    if vector:
        values, status = _parse_vector(text)
    else:
        value, status = _parse_float(text)
        values = None if value is None else [value]
    if status in ("malformed", "missing") or values is None:
        count = "three numbers" if vector else "a number"
        report.structure("geometry-malformed", element, f"{what} must be {count}, got {_q(text)}")
    elif status == "nonfinite":
        report.structure("geometry-malformed", element, f"{what} must be finite, got {_q(text)}")
    elif min(values) < 0.0 and not what.endswith("scale"):  # a negative scale mirrors a mesh
        report.structure("geometry-malformed", element, f"{what} must be >= 0, got {_q(text)}")


def _check_shapes(link_el: ET.Element, report: _Report) -> None:
    """Check the origins and sizes of one link's visual and collision shapes."""
    element = _link(link_el.get("name") or "?")
    for tag in ("visual", "collision"):
        for shape in link_el.findall(tag):
            _check_origin(shape.find("origin"), element, f"{tag} ", URDFStructureError, report)
            for kind, attr, vector in _SHAPE_SIZES:
                for geometry in shape.findall(f"geometry/{kind}"):
                    _check_size_attr(geometry.get(attr), f"{tag} {kind} {attr}", vector, element,
                                     report)
