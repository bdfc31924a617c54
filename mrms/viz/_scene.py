"""One meshcat scene holding a whole team: arms, colours, trails, camera, animation.

Each arm gets its own ``pinocchio.visualize.MeshcatVisualizer`` under the
node ``mrms/NN_<role>_<arm>`` of a shared ``meshcat.Visualizer``; the node's
transform places the arm's base (see :mod:`mrms.viz.layout`). The ``mrms``
node itself is shifted so that the framed team is centred on meshcat's
origin, which its camera always looks at.

Meshes. meshcat 0.3.2 ignores the material of DAE meshes that Pinocchio
sends as files, and Coal's loaded triangles lose the parts' colours and the
files' units, so mrms sends every mesh itself (:mod:`mrms.viz._meshes`): each
file loaded with trimesh, all parts, in metres, scaled by the URDF, coloured
by the team colour or by its materials (``color_by="material"``), and for the
default ``"light"`` geometry decimated to a triangle budget per arm. Pinocchio
builds the nodes (with a tiny placeholder box for each mesh) and the mesh
replaces it at the same path. A file trimesh cannot read is sent as Coal's
triangles (``meshPath`` cleared, ``meshScale`` reset: they are already
scaled). Primitives (cylinders, boxes) are Pinocchio's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.viz._meshes import (
    LIGHT_TRIANGLES_PER_ARM,
    MeshData,
    PackedMeshGeometry,
    _shape_base,
    arm_meshes,
    source_kind,
)
from mrms.viz.colors import LEADER_COLOR, rgb_to_int
from mrms.viz.layout import (
    FOV_DEG,
    FRAME_BORDER,
    ROW_ELEVATION,
    ROWS_ELEVATION,
    auto_yaw,
    base_placements,
    box_corners,
    camera_fit,
    camera_pose,
    choose_rows,
    default_spacing,
    frame_points,
    reach,
    row_spacing,
    swept_boxes,
)

__all__ = ["GEOMETRY_KINDS", "LIGHT_TRIANGLES_PER_ARM", "PackedTrack", "TeamScene", "arm_meshes"]

FloatArray = NDArray[np.float64]

#: Accepted values of ``geometry``: decimated visual meshes (default), full visual
#: meshes, collision meshes.
GEOMETRY_KINDS: tuple[str, ...] = ("light", "visual", "collision")
#: Opacity of the leader's ghosts on the followers.
GHOST_OPACITY = 0.3
#: Label height as a fraction of the tallest arm, and its gap above the arm.
_LABEL_HEIGHT, _LABEL_GAP = 0.11, 0.05
_GRID_SIZE = 20.0  # [m], meshcat's default grid

_ROOT = "mrms"
_MAX_TRAIL_POINTS = 2000


def colored_geometry(geom_model: Any, rgb: Sequence[float] | None,
                     meshes: Sequence[MeshData | None] | None = None,
                     opacity: float = 1.0) -> Any:
    """A copy of ``geom_model`` whose objects meshcat will draw in colour ``rgb``.

    ``rgb=None`` keeps each object's own colour (the URDF's material).
    Objects with an entry in ``meshes`` get a tiny placeholder box (the scene
    sends their triangles itself); other meshes lose ``meshPath`` so that
    Pinocchio sends the vertices it loaded, which meshcat colours.
    """
    import coal
    import pinocchio as pin

    out = pin.GeometryModel()
    for k, obj in enumerate(geom_model.geometryObjects):
        c = obj.copy()
        if meshes is not None and meshes[k] is not None:
            c.geometry = coal.Box(1e-6, 1e-6, 1e-6)
            c.meshPath = ""
            c.meshScale = np.ones(3)
        elif c.meshPath and not isinstance(c.geometry, _shape_base()):
            c.meshPath = ""  # send vertices, not the file: meshcat colours those
            c.meshScale = np.ones(3)  # the loaded vertices are already scaled
        own = np.asarray(c.meshColor, dtype=float)[:3]
        c.meshColor = np.array([*map(float, own if rgb is None else rgb[:3]), float(opacity)])
        c.overrideMaterial = False
        out.addGeometryObject(c)
    return out




class TeamScene:
    """The arms of a team side by side in one meshcat scene.

    Args:
        vis: A ``meshcat.Visualizer`` (live or recording).
        arms: Leader first, then followers.
        colors: One RGB colour per arm, shape ``(n_arms, 3)``.
        layout: ``"row"`` or ``"circle"``.
        spacing: Distance between bases [m]; default from the arms' reach.
        geometry: ``"light"`` (decimated visual meshes), ``"visual"`` or
            ``"collision"`` meshes.
        material_colors: Draw meshes in their own material colours (the
            team colours then only tint primitives and trails).
        motion: Sampled configurations ``(S, n_arms, nq)`` of the run: the
            default spacing, the arms' turn and the camera then follow the
            boxes the arms actually sweep (else the reach bound).
        yaw: Turn of every arm about z in the row layout [rad]; default: -90°
            (facing the camera) when that makes the row at least 20 % narrower.
        ghosts: Also draw the leader as a translucent gold copy on every
            follower's base (animated with the leader), so lag shows at a glance.
    """

    def __init__(self, vis: Any, arms: Sequence[Any], colors: FloatArray, *,
                 layout: str = "row", spacing: float | None = None,
                 geometry: str = "light", material_colors: bool = False,
                 motion: FloatArray | None = None, yaw: float | None = None,
                 ghosts: bool = False) -> None:
        _v.choice(geometry, "geometry", GEOMETRY_KINDS)
        from pinocchio.visualize import MeshcatVisualizer

        self.vis = vis
        self.arms = list(arms)
        self.geometry = geometry
        kind = source_kind(geometry)
        self.reach = max(reach(a, kind) for a in self.arms)
        self.boxes: FloatArray | None = None
        if motion is not None:
            self.boxes = swept_boxes(self.arms, np.asarray(motion), geometry)
        rowlike = layout in ("auto", "row", "rows")
        if yaw is not None:
            self.yaw = float(yaw)
        elif self.boxes is not None and rowlike:
            self.yaw = auto_yaw(self.boxes)
        else:
            self.yaw = 0.0
        if spacing is not None:
            self.spacing = float(spacing)
        elif self.boxes is None:
            self.spacing = default_spacing(self.arms, kind)
        elif rowlike:
            self.spacing = row_spacing(self.boxes, self.yaw)
        else:  # circle: neighbours may face any way, keep the larger horizontal size apart
            self.spacing = max(row_spacing(self.boxes, 0.0), row_spacing(self.boxes, math.pi / 2))
        self.rows, row_depth = 1, 0.0
        if layout in ("auto", "rows") and len(self.arms) > 1:
            if self.boxes is not None:
                self.rows, row_depth = choose_rows(self.boxes, self.yaw, self.spacing,
                                                   min_rows=2 if layout == "rows" else 1)
            elif layout == "rows":
                self.rows, row_depth = 2, 2.0 * self.reach + self.reach / math.tan(
                    math.radians(ROWS_ELEVATION))
        self.layout = layout if layout != "auto" else ("rows" if self.rows > 1 else "row")
        #: Camera elevation above the horizon [deg] (None: from the framed box's shape).
        self.elevation: float | None = (ROWS_ELEVATION if self.rows > 1 else ROW_ELEVATION) \
            if self.layout in ("row", "rows") else None
        self.bases = base_placements(len(self.arms), self.layout, self.spacing, self.yaw,
                                     self.rows, row_depth)
        self.roots: list[str] = []
        self.vizs: list[Any] = []
        self.ghost_vizs: list[Any] = []
        self._label_points: list[FloatArray] = []
        self.camera: tuple[FloatArray, FloatArray] = (np.zeros(3), np.ones(3))  # (target, eye)
        self._moving: list[list[tuple[int, str]]] = []
        self._ghost_moving: list[list[tuple[int, str]]] = []
        vis[_ROOT].delete()
        for k, (arm, rgb) in enumerate(zip(self.arms, colors, strict=True)):
            role = "leader" if k == 0 else f"follower{k}"
            root = f"{_ROOT}/{k:02d}_{role}_{_node_safe(arm.name)}"
            meshes = arm_meshes(arm, geometry)
            gm = colored_geometry(arm.geometry(kind), None if material_colors else rgb, meshes)
            viz = MeshcatVisualizer(arm.model, None, gm)
            viz.initViewer(viewer=vis, loadModel=False)
            viz.loadViewerModel(rootNodeName=root, visual_color=None if material_colors
                                else [*map(float, rgb), 1.0])
            self._send_meshes(viz, gm, meshes, material_colors)
            vis[root].set_transform(self.bases[k])
            self.roots.append(root)
            self.vizs.append(viz)
            self._moving.append([
                (gid, viz.getViewerNodeName(obj, _visual()))
                for gid, obj in enumerate(gm.geometryObjects) if obj.parentJoint > 0
            ])
        if ghosts:
            self._add_ghosts(geometry)
        self._style()

    # ----------------------------------------------------------- scene setup
    def _send_meshes(self, viz: Any, gm: Any, meshes: Sequence[MeshData | None],
                     material_colors: bool) -> None:
        """Replace each mesh's placeholder by its triangles (see the module docstring).

        The colour is the object's ``meshColor`` (the team colour, or the URDF's
        material), or the file's own materials with ``material_colors``.
        """
        import meshcat.geometry as mg

        for obj, mesh in zip(gm.geometryObjects, meshes, strict=True):
            if mesh is None:
                continue
            own = material_colors and mesh.colors is not None
            rgba = np.asarray(obj.meshColor, dtype=float)
            material = mg.MeshPhongMaterial(color=0xFFFFFF if own else rgb_to_int(rgba[:3]),
                                            vertexColors=own)
            if rgba[3] < 1.0:
                material.transparent = True
                material.opacity = float(rgba[3])
            self.vis[viz.getViewerNodeName(obj, _visual())].set_object(
                PackedMeshGeometry(mesh, vertex_colors=own), material)

    def _add_ghosts(self, geometry: str) -> None:
        """A translucent gold leader on every follower's base (see ``ghosts``)."""
        from pinocchio.visualize import MeshcatVisualizer

        leader = self.arms[0]
        kind = source_kind(geometry)
        meshes = arm_meshes(leader, geometry)
        for k in range(1, len(self.arms)):
            root = f"{_ROOT}/{k:02d}_ghost_leader_on_follower{k}"
            gm = colored_geometry(leader.geometry(kind), LEADER_COLOR, meshes,
                                  opacity=GHOST_OPACITY)
            viz = MeshcatVisualizer(leader.model, None, gm)
            viz.initViewer(viewer=self.vis, loadModel=False)
            viz.loadViewerModel(rootNodeName=root,
                                visual_color=[*map(float, LEADER_COLOR), GHOST_OPACITY])
            self._send_meshes(viz, gm, meshes, False)
            self.vis[root].set_transform(self.bases[k])
            self.ghost_vizs.append(viz)
            self._ghost_moving.append([
                (gid, viz.getViewerNodeName(obj, _visual()))
                for gid, obj in enumerate(gm.geometryObjects) if obj.parentJoint > 0
            ])

    def world_boxes(self) -> list[FloatArray]:
        """Corners (8, 3) of each arm's box in the world: swept boxes, else reach cylinders."""
        out = []
        for k in range(len(self.arms)):
            if self.boxes is not None:
                local = box_corners(self.boxes[k, 0], self.boxes[k, 1])
            else:
                r = self.reach
                local = box_corners(np.array([-r, -r, 0.0]), np.array([r, r, r]))
            out.append(local @ self.bases[k, :3, :3].T + self.bases[k, :3, 3])
        return out

    def _style(self) -> None:
        """Plain white background (arms stand out), no axes, camera on every arm's box."""
        # meshcat 0.3.2 garbles re-set gradient colours (a 3-byte-row texture): hide it,
        # the transparent canvas then shows the page's white.
        self.vis["/Background"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)
        self.frame(np.vstack(self.world_boxes()))

    def frame(self, points: FloatArray, margin: float = 0.0) -> None:
        """Point meshcat's camera so that every world point in ``points`` (N, 3) is in view.

        meshcat 0.3.2's orbit controls always look at the world origin (its
        camera-target command does not exist), so the team is moved instead:
        the ``mrms`` node is shifted by ``-target`` and the grid follows in z,
        which puts the framed box's centre at the origin.
        """
        target, position = camera_pose(points, margin, elevation=self.elevation)
        _, half, elevation = camera_fit(points, margin, self.elevation)
        self.camera = (target, position)
        rel = frame_points(points, target, margin)
        #: What the offline page needs to refit the camera to the window's aspect.
        self.camera_fit = {"points": np.round(rel, 4).tolist(), "elevation": float(elevation),
                           "fov": FOV_DEG, "border": FRAME_BORDER}
        if hasattr(self.vis.window, "camera_fit"):  # a SceneRecorder: the page refits too
            self.vis.window.camera_fit = self.camera_fit
        shift = np.eye(4)
        shift[:3, 3] = -target
        self.vis[_ROOT].set_transform(shift)
        grid = np.eye(4)
        # meshcat's grid is 20 m wide: grow it to 1.5 times the framed box
        grid[:2, :2] *= max(1.0, 3.0 * float(max(half[0], half[1])) / _GRID_SIZE)
        grid[2, 3] = -target[2]
        self.vis["/Grid"].set_transform(grid)
        offset = position - target
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        # The camera lives in a y-up frame rotated +90° about x: (x, y, z) -> (x, z, -y).
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])])
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "far", float(max(100.0, 4.0 * np.linalg.norm(offset))))
        self.vis["/Cameras/default/rotated/<object>"].set_property("fov", FOV_DEG)

    def tip_paths(self, q_all: FloatArray) -> list[FloatArray]:
        """Each arm's tip positions in its base frame [m], at most 2000 samples.

        Args:
            q_all: Configurations, shape ``(T, n_arms, nq)``.

        Returns:
            One array of shape ``(T', 3)`` per arm.
        """
        T = q_all.shape[0]
        idx = np.unique(np.linspace(0, T - 1, min(T, _MAX_TRAIL_POINTS)).round().astype(int))
        return [tip_positions(arm, q_all[idx, k]) for k, arm in enumerate(self.arms)]

    def frame_motion(self, paths: Sequence[FloatArray]) -> None:
        """Frame the arms' boxes, labels, colour bar and the recorded tip paths.

        Args:
            paths: Tip positions per arm in its base frame (:meth:`tip_paths`).
        """
        world = [(self.bases[k, :3, :3] @ p.T + self.bases[k, :3, 3:4]).T
                 for k, p in enumerate(paths) if len(p)]
        trails = [box_corners(w.min(axis=0), w.max(axis=0)) for w in world]
        pts = np.vstack([self.bases[:, :3, 3], *trails, *self.world_boxes(),
                         *self._label_points])
        self.frame(pts, margin=0.0 if self.boxes is not None else 0.15 * self.reach)

    def _height(self) -> float:
        """Height of the tallest arm's box [m]."""
        if self.boxes is not None:
            return float(np.max(self.boxes[:, 1, 2] - np.minimum(self.boxes[:, 0, 2], 0.0)))
        return self.reach

    def draw_labels(self, texts: Sequence[str], colors: FloatArray) -> None:
        """A label over each arm (``"leader"``, ``"follower 1"``...), in its colour.

        Labels stand just above the arm's box, facing the camera's side (-y).
        """
        from mrms.viz._overlay import image_material, label_png, textured_quad

        height = _LABEL_HEIGHT * self._height()
        boxes = self.world_boxes()
        images = [label_png(text, rgb) for text, rgb in zip(texts, colors, strict=True)]
        if len(self.arms) > 1:  # one text size for all labels, each fitting its spacing
            widest = max(aspect for _, aspect in images)
            height = min(height, 0.95 * self.spacing / widest)
        for k, (png, aspect) in enumerate(images):
            h = height
            w = h * aspect
            corners = boxes[k]
            mid = 0.5 * (corners.min(axis=0) + corners.max(axis=0))
            center = np.array([mid[0], mid[1],
                               float(corners[:, 2].max()) + _LABEL_GAP * self._height() + h / 2])
            M = np.eye(4)
            M[:3, 3] = center
            self.vis[f"{_ROOT}/labels/{k:02d}"].set_object(textured_quad(w, h),
                                                           image_material(png))
            self.vis[f"{_ROOT}/labels/{k:02d}"].set_transform(M)
            self._label_points.append(center + np.array([[-w / 2, 0, -h / 2], [w / 2, 0, h / 2]]))

    def draw_colorbar(self, vmax: float, label: str = "‖[e_p, e_v]‖") -> None:
        """The sync-error colour scale (0 to ``vmax``) beside the row, right of the last arm."""
        from mrms.viz._overlay import colorbar_png, image_material, textured_quad

        png, aspect = colorbar_png(vmax, label)
        h = 0.8 * self._height()
        w = h * aspect
        pts = np.vstack(self.world_boxes())
        center = np.array([float(pts[:, 0].max()) + 0.6 * w, float(pts[:, 1].min()),
                           float(max(pts[:, 2].min(), 0.0)) + 0.55 * self._height()])
        M = np.eye(4)
        M[:3, 3] = center
        self.vis[f"{_ROOT}/colorbar"].set_object(textured_quad(w, h), image_material(png))
        self.vis[f"{_ROOT}/colorbar"].set_transform(M)
        self._label_points.append(center + np.array([[-w / 2, 0, -h / 2], [w / 2, 0, h / 2]]))

    def draw_trails(self, paths: Sequence[FloatArray], colors: FloatArray) -> None:
        """End-effector paths as lines, one per arm.

        Args:
            paths: Tip positions per arm in its base frame (:meth:`tip_paths`).
            colors: RGB per arm, shape ``(n_arms, 3)``.
        """
        import meshcat.geometry as mg

        for k, pts in enumerate(paths):
            if pts.shape[0] < 2:
                continue
            line = mg.Line(mg.PointsGeometry(pts.T.astype(np.float32)),
                           mg.LineBasicMaterial(color=rgb_to_int(colors[k])))
            self.vis[f"{self.roots[k]}/trail"].set_object(line)

    # -------------------------------------------------------------- drawing
    def _drawn(self, q_all: FloatArray) -> list[tuple[Any, list[tuple[int, str]], FloatArray]]:
        """(visualizer, moving nodes, configuration) of every arm and ghost for ``q_all``."""
        out = [(v, m, q) for v, m, q in zip(self.vizs, self._moving, q_all, strict=True)]
        out += [(v, m, q_all[0]) for v, m in zip(self.ghost_vizs, self._ghost_moving,
                                                 strict=True)]
        return out

    def display(self, q_all: FloatArray) -> None:
        """Place every arm at its configuration; ``q_all`` has shape ``(n_arms, nq)``.

        Sends one transform per moving mesh (fixed base meshes were placed at
        load time), as a single batch when the window supports it.
        """
        import pinocchio as pin

        items = []
        prefix = self.vis.path.lower()
        for viz, moving, q in self._drawn(q_all):
            pin.forwardKinematics(viz.model, viz.data, np.asarray(q, dtype=float))
            pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
            for gid, node in moving:
                items.append((f"{prefix}/{node}", viz.visual_data.oMg[gid].homogeneous))
        window = self.vis.window
        if hasattr(window, "send_transforms"):
            window.send_transforms(items)
        else:  # a plain meshcat window
            for path, matrix in items:
                self.vis[path].set_transform(matrix)

    def animation(self, q_frames: FloatArray, fps: float,
                  frame_colors: FloatArray | None = None) -> Any:
        """A ``meshcat.animation.Animation`` of the frames.

        Args:
            q_frames: Configurations per frame, shape ``(F, n_arms, nq)``.
            fps: Frames per second of playback.
            frame_colors: Optional RGB per frame and arm, shape
                ``(F, n_arms, 3)``; animates the mesh colours of the arms
                whose colour changes.
        """
        import meshcat.animation as ma
        import pinocchio as pin

        anim = ma.Animation(default_framerate=fps)
        n_frames = q_frames.shape[0]
        drawn = [(v, m, k) for k, (v, m) in enumerate(zip(self.vizs, self._moving, strict=True))]
        drawn += [(v, m, 0) for v, m in zip(self.ghost_vizs, self._ghost_moving, strict=True)]
        for idx, (viz, moving, k) in enumerate(drawn):
            n = len(moving)
            pos = np.empty((n_frames, n, 3))
            quat = np.empty((n_frames, n, 4))
            for j in range(n_frames):
                pin.forwardKinematics(viz.model, viz.data, q_frames[j, k])
                pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
                for i, (gid, _) in enumerate(moving):
                    M = viz.visual_data.oMg[gid]
                    pos[j, i] = M.translation
                    quat[j, i] = pin.Quaternion(M.rotation).coeffs()  # x, y, z, w (three.js order)
            for i, (_, node) in enumerate(moving):
                clip = ma.AnimationClip(fps=fps)
                clip.tracks["position"] = PackedTrack("position", "vector3", pos[:, i])
                clip.tracks["quaternion"] = PackedTrack("quaternion", "quaternion", quat[:, i])
                anim.clips[self.vis.path.append(node)] = clip
            if idx >= len(self.vizs):  # ghosts keep their colour
                continue
            if frame_colors is not None and np.ptp(frame_colors[:, k], axis=0).max() > 0:
                for obj in viz.visual_model.geometryObjects:
                    node = viz.getViewerNodeName(obj, _visual()) + "/<object>"
                    clip = ma.AnimationClip(fps=fps)
                    clip.tracks["material.color"] = PackedTrack("material.color", "color",
                                                                frame_colors[:, k])
                    anim.clips[self.vis.path.append(node)] = clip
        return anim


