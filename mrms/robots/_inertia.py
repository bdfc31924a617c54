"""Estimating missing ``<inertial>`` data from a link's geometry (``inertia_from``).

Many vendor URDFs describe the kinematics only: no link has an
``<inertial>``, so the dynamics are undefined and :func:`mrms.load_arm`
refuses them. With ``inertia_from="collision"`` (or ``"visual"``) every link
without an ``<inertial>`` gets one computed from its geometry of that kind,
as a solid of uniform density:

* each ``<box>``, ``<cylinder>``, ``<sphere>`` and ``<capsule>`` in closed
  form; each ``<mesh>`` with trimesh's mass properties (volume integrals over
  the triangles), after its ``scale`` and the file's unit; a mesh that is not
  a closed surface is replaced by its convex hull (a warning: concave or
  hollow parts then weigh too much);
* each placed by its ``<origin>`` in the link frame, and the link's shapes
  combined with the parallel-axis theorem (overlapping shapes count twice);
* the mass from ``density`` [kg/m³] (default :data:`DEFAULT_DENSITY`, the
  density of water, as MuJoCo's geoms), or from ``total_mass`` (the whole
  description, links with their own ``<inertial>`` included, shared out by
  volume), with ``link_masses`` fixing single links.

Links that have an ``<inertial>`` are left untouched (mass 0 included: an
explicit massless frame stays massless); a link without geometry of that
kind stays massless. Every estimate is a warning finding
(``inertia-estimated``): the dynamics follow an estimate, not the vendor's data.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.robots.home import finding as _finding
from mrms.robots.validation import Finding, resolve_mesh_path
from mrms.robots.validation._numbers import _parse_float, _parse_vector

__all__ = ["DEFAULT_DENSITY", "GEOMETRIES", "InertiaEstimate", "MassProperties", "box",
           "capsule", "combine", "cylinder", "estimate_inertials", "mesh_properties",
           "rpy_matrix", "sphere"]

#: Density used when neither ``density`` nor ``total_mass`` is given [kg/m³] (water;
#: MuJoCo's default geom density).
DEFAULT_DENSITY = 1000.0
#: The geometry kinds an estimate can use.
GEOMETRIES: tuple[str, ...] = ("collision", "visual")
#: Largest density accepted [kg/m³] (osmium is 22 590).
MAX_DENSITY = 1e5
#: Largest mass accepted [kg] (the loader refuses link masses above it).
MAX_MASS = 1e6
#: A shape of smaller volume [m³] has none (a plane, a line): it is skipped.
MIN_VOLUME = 1e-15


@dataclass(frozen=True)
class InertiaEstimate:
    """How to estimate missing inertials (the ``inertia_from`` options of ``load_arm``).

    Attributes:
        geometry: ``"collision"`` or ``"visual"``: which shapes of a link to use.
        density: Uniform density [kg/m³]; default :data:`DEFAULT_DENSITY`
            unless ``total_mass`` is given.
        total_mass: Mass of the whole description [kg] (every link, the fixed
            base and links with their own ``<inertial>`` included); the mass
            left after those and ``link_masses`` is shared out by volume.
        link_masses: Mass [kg] of single estimated links, by link name.
    """

    geometry: str
    density: float | None = None
    total_mass: float | None = None
    link_masses: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _v.choice(self.geometry, "inertia_from", GEOMETRIES)
        if self.density is not None and self.total_mass is not None:
            raise ConfigError("inertia_from: give density [kg/m³] or total_mass [kg], not both "
                              f"(got density={self.density!r}, total_mass={self.total_mass!r})")
        if self.density is not None:
            object.__setattr__(self, "density", _positive(self.density, "density", MAX_DENSITY,
                                                          "kg/m³"))
        if self.total_mass is not None:
            object.__setattr__(self, "total_mass", _positive(self.total_mass, "total_mass",
                                                             MAX_MASS, "kg"))
        if not isinstance(self.link_masses, Mapping):
            raise ConfigError(f"link_masses must be a mapping link name -> mass [kg], got "
                              f"{self.link_masses!r}")
        masses = {}
        for name, value in self.link_masses.items():
            if not isinstance(name, str) or not name:
                raise ConfigError(f"link_masses: link names must be non-empty strings, got "
                                  f"{name!r}")
            masses[name] = _positive(value, f"link_masses[{name!r}]", MAX_MASS, "kg")
        object.__setattr__(self, "link_masses", masses)

    @classmethod
    def from_options(
        cls, inertia_from: str | None, density: float | None = None,
        total_mass: float | None = None, link_masses: Mapping[str, float] | None = None,
    ) -> InertiaEstimate | None:
        """The estimate ``load_arm``'s keywords ask for, or ``None`` (no estimate).

        Raises:
            ConfigError: A mass option without ``inertia_from``, or a bad value.
        """
        if inertia_from is None:
            given = [k for k, v in (("density", density), ("total_mass", total_mass),
                                    ("link_masses", link_masses)) if v is not None]
            if given:
                raise ConfigError(f"{', '.join(given)} only apply with inertia_from='collision' "
                                  "or 'visual' (--inertia-from): they set the masses of the "
                                  "inertials estimated from the geometry")
            return None
        return cls(inertia_from, density, total_mass, dict(link_masses or {}))

    def describe_mass(self) -> str:
        """How the masses are set, for messages."""
        if self.total_mass is not None:
            return f"total_mass {self.total_mass:g} kg shared out by volume"
        return f"density {self.density if self.density is not None else DEFAULT_DENSITY:g} kg/m³"


def _positive(value: Any, key: str, high: float, unit: str) -> float:
    return _v.real(value, key, 0.0, high, low_open=True, unit=unit)


# ------------------------------------------------------------------ mass properties
@dataclass(frozen=True)
class MassProperties:
    """Mass, centre of mass and inertia of a rigid body.

    Attributes:
        mass: [kg] (for a shape at unit density: its volume [m³]).
        com: ``(3,)`` centre of mass [m] in the frame of the body's parent.
        inertia: ``(3, 3)`` inertia tensor about the centre of mass, in the
            parent frame's axes [kg m²].
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> MassProperties:
        """The same body placed by ``x -> rotation @ x + translation``."""
        return MassProperties(self.mass, rotation @ self.com + translation,
                              rotation @ self.inertia @ rotation.T)

    def scaled(self, factor: float) -> MassProperties:
        """Mass and inertia times ``factor`` (a density, for a unit-density shape)."""
        return MassProperties(self.mass * factor, self.com.copy(), self.inertia * factor)


