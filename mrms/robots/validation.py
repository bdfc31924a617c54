"""Validation of untrusted URDF files before Pinocchio sees them.

URDFs come from strangers, so mrms checks them itself, in three steps. Every
message has the form ``"<source>: <element>: <what is wrong>, got <value>"``.

1. :func:`read_urdf_bytes` and :func:`parse_urdf` refuse oversized, binary,
   malformed and hostile XML. A pre-scan of the raw text refuses every
   ``<!DOCTYPE`` and ``<!ENTITY`` (entity-expansion bombs, XXE, parameter
   entities, external DTDs) and XInclude *before* anything can be expanded.
   The document is then parsed by an expat parser whose DTD, entity and
   external-reference handlers all refuse, so nothing is ever fetched from
   the file system or the network.
2. :func:`validate_urdf_tree` checks the structure (a fixed-base serial
   chain), the physics (masses, inertia tensors), the shape sizes and the
   mesh references (no path may leave the allowed roots). It returns one
   :class:`Finding` per problem, and :func:`raise_for_errors` raises the
   first error as the matching :mod:`mrms.errors` exception.
3. :func:`check_model_masses` compares the model Pinocchio built with the XML
   masses, to catch masses the parser dropped without raising.

Policy for things real arm URDFs do. An ``<inertial>`` with mass 0 and an
all-zero tensor is a massless frame, the same as having no ``<inertial>``
(Panda, UR and Kinova mark their tool frames this way). A positive mass with
an all-zero tensor is a point mass, which gets a warning (TALOS's
force-torque sensor links). A branch is a warning only when at least two
child joints lead to movable joints (gripper fingers); fixed side branches to
frames do not count.

Finding codes. Errors:

* structure (:class:`~mrms.errors.URDFStructureError`): ``robot-name-missing``,
  ``no-links``, ``link-name-missing``, ``duplicate-link``, ``joint-name-missing``,
  ``duplicate-joint``, ``joint-type-missing``, ``joint-type-unsupported``
  (floating, planar), ``joint-type-unknown``, ``joint-parent-missing``,
  ``joint-child-missing``, ``link-multiple-parents``, ``several-roots``,
  ``cycle``, ``no-movable-joint``, ``origin-malformed``, ``origin-nonfinite``,
  ``axis-malformed``, ``axis-nonfinite``, ``axis-zero``, ``limit-missing``,
  ``limit-incomplete``, ``limit-malformed``, ``limit-nonfinite``,
  ``limit-negative``, ``limit-inverted``, ``geometry-malformed``,
  ``mesh-filename-missing``;
* physics (:class:`~mrms.errors.URDFPhysicsError`): ``inertial-duplicate``,
  ``mass-missing``, ``mass-malformed``, ``mass-nonfinite``, ``mass-nonpositive``,
  ``inertia-missing``, ``inertia-malformed``, ``inertia-nonfinite``,
  ``inertia-not-pd``, ``inertia-triangle``, and from :func:`check_model_masses`
  ``mass-zeroed``, ``mass-mismatch``, ``mass-total-mismatch`` (``origin-*``
  inside an ``<inertial>`` are physics errors too);
* ``mesh-escape`` (:class:`~mrms.errors.URDFSecurityError`) and
  ``mesh-missing`` (:class:`~mrms.errors.MeshNotFoundError`);
* ``root-not-robot`` (:class:`~mrms.errors.URDFSyntaxError`) and
  ``internal-error`` (:class:`~mrms.errors.URDFError`, a bug in this module).

Warnings: ``tree-branch``, ``massless-subtree``, ``inertia-point-mass``,
``mass-unmapped``.

What Pinocchio 4.1 (with urdfdom) does with bad input, as measured with
``pin.buildModelFromXML``:

* ``mass="0"`` is accepted silently, and the body gets mass 0.
* ``mass="-1"`` is accepted silently, and the negative mass is kept. A link
  merged through a fixed joint adds its mass to the parent body, so a -1 kg
  tool on a 1 kg link gives a body of 0 kg.
* ``mass="nan"``, ``"inf"``, ``"abc"``, ``"1.0 "`` (trailing space), a
  missing ``<mass>`` and a non-finite inertial ``<origin>`` all make urdfdom
  print ``Could not parse inertial element for Link [l1]`` to stderr. It then
  drops the whole ``<inertial>``, so the link silently becomes massless
  (0 kg). No exception is raised.
* An ``<inertial>`` without ``<inertia>`` keeps its mass but has zero
  rotational inertia. Tensors that are not positive definite, or that break
  the triangle inequality, are accepted silently.
* A zero axis (``<axis xyz="0 0 0"/>`` or ``<axis/>``) gives a
  ``JointModelRevoluteUnaligned`` about a zero vector, silently.
* ``lower > upper`` is accepted silently. A negative effort or velocity
  raises ``ValueError("Some components of min_effort are greater than
  max_effort")``.
* A revolute or prismatic joint without ``<limit>``, a ``<limit>`` without
  ``effort`` or ``velocity``, a robot without a name, a joint type with stray
  whitespace, and non-finite or wrong-length origins, axes or box sizes all
  raise ``ValueError("The XML stream does not contain a valid URDF model.")``,
  which does not say what is wrong. That is why a missing limit is an error
  here, not a warning.
"""

