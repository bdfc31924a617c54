"""Serial N-link arms generated as URDF text, to scale the DOF of a team.

``chain_urdf(n)`` describes one uniform rod of fixed reach and fixed total
mass cut into ``n`` equal revolute links, so the arm's size, weight and
gravity load stay the same as ``n`` grows from 1 to 64 and only the number of
degrees of freedom changes. Two variants:

- planar: every joint turns about the same horizontal axis ``(0, -1, 0)`` and
  the links point along ``+x`` at ``q = 0``, like the paper's 2-link arm; the
  arm moves in the vertical x-z plane and ``q = 0`` is horizontal.
- spatial: the links point along ``+z`` (upright) and the joint axes cycle
  through ``z, y, x`` (base yaw, then alternating pitch and roll), so no two
  consecutive axes are parallel and the arm is genuinely three-dimensional.

The registry names are ``chain-N`` (spatial) and ``chain-N-planar``; see
:func:`parse_chain_name`.
"""

from __future__ import annotations

import math
import re
from xml.sax.saxutils import quoteattr

from mrms import _validate as _v
from mrms.errors import ConfigError

__all__ = [
    "MAX_LINKS",
    "MIN_LINKS",
    "chain_urdf",
    "parse_chain_name",
]

MIN_LINKS = 1
MAX_LINKS = 64

_TOTAL_REACH = 1.0  # [m] default n_links * link_length
_TOTAL_MASS = 10.0  # [kg] default n_links * link_mass
_RADIUS_FRACTION = 0.04  # link radius as a fraction of the total reach
_VELOCITY_LIMIT = 3.0  # [rad/s]
_EFFORT_SAFETY = 5.0  # effort limit = this x worst-case static gravity torque
_GRAVITY = 9.81  # [m/s^2] used only to size the effort limits
_SPATIAL_AXES = ("0 0 1", "0 1 0", "1 0 0")  # z, y, x, z, y, x, ...
_PLANAR_AXIS = "0 -1 0"
_COLOURS = (
    ("chain_orange", "0.95 0.5 0.1 1.0"),
    ("chain_blue", "0.15 0.4 0.85 1.0"),
)
_NAME_RE = re.compile(r"chain-(?P<n>[1-9][0-9]{0,2})(?P<planar>-planar)?")
_VALID_NAME_FORMS = f"'chain-N' or 'chain-N-planar' with N an integer in {MIN_LINKS}..{MAX_LINKS}"


def _f(x: float) -> str:
    """Shortest decimal that round-trips to the same float."""
    return repr(float(x))


def _check_n_links(n_links: object) -> int:
    return _v.integer(n_links, "chain length", MIN_LINKS, MAX_LINKS)


def _check_positive(key: str, value: object, unit: str) -> float:
    return _v.real(value, key, 0.0, low_open=True, unit=unit)


def _cylinder_inertia(mass: float, radius: float, length: float, planar: bool) -> str:
    """Solid-cylinder inertia about its centre of mass, axis along the link."""
    axial = mass * radius**2 / 2.0
    transverse = mass * (3.0 * radius**2 + length**2) / 12.0
    ixx, iyy, izz = (axial, transverse, transverse) if planar else (transverse, transverse, axial)
    return (
        f'<inertia ixx="{_f(ixx)}" ixy="0.0" ixz="0.0" iyy="{_f(iyy)}" iyz="0.0" izz="{_f(izz)}"/>'
    )