def combine(parts: Sequence[MassProperties]) -> MassProperties:
    """One body of several (parallel-axis theorem about the common centre of mass).

    .. math:: I = \\sum_i I_i + m_i (\\lVert d_i \\rVert^2 E - d_i d_i^T),
              \\quad d_i = c_i - c
    """
    mass = math.fsum(p.mass for p in parts)
    com = sum((p.mass * p.com for p in parts), np.zeros(3)) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.com - com
        inertia += p.inertia + p.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return MassProperties(mass, com, inertia)


def box(size: Sequence[float] | np.ndarray) -> MassProperties:
    """Solid box of edges ``size`` [m] centred at the origin, unit density."""
    x, y, z = (float(v) for v in size)
    m = x * y * z
    return MassProperties(m, np.zeros(3), m / 12.0 * np.diag([y * y + z * z, x * x + z * z,
                                                                x * x + y * y]))


def cylinder(radius: float, length: float) -> MassProperties:
    """Solid cylinder along z centred at the origin, unit density."""
    r, h = float(radius), float(length)
    m = math.pi * r * r * h
    side = m * (3.0 * r * r + h * h) / 12.0
    return MassProperties(m, np.zeros(3), np.diag([side, side, m * r * r / 2.0]))


def sphere(radius: float) -> MassProperties:
    """Solid sphere centred at the origin, unit density."""
    r = float(radius)
    m = 4.0 / 3.0 * math.pi * r ** 3
    return MassProperties(m, np.zeros(3), np.eye(3) * 0.4 * m * r * r)


