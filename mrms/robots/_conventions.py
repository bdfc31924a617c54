"""Vendor conventions, applied to a parsed URDF tree before Pinocchio sees it.

Real arm descriptions do things the URDF specification does not say but whose
meaning is clear; each rewrite here is reported as a finding:

* ``<inertial>`` with mass 0 (pybullet's static base, massless tool frames
  that carry a dummy tensor): the element is dropped, since a tensor without
  mass is no rigid body. Pinocchio would otherwise add the tensor to the
  parent body (0.1 kg m² on pybullet's Panda wrist).
* an inertia that is not physical (breaks the triangle inequality, or is not
  positive definite, e.g. a placeholder with six equal entries), with
  ``repair_inertia``: replaced by the nearest physical inertia
  (:func:`nearest_physical_moments`), before validation checks it.
* ``package://NAME/...`` where the user mapped ``NAME`` to a folder
  (``package_dirs`` entry ``"NAME=DIR"``): rewritten to the path inside DIR.
* ``file://relative/path``: a path relative to the URDF's folder.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from mrms.errors import ConfigError
from mrms.robots.home import finding as _finding
from mrms.robots.validation import Finding
from mrms.robots.validation._numbers import _parse_float

__all__ = ["apply_inertial_conventions", "nearest_physical_moments", "repair_inertias",
           "rewrite_mesh_uris", "split_package_dirs"]

_AXES = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def split_package_dirs(
    package_dirs: Sequence[str | Path],
) -> tuple[list[Path], dict[str, Path]]:
    """Split ``package_dirs`` into plain folders and ``NAME=DIR`` mappings.

    A plain folder holds ROS packages (``package://pkg/x`` is ``<dir>/pkg/x``);
    ``"NAME=DIR"`` says that ``package://NAME/x`` is ``DIR/x`` (a package whose
    folder has another name, e.g. rtb-data's ``kuka_kr120`` for
    ``package://kuka_kr120_support``).

    Raises:
        ConfigError: An empty name or folder, or one name mapped twice.
    """
    plain: list[Path] = []
    mapped: dict[str, Path] = {}
    for item in package_dirs:
        text = str(item)
        name, sep, folder = text.partition("=")
        if not sep or "/" in name or "\\" in name or isinstance(item, Path):
            plain.append(Path(text).expanduser())
            continue
        name, folder = name.strip(), folder.strip()
        if not name or not folder:
            raise ConfigError(f"package_dirs: {text!r} must be a folder or NAME=DIR with both "
                              "parts non-empty")
        if name in mapped and mapped[name] != Path(folder).expanduser():
            raise ConfigError(f"package_dirs: package {name!r} is mapped twice "
                              f"({mapped[name]} and {folder})")
        mapped[name] = Path(folder).expanduser()
    return plain, mapped


#: Normals of the faces of the cone of physical principal moments: I_i + I_j - I_k >= 0.
_FACES = np.array([[1.0, 1.0, -1.0], [1.0, -1.0, 1.0], [-1.0, 1.0, 1.0]])


def nearest_physical_moments(moments: np.ndarray) -> np.ndarray:
    """The principal moments nearest to ``moments`` (Euclidean) that a rigid body can have.

    Physical moments lie in the convex cone ``I_i + I_j >= I_k`` for every
    permutation (which implies ``I_i >= 0``). The nearest point of a
    polyhedral cone is the projection onto the span of one of its faces:
    the cone itself, a face plane, an edge line or the apex. Each candidate
    is computed and the nearest one inside the cone is returned. For
    positive sorted moments with ``d = I1 + I2 - I3 < 0`` that is the face
    ``I1 + I2 = I3``: each moment moves by ``|d| / 3`` (the largest down,
    the two others up).

    Args:
        moments: Three principal moments (any order, any sign).

    Returns:
        The repaired moments, in the same order (equal to the input if already physical).
    """
    m = np.asarray(moments, dtype=float).reshape(3)
    if np.all(_FACES @ m >= 0.0):
        return m.copy()
    candidates = [np.zeros(3)]
    for n in _FACES:
        candidates.append(m - (n @ m) / (n @ n) * n)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        d = np.cross(_FACES[i], _FACES[j])
        candidates.append((d @ m) / (d @ d) * d)
    slack = 1e-12 * float(np.max(np.abs(m)))
    inside = [c for c in candidates if np.all(_FACES @ c >= -slack)]
    return min(inside, key=lambda c: float(np.linalg.norm(c - m)))


def _tensor(inertia_el: ET.Element) -> np.ndarray | None:
    values = []
    for axis in _AXES:
        value, status = _parse_float(inertia_el.get(axis))
        if status != "ok" or value is None:
            return None
        values.append(value)
    ixx, ixy, ixz, iyy, iyz, izz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _repair(inertia_el: ET.Element) -> tuple[np.ndarray, np.ndarray] | None:
    matrix = _tensor(inertia_el)
    if matrix is None or not np.all(np.isfinite(matrix)):
        return None  # malformed: the validator refuses it
    moments, axes = np.linalg.eigh(matrix)
    if moments[0] > 0.0 and moments[0] + moments[1] >= moments[2]:
        return None  # already physical
    fixed = nearest_physical_moments(moments)
    if np.allclose(fixed, moments, rtol=0.0, atol=0.0):
        return None
    repaired = axes @ np.diag(fixed) @ axes.T
    for (i, j), axis in zip(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), _AXES,
                            strict=True):
        inertia_el.set(axis, repr(float(repaired[i, j])))
    return moments, fixed


def repair_inertias(root: ET.Element, *, source: str) -> list[Finding]:
    """Replace every inertia tensor that is not physical by the nearest physical one.

    Runs before validation (``repair_inertia``), so the validator checks the
    repaired tensors. Inertials with no positive mass are left alone (a
    massless frame's tensor is ignored anyway).

    Returns:
        One ``inertia-repaired`` warning per repaired link.
    """
    findings: list[Finding] = []
    for link_el in root.findall("link"):
        name = link_el.get("name") or "?"
        for inertial in link_el.findall("inertial"):
            mass_el = inertial.find("mass")
            value, status = _parse_float(mass_el.get("value") if mass_el is not None else None)
            inertia_el = inertial.find("inertia")
            if status != "ok" or value is None or not value > 0.0 or inertia_el is None:
                continue
            result = _repair(inertia_el)
            if result is None:
                continue
            before, after = result
            kind = ("is not positive definite" if before[0] <= 0.0
                    else "breaks the triangle inequality")
            findings.append(_finding(
                "warning", "inertia-repaired", f"link {name!r}",
                f"{source}: link {name!r}: the inertia {kind}: principal moments "
                f"({', '.join(f'{m:.6g}' for m in before)}) replaced by the nearest "
                f"physical ones ({', '.join(f'{m:.6g}' for m in after)}), same axes, "
                "mass and centre of mass (repair_inertia)",
            ))
    return findings


def apply_inertial_conventions(root: ET.Element, *, source: str) -> list[Finding]:
    """Drop mass-0 ``<inertial>`` elements (runs after validation, which reports each
    massless link by its role)."""
    for link_el in root.findall("link"):
        for inertial in link_el.findall("inertial"):
            mass_el = inertial.find("mass")
            value, status = _parse_float(mass_el.get("value") if mass_el is not None else None)
            if status == "ok" and value == 0.0:
                link_el.remove(inertial)
    return []


def rewrite_mesh_uris(
    root: ET.Element, *, source: str, base_dir: Path | None, package_map: Mapping[str, Path],
) -> list[Finding]:
    """Mapped ``package://NAME/`` to their folder, ``file://relative`` to relative paths.

    Runs before validation, so the validator checks the rewritten paths.
    """
    findings: list[Finding] = []
    mapped_used: set[str] = set()
    for mesh in root.iter("mesh"):
        filename = (mesh.get("filename") or "").strip()
        scheme, sep, rest = filename.partition("://")
        if not sep:
            continue
        if scheme.lower() == "package":
            package, _, inner = rest.lstrip("/").partition("/")
            if package in package_map:
                mesh.set("filename", str(package_map[package].resolve() / inner))
                mapped_used.add(package)
        elif scheme.lower() == "file" and not rest.startswith("/") and base_dir is not None:
            mesh.set("filename", rest)
            findings.append(_finding(
                "info", "file-uri-relative", "robot",
                f"{source}: mesh {filename!r}: a file:// URI without an absolute path, read as "
                f"relative to the URDF's folder {base_dir}",
            ))
    for package in sorted(mapped_used):
        findings.append(_finding(
            "info", "package-mapped", "robot",
            f"{source}: package://{package}/ resolved in {package_map[package]} (package_dirs)",
        ))
    return _dedupe(findings)


def _dedupe(findings: list[Finding]) -> list[Finding]:
    seen: set[tuple[str, str, str]] = set()
    out = []
    for f in findings:
        key = (f.code, f.element, f.message if f.code != "file-uri-relative" else "")
        if key not in seen:
            seen.add(key)
            out.append(f)
    return out
