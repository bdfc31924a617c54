"""Where the arms of a team stand in the shared scene, and where the camera looks.

``"row"`` puts the bases on the x axis, leader first, ``spacing`` apart;
``"circle"`` puts them on a circle, every arm turned to face the centre.
The default spacing is 2.1 times the largest horizontal reach, so neighbours
never overlap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v

__all__ = ["LAYOUTS", "base_placements", "camera_pose", "default_spacing", "reach"]

FloatArray = NDArray[np.float64]

#: Accepted values of ``layout``.
LAYOUTS: tuple[str, ...] = ("row", "circle")
_SPACING_FACTOR = 2.1
_MIN_REACH = 0.05  # [m]


def reach(arm: Any, geometry: str | None = None) -> float:
    """Upper bound of the arm's horizontal reach around its base [m].

    The first joint sits at a fixed offset from the base, of which only the
    horizontal part counts; every later joint offset can point anywhere, so
    lengths add up along the chain. The bound covers the end-effector frame
    and, if ``geometry`` (``"light"``, ``"visual"`` or ``"collision"``) is given, every
    geometry object's bounding sphere: no point of the arm gets farther from
    the base's vertical axis, whatever the configuration.
    """
    model = arm.model
    to_joint = [0.0] * model.njoints  # bound on the horizontal distance of each joint
    for j in range(1, model.njoints):
        t = model.jointPlacements[j].translation
        parent = model.parents[j]
        to_joint[j] = to_joint[parent] + float(np.linalg.norm(t[:2] if parent == 0 else t))
    total = max(to_joint)
    if arm.ee_frame and model.existFrame(arm.ee_frame):
        f = model.frames[model.getFrameId(arm.ee_frame)]
        total = max(total, to_joint[f.parentJoint] + float(np.linalg.norm(f.placement.translation)))
    if geometry is not None:
        from mrms.viz._meshes import arm_meshes, source_kind

        kind = source_kind(geometry)
        meshes = arm_meshes(arm, kind)  # what the scene draws: files' units honoured
        for obj, mesh in zip(arm.geometry(kind).geometryObjects, meshes, strict=True):
            if mesh is not None and mesh.n_triangles:
                lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
                center, radius = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
            else:
                geo = obj.geometry
                geo.computeLocalAABB()
                center, radius = geo.aabb_center, float(geo.aabb_radius)
            extent = (float(np.linalg.norm(obj.placement.translation))
                      + float(np.linalg.norm(center)) + radius)
            total = max(total, to_joint[obj.parentJoint] + extent)
    return max(total, _MIN_REACH)


def default_spacing(arms: Sequence[Any], geometry: str | None = None) -> float:
    """Distance between neighbouring bases [m] so that no two arms overlap."""
    return _SPACING_FACTOR * max(reach(a, geometry) for a in arms)


def base_placements(n_arms: int, layout: str = "row", spacing: float = 1.0) -> FloatArray:
    """Homogeneous base transforms of ``n_arms`` arms, shape ``(n_arms, 4, 4)``.

    Args:
        n_arms: Leader plus followers.
        layout: ``"row"`` (along x, centred on the origin) or ``"circle"``
            (facing the centre, leader on +x).
        spacing: Distance between neighbouring bases [m].

    Raises:
        ConfigError: For an unknown layout or a non-positive spacing.
    """
    _v.choice(layout, "layout", LAYOUTS)
    spacing = _v.real(spacing, "spacing", 0.0, low_open=True, unit="m")
    out = np.tile(np.eye(4), (n_arms, 1, 1))
    if layout == "row":
        out[:, 0, 3] = (np.arange(n_arms) - 0.5 * (n_arms - 1)) * spacing
        return out
    if n_arms == 1:
        return out
    radius = max(spacing / (2.0 * math.sin(math.pi / n_arms)), 0.5 * spacing)
    for k in range(n_arms):
        theta = 2.0 * math.pi * k / n_arms
        yaw = theta + math.pi  # the arm's +x axis points to the centre
        c, s = math.cos(yaw), math.sin(yaw)
        out[k, :2, :2] = [[c, -s], [s, c]]
        out[k, 0, 3] = radius * math.cos(theta)
        out[k, 1, 3] = radius * math.sin(theta)
    return out


def camera_pose(points: FloatArray, margin: float = 0.0,
                fov_deg: float = 75.0, aspect: float = 4.0 / 3.0) -> tuple[FloatArray, FloatArray]:
    """A camera target and position [m] that frame ``points``.

    The camera looks at the centre of the points' bounding box from the -y
    side, 25° above the horizon (45° for a deep scene such as a circle), from
    just far enough to see the whole box (plus ``margin`` on every side) in a
    window of the given aspect.

    Args:
        points: World points to keep in view, shape ``(N, 3)``.
        margin: Extra room around the bounding box [m].
        fov_deg: Vertical field of view of meshcat's default camera.
        aspect: Expected width / height of the browser window.

    Returns:
        ``(target, position)`` in world coordinates, each of shape ``(3,)``.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    target = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    tan_v = math.tan(math.radians(fov_deg) / 2.0)
    # A row is seen from the front; a deep scene (a circle) from higher up.
    elevation = math.radians(25.0 if half[1] < 0.5 * half[0] else 45.0)
    direction = np.array([0.0, -math.cos(elevation), math.sin(elevation)])
    # Seen from `direction`, the box spans half_x across and about
    # half_z cos(elev) + half_y sin(elev) up; step back until both fit, then
    # add the box's half depth (its near side is closer than its centre).
    half_up = float(half[2]) * math.cos(elevation) + float(half[1]) * math.sin(elevation)
    dist = 1.15 * max(float(half[0]) / (tan_v * aspect), half_up / tan_v, 0.5)
    dist += float(half[1]) * math.cos(elevation) + float(half[2]) * math.sin(elevation)
    return target, target + dist * direction