def capsule(radius: float, length: float) -> MassProperties:
    """Solid capsule along z (a cylinder of ``length`` with two hemispherical caps).

    The caps together are a sphere of mass :math:`m_s`; each cap's centre of
    mass is :math:`3r/8` from its flat face, which sits at :math:`\\pm l/2`.
    """
    r, h = float(radius), float(length)
    m_c = math.pi * r * r * h
    m_s = 4.0 / 3.0 * math.pi * r ** 3
    side = m_c * (h * h / 12.0 + r * r / 4.0) + m_s * (0.4 * r * r + h * h / 4.0
                                                         + 3.0 * h * r / 8.0)
    axial = m_c * r * r / 2.0 + 0.4 * m_s * r * r
    return MassProperties(m_c + m_s, np.zeros(3), np.diag([side, side, axial]))


def mesh_properties(mesh: Any) -> tuple[MassProperties, bool]:
    """Unit-density mass properties of a ``trimesh.Trimesh`` in its own frame.

    Returns:
        ``(properties, hull)``: ``hull`` is True when the mesh is not a closed,
        consistently wound surface and its convex hull was used instead.

    Raises:
        ValueError: The mesh (or its hull) has no volume.
    """
    with np.errstate(divide="ignore", invalid="ignore"):  # flat shapes: volume 0 (refused)
        return _mesh_properties(mesh)


def _mesh_properties(mesh: Any) -> tuple[MassProperties, bool]:
    import trimesh

    solid = mesh
    if not solid.is_volume and solid.is_watertight:
        solid = mesh.copy()
        trimesh.repair.fix_normals(solid)  # closed but wound inconsistently or inside out
    hull = not solid.is_volume
    if hull:
        try:
            solid = mesh.convex_hull
        except Exception as exc:  # qhull: all points on a plane or a line
            raise ValueError("its points span no volume (flat)") from exc
    props = solid.mass_properties
    volume = float(props.volume)
    if not (math.isfinite(volume) and volume > MIN_VOLUME):
        raise ValueError(f"its {'convex hull ' if hull else ''}volume is {volume:.3g} m³ (flat)")
    inertia = np.asarray(props.inertia, dtype=float) * (volume / float(props.mass))
    com = np.asarray(props.center_mass, dtype=float)
    if not (np.all(np.isfinite(inertia)) and np.all(np.isfinite(com))):
        raise ValueError("its mass properties are not finite")
    return MassProperties(volume, com, (inertia + inertia.T) / 2.0), hull


