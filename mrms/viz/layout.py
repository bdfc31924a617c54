"""Where the arms of a team stand in the shared scene, and where the camera looks.

``"row"`` puts the bases on the x axis, leader first, ``spacing`` apart;
``"rows"`` puts them in several rows one behind the other (back rows far
enough behind to be seen over the front ones); ``"circle"`` puts them on a
circle, every arm turned to face the centre; ``"auto"`` (the replay's
default) picks the row or rows that draw every arm largest. With the run's
motion known, spacing follows the boxes the arms actually sweep (a gap of
15 % of the tallest arm); without it, 2.1 times the largest horizontal
reach, so neighbours never overlap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v

__all__ = ["DEEP_ELEVATION", "FOV_DEG", "FRAME_BORDER", "LAYOUTS", "MAX_BOX_EXTENT",
           "ROWS_ELEVATION", "ROW_ELEVATION", "auto_yaw", "base_placements", "box_corners",
           "camera_distance", "camera_fit", "camera_pose", "choose_rows", "default_spacing",
           "frame_points", "reach", "row_spacing", "swept_boxes"]

FloatArray = NDArray[np.float64]

#: Accepted values of ``layout``.
LAYOUTS: tuple[str, ...] = ("auto", "row", "rows", "circle")
#: Camera elevation above the horizon [deg]: one row, several rows, a deep scene.
ROW_ELEVATION, ROWS_ELEVATION, DEEP_ELEVATION = 25.0, 35.0, 45.0
_MAX_ROWS = 4
_SPACING_FACTOR = 2.1
_MIN_REACH = 0.05  # [m]
_GAP_FRACTION = 0.05  # free space between swept boxes, as a fraction of the tallest arm
_MIN_GAP = 0.02  # [m]
#: A drawn primitive whose box reaches farther than this [m] is unbounded (a floor plane),
#: not a part of the arm: the swept box leaves it out.
MAX_BOX_EXTENT = 1e3
_TURN_GAIN = 0.8  # turn the team to face the camera when that narrows the row to 80 % or less
#: Free border around the framed scene, as a fraction of the half-width of the view.
FRAME_BORDER = 0.02
#: Vertical field of view the scene sets on meshcat's camera [deg]. Narrower than
#: meshcat's 75°: from farther away, arms at the ends of a row are not spread
#: (a hand reaching towards the camera does not appear over the neighbour).
FOV_DEG = 30.0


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
                if not (np.all(np.isfinite(center)) and math.isfinite(radius)) \
                        or radius > MAX_BOX_EXTENT:
                    continue  # unbounded (a floor plane): not part of the arm's reach
            extent = (float(np.linalg.norm(obj.placement.translation))
                      + float(np.linalg.norm(center)) + radius)
            total = max(total, to_joint[obj.parentJoint] + extent)
    return max(total, _MIN_REACH)


def default_spacing(arms: Sequence[Any], geometry: str | None = None) -> float:
    """Distance between neighbouring bases [m] so that no two arms overlap."""
    return _SPACING_FACTOR * max(reach(a, geometry) for a in arms)


def box_corners(lo: FloatArray, hi: FloatArray) -> FloatArray:
    """The 8 corners of the axis-aligned box [lo, hi], shape ``(8, 3)``."""
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])], dtype=float)


def swept_boxes(arms: Sequence[Any], q_samples: FloatArray, geometry: str = "light"
                ) -> FloatArray:
    """Each arm's bounding box over the sampled motion, in its base frame [m].

    Every drawn geometry object (its extreme vertices along 26 directions,
    or Coal's box for primitives) is placed at each sampled configuration;
    the result bounds what the scene shows of the arm during the run.

    Args:
        arms: Leader first, then followers.
        q_samples: Configurations, shape ``(S, n_arms, nq)``.
        geometry: ``"light"``, ``"visual"`` or ``"collision"``.

    Returns:
        ``(n_arms, 2, 3)``: the low and high corner of each arm's box.
    """
    import pinocchio as pin

    from mrms.viz._meshes import arm_meshes, source_kind

    kind = source_kind(geometry)
    out = np.empty((len(arms), 2, 3))
    cache: dict[int, list[tuple[int, FloatArray]]] = {}
    for k, arm in enumerate(arms):
        gm = arm.geometry(kind)
        if id(arm) not in cache:
            local: list[tuple[int, FloatArray]] = []
            for g, (obj, mesh) in enumerate(zip(gm.geometryObjects, arm_meshes(arm, geometry),
                                                strict=True)):
                if mesh is not None and mesh.n_triangles:
                    local.append((g, _extreme_points(np.asarray(mesh.vertices, dtype=float))))
                else:
                    geo = obj.geometry
                    geo.computeLocalAABB()
                    c, r = np.asarray(geo.aabb_center), float(geo.aabb_radius)
                    if not (np.all(np.isfinite(c)) and math.isfinite(r)) or r > MAX_BOX_EXTENT:
                        # an unbounded primitive (an MJCF floor plane, a half-space) has no
                        # box; it is not part of the arm's size
                        continue
                    local.append((g, box_corners(c - r, c + r)))
            cache[id(arm)] = local
        local = cache[id(arm)]
        data, gdata = arm.model.createData(), gm.createData()
        pts = []
        for q in q_samples[:, k]:
            pin.forwardKinematics(arm.model, data, np.asarray(q, dtype=float))
            pin.updateGeometryPlacements(arm.model, data, gm, gdata)
            for g, corners in local:
                M = gdata.oMg[g]
                pts.append(corners @ M.rotation.T + M.translation)
        allpts = np.vstack(pts) if pts else np.zeros((1, 3))
        out[k, 0], out[k, 1] = allpts.min(axis=0), allpts.max(axis=0)
    return out


_DIRECTIONS = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                        if (x, y, z) != (0, 0, 0)], dtype=float)


def _extreme_points(vertices: FloatArray) -> FloatArray:
    """The vertices farthest along 26 directions: a tight stand-in for the mesh's hull.

    A turned link's box corners stand far off its surface; these points do
    not, so the swept box (and the spacing derived from it) stays tight.
    """
    v = np.asarray(vertices, dtype=float)
    return v[np.unique(np.argmax(v @ _DIRECTIONS.T, axis=0))]


def _turned(box: FloatArray, yaw: float) -> FloatArray:
    """The axis-aligned box of ``box`` (2, 3) turned by ``yaw`` [rad] about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pts = box_corners(box[0], box[1]) @ R.T
    return np.stack([pts.min(axis=0), pts.max(axis=0)])


def auto_yaw(boxes: FloatArray) -> float:
    """0, or -90° when turning every arm to face the camera narrows the row to <= 80 %.

    Turned by -90°, an arm's +x (where most arms reach at home) points to -y,
    towards the camera; a row of such arms is narrower and each arm is drawn
    larger.
    """
    def width(yaw: float) -> float:
        return max(float(np.ptp(_turned(b, yaw)[:, 0])) for b in boxes)

    return -0.5 * math.pi if width(-0.5 * math.pi) <= _TURN_GAIN * width(0.0) else 0.0


def choose_rows(boxes: FloatArray, yaw: float, spacing: float, *, min_rows: int = 1,
                aspect: float = 16.0 / 10.0, height_px: int = 800) -> tuple[int, float]:
    """``(rows, row_depth)`` that draw the smallest arm largest (at ``aspect``, ``height_px``).

    Each candidate (1 to 4 rows) is framed like the scene and the vertical
    centre line of every arm's box is projected; back rows stand
    ``depth + height / tan(35°)`` behind the row in front, so that they are
    seen over it.
    """
    n = len(boxes)
    turned = [_turned(b, yaw) for b in boxes]
    depth = max(float(b[1, 1] - b[0, 1]) for b in turned)
    height = max(float(b[1, 2] - min(b[0, 2], 0.0)) for b in turned)
    row_depth = depth + height / math.tan(math.radians(ROWS_ELEVATION))
    best: tuple[float, int] | None = None
    for rows in range(max(1, min_rows), min(_MAX_ROWS, n) + 1):
        bases = base_placements(n, "rows" if rows > 1 else "row", spacing, yaw, rows, row_depth)
        corners = [box_corners(*b) + base[:3, 3] for b, base in zip(turned, bases, strict=True)]
        pts = np.vstack(corners)
        elevation = ROWS_ELEVATION if rows > 1 else ROW_ELEVATION
        target, position = camera_pose(pts, 0.0, aspect=aspect, elevation=elevation)
        # an arm's drawn height: its box's vertical centre line, projected
        smallest = min(_pixel_height(_centre_line(c), target, position, aspect, height_px)
                       for c in corners)
        if best is None or smallest > best[0] * 1.02:  # fewer rows unless clearly better
            best = (smallest, rows)
    assert best is not None
    return best[1], row_depth


def _centre_line(corners: FloatArray) -> FloatArray:
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    mid = 0.5 * (lo + hi)
    return np.array([[mid[0], mid[1], lo[2]], [mid[0], mid[1], hi[2]]])


def _pixel_height(points: FloatArray, target: FloatArray, eye: FloatArray, aspect: float,
                  height_px: int, fov_deg: float = FOV_DEG) -> float:
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    rel = points - eye
    y = (rel @ u) / ((rel @ f) * math.tan(math.radians(fov_deg) / 2.0))
    return float(np.ptp(y)) * 0.5 * height_px


def row_spacing(boxes: FloatArray, yaw: float = 0.0) -> float:
    """Base spacing of a row [m] so that neighbouring swept boxes keep a gap.

    The gap is 15 % of the tallest box (at least 2 cm).
    """
    turned = [_turned(b, yaw) for b in boxes]
    height = max(float(b[1, 2] - b[0, 2]) for b in boxes)
    gap = max(_GAP_FRACTION * height, _MIN_GAP)
    if len(turned) == 1:
        return float(turned[0][1, 0] - turned[0][0, 0]) + gap
    need = max(float(a[1, 0] - b[0, 0]) for a, b in zip(turned[:-1], turned[1:], strict=True))
    return max(need + gap, _MIN_GAP)


def base_placements(n_arms: int, layout: str = "row", spacing: float = 1.0,
                    yaw: float = 0.0, rows: int = 1, row_depth: float = 0.0) -> FloatArray:
    """Homogeneous base transforms of ``n_arms`` arms, shape ``(n_arms, 4, 4)``.

    Args:
        n_arms: Leader plus followers.
        layout: ``"row"`` (along x, centred on the origin) or ``"circle"``
            (facing the centre, leader on +x).
        spacing: Distance between neighbouring bases [m].
        yaw: Turn of every arm about z in the row layouts [rad].
        rows: Number of rows of the ``"rows"`` layout (front row first, each
            row centred on x).
        row_depth: Distance between rows [m] (back rows at +y, away from the camera).

    Raises:
        ConfigError: For an unknown layout or a non-positive spacing.
    """
    _v.choice(layout, "layout", LAYOUTS)
    spacing = _v.real(spacing, "spacing", 0.0, low_open=True, unit="m")
    out = np.tile(np.eye(4), (n_arms, 1, 1))
    if layout == "rows" and rows > 1:
        cols = math.ceil(n_arms / rows)
        c, s = math.cos(yaw), math.sin(yaw)
        for k in range(n_arms):
            r, col = divmod(k, cols)
            in_row = min(cols, n_arms - r * cols)
            out[k, 0, 3] = (col - 0.5 * (in_row - 1)) * spacing
            out[k, 1, 3] = r * row_depth
            out[k, :2, :2] = [[c, -s], [s, c]]
        return out
    if layout in ("row", "rows", "auto"):
        out[:, 0, 3] = (np.arange(n_arms) - 0.5 * (n_arms - 1)) * spacing
        c, s = math.cos(yaw), math.sin(yaw)
        out[:, :2, :2] = [[c, -s], [s, c]]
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


def camera_fit(points: FloatArray, margin: float = 0.0, elevation: float | None = None
               ) -> tuple[FloatArray, FloatArray, float]:
    """``(target, half extents, elevation [deg])`` of the view that frames ``points``.

    The target is the centre of the points' bounding box (grown by ``margin``
    [m]); by default a row is seen from 25° above the horizon, a deep scene
    (a circle) from 45°.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    half = 0.5 * (hi - lo)
    if elevation is None:
        elevation = ROW_ELEVATION if half[1] < 0.5 * half[0] else DEEP_ELEVATION
    return 0.5 * (lo + hi), half, float(elevation)


def _view_axes(elevation_deg: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(direction to the camera, forward, right, up) for a camera on the -y side."""
    e = math.radians(elevation_deg)
    back = np.array([0.0, -math.cos(e), math.sin(e)])
    f = -back
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    return back, f, r, np.cross(r, f)


def camera_distance(points: FloatArray, elevation_deg: float, fov_deg: float = FOV_DEG,
                    aspect: float = 4.0 / 3.0, border: float = FRAME_BORDER) -> float:
    """The nearest distance from which every point is in view, ``border`` inside the frame.

    The camera looks at the origin from ``elevation`` above the -y axis;
    ``points`` (N, 3) are relative to the target. Found by bisection on the
    points' projections (a point's normalised screen coordinates shrink as
    the camera backs away). The offline page runs the same search in
    JavaScript with the window's real aspect.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    back, f, r, u = _view_axes(elevation_deg)
    tan_v = math.tan(math.radians(fov_deg) / 2.0)
    limit = 1.0 - border

    def fits(d: float) -> bool:
        rel = pts - d * back
        depth = rel @ f
        if np.any(depth <= 0.05):
            return False
        x = np.abs(rel @ r) / (depth * tan_v * aspect)
        y = np.abs(rel @ u) / (depth * tan_v)
        return bool(max(x.max(), y.max()) <= limit)

    lo, hi = 0.0, 1.0
    while not fits(hi):
        hi *= 2.0
        if hi > 1e6:
            return hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    return max(hi, 0.3)


def camera_pose(points: FloatArray, margin: float = 0.0, fov_deg: float = FOV_DEG,
                aspect: float = 4.0 / 3.0, elevation: float | None = None
                ) -> tuple[FloatArray, FloatArray]:
    """A camera target and position [m] that frame ``points``.

    The camera looks at the centre of the points' bounding box from the -y
    side (:func:`camera_fit`), from the nearest distance at which every point
    (of the box grown by ``margin`` [m]) is in view in a window of the given
    aspect (:func:`camera_distance`).

    Args:
        points: World points to keep in view, shape ``(N, 3)``.
        margin: Extra room around the bounding box [m].
        fov_deg: Vertical field of view of the camera (the scene sets :data:`FOV_DEG`).
        aspect: Expected width / height of the browser window.
        elevation: Camera elevation [deg] (default from :func:`camera_fit`).

    Returns:
        ``(target, position)`` in world coordinates, each of shape ``(3,)``.
    """
    target, half, elevation = camera_fit(points, margin, elevation)
    rel = frame_points(points, target, margin)
    back = _view_axes(elevation)[0]
    return target, target + camera_distance(rel, elevation, fov_deg, aspect) * back


def frame_points(points: FloatArray, target: FloatArray, margin: float = 0.0) -> FloatArray:
    """``points`` relative to ``target``, each pushed ``margin`` [m] away from it."""
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - target
    if margin > 0:
        norm = np.linalg.norm(rel, axis=1, keepdims=True)
        rel = rel + margin * rel / np.maximum(norm, 1e-12)
    return rel
