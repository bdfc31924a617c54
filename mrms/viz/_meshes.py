"""Mesh files as meshcat geometry: every part, in metres, with its material colours.

Pinocchio hands meshcat the triangles Coal (assimp) loaded: all parts merged
into one list with no colours, and Collada files' ``<unit meter="...">``
ignored, so KUKA's KR210 (modelled in inches) is drawn 39 times too large.
This module loads each mesh file with ``trimesh`` instead, as a scene:

* every geometry of a multi-part file (several DAE geometries, a
  multi-material OBJ) with its node transform applied, duplicate vertices
  merged (exporters write one vertex per face corner; merging makes the
  HTML several times smaller and lets decimation work; normals are then
  smoothed by three.js);
* converted to metres from the file's declared unit, then scaled by the
  URDF's ``scale``;
* one colour per part from its material (textures give their mean colour),
  as vertex colours for ``color_by="material"``;
* optionally decimated (``fast_simplification``) to a triangle budget, for
  the light default geometry of :func:`mrms.viz.replay`.

Triangles go out as one indexed ``BufferGeometry`` per mesh with 16-bit
indices where they fit. A file trimesh cannot read falls back to Coal's
triangles (what Pinocchio would send).
"""

from __future__ import annotations

import logging
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.robots._mesh_io import unit_scale as _unit_scale

__all__ = ["LIGHT_TRIANGLES_PER_ARM", "MeshData", "PackedMeshGeometry", "arm_meshes", "decimate",
           "load_mesh_file", "mesh_from_coal", "source_kind"]

log = logging.getLogger(__name__)

_CACHE_SIZE = 256  # mesh files kept in memory (per process)
_cache: OrderedDict[tuple[str, int, int], MeshData | None] = OrderedDict()
_lock = threading.Lock()
_GREY = (0.75, 0.75, 0.75)
#: Triangles per arm of the ``"light"`` geometry (visual meshes decimated to it).
LIGHT_TRIANGLES_PER_ARM = 20_000


@dataclass(frozen=True)
class MeshData:
    """Triangles of one mesh file in metres (before the URDF's ``scale``).

    Attributes:
        vertices: ``(V, 3)`` float32 positions [m].
        faces: ``(F, 3)`` vertex indices.
        colors: ``(V, 3)`` float32 RGB of each vertex from its part's material,
            or ``None`` when the file has no material colours.
        n_parts: Geometries the file held (after merging none away).
        unit_scale: Factor applied to reach metres (1 unless the file declares a unit).
    """

    vertices: NDArray[np.float32]
    faces: NDArray[np.uint32]
    colors: NDArray[np.float32] | None
    n_parts: int
    unit_scale: float = 1.0

    @property
    def n_triangles(self) -> int:
        """Number of triangles."""
        return int(self.faces.shape[0])

    def scaled(self, scale: Any) -> MeshData:
        """A copy with vertices multiplied by ``scale`` (a number or 3 factors)."""
        s = np.asarray(scale, dtype=np.float64).reshape(-1)
        if s.size == 1:
            s = np.repeat(s, 3)
        if np.allclose(s, 1.0):
            return self
        faces = self.faces
        if np.prod(np.sign(s)) < 0:  # a mirror flips the winding
            faces = faces[:, ::-1].copy()
        return MeshData((self.vertices * s).astype(np.float32), faces, self.colors,
                        self.n_parts, self.unit_scale)


def load_mesh_file(path: str | os.PathLike[str]) -> MeshData | None:
    """Every part of a mesh file (DAE, OBJ, STL, ...) in metres; ``None`` if unreadable.

    Results are cached per file (path, size and modification time).
    """
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        return None
    key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
    with _lock:
        if key in _cache:
            _cache.move_to_end(key)
            return _cache[key]
    data = _load(p)
    with _lock:
        _cache[key] = data
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return data