def rpy_matrix(rpy: Sequence[float] | np.ndarray) -> np.ndarray:
    """URDF's roll-pitch-yaw: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


# ------------------------------------------------------------------ URDF links
def _vector(element: ET.Element | None, attr: str, default: Sequence[float]) -> np.ndarray | None:
    text = element.get(attr) if element is not None else None
    if text is None:
        return np.asarray(default, dtype=float)
    values, status = _parse_vector(text)
    return np.asarray(values, dtype=float) if status == "ok" and values is not None else None


def _number(element: ET.Element, attr: str) -> float | None:
    value, status = _parse_float(element.get(attr))
    return value if status == "ok" and value is not None and value > 0.0 else None


@dataclass
class _Shape:
    label: str        # "mesh 'link_1.stl'", "cylinder"
    props: MassProperties
    hull: bool = False


def _shape(
    shape_el: ET.Element, *, source: str, base_dir: Path | None,
    package_dirs: Sequence[Path], meshes: dict[Path, Any], findings: list[Finding],
    link: str, kind: str,
) -> _Shape | None:
    """One ``<visual>``/``<collision>`` element as a unit-density body in the link frame.

    Malformed sizes and origins give ``None``: the validator refuses them with its message.
    """
    geometry = shape_el.find("geometry")
    if geometry is None or len(geometry) == 0:
        return None
    origin = shape_el.find("origin")
    xyz, rpy = _vector(origin, "xyz", (0, 0, 0)), _vector(origin, "rpy", (0, 0, 0))
    if xyz is None or rpy is None or not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(rpy))):
        return None
    el = geometry[0]
    tag = str(el.tag)
    props: MassProperties | None = None
    hull = False
    label = tag
    if tag == "box":
        size = _vector(el, "size", ())
        if size is not None and size.size == 3 and np.all(np.isfinite(size)):
            props = box(size)
    elif tag in ("cylinder", "capsule"):
        radius, length = _number(el, "radius"), _number(el, "length")
        if radius is not None and length is not None:
            props = (cylinder if tag == "cylinder" else capsule)(radius, length)
    elif tag == "sphere":
        radius = _number(el, "radius")
        if radius is not None:
            props = sphere(radius)
    elif tag == "mesh":
        filename = (el.get("filename") or "").strip()
        scale = _vector(el, "scale", (1, 1, 1))
        if not filename or scale is None or not np.all(np.isfinite(scale)):
            return None
        label = f"mesh {Path(filename).name!r}"
        path = resolve_mesh_path(filename, source=source, base_dir=base_dir,
                                 package_dirs=package_dirs, element=f"link {link!r}")
        if path not in meshes:
            from mrms.robots._mesh_io import read_mesh

            meshes[path] = read_mesh(path, what=f"{source}: link {link!r}: {kind} mesh "
                                                f"{filename!r}")
        mesh = meshes[path]
        if not np.allclose(scale, 1.0):
            mesh = mesh.copy()
            mesh.apply_transform(np.diag([*scale, 1.0]))  # a mirror keeps the volume positive
        try:
            props, hull = mesh_properties(mesh)
        except ValueError as exc:
            findings.append(_finding(
                "warning", "inertia-geometry-flat", f"link {link!r}",
                f"{source}: link {link!r}: {kind} {label} has no volume ({exc}); it adds no mass "
                "to the estimate"))
            return None
        if hull:
            findings.append(_finding(
                "warning", "inertia-convex-hull", f"link {link!r}",
                f"{source}: link {link!r}: {kind} {label} is not a closed surface, so the "
                f"estimate uses its convex hull (volume {props.mass:.4g} m³): concave or hollow "
                "parts make it too heavy"))
    else:
        return None
    if props is None or props.mass <= MIN_VOLUME:
        return None
    return _Shape(label, props.moved(rpy_matrix(rpy), xyz), hull)


def estimate_inertials(
    root: ET.Element, estimate: InertiaEstimate, *, source: str, base_dir: Path | None,
    package_dirs: Sequence[Path],
) -> tuple[list[Finding], list[str], list[Path]]:
    """Add an estimated ``<inertial>`` to every link of ``root`` that has none.

    Args:
        root: The ``<robot>`` element (changed in place).
        estimate: Which geometry and how to set the masses.
        source: The description's name, for messages.
        base_dir: The URDF's folder (relative mesh paths).
        package_dirs: Folders for ``package://`` meshes (mapped names already rewritten).

    Returns:
        ``(findings, massless, meshes)``: one ``inertia-estimated`` warning per
        link (plus ``inertia-convex-hull`` / ``inertia-geometry-flat`` warnings
        and an ``inertia-not-estimated`` info), the links left without an
        ``<inertial>`` (no geometry of that kind), and the mesh files the
        estimate read, resolved, in the order read (the arm's origin hashes
        them, so that a changed mesh is noticed like a changed description).

    Raises:
        ConfigError: ``link_masses`` names an unknown link, one with its own
            ``<inertial>`` or one without geometry; ``total_mass`` leaves no
            mass for the estimated links.
        MeshNotFoundError, URDFSecurityError, URDFError: A mesh that cannot
            be found, leaves the allowed folders, or cannot be read.
    """
    kind = estimate.geometry
    links = [el for el in root.findall("link") if el.get("name")]
    names = [str(el.get("name")) for el in links]
    own = {str(el.get("name")) for el in links if el.find("inertial") is not None}
    _v.known_names(estimate.link_masses, f"{source}: link_masses", names, noun="links")
    for name in estimate.link_masses:
        if name in own:
            raise ConfigError(f"{source}: link_masses: link {name!r} has its own <inertial>, "
                              "which an estimate leaves untouched")
    findings: list[Finding] = []
    meshes: dict[Path, Any] = {}
    bodies: dict[str, tuple[ET.Element, MassProperties, list[_Shape]]] = {}
    massless: list[str] = []
    for link_el, name in zip(links, names, strict=True):
        if name in own or name in bodies:
            continue
        shapes = [s for el in link_el.findall(kind) if (s := _shape(
            el, source=source, base_dir=base_dir, package_dirs=package_dirs,
            meshes=meshes, findings=findings, link=name, kind=kind)) is not None]
        if not shapes:
            if name in estimate.link_masses:
                raise ConfigError(f"{source}: link_masses: link {name!r} has no {kind} geometry "
                                  "with a volume, so there is no shape to give that mass to")
            massless.append(name)
            continue
        bodies[name] = (link_el, combine([s.props for s in shapes]), shapes)
    if not bodies:
        findings.append(_finding(
            "warning", "inertia-not-estimated", "robot",
            f"{source}: inertia_from={kind!r}: nothing to estimate: "
            + (f"the links without <inertial> ({_list(massless)}) have no {kind} geometry"
               if massless else "every link has an <inertial>")))
        return findings, massless, list(meshes)
    factors = _mass_factors(root, estimate, bodies, source=source, own=own)
    for name, (link_el, unit, shapes) in bodies.items():
        body = unit.scaled(factors[name])
        link_el.append(_inertial_element(body))
        moments = np.linalg.eigvalsh(body.inertia)
        how = ("mass from link_masses" if name in estimate.link_masses
               else estimate.describe_mass())
        findings.append(_finding(
            "warning", "inertia-estimated", f"link {name!r}",
            f"{source}: link {name!r}: no <inertial>; estimated from its {kind} geometry "
            f"({', '.join(s.label for s in shapes)}; {how}): mass {body.mass:.4g} kg, centre of "
            f"mass ({_fmt(body.com)}) m, principal moments ({_fmt(moments)}) kg m²: the "
            "dynamics follow this estimate"))
    if massless:
        findings.append(_finding(
            "info", "inertia-not-estimated", "robot",
            f"{source}: links without <inertial> and without {kind} geometry stay massless: "
            f"{_list(massless)}"))
    return findings, massless, list(meshes)


def _mass_factors(
    root: ET.Element, estimate: InertiaEstimate,
    bodies: Mapping[str, tuple[ET.Element, MassProperties, list[_Shape]]], *, source: str,
    own: set[str],
) -> dict[str, float]:
    """Per estimated link, the factor from its unit-density body to its mass."""
    given = estimate.link_masses
    factors = {name: given[name] / unit.mass for name, (_, unit, _) in bodies.items()
               if name in given}
    rest = [name for name in bodies if name not in given]
    if estimate.total_mass is None:
        density = estimate.density if estimate.density is not None else DEFAULT_DENSITY
        factors.update({name: density for name in rest})
        return factors
    existing = 0.0
    for link_el in root.findall("link"):
        mass_el = link_el.find("inertial/mass")
        if link_el.get("name") in own and mass_el is not None:
            value, status = _parse_float(mass_el.get("value"))
            existing += value if status == "ok" and value is not None and value > 0 else 0.0
    fixed = existing + math.fsum(given.values())
    left = estimate.total_mass - fixed
    if not rest:
        if abs(left) > 1e-9 * estimate.total_mass:
            raise ConfigError(f"{source}: total_mass {estimate.total_mass:g} kg, but the links "
                              f"with an <inertial> and link_masses already weigh {fixed:g} kg "
                              "and no other link is estimated")
        return factors
    if left <= 0.0:
        raise ConfigError(f"{source}: total_mass {estimate.total_mass:g} kg leaves nothing for "
                          f"the {len(rest)} estimated links: the links with an <inertial> "
                          f"weigh {existing:g} kg and link_masses {fixed - existing:g} kg")
    volume = math.fsum(bodies[name][1].mass for name in rest)
    factors.update({name: left / volume for name in rest})
    return factors


def _inertial_element(body: MassProperties) -> ET.Element:
    inertial = ET.Element("inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(repr(float(v)) for v in body.com),
                  rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(float(body.mass)))
    i = body.inertia
    ET.SubElement(inertial, "inertia", ixx=repr(float(i[0, 0])), ixy=repr(float(i[0, 1])),
                  ixz=repr(float(i[0, 2])), iyy=repr(float(i[1, 1])), iyz=repr(float(i[1, 2])),
                  izz=repr(float(i[2, 2])))
    return inertial


def _fmt(values: Any) -> str:
    return ", ".join(f"{float(v):.4g}" for v in values)


def _list(names: Sequence[str], limit: int = 8) -> str:
    shown = ", ".join(repr(n) for n in names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")
