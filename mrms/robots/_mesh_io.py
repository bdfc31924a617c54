"""Reading mesh files with ``trimesh``: every part, node transforms applied, in metres.

Shared by the inertia estimate (:mod:`mrms.robots._inertia`) and the replay's
meshes (:mod:`mrms.viz._meshes`). Collada files declare their unit
(``<unit meter="0.0254"/>`` for KUKA's KR210); STL and OBJ have none (metres).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mrms.errors import URDFError

__all__ = ["MAX_MESH_BYTES", "read_mesh", "unit_scale"]

#: Largest mesh file read for an inertia estimate [bytes]; real arm meshes are < 50 MiB.
MAX_MESH_BYTES = 200 * 1024 * 1024


def unit_scale(scene: Any) -> float:
    """Metres per file unit (Collada's ``<unit meter>``; 1 when undeclared)."""
    units = getattr(scene, "units", None)
    if not units or str(units).strip() in ("meters", "meter", "m"):
        return 1.0
    text = str(units)
    if "*" in text:  # trimesh writes Collada's unit as "0.0254 * meters"
        factor, _, base = text.partition("*")
        if base.strip() in ("meters", "meter", "m"):
            try:
                value = float(factor)
            except ValueError:
                value = 1.0
            return value if np.isfinite(value) and value > 0 else 1.0
    try:
        from trimesh.units import unit_conversion

        return float(unit_conversion(text, "meters"))
    except Exception:  # unknown unit names: leave the numbers alone
        return 1.0


def read_mesh(path: Path, *, what: str) -> Any:
    """All triangles of a mesh file as one ``trimesh.Trimesh`` in metres.

    Args:
        path: The resolved mesh file.
        what: Who asks, for messages (``"file.urdf: link 'l1': collision mesh 'x.stl'"``).

    Raises:
        URDFError: The file is larger than :data:`MAX_MESH_BYTES`, trimesh
            cannot read it, or it holds no triangles.
    """
    import trimesh

    size = path.stat().st_size
    if size > MAX_MESH_BYTES:
        raise URDFError(f"{what}: the file {path} has {size} bytes, more than the limit of "
                        f"{MAX_MESH_BYTES} for a mesh")
    try:
        scene: Any = trimesh.load(str(path), force="scene")
        scale = unit_scale(scene)
        parts = [g for g in scene.dump(concatenate=False)
                 if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    except Exception as exc:  # trimesh raises many types on odd files
        raise URDFError(f"{what}: trimesh cannot read {path} "
                        f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})") from exc
    if not parts:
        raise URDFError(f"{what}: {path} holds no triangles")
    mesh: Any = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
    mesh = trimesh.Trimesh(vertices=np.asarray(mesh.vertices, dtype=np.float64) * scale,
                           faces=np.asarray(mesh.faces), process=True)
    return mesh