from __future__ import annotations

import logging
import math
import re
import xml.etree.ElementTree as ET
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Literal, NoReturn
from xml.parsers import expat

import numpy as np

from mrms.errors import (
    MeshNotFoundError,
    URDFError,
    URDFPhysicsError,
    URDFSecurityError,
    URDFStructureError,
    URDFSyntaxError,
)

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = [
    "MAX_URDF_BYTES",
    "Finding",
    "check_model_masses",
    "parse_urdf",
    "raise_for_errors",
    "read_urdf_bytes",
    "resolve_mesh_path",
    "validate_urdf_tree",
]

_log = logging.getLogger(__name__)

MAX_URDF_BYTES: int = 20 * 1024 * 1024
"""Largest URDF accepted [bytes] (20 MiB); real arm URDFs are well under 1 MiB."""

_MAX_XML_DEPTH = 64  # URDFs nest about 5 elements deep
_TRIANGLE_RTOL = 1e-9  # relative tolerance of the triangle inequality on principal moments
_PD_RTOL = 1e-12  # smallest principal moment must exceed this fraction of the largest
_MASS_RTOL = 1e-9  # relative tolerance comparing Pinocchio body masses with XML masses
_MAX_LISTED = 12  # at most this many names are listed in one message

_MOVABLE = frozenset({"revolute", "continuous", "prismatic"})
_LIMITED = frozenset({"revolute", "prismatic"})
_SERIAL_TYPES = ["continuous", "fixed", "prismatic", "revolute"]
_XINCLUDE_NS = "http://www.w3.org/2001/XInclude"

_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NONFINITE_RE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_DOCTYPE_RE = re.compile(r"<!\s{0,64}DOCTYPE\b", re.IGNORECASE)
_EXTERNAL_DTD_RE = re.compile(
    r"<!\s{0,64}DOCTYPE\s{1,64}[^\s\[>]{1,256}\s{1,64}(?:SYSTEM|PUBLIC)\b", re.IGNORECASE
)
_ENTITY_RE = re.compile(
    r"<!\s{0,64}ENTITY\s{1,64}(%\s{1,64})?([^\s>]{0,256})\s{0,64}(SYSTEM\b|PUBLIC\b)?",
    re.IGNORECASE,
)
_XINCLUDE_RE = re.compile(r"<\s{0,64}xi:include\b|www\.w3\.org/2001/xinclude", re.IGNORECASE)

_Severity = Literal["error", "warning", "info"]


@dataclass(frozen=True)
class Finding:
    """One problem found in a URDF.

    Attributes:
        severity: ``"error"`` (the URDF is refused), ``"warning"`` (usable,
            but probably not what the author meant) or ``"info"``.
        code: Short stable identifier, e.g. ``"mass-nonpositive"``.
        element: The offending element, e.g. ``"link 'link2'"``,
            ``"joint 'elbow'"``, ``"robot"`` or ``"file"``.
        message: A full sentence naming the file and the element.
        error_type: The exception class to raise for an error; ``None`` for
            warnings and infos.
    """

    severity: _Severity
    code: str
    element: str
    message: str
    error_type: type[URDFError] | None

    def __post_init__(self) -> None:
        """Check that the severity and the error type agree.

        Raises:
            ValueError: If the severity is unknown, if an error has no
                exception class, or if a warning or info has one.
        """
        if self.severity not in ("error", "warning", "info"):
            raise ValueError(f"Finding.severity must be error, warning or info: {self.severity!r}")
        if (self.severity == "error") != (self.error_type is not None):
            raise ValueError("Finding.error_type must be set for errors and only for errors")


def raise_for_errors(findings: Sequence[Finding]) -> None:
    """Raise the exception of the first error finding, if there is one.

    The message is the first error's message; when there are more errors, a
    short list of their codes and elements is appended in brackets.

    Args:
        findings: Findings from :func:`validate_urdf_tree` or
            :func:`check_model_masses`.

    Raises:
        URDFError: The first error's ``error_type`` (a subclass of
            :class:`~mrms.errors.URDFError`) with its message.
    """
    errors = [f for f in findings if f.severity == "error"]
    if not errors:
        return
    message = errors[0].message
    rest = errors[1:]
    if rest:
        listed = "; ".join(f"{f.code} at {f.element}" for f in rest[:_MAX_LISTED])
        if len(rest) > _MAX_LISTED:
            listed += f"; ... ({len(rest) - _MAX_LISTED} more)"
        message += f" [{len(rest)} more error(s): {listed}]"
    raise (errors[0].error_type or URDFError)(message)