def _load(path: Path) -> MeshData | None:
    try:
        import trimesh
    except ImportError:  # pragma: no cover - a dependency of mrms
        return None
    try:
        scene: Any = trimesh.load(str(path), force="scene")
        unit_scale = _unit_scale(scene)
        parts = [g for g in scene.dump(concatenate=False) if len(g.faces)]
    except Exception as exc:  # trimesh raises many types on odd files
        log.info("trimesh cannot read %s (%s: %s); using Coal's triangles", path,
                 type(exc).__name__, exc)
        return None
    if not parts:
        return None
    verts, faces, colors = [], [], []
    offset = 0
    any_color = False
    for part in parts:
        c = _part_colors(part)
        if c is None or c.ndim == 1:  # one colour per part: positions alone identify vertices
            try:
                part.merge_vertices(merge_tex=True, merge_norm=True)
            except Exception:  # keep the part as loaded
                pass
            c = _part_colors(part) if c is not None else None
        v = np.asarray(part.vertices, dtype=np.float64)
        f = np.asarray(part.faces, dtype=np.int64)
        verts.append(v)
        faces.append(f + offset)
        any_color = any_color or c is not None
        colors.append(np.broadcast_to(c if c is not None else _GREY, (len(v), 3)))
        offset += len(v)
    vertices = (np.vstack(verts) * unit_scale).astype(np.float32)
    return MeshData(
        vertices=vertices,
        faces=np.vstack(faces).astype(np.uint32),
        colors=np.vstack(colors).astype(np.float32) if any_color else None,
        n_parts=len(parts),
        unit_scale=unit_scale,
    )


def _part_colors(part: Any) -> NDArray[np.float64] | None:
    """RGB per vertex of one part from its visual (material or colours), or None."""
    visual = getattr(part, "visual", None)
    if visual is None:
        return None
    kind = getattr(visual, "kind", None)
    try:
        if kind == "texture":
            material = getattr(visual, "material", None)
            color = getattr(material, "main_color", None)
            if color is None:
                return None
            return np.asarray(color[:3], dtype=np.float64) / 255.0
        if kind in ("vertex", "face"):
            return np.asarray(visual.vertex_colors[:, :3], dtype=np.float64) / 255.0
    except Exception:  # a visual trimesh cannot convert: no colour
        return None
    return None


def mesh_from_coal(geometry: Any) -> MeshData | None:
    """The triangles Coal loaded (Pinocchio's path), already scaled; None if not a mesh."""
    try:
        import coal
    except ImportError:  # pragma: no cover
        return None
    if not isinstance(geometry, coal.BVHModelBase) or geometry.num_tris == 0:
        return None
    vertices = np.asarray(geometry.vertices(), dtype=np.float32)
    tris = map(geometry.tri_indices, range(geometry.num_tris))
    faces = np.array([[t[0], t[1], t[2]] for t in tris], dtype=np.uint32).reshape(-1, 3)
    return MeshData(vertices, faces, None, 1)


def decimate(mesh: MeshData, target_triangles: int) -> MeshData:
    """``mesh`` reduced to about ``target_triangles`` (quadric decimation); colours kept.

    Meshes already small enough, and meshes that ``fast_simplification``
    cannot reduce, come back unchanged.
    """
    if target_triangles >= mesh.n_triangles or mesh.n_triangles < 64:
        return mesh
    try:
        import fast_simplification
    except ImportError:  # pragma: no cover - a dependency of mrms
        return mesh
    reduction = 1.0 - max(target_triangles, 16) / mesh.n_triangles
    try:
        points, faces, collapses = fast_simplification.simplify(
            mesh.vertices.astype(np.float64), mesh.faces.astype(np.int64),
            target_reduction=reduction, return_collapses=True)
    except Exception as exc:
        log.info("cannot decimate a mesh of %d triangles: %s", mesh.n_triangles, exc)
        return mesh
    if len(faces) == 0:
        return mesh
    colors = None
    if mesh.colors is not None:  # each kept vertex: the colour of its nearest original
        colors = _nearest_colors(mesh.vertices, mesh.colors, np.asarray(points))
    return MeshData(np.asarray(points, dtype=np.float32), np.asarray(faces, dtype=np.uint32),
                    colors, mesh.n_parts, mesh.unit_scale)


