"""Small mesh files written by the tests: a multi-part Collada file with a unit, a
multi-material OBJ (the layouts of UR5e's and KR210's vendor meshes, in miniature)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The unit cube's 8 corners and 12 triangles (outward winding).
CUBE_V = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
CUBE_F = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                   (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)])

_DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="{meter}" name="unit"/><up_axis>Z_UP</up_axis></asset>
  <library_effects>{effects}</library_effects>
  <library_materials>{materials}</library_materials>
  <library_geometries>{geometries}</library_geometries>
  <library_visual_scenes><visual_scene id="scene">{nodes}</visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""


def write_multipart_dae(path: Path, parts: list[tuple[float, tuple[float, float, float],
                                                      tuple[float, float, float]]],
                        meter: float = 1.0) -> int:
    """A Collada file with one cube geometry per part: (edge, offset, rgb) in file units.

    Each part is placed by its own node matrix. Returns the number of triangles.
    """
    effects, materials, geometries, nodes = [], [], [], []
    for k, (edge, offset, rgb) in enumerate(parts):
        v = (CUBE_V * edge).reshape(-1)
        effects.append(
            f'<effect id="e{k}"><profile_COMMON><technique sid="t"><phong><diffuse><color>'
            f'{rgb[0]} {rgb[1]} {rgb[2]} 1</color></diffuse></phong></technique>'
            f'</profile_COMMON></effect>')
        materials.append(f'<material id="m{k}"><instance_effect url="#e{k}"/></material>')
        geometries.append(
            f'<geometry id="g{k}"><mesh><source id="g{k}p"><float_array id="g{k}a" '
            f'count="{v.size}">{" ".join(f"{x:g}" for x in v)}</float_array>'
            f'<technique_common><accessor source="#g{k}a" count="8" stride="3">'
            '<param name="X" type="float"/><param name="Y" type="float"/>'
            '<param name="Z" type="float"/></accessor></technique_common></source>'
            f'<vertices id="g{k}v"><input semantic="POSITION" source="#g{k}p"/></vertices>'
            f'<triangles count="12" material="s{k}"><input semantic="VERTEX" source="#g{k}v" '
            f'offset="0"/><p>{" ".join(str(i) for i in CUBE_F.reshape(-1))}</p></triangles>'
            '</mesh></geometry>')
        m = np.eye(4)
        m[:3, 3] = offset
        nodes.append(
            f'<node id="n{k}"><matrix>{" ".join(f"{x:g}" for x in m.reshape(-1))}</matrix>'
            f'<instance_geometry url="#g{k}"><bind_material><technique_common>'
            f'<instance_material symbol="s{k}" target="#m{k}"/></technique_common>'
            '</bind_material></instance_geometry></node>')
    path.write_text(_DAE.format(meter=meter, effects="".join(effects),
                                materials="".join(materials), geometries="".join(geometries),
                                nodes="".join(nodes)))
    return 12 * len(parts)


def write_multimaterial_obj(path: Path, parts: list[tuple[float, tuple[float, float, float],
                                                          tuple[float, float, float]]]) -> int:
    """An OBJ with one cube per part, each under its own ``usemtl``, plus its ``.mtl``."""
    mtl = path.with_suffix(".mtl")
    lines = [f"mtllib {mtl.name}"]
    mats = []
    for k, (edge, offset, rgb) in enumerate(parts):
        mats.append(f"newmtl mat{k}\nKd {rgb[0]} {rgb[1]} {rgb[2]}\n")
        for v in CUBE_V * edge + np.asarray(offset):
            lines.append(f"v {v[0]:g} {v[1]:g} {v[2]:g}")
    for k in range(len(parts)):
        lines.append(f"o part{k}\nusemtl mat{k}")
        lines.extend(f"f {a + 1 + 8 * k} {b + 1 + 8 * k} {c + 1 + 8 * k}" for a, b, c in CUBE_F)
    mtl.write_text("".join(mats))
    path.write_text("\n".join(lines) + "\n")
    return 12 * len(parts)


def urdf_with_visual_mesh(template: str, mesh_filename: str, scale: str = "1 1 1") -> str:
    """``template`` (a URDF's text) with a mesh visual added to its first link's inertial."""
    visual = (f'<visual><geometry><mesh filename="{mesh_filename}" scale="{scale}"/>'
              '</geometry></visual>')
    return template.replace("</inertial>", "</inertial>" + visual, 1)