# --------------------------------------------------------------------------- helpers


def _q(name: object, limit: int = 80) -> str:
    """Quote a name taken from the file for a message, keeping it short."""
    text = str(name)
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _names(names: Sequence[str], limit: int = 80) -> str:
    """Format names for a message as a list, eliding a long tail."""
    shown = ", ".join(_q(n, limit) for n in names[:_MAX_LISTED])
    if len(names) > _MAX_LISTED:
        shown += f", ... ({len(names) - _MAX_LISTED} more)"
    return f"[{shown}]"


def _link(name: str) -> str:
    return f"link {_q(name)}"


def _joint(name: str) -> str:
    return f"joint {_q(name)}"


@dataclass
class _Report:
    """Collects findings for one source, formatting the messages."""

    source: str
    findings: list[Finding] = field(default_factory=list)

    def error(self, cls: type[URDFError], code: str, element: str, what: str) -> None:
        message = f"{self.source}: {element}: {what}"
        self.findings.append(Finding("error", code, element, message, cls))

    def structure(self, code: str, element: str, what: str) -> None:
        self.error(URDFStructureError, code, element, what)

    def physics(self, code: str, element: str, what: str) -> None:
        self.error(URDFPhysicsError, code, element, what)

    def warn(self, code: str, element: str, what: str) -> None:
        self.findings.append(
            Finding("warning", code, element, f"{self.source}: {element}: {what}", None)
        )

    def has(self, *codes: str) -> bool:
        return any(f.code in codes for f in self.findings)


def _parse_float(text: str | None) -> tuple[float | None, str]:
    """Parse a number the way urdfdom accepts it (no ``1_0``, no ``0x1``).

    Returns:
        ``(value, status)`` with status ``"ok"``, ``"missing"``, ``"nonfinite"``
        (NaN, inf or overflow; the value is that float) or ``"malformed"``
        (the value is ``None``).
    """
    if text is None:
        return None, "missing"
    text = text.lstrip()  # urdfdom skips leading whitespace but refuses trailing text
    if _NONFINITE_RE.fullmatch(text):
        return float(text), "nonfinite"
    if not _FLOAT_RE.fullmatch(text):
        return None, "malformed"
    value = float(text)
    return value, "ok" if math.isfinite(value) else "nonfinite"


def _parse_vector(text: str) -> tuple[list[float] | None, str]:
    """Parse a whitespace-separated 3-vector; statuses as :func:`_parse_float`."""
    parts = text.split()
    if len(parts) != 3:
        return None, "malformed"
    parsed = [_parse_float(p) for p in parts]
    if any(v is None for v, _ in parsed):
        return None, "malformed"
    values = [v for v, _ in parsed if v is not None]
    return values, "nonfinite" if any(s == "nonfinite" for _, s in parsed) else "ok"


# --------------------------------------------------------------------------- reading and parsing


def read_urdf_bytes(path: Path) -> bytes:
    """Read a URDF file, refusing oversized, binary and unreadable files.

    Args:
        path: The URDF file.

    Returns:
        The raw bytes: UTF-8 text without NUL bytes, at most
        :data:`MAX_URDF_BYTES` long.

    Raises:
        URDFSyntaxError: If the file does not exist, is not a regular file,
            cannot be read, is empty, or is binary (NUL bytes or not UTF-8).
        URDFSecurityError: If the file is larger than :data:`MAX_URDF_BYTES`.
    """
    path = Path(path)
    source = str(path)
    try:
        if not path.is_file():  # also refuses FIFOs and devices, which could block or never end
            what = "is a directory" if path.is_dir() else "does not exist or is not a regular file"
            raise URDFSyntaxError(f"{source}: file: cannot read the URDF: the path {what}")
        with path.open("rb") as handle:
            data = handle.read(MAX_URDF_BYTES + 1)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise URDFSyntaxError(f"{source}: file: cannot read the URDF ({reason})") from exc
    _check_size(len(data), source)
    _decode_text(data, source=source)
    return data


def _check_size(size: int, source: str) -> None:
    if size > MAX_URDF_BYTES:
        raise URDFSecurityError(
            f"{source}: file: the URDF is larger than the limit of {MAX_URDF_BYTES} bytes; refused"
        )