def chain_urdf(
    n_links: int,
    *,
    planar: bool = False,
    link_length: float | None = None,
    link_mass: float | None = None,
    name: str | None = None,
) -> str:
    """URDF text of a serial arm of ``n_links`` revolute joints.

    Scaling: by default the arm is a uniform solid rod of reach 1 m, mass
    10 kg and radius 0.04 m cut into ``n_links`` equal links, i.e.
    ``link_length = 1.0 / n_links`` [m] and ``link_mass = 10.0 / n_links``
    [kg]. The total size and gravity load are then independent of ``n_links``
    and M(q) stays well conditioned: its base entries stay ~ 3 kg m^2 while
    the fixed 0.04 m radius keeps each tip link's inertia from vanishing
    (about ``link_mass * r**2 / 4``), so cond(M) is ~ 1e2 at 8 links and
    ~ 1e4 at 64 links for random q. Explicit
    ``link_length`` / ``link_mass`` override either value; the link radius is
    always 4 % of the total reach ``n_links * link_length``.

    Each link is a solid cylinder from its joint to the next one, with the
    solid-cylinder inertia about its centre of mass (axial ``m r^2 / 2``,
    transverse ``m (3 r^2 + l^2) / 12``), identical visual and collision
    cylinders and alternating colours. Joint ``i`` has position limits
    ``[-pi, pi]``, a velocity limit of 3 rad/s and an effort limit of five
    times the largest static gravity torque it can see, which is that of the
    links it carries held straight out: ``5 * g * link_mass * link_length *
    k**2 / 2`` with ``k = n_links - i + 1`` links outboard and g = 9.81. A
    massless fixed frame ``tool0`` sits at the tip. Note that the spatial
    1-link arm is a pure yaw joint about its own (vertical) axis, so gravity
    does no work on it.

    Names: joints ``joint1..jointN``, links ``base_link``, ``link1..linkN``,
    ``tool0``. The base is fixed (no floating joint).

    Args:
        n_links: Number of links and revolute joints, 1..64.
        planar: All joint axes parallel and horizontal (``(0, -1, 0)``), links
            along ``+x``. Otherwise links along ``+z`` with axes cycling
            ``z, y, x``.
        link_length: Length of each link [m]; default ``1.0 / n_links``.
        link_mass: Mass of each link [kg]; default ``10.0 / n_links``.
        name: The ``<robot name=...>``; default ``chain-N`` or
            ``chain-N-planar`` (the registry name).

    Returns:
        The URDF document as a string, ready for
        ``pinocchio.buildModelFromXML``.

    Raises:
        ConfigError: ``n_links`` is not an integer in 1..64, ``link_length`` or
            ``link_mass`` is not a finite positive number, or ``name`` is not a
            non-empty string.
    """
    n = _check_n_links(n_links)
    length = (
        _TOTAL_REACH / n
        if link_length is None
        else _check_positive("link_length", link_length, "m")
    )
    mass = _TOTAL_MASS / n if link_mass is None else _check_positive("link_mass", link_mass, "kg")
    if name is None:
        name = f"chain-{n}-planar" if planar else f"chain-{n}"
    elif not isinstance(name, str) or not name.strip():
        raise ConfigError(f"chain name must be a non-empty string, got {name!r}")

    radius = _RADIUS_FRACTION * n * length
    half_pi = _f(math.pi / 2.0)
    pi = _f(math.pi)
    # rpy turning a URDF cylinder (local z) onto the link direction.
    cyl_rpy = f"0.0 {half_pi} 0.0" if planar else "0.0 0.0 0.0"

    def along(d: float) -> str:
        """Offset of ``d`` [m] along the link direction, as a URDF xyz."""
        return f"{_f(d)} 0.0 0.0" if planar else f"0.0 0.0 {_f(d)}"

    inertia = _cylinder_inertia(mass, radius, length, planar)
    cylinder = (
        f'<origin xyz="{along(length / 2.0)}" rpy="{cyl_rpy}"/>\n'
        f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>'
    )
    base_size = _f(3.0 * radius)

    parts = [
        '<?xml version="1.0"?>',
        f"<!-- Generated by mrms.robots.chain.chain_urdf({n}, planar={planar}): "
        f"{n} links of {_f(length)} m and {_f(mass)} kg. -->",
        f"<robot name={quoteattr(name)}>",
        '  <material name="chain_grey"><color rgba="0.3 0.3 0.3 1.0"/></material>',
    ]
    parts += [f'  <material name="{c}"><color rgba="{rgba}"/></material>' for c, rgba in _COLOURS]
    base_origin = f'<origin xyz="{along(-1.5 * radius)}" rpy="0.0 0.0 0.0"/>'
    base_box = f'<geometry><box size="{base_size} {base_size} {base_size}"/></geometry>'
    parts += [
        '  <link name="base_link">',
        f'    <visual>{base_origin}{base_box}<material name="chain_grey"/></visual>',
        f"    <collision>{base_origin}{base_box}</collision>",
        "  </link>",
    ]
    for i in range(1, n + 1):
        parent = "base_link" if i == 1 else f"link{i - 1}"
        offset = "0.0 0.0 0.0" if i == 1 else along(length)
        axis = _PLANAR_AXIS if planar else _SPATIAL_AXES[(i - 1) % len(_SPATIAL_AXES)]
        carried = n - i + 1
        effort = _EFFORT_SAFETY * _GRAVITY * mass * length * carried**2 / 2.0
        colour = _COLOURS[(i - 1) % len(_COLOURS)][0]
        parts += [
            f'  <joint name="joint{i}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{i}"/>',
            f'    <origin xyz="{offset}" rpy="0.0 0.0 0.0"/>',
            f'    <axis xyz="{axis}"/>',
            f'    <limit lower="-{pi}" upper="{pi}" effort="{_f(effort)}" '
            f'velocity="{_f(_VELOCITY_LIMIT)}"/>',
            "  </joint>",
            f'  <link name="link{i}">',
            "    <inertial>",
            f'      <origin xyz="{along(length / 2.0)}" rpy="0.0 0.0 0.0"/>',
            f'      <mass value="{_f(mass)}"/>',
            f"      {inertia}",
            "    </inertial>",
            "    <visual>",
            f"      {cylinder}",
            f'      <material name="{colour}"/>',
            "    </visual>",
            "    <collision>",
            f"      {cylinder}",
            "    </collision>",
            "  </link>",
        ]
    parts += [
        '  <joint name="tool0_joint" type="fixed">',
        f'    <parent link="link{n}"/>',
        '    <child link="tool0"/>',
        f'    <origin xyz="{along(length)}" rpy="0.0 0.0 0.0"/>',
        "  </joint>",
        '  <link name="tool0"/>',
        "</robot>",
        "",
    ]
    return "\n".join(parts)


def parse_chain_name(name: str) -> tuple[int, bool] | None:
    """Recognise a generated-chain registry name.

    Args:
        name: A registry name such as ``"chain-7"`` (spatial) or
            ``"chain-16-planar"`` (planar). Matching is case-sensitive.

    Returns:
        ``(n_links, planar)`` for a chain name, ``None`` for any name that does
        not start with ``"chain-"`` (e.g. ``"paper_2link"``).

    Raises:
        ConfigError: The name starts with ``"chain-"`` but is not of the form
            ``chain-N`` / ``chain-N-planar`` with N an integer in 1..64 written
            without leading zeros (e.g. ``"chain-0"``, ``"chain-65"``,
            ``"chain-x"``, ``"chain-3-spatial"``).
    """
    if not isinstance(name, str) or not name.startswith("chain-"):
        return None
    match = _NAME_RE.fullmatch(name)
    if match is None or not MIN_LINKS <= int(match.group("n")) <= MAX_LINKS:
        raise ConfigError(f"invalid chain name {name!r}: expected {_VALID_NAME_FORMS}")
    return int(match.group("n")), match.group("planar") is not None
