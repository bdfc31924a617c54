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

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.errors import ConfigError
from mrms.viz._meshes import (
    LIGHT_TRIANGLES_PER_ARM,
    MeshData,
    PackedMeshGeometry,
    _shape_base,
    arm_meshes,
    source_kind,
)
from mrms.viz.colors import rgb_to_int
from mrms.viz.layout import base_placements, camera_pose, default_spacing, reach

__all__ = ["GEOMETRY_KINDS", "LIGHT_TRIANGLES_PER_ARM", "PackedTrack", "TeamScene", "arm_meshes"]

FloatArray = NDArray[np.float64]

#: Accepted values of ``geometry``: decimated visual meshes (default), full visual
#: meshes, collision meshes.
GEOMETRY_KINDS: tuple[str, ...] = ("light", "visual", "collision")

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
    """

    def __init__(self, vis: Any, arms: Sequence[Any], colors: FloatArray, *,
                 layout: str = "row", spacing: float | None = None,
                 geometry: str = "light", material_colors: bool = False) -> None:
        if geometry not in GEOMETRY_KINDS:
            raise ConfigError(f"geometry must be one of {list(GEOMETRY_KINDS)}, got {geometry!r}")
        from pinocchio.visualize import MeshcatVisualizer

        self.vis = vis
        self.arms = list(arms)
        self.geometry = geometry
        kind = source_kind(geometry)
        self.reach = max(reach(a, kind) for a in self.arms)
        self.spacing = default_spacing(self.arms, kind) if spacing is None else spacing
        self.bases = base_placements(len(self.arms), layout, self.spacing)
        self.roots: list[str] = []
        self.vizs: list[Any] = []
        self.camera: tuple[FloatArray, FloatArray] = (np.zeros(3), np.ones(3))  # (target, eye)
        self._moving: list[list[tuple[int, str]]] = []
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

    def _style(self) -> None:
        """Plain white background (arms stand out), no axes, camera on every arm's reach."""
        # meshcat 0.3.2 garbles re-set gradient colours (a 3-byte-row texture): hide it,
        # the transparent canvas then shows the page's white.
        self.vis["/Background"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (0, 1)])
        pts = (self.bases[:, None, :3, 3] + self.reach * corners[None]).reshape(-1, 3)
        self.frame(pts)

    def frame(self, points: FloatArray, margin: float = 0.0) -> None:
        """Point meshcat's camera so that every world point in ``points`` (N, 3) is in view.

        meshcat 0.3.2's orbit controls always look at the world origin (its
        camera-target command does not exist), so the team is moved instead:
        the ``mrms`` node is shifted by ``-target`` and the grid follows in z,
        which puts the framed box's centre at the origin.
        """
        target, position = camera_pose(points, margin)
        self.camera = (target, position)
        shift = np.eye(4)
        shift[:3, 3] = -target
        self.vis[_ROOT].set_transform(shift)
        grid = np.eye(4)
        grid[2, 3] = -target[2]
        self.vis["/Grid"].set_transform(grid)
        offset = position - target
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        # The camera lives in a y-up frame rotated +90° about x: (x, y, z) -> (x, z, -y).
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])])
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "far", float(max(100.0, 4.0 * np.linalg.norm(offset))))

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
        """Frame the bases and the recorded tip paths (from :meth:`tip_paths`)."""
        world = [self.bases[k, :3, :3] @ p.T + self.bases[k, :3, 3:4] for k, p in enumerate(paths)]
        pts = np.vstack([self.bases[:, :3, 3], *[w.T for w in world]])
        self.frame(pts, margin=0.15 * self.reach)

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
    def display(self, q_all: FloatArray) -> None:
        """Place every arm at its configuration; ``q_all`` has shape ``(n_arms, nq)``.

        Sends one transform per moving mesh (fixed base meshes were placed at
        load time), as a single batch when the window supports it.
        """
        import pinocchio as pin

        items = []
        prefix = self.vis.path.lower()
        for k, (viz, q) in enumerate(zip(self.vizs, q_all, strict=True)):
            pin.forwardKinematics(viz.model, viz.data, np.asarray(q, dtype=float))
            pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
            for gid, node in self._moving[k]:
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
        for k, viz in enumerate(self.vizs):
            n = len(self._moving[k])
            pos = np.empty((n_frames, n, 3))
            quat = np.empty((n_frames, n, 4))
            for j in range(n_frames):
                pin.forwardKinematics(viz.model, viz.data, q_frames[j, k])
                pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
                for i, (gid, _) in enumerate(self._moving[k]):
                    M = viz.visual_data.oMg[gid]
                    pos[j, i] = M.translation
                    quat[j, i] = pin.Quaternion(M.rotation).coeffs()  # x, y, z, w (three.js order)
            for i, (_, node) in enumerate(self._moving[k]):
                clip = ma.AnimationClip(fps=fps)
                clip.tracks["position"] = PackedTrack("position", "vector3", pos[:, i])
                clip.tracks["quaternion"] = PackedTrack("quaternion", "quaternion", quat[:, i])
                anim.clips[self.vis.path.append(node)] = clip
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