def _decode_text(data: bytes, *, source: str) -> str:
    """Decode URDF bytes as UTF-8, refusing empty and binary data."""
    if not data.strip():
        raise URDFSyntaxError(f"{source}: file: the URDF is empty (no XML content)")
    nul = data.find(b"\x00")
    if nul >= 0:
        raise URDFSyntaxError(
            f"{source}: file: the URDF has a NUL byte at offset {nul}; binary file, not XML"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise URDFSyntaxError(
            f"{source}: file: the URDF is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
            f"{exc.start}); binary file or unsupported encoding"
        ) from exc


def _prescan(text: str, *, source: str) -> None:
    """Refuse DTDs, entities and XInclude by looking at the raw text.

    This runs before any parser sees the document, so an expansion bomb
    costs one linear scan and nothing is ever expanded or fetched.
    """
    kinds: dict[str, list[str]] = defaultdict(list)
    first = None
    for match in _ENTITY_RE.finditer(text):
        first = match.start() if first is None else first
        kind = "parameter" if match.group(1) else "external" if match.group(3) else "internal"
        kinds[kind].append(match.group(2))
    found = [
        f"{len(kinds[k])} {k} entity declaration(s) {_names(kinds[k])}"
        for k in ("external", "parameter", "internal")
        if kinds[k]
    ]
    if _EXTERNAL_DTD_RE.search(text):
        found.insert(0, "an external DTD (<!DOCTYPE ... SYSTEM/PUBLIC ...>)")
    doctype = _DOCTYPE_RE.search(text)
    if doctype is not None and not found:
        found.append("a document type declaration (<!DOCTYPE ...>)")
    if found:
        start = doctype.start() if doctype is not None else first or 0
        raise URDFSecurityError(
            f"{source}: file: refused before parsing: line {text.count(chr(10), 0, start) + 1} "
            f"starts a DTD with {'; '.join(found)}. DOCTYPE, entity and external DTD declarations "
            "are not allowed in a URDF (entity-expansion bombs, external entity file disclosure)"
        )
    xinclude = _XINCLUDE_RE.search(text)
    if xinclude is not None:
        raise URDFSecurityError(
            f"{source}: file: refused before parsing: XInclude (xi:include or the {_XINCLUDE_NS} "
            f"namespace) at line {text.count(chr(10), 0, xinclude.start()) + 1}; a URDF may not "
            "include other files"
        )


class _Refused(Exception):
    """Raised from an expat handler to abort parsing a hostile document."""


def parse_urdf(data: bytes | str, *, source: str) -> ET.Element:
    """Parse URDF text safely into an element tree.

    No DTD is processed, no entity is declared or expanded, and nothing is
    fetched from the file system or the network. Works for SRDF too (its
    root is also ``<robot>``).

    Args:
        data: The URDF document, as bytes (must be UTF-8) or as a string.
        source: The name of the file (or another label) used in messages.

    Returns:
        The ``<robot>`` root element.

    Raises:
        URDFSecurityError: On DOCTYPE, entity, external DTD or XInclude
            content, on elements nested more than 64 deep, or if the
            document is larger than :data:`MAX_URDF_BYTES`.
        URDFSyntaxError: On empty, whitespace-only, binary, malformed or
            truncated input (naming the line and column), or if the root
            element is not ``<robot>``.
    """
    if isinstance(data, str):
        if "\x00" in data:
            raise URDFSyntaxError(f"{source}: file: the URDF has a NUL character; not XML text")
        try:
            raw = data.encode("utf-8")
        except UnicodeEncodeError as exc:
            raise URDFSyntaxError(
                f"{source}: file: the URDF text has an unencodable character at offset {exc.start}"
            ) from exc
    elif isinstance(data, (bytes, bytearray, memoryview)):
        raw = bytes(data)
    else:
        raise TypeError(f"parse_urdf expects bytes or str, got {type(data).__name__}")
    _check_size(len(raw), source)
    _prescan(_decode_text(raw, source=source), source=source)
    root = _expat_parse(raw, source=source)
    if root.tag != "robot":
        raise URDFSyntaxError(
            f"{source}: file: the root element is <{root.tag[:80]}>, expected <robot>; not a URDF"
        )
    return root


def _expat_parse(raw: bytes, *, source: str) -> ET.Element:
    """Parse with an expat parser whose DTD and entity handlers all refuse."""
    builder = ET.TreeBuilder()
    # The explicit encoding overrides the XML declaration, so a document cannot
    # switch to e.g. UTF-7 to hide markup from the pre-scan.
    parser = expat.ParserCreate(encoding="utf-8")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    depth = 0

    def refuse(what: str) -> Callable[..., NoReturn]:
        def handler(*_args: object) -> NoReturn:
            raise _Refused(what)

        return handler

    def start(tag: str, attrs: dict[str, str]) -> None:
        nonlocal depth
        depth += 1
        if depth > _MAX_XML_DEPTH:
            raise _Refused(f"elements nested more than {_MAX_XML_DEPTH} deep")
        if tag == "xi:include":
            raise _Refused("an XInclude element (<xi:include>)")
        if any(k.startswith("xmlns") and "xinclude" in v.lower() for k, v in attrs.items()):
            raise _Refused(f"the XInclude namespace ({_XINCLUDE_NS})")
        builder.start(tag, attrs)

    def end(tag: str) -> None:
        nonlocal depth
        depth -= 1
        builder.end(tag)

    parser.StartDoctypeDeclHandler = refuse("a document type declaration (<!DOCTYPE ...>)")
    parser.EntityDeclHandler = refuse("an entity declaration")
    parser.UnparsedEntityDeclHandler = refuse("an unparsed entity declaration")
    parser.ExternalEntityRefHandler = refuse("an external entity reference")
    parser.NotationDeclHandler = refuse("a notation declaration")
    parser.ElementDeclHandler = refuse("an element declaration")
    parser.AttlistDeclHandler = refuse("an attribute list declaration")
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = builder.data
    parser.buffer_text = True
    try:
        parser.Parse(raw, True)
    except _Refused as exc:
        raise URDFSecurityError(
            f"{source}: file: refused at line {parser.CurrentLineNumber}: the XML contains {exc}, "
            "which is not allowed in a URDF"
        ) from exc
    except expat.ExpatError as exc:
        raise URDFSyntaxError(
            f"{source}: file: malformed XML at line {exc.lineno}, column {exc.offset + 1}: "
            f"{expat.ErrorString(exc.code)}"
        ) from exc
    except (ValueError, RecursionError, MemoryError) as exc:
        raise URDFSyntaxError(f"{source}: file: the XML cannot be parsed ({exc})") from exc
    return builder.close()


# --------------------------------------------------------------------------- tree validation


@dataclass
class _JointInfo:
    name: str
    element: str
    type: str
    parent: str | None
    child: str | None


def validate_urdf_tree(
    root: ET.Element,
    *,
    source: str,
    base_dir: Path | None,
    package_dirs: Sequence[Path],
    check_meshes: bool,
) -> list[Finding]:
    """Check a parsed URDF for structural, physical and mesh problems.

    Args:
        root: The ``<robot>`` element returned by :func:`parse_urdf`.
        source: The name of the file, used in messages.
        base_dir: Directory that relative mesh paths are relative to (the
            URDF's directory); ``None`` if the URDF did not come from a file.
        package_dirs: Directories holding ROS packages: ``package://pkg/x``
            is looked up as ``<dir>/pkg/x``.
        check_meshes: Whether every mesh file must exist. Mesh paths that
            leave the allowed roots are errors either way.

    Returns:
        One finding per problem: structure first, then physics, then meshes.
        A list without errors means the URDF may be given to Pinocchio.
    """
    report = _Report(source)
    try:
        if root.tag != "robot":
            report.error(URDFSyntaxError, "root-not-robot", "file",
                         f"the root element is <{str(root.tag)[:80]}>, expected <robot>")
            return report.findings
        if not root.get("name"):
            report.structure("robot-name-missing", "robot",
                             "the <robot> element has no name attribute (Pinocchio needs one)")
        links = _check_links(root, report)
        joints = _check_joints(root, links, report)
        _check_graph(links, joints, report)
        for link_el in root.findall("link"):
            _check_link(link_el, report)
        _check_subtrees(root, links, joints, report)
        _check_meshes(root, base_dir, package_dirs, check_meshes, report)
    except Exception as exc:  # a crash here is a bug: report it as an error, never pass the URDF
        _log.exception("internal error while validating %s", source)
        report.error(URDFError, "internal-error", "file",
                     f"the validator failed ({type(exc).__name__}); this is a bug in mrms")
    return report.findings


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
                             f"unknown joint type {_q(jtype)}; expected one of {_SERIAL_TYPES}")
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
        _, status = _parse_vector(text)
        if status == "malformed":
            report.error(cls, "origin-malformed", element,
                         f"{where}origin {attr} must be three numbers, got {_q(text, 60)}")
        elif status == "nonfinite":
            report.error(cls, "origin-nonfinite", element,
                         f"{where}origin {attr} must be finite, got {_q(text, 60)}")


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