def _nearest_colors(src: NDArray[Any], colors: NDArray[Any], dst: NDArray[Any]) -> NDArray[Any]:
    from scipy.spatial import cKDTree

    _, idx = cKDTree(src).query(dst)
    return np.asarray(colors[idx], dtype=np.float32)


def source_kind(geometry: str) -> str:
    """The arm geometry a scene geometry choice draws from (``"light"`` is visual)."""
    return "collision" if geometry == "collision" else "visual"


def arm_meshes(arm: Any, geometry: str = "light") -> list[MeshData | None]:
    """The triangles sent for each geometry object of ``arm`` (None for primitives).

    ``"light"`` decimates the visual meshes so the arm holds at most
    :data:`LIGHT_TRIANGLES_PER_ARM` triangles, each mesh keeping its share.
    Cached on the arm per geometry choice.
    """
    cache = arm._geometry_cache.setdefault("_viz_meshes", {})
    if geometry in cache:
        return list(cache[geometry])
    gm = arm.geometry(source_kind(geometry))
    shape = _shape_base()
    out: list[MeshData | None] = []
    for obj in gm.geometryObjects:
        if isinstance(obj.geometry, shape):
            out.append(None)
            continue
        mesh = load_mesh_file(obj.meshPath) if obj.meshPath else None
        mesh = mesh.scaled(obj.meshScale) if mesh is not None else mesh_from_coal(obj.geometry)
        out.append(mesh)
    if geometry == "light":
        total = sum(m.n_triangles for m in out if m is not None)
        if total > LIGHT_TRIANGLES_PER_ARM:
            share = LIGHT_TRIANGLES_PER_ARM / total
            out = [decimate(m, int(m.n_triangles * share)) if m is not None else None
                   for m in out]
    cache[geometry] = tuple(out)
    return out


def _shape_base() -> type:
    try:
        import coal

        return coal.ShapeBase  # type: ignore[no-any-return]
    except ImportError:  # pragma: no cover - Pinocchio always ships coal here
        return type(None)


def PackedMeshGeometry(mesh: MeshData, vertex_colors: bool = False) -> Any:  # noqa: N802
    """A ``meshcat.geometry.Geometry`` of one mesh (16-bit indices when they fit).

    Args:
        mesh: The triangles.
        vertex_colors: Send the mesh's per-vertex colours (``color_by="material"``).
    """
    return _packed_class()(mesh, vertex_colors)


_EXT = {"<f4": ("Float32Array", 0x17), "<u2": ("Uint16Array", 0x14),
        "<u4": ("Uint32Array", 0x16)}
_PACKED: list[type] = []


def _packed_class() -> type:
    """The geometry class, made on first use (meshcat is imported only then)."""
    if _PACKED:
        return _PACKED[0]
    import meshcat.geometry as mg
    import umsgpack

    def pack(array: NDArray[Any], dtype: str, item_size: int) -> dict[str, Any]:
        typename, ext = _EXT[dtype]
        data = np.ascontiguousarray(array, dtype=dtype).reshape(-1).tobytes()
        return {"itemSize": item_size, "type": typename, "array": umsgpack.Ext(ext, data),
                "normalized": False}

    class _Packed(mg.Geometry):  # type: ignore[misc]
        def __init__(self, mesh: MeshData, vertex_colors: bool) -> None:
            super().__init__()
            self.mesh = mesh
            self.vertex_colors = vertex_colors and mesh.colors is not None

        def lower(self, object_data: Any = None) -> dict[str, Any]:
            m = self.mesh
            index = "<u2" if m.vertices.shape[0] <= 0xFFFF else "<u4"
            attrs = {"position": pack(m.vertices, "<f4", 3)}
            if self.vertex_colors and m.colors is not None:
                attrs["color"] = pack(m.colors, "<f4", 3)
            return {"uuid": self.uuid, "type": "BufferGeometry",
                    "data": {"attributes": attrs, "index": pack(m.faces, index, 1)}}

    _PACKED.append(_Packed)
    return _Packed
