"""Mesh references: resolving them inside the allowed roots, and checking every mesh."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path, PurePosixPath

from mrms.errors import MeshNotFoundError, URDFSecurityError
from mrms.robots.validation._findings import Finding, _link, _names, _q, _Report

__all__ = ["resolve_mesh_path"]

_HINT_LEVELS = 3  # how far above the URDF's folder a hint may look
_HINT_MAX_DIRS = 4000  # folders visited at most when looking for a misnamed package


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
                + (_climb_hint(resolved, base_dir) if not scheme and not Path(rest).is_absolute()
                   else "")
            )
    return candidates, roots


def _climb_hint(target: Path, base_dir: Path | None) -> str:
    """For a relative path that climbs out of the URDF's folder to an existing file."""
    if base_dir is None or not target.is_file():
        return ""
    base = Path(base_dir).resolve()
    for level, ancestor in enumerate(base.parents, start=1):
        if level > _HINT_LEVELS:
            return ""
        if target.is_relative_to(ancestor):
            return (f"; the file is {target}: if you trust that folder, pass --package-dir "
                    f"{ancestor} (package_dirs=[{str(ancestor)!r}])")
    return ""


def _package_hint(filename: str, base_dir: Path | None, package_dirs: Sequence[Path]) -> str:
    """For ``package://NAME/inner`` not found: a folder that holds ``inner``, as NAME=DIR."""
    scheme, _, rest = filename.partition("://")
    name, _, inner = rest.lstrip("/").partition("/")
    if scheme.lower() != "package" or not name or not inner or _climbs_out(inner):
        return ""
    starts: list[Path] = []
    if base_dir is not None:
        base = Path(base_dir).resolve()
        starts += [base, *list(base.parents)[:_HINT_LEVELS]]
    starts += [Path(d).resolve() for d in package_dirs]
    seen: set[Path] = set()
    queue = [(d, 0) for d in starts]
    while queue and len(seen) < _HINT_MAX_DIRS:
        folder, depth = queue.pop(0)
        if folder in seen or not folder.is_dir():
            continue
        seen.add(folder)
        if (folder / inner).is_file():
            return (f"; the file exists as {folder / inner}: package {name!r} is the folder "
                    f"{folder.name!r}, so pass --package-dir {name}={folder} "
                    f"(package_dirs=['{name}={folder}'])")
        if depth < 2:
            try:
                queue += [(c, depth + 1) for c in sorted(folder.iterdir()) if c.is_dir()]
            except OSError:
                continue
    return ""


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
        raise MeshNotFoundError(f"{source}: {element}: mesh {_q(filename)} not found: {why}"
                                + _package_hint(filename, base_dir, package_dirs))
    searched = _names([str(c) for c in candidates], 300)
    raise MeshNotFoundError(
        f"{source}: {element}: mesh {_q(filename)} not found; searched {searched} under the "
        f"roots {_names([str(r) for r in roots], 300)}"
        + _package_hint(filename, base_dir, package_dirs)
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