def _check_graph(links: list[str], joints: list[_JointInfo], report: _Report) -> None:
    """Check the kinematic graph: one root, no cycle, one parent per link."""
    parents: dict[str, list[str]] = defaultdict(list)
    children: dict[str, list[str]] = defaultdict(list)
    for joint in joints:
        if joint.parent is not None and joint.child is not None:
            parents[joint.child].append(joint.name)
            children[joint.parent].append(joint.child)
    for link in links:
        if len(parents[link]) > 1:
            report.structure("link-multiple-parents", _link(link),
                             f"the link is the child of {len(parents[link])} joints "
                             f"{_names(parents[link])}; a link has at most one parent joint")
    roots = [link for link in links if not parents[link]]
    if len(roots) > 1:
        report.structure("several-roots", "robot",
                         f"the URDF has {len(roots)} root links (links that are no joint's child) "
                         f"{_names(roots)}; an arm has exactly one base link")
    for cycle in _find_cycles(links, children):
        report.structure("cycle", _link(cycle[0]),
                         f"the joints form a cycle through the links {_names(cycle)}; a URDF "
                         "must be a tree")


def _find_cycles(links: list[str], children: dict[str, list[str]]) -> list[list[str]]:
    """Find cycles by an iterative depth-first search, one per back edge."""
    state = dict.fromkeys(links, 0)  # 0 unvisited, 1 on the current path, 2 done
    cycles: list[list[str]] = []
    seen: set[frozenset[str]] = set()
    for start in links:
        if state[start]:
            continue
        path = [start]
        stack = [iter(children.get(start, ()))]
        state[start] = 1
        while stack:
            child = next(stack[-1], None)
            if child is None:
                stack.pop()
                state[path.pop()] = 2
            elif state.get(child) == 1:
                cycle = path[path.index(child):]
                if frozenset(cycle) not in seen:
                    seen.add(frozenset(cycle))
                    cycles.append(cycle)
            elif state.get(child) == 0:
                state[child] = 1
                path.append(child)
                stack.append(iter(children.get(child, ())))
    return cycles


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


