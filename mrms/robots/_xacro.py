"""xacro: expanding ``.xacro`` files (and URDFs whose content is xacro) into URDF.

Expansion uses the ``xacro`` package from PyPI (an optional extra,
``pip install 'mrms[xacro]'``; also in ``dev``), with the user's arguments
(``xacro_args={"k": "v"}``, ``--xacro-arg k:=v``). ``$(find PKG)`` resolves
without ROS: a ``package_dirs`` entry ``PKG=DIR``, else ``<dir>/PKG`` in a
plain package folder, else an ancestor folder of the file named ``PKG``.

The ``xacro`` module keeps its state in globals, so expansions are serialized
by a lock, and its ``$(find)`` hook is swapped in only for the duration of one
expansion.
"""

from __future__ import annotations

import contextlib
import re
import threading
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from mrms.errors import XacroError

__all__ = ["expand_xacro", "parse_xacro_args", "uses_xacro"]

_LOCK = threading.Lock()
_SUBSTITUTION = re.compile(r"\$\{|\$\(")
_ARG_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")
INSTALL_HINT = "pip install 'mrms[xacro]' (or: pip install xacro)"


def uses_xacro(path: Path | None, root: ET.Element) -> bool:
    """Whether a description needs xacro: a ``.xacro`` name, ``xacro:`` elements or ``${...}``."""
    if path is not None and path.name.lower().endswith(".xacro"):
        return True
    for element in root.iter():
        if str(element.tag).startswith("xacro:"):
            return True
        if any(_SUBSTITUTION.search(v) for v in element.attrib.values()):
            return True
    return False


def parse_xacro_args(args: Mapping[str, Any] | Sequence[str] | None) -> dict[str, str]:
    """``{"k": "v"}`` or ``["k:=v", ...]`` (the xacro command line's form) to a dict.

    Raises:
        XacroError: A malformed ``k:=v`` or a bad name.
    """
    if not args:
        return {}
    out: dict[str, str] = {}
    if isinstance(args, Mapping):
        items = [(str(k), v) for k, v in args.items()]
    elif isinstance(args, (str, bytes)):
        raise XacroError(f"xacro_args must be a mapping or a list of 'name:=value', got {args!r}")
    else:
        items = []
        for item in args:
            name, sep, value = str(item).partition(":=")
            if not sep:
                raise XacroError(f"xacro argument {item!r} must have the form name:=value")
            items.append((name.strip(), value))
    for name, value in items:
        if not _ARG_NAME.match(name):
            raise XacroError(f"xacro argument name {name!r} is not a valid name")
        if isinstance(value, bool):
            value = "true" if value else "false"
        if not isinstance(value, (str, int, float)):
            raise XacroError(f"xacro argument {name!r} must be a string or a number, got "
                             f"{value!r}")
        out[name] = str(value)
    return out


def _finder(path: Path, plain: Sequence[Path], mapped: Mapping[str, Path]) -> Any:
    def find(package: str) -> str:
        if package in mapped:
            return str(mapped[package].resolve())
        for folder in plain:
            if (folder / package).is_dir():
                return str((folder / package).resolve())
        for ancestor in path.resolve().parents:
            if ancestor.name == package:
                return str(ancestor)
        raise XacroError(
            f"{path}: xacro: $(find {package}): no package {package!r} in the package folders "
            f"{[str(p) for p in plain]} nor above the file; pass --package-dir {package}=DIR "
            f"(package_dirs=['{package}=DIR'])"
        )

    return find


@contextlib.contextmanager
def _patched_find(module: Any, find: Any) -> Iterator[None]:
    sub = module.substitution_args
    saved = (sub._eval_find, sub._eval_dict.get("find"))
    sub._eval_find = find
    sub._eval_dict["find"] = find
    try:
        yield
    finally:
        sub._eval_find = saved[0]
        sub._eval_dict["find"] = saved[1]


def expand_xacro(
    path: Path,
    *,
    args: Mapping[str, str],
    package_dirs: Sequence[Path],
    package_map: Mapping[str, Path],
    max_bytes: int,
) -> str:
    """Expand ``path`` with xacro; returns the URDF text.

    Raises:
        XacroError: ``xacro`` is not installed (the message says what to
            install), the expansion failed (xacro's reason, one line), or its
            output is larger than ``max_bytes``.
    """
    try:
        import xacro
        import xacro.substitution_args  # noqa: F401  (the $(find) hook lives there)
    except ImportError as exc:
        raise XacroError(f"{path}: is a xacro file (or its content is xacro); expanding it needs "
                         f"the 'xacro' package: {INSTALL_HINT}") from exc
    find = _finder(path, package_dirs, package_map)
    with _LOCK, _patched_find(xacro, find):
        try:
            document = xacro.process_file(str(path), mappings=dict(args))
            text = document.toxml()
        except XacroError:
            raise
        except BaseException as exc:  # xacro raises its own types, NameError, SystemExit, ...
            if isinstance(exc, (KeyboardInterrupt, MemoryError)):
                raise
            reason = " ".join(str(exc).split()) or type(exc).__name__
            hint = ""
            if "arg" in type(exc).__name__.lower() or "undefined" in reason:
                hint = "; set the file's arguments with --xacro-arg name:=value"
            raise XacroError(f"{path}: xacro could not expand the file: "
                             f"{type(exc).__name__}: {reason[:300]}{hint}") from exc
    if len(text.encode("utf-8")) > max_bytes:
        raise XacroError(f"{path}: the xacro expansion is larger than the limit of {max_bytes} "
                         "bytes; refused")
    return text
