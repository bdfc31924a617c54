"""Reading and safely parsing URDF bytes: size, encoding, pre-scan, refusing expat parser."""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn
from xml.parsers import expat

from mrms.errors import URDFSecurityError, URDFSyntaxError
from mrms.robots.validation._findings import _names

__all__ = ["parse_urdf", "read_urdf_bytes"]

_MAX_XML_DEPTH = 64  # URDFs nest about 5 elements deep; MJCF bodies nest once per joint
_XINCLUDE_NS = "http://www.w3.org/2001/XInclude"

_DOCTYPE_RE = re.compile(r"<!\s{0,64}DOCTYPE\b", re.IGNORECASE)
_EXTERNAL_DTD_RE = re.compile(
    r"<!\s{0,64}DOCTYPE\s{1,64}[^\s\[>]{1,256}\s{1,64}(?:SYSTEM|PUBLIC)\b", re.IGNORECASE
)
_ENTITY_RE = re.compile(
    r"<!\s{0,64}ENTITY\s{1,64}(%\s{1,64})?([^\s>]{0,256})\s{0,64}(SYSTEM\b|PUBLIC\b)?",
    re.IGNORECASE,
)
_XINCLUDE_RE = re.compile(r"<\s{0,64}xi:include\b|www\.w3\.org/2001/xinclude", re.IGNORECASE)


def _max_urdf_bytes() -> int:
    """The size limit [bytes]: ``MRMS_MAX_DESCRIPTION_BYTES`` if set, else the package's
    :data:`MAX_URDF_BYTES` (read there at each call, so that changing it takes effect)."""
    from mrms import limits
    from mrms.robots import validation

    if os.environ.get(limits.LIMITS["description_bytes"].env, "").strip():
        return limits.get("description_bytes")
    return validation.MAX_URDF_BYTES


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
            data = handle.read(_max_urdf_bytes() + 1)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise URDFSyntaxError(f"{source}: file: cannot read the URDF ({reason})") from exc
    _check_size(len(data), source)
    _decode_text(data, source=source)
    return data


def _check_size(size: int, source: str) -> None:
    limit = _max_urdf_bytes()
    if size > limit:
        from mrms.limits import LIMITS

        env = LIMITS["description_bytes"].env
        raise URDFSecurityError(
            f"{source}: file: the URDF is larger than the limit of {limit} bytes ({env}); "
            f"refused. If this is intended, raise it: {env}={size}"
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


class _TooMany(Exception):
    """Raised from an expat handler when the document has too many elements."""


def parse_urdf(
    data: bytes | str, *, source: str, root_tags: tuple[str, ...] = ("robot",)
) -> ET.Element:
    """Parse URDF text safely into an element tree.

    No DTD is processed, no entity is declared or expanded, and nothing is
    fetched from the file system or the network. Works for SRDF too (its
    root is also ``<robot>``).

    Args:
        data: The URDF document, as bytes (must be UTF-8) or as a string.
        source: The name of the file (or another label) used in messages.
        root_tags: Accepted root elements (the loader also accepts MJCF's
            ``<mujoco>``).

    Returns:
        The root element.

    Raises:
        URDFSecurityError: On DOCTYPE, entity, external DTD or XInclude
            content, on elements nested more than 64 deep, if the document
            is larger than :data:`MAX_URDF_BYTES` or has more elements than
            the ``xml_elements`` limit (:mod:`mrms.limits`), counted while
            parsing.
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
    if root.tag not in root_tags:
        expected = " or ".join(f"<{t}>" for t in root_tags)
        what = "a URDF" if root_tags == ("robot",) else "a URDF or MJCF file"
        raise URDFSyntaxError(
            f"{source}: file: the root element is <{root.tag[:80]}>, expected {expected}; "
            f"not {what}"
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
    count = 0
    from mrms import limits

    max_elements = limits.get("xml_elements")
    max_depth = max(_MAX_XML_DEPTH, limits.get("joints") + 32)

    def refuse(what: str) -> Callable[..., NoReturn]:
        def handler(*_args: object) -> NoReturn:
            raise _Refused(what)

        return handler

    def start(tag: str, attrs: dict[str, str]) -> None:
        nonlocal depth, count
        depth += 1
        count += 1
        if count > max_elements:  # before the tree grows further: memory stays bounded
            raise _TooMany()
        if depth > max_depth:
            raise _Refused(f"elements nested more than {max_depth} deep (the limit: 64, or "
                           "MRMS_MAX_JOINTS + 32 for the bodies of an MJCF chain)")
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
    except _TooMany:
        env = limits.LIMITS["xml_elements"].env
        raise URDFSecurityError(
            f"{source}: file: refused while parsing (line {parser.CurrentLineNumber}): the XML "
            f"has more than {max_elements} elements, the limit ({env}); real arm descriptions "
            f"have a few hundred. If this is intended, raise it: {env}=<larger number>"
        ) from None
    except _Refused as exc:
        raise URDFSecurityError(
            f"{source}: file: refused at line {parser.CurrentLineNumber}: the XML contains {exc}, "
            "which is not allowed in an arm description"
        ) from exc
    except expat.ExpatError as exc:
        raise URDFSyntaxError(
            f"{source}: file: malformed XML at line {exc.lineno}, column {exc.offset + 1}: "
            f"{expat.ErrorString(exc.code)}"
        ) from exc
    except (ValueError, RecursionError, MemoryError) as exc:
        raise URDFSyntaxError(f"{source}: file: the XML cannot be parsed ({exc})") from exc
    return builder.close()