class PackedTrack:
    """An animation track sent as two binary float32 arrays (``times``, ``values``).

    meshcat's ``AnimationTrack`` lowers every key as ``{"time", "value"}``
    (about 40 bytes per key); three.js also reads ``times`` / flat
    ``values`` arrays, which msgpack carries as typed-array extensions
    (4 bytes per number). Times are frame numbers; the clip's fps scales them.

    Args:
        name: Animated property (``"position"``, ``"quaternion"``, ``"material.color"``).
        jstype: three.js track type (``"vector3"``, ``"quaternion"``, ``"color"``).
        values: One row per frame, shape ``(F, k)``.
    """

    _FLOAT32_EXT = 0x17  # msgpack extension code of Float32Array in meshcat / msgpack-lite

    def __init__(self, name: str, jstype: str, values: FloatArray) -> None:
        self.name = name
        self.jstype = jstype
        self.values = np.ascontiguousarray(values, dtype="<f4")
        self.times = np.arange(self.values.shape[0], dtype="<f4")

    def lower(self) -> dict[str, Any]:
        """The track's three.js JSON, with binary arrays."""
        import umsgpack

        return {
            "name": "." + self.name,
            "type": self.jstype,
            "times": umsgpack.Ext(self._FLOAT32_EXT, self.times.tobytes()),
            "values": umsgpack.Ext(self._FLOAT32_EXT, self.values.tobytes()),
        }


def tip_positions(arm: Any, q: FloatArray) -> FloatArray:
    """Positions of the arm's tip frame [m], shape ``(T, 3)``, for ``q`` of shape ``(T, nq)``."""
    import pinocchio as pin

    model = arm.model
    data = model.createData()
    fid = model.getFrameId(arm.ee_frame) if arm.ee_frame and model.existFrame(arm.ee_frame) \
        else model.nframes - 1
    out = np.empty((q.shape[0], 3))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(model, data, np.asarray(qi, dtype=float))
        out[i] = data.oMf[fid].translation
    return out


def _visual() -> Any:
    import pinocchio as pin

    return pin.GeometryType.VISUAL


def _node_safe(name: str) -> str:
    """A meshcat path element: no slashes, no spaces."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "arm"