def _check_link(link_el: ET.Element, report: _Report) -> None:
    """Check one link's ``<inertial>`` and the origins and sizes of its shapes."""
    element = _link(link_el.get("name") or "?")
    for tag in ("visual", "collision"):
        for shape in link_el.findall(tag):
            _check_origin(shape.find("origin"), element, f"{tag} ", URDFStructureError, report)
            for kind, attr, vector in _SHAPE_SIZES:
                for geometry in shape.findall(f"geometry/{kind}"):
                    _check_size_attr(geometry.get(attr), f"{tag} {kind} {attr}", vector, element,
                                     report)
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
    if mass == 0.0 and status == "ok" and zero_tensor:
        return  # mass 0 and a zero tensor: an explicitly massless frame (e.g. UR's tool0)
    if status == "missing":
        report.physics("mass-missing", element,
                       "the <inertial> has no <mass value=...> (Pinocchio would silently make "
                       "the link massless)")
    elif status == "malformed":
        report.physics("mass-malformed", element, f"mass must be > 0 and finite, got {_q(text)}")
    elif status == "nonfinite":
        report.physics("mass-nonfinite", element, f"mass must be > 0 and finite, got {mass!r}")
    elif mass is not None and mass <= 0.0:
        report.physics("mass-nonpositive", element, f"mass must be > 0 and finite, got {mass!r}")
    if zero_tensor and status == "ok" and mass is not None and mass > 0.0:
        report.warn("inertia-point-mass", element,
                    f"the inertia tensor is zero, so the link is a point mass ({mass!r} kg); "
                    "Pinocchio accepts this, but check that it is intended")
        return
    _check_inertia(inertial.find("inertia"), element, report)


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
    ixx, ixy, ixz, iyy, iyz, izz = (values[k] for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    scale = float(np.max(np.abs(matrix)))
    # Scaling first keeps eigvalsh from overflowing on entries near 1e308.
    moments = np.linalg.eigvalsh(matrix / scale) * scale if scale > 0.0 else np.zeros(3)
    shown = "(" + ", ".join(f"{m:.6g}" for m in moments) + ")"
    if not np.all(np.isfinite(moments)) or moments[0] <= _PD_RTOL * abs(moments[2]):
        report.physics("inertia-not-pd", element,
                       f"the inertia tensor must be positive definite, got principal moments "
                       f"{shown}")
        return
    small, middle, large = (float(m) for m in moments)
    if large > small + middle + _TRIANGLE_RTOL * (small + middle + large):
        report.physics("inertia-triangle", element,
                       f"the principal moments of inertia {shown} break the triangle inequality "
                       f"({large:.6g} > {small:.6g} + {middle:.6g}); no rigid body has them")


def _check_subtrees(
    root: ET.Element, links: list[str], joints: list[_JointInfo], report: _Report
) -> None:
    """Warn about branches of movable joints and about joints that move no mass."""
    if report.has("cycle", "link-multiple-parents"):
        return  # not a tree; the structure errors say why
    has_mass = {
        name: value is None or value != 0.0 for name, (value, _) in _xml_masses(root).items()
    }
    below: dict[str, list[tuple[_JointInfo, str]]] = defaultdict(list)
    for joint in joints:
        if joint.parent is not None and joint.child is not None:
            below[joint.parent].append((joint, joint.child))
    massive: dict[str, bool] = {}  # some link at or below has mass
    movable: dict[str, bool] = {}  # some movable joint below
    for start in links:  # iterative post-order, so long chains cannot overflow the stack
        stack = [(start, False)]
        while stack:
            link, expanded = stack.pop()
            if expanded:
                massive[link] = has_mass.get(link, False) or any(massive[c] for _, c in below[link])
                movable[link] = any(j.type in _MOVABLE or movable[c] for j, c in below[link])
            elif link not in massive:
                stack.append((link, True))
                stack.extend((c, False) for _, c in below[link] if c not in massive)
    for link in links:
        branches = [j.name for j, c in below[link] if j.type in _MOVABLE or movable[c]]
        if len(branches) > 1:
            report.warn("tree-branch", _link(link),
                        f"the link has {len(branches)} child joints leading to movable joints "
                        f"{_names(branches)}, so the kinematic tree branches (fine for a gripper; "
                        "lock the extra joints to get a serial chain)")
    for joint in joints:
        if joint.type in _MOVABLE and joint.child is not None and not massive.get(joint.child):
            report.warn("massless-subtree", joint.element,
                        f"the {joint.type} joint moves only massless links (no link with mass at "
                        f"or below link {_q(joint.child)}), so its dynamics are degenerate")


# --------------------------------------------------------------------------- meshes


def _allowed_roots(base_dir: Path | None, package_dirs: Sequence[Path]) -> list[Path]:
    roots: list[Path] = []
    for directory in ([base_dir] if base_dir is not None else []) + list(package_dirs):
        resolved = Path(directory).resolve()
        if resolved not in roots:
            roots.append(resolved)
    return roots


def _climbs_out(relative: str) -> bool:
    """Whether a relative path climbs above its starting folder at some point."""
    depth = 0
    for part in PurePosixPath(relative.lstrip("/")).parts:
        depth += -1 if part == ".." else 0 if part == "." else 1
        if depth < 0:
            return True
    return False


def _mesh_candidates(
    filename: str,
    *,
    source: str,
    element: str,
    base_dir: Path | None,
    package_dirs: Sequence[Path],
) -> tuple[list[Path], list[Path]]:
    """Resolve a mesh reference to candidate paths, all inside the allowed roots.

    Mirrors Pinocchio's ``retrieveResourcePath``: ``package://`` (and
    Gazebo's ``model://``) are looked up in each package directory,
    ``file://`` is taken literally (no percent-decoding), and Pinocchio also
    tries relative paths in every package directory, so all of those
    candidates must stay inside the roots. Touches the file system only
    through :meth:`Path.resolve` (which follows symlinks); no file is opened.

    Returns:
        ``(candidates, roots)``: the resolved candidates in search order (empty
        if the reference cannot be anchored) and the allowed roots.

    Raises:
        URDFSecurityError: If a candidate leaves every allowed root, or the
            reference is a URL other than ``package://``, ``model://`` and
            ``file:///absolute/path``.
    """
    roots = _allowed_roots(base_dir, package_dirs)
    scheme, sep, rest = filename.partition("://")
    if not sep:
        scheme, rest = "", filename
    scheme = scheme.lower()
    if scheme and scheme not in ("package", "model", "file"):
        raise URDFSecurityError(
            f"{source}: {element}: mesh path {_q(filename)} uses the URL scheme {_q(scheme)}; only "
            "package://, file:// and plain paths are allowed (nothing is fetched from the network)"
        )
    if scheme == "file" and not rest.startswith("/"):
        raise URDFSecurityError(
            f"{source}: {element}: mesh path {_q(filename)} is a file:// URL without an absolute "
            "path (file:///...); host names and paths relative to the working directory are refused"
        )
    if scheme in ("package", "model") and _climbs_out(rest):
        raise URDFSecurityError(
            f"{source}: {element}: mesh path {_q(filename)} leaves the allowed package roots "
            f"{_names([str(r) for r in roots], 300)} (it climbs above the package folder)"
        )
    # (path, strict): a strict candidate must stay inside the roots; a lenient one (a relative
    # path tried in a package directory) only matters if it exists, as Pinocchio skips it if not.
    raw: list[tuple[Path, bool]] = []
    if scheme in ("package", "model"):  # 'package:///pkg/x' (TALOS) means 'package://pkg/x'
        raw = [(Path(d) / rest.lstrip("/"), True) for d in package_dirs]
    elif Path(rest).is_absolute():
        raw = [(Path(rest), True)]
    elif base_dir is not None or package_dirs:
        raw = [(Path(base_dir) / rest, True)] if base_dir is not None else []
        raw += [(Path(d) / rest, base_dir is None) for d in package_dirs]
    elif ".." in PurePosixPath(rest).parts:
        raise URDFSecurityError(
            f"{source}: {element}: mesh path {_q(filename)} climbs with '..' but there is no base "
            "or package directory to anchor it; refused"
        )
    candidates: list[Path] = []
    for path, strict in raw:
        resolved = path.resolve()
        if any(resolved == r or resolved.is_relative_to(r) for r in roots):
            candidates.append(resolved)
        elif strict or resolved.exists():
            raise URDFSecurityError(
                f"{source}: {element}: mesh path {_q(filename)} leaves the allowed package roots "
                f"{_names([str(r) for r in roots], 300)}"
            )
    return candidates, roots


def resolve_mesh_path(
    filename: str,
    *,
    source: str,
    base_dir: Path | None,
    package_dirs: Sequence[Path],
    element: str = "mesh",
) -> Path:
    """Find the file that a URDF ``<mesh filename=...>`` refers to.

    ``package://pkg/rest`` is looked up as ``<dir>/pkg/rest`` in each package
    directory in turn. Relative paths are looked up in ``base_dir`` first,
    then in each package directory (where Pinocchio also looks for them).
    ``file:///...`` URLs and absolute paths are allowed only inside
    ``base_dir`` or a package directory. The containment check runs on every
    candidate, after symlinks are followed.

    Args:
        filename: The ``filename`` attribute of the ``<mesh>``.
        source: The name of the URDF file, used in messages.
        base_dir: The URDF's directory, or ``None``.
        package_dirs: Directories holding ROS packages.
        element: The element named in messages, e.g. ``"link 'forearm'"``.

    Returns:
        The resolved path of the first candidate that is an existing file.

    Raises:
        URDFSecurityError: If the path leaves every allowed root or uses an
            unsupported URL scheme.
        MeshNotFoundError: If no candidate exists; names the paths searched.
    """
    candidates, roots = _mesh_candidates(
        filename, source=source, element=element, base_dir=base_dir, package_dirs=package_dirs
    )
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    if not candidates:
        why = (
            "no package directories were given"
            if filename.lower().startswith(("package://", "model://"))
            else "there is no base or package directory to resolve a relative path against"
        )
        raise MeshNotFoundError(f"{source}: {element}: mesh {_q(filename)} not found: {why}")
    searched = _names([str(c) for c in candidates], 300)
    raise MeshNotFoundError(
        f"{source}: {element}: mesh {_q(filename)} not found; searched {searched} under the "
        f"roots {_names([str(r) for r in roots], 300)}"
    )


def _check_meshes(
    root: ET.Element,
    base_dir: Path | None,
    package_dirs: Sequence[Path],
    check_meshes: bool,
    report: _Report,
) -> None:
    for link_el in root.findall("link"):
        element = _link(link_el.get("name") or "?")
        for tag in ("visual", "collision"):
            for mesh in link_el.findall(f"{tag}/geometry/mesh"):
                filename = (mesh.get("filename") or "").strip()
                if not filename:
                    report.structure("mesh-filename-missing", element,
                                     f"a {tag} <mesh> has no filename")
                    continue
                kwargs = dict(source=report.source, element=element, base_dir=base_dir,
                              package_dirs=package_dirs)
                try:
                    if check_meshes:
                        resolve_mesh_path(filename, **kwargs)  # type: ignore[arg-type]
                    else:
                        _mesh_candidates(filename, **kwargs)  # type: ignore[arg-type]
                except URDFSecurityError as exc:
                    report.findings.append(
                        Finding("error", "mesh-escape", element, str(exc), URDFSecurityError)
                    )
                except MeshNotFoundError as exc:
                    report.findings.append(
                        Finding("error", "mesh-missing", element, str(exc), MeshNotFoundError)
                    )
                except (OSError, RuntimeError, ValueError) as exc:  # e.g. a symlink loop
                    report.error(MeshNotFoundError, "mesh-missing", element,
                                 f"{tag} mesh {_q(filename)} cannot be resolved ({exc})")


# --------------------------------------------------------------------------- Pinocchio cross-check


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
    try:
        _compare_masses(model, root, report)
    except Exception as exc:  # a crash here is a bug: report it as an error, never pass the URDF
        _log.exception("internal error while checking the masses of %s", source)
        report.error(URDFError, "internal-error", "file",
                     f"the mass check failed ({type(exc).__name__}); this is a bug in mrms")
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
