"""Text and colour bars inside the meshcat scene: labels over the arms, the error scale.

meshcat 0.3.2 has no 2-D overlay, so labels and the colour bar are images
(rendered with matplotlib's Agg, transparent PNG) on flat rectangles in the
scene, facing the camera's side (-y). They are part of the scene, so they
appear alike in the live viewer, the offline HTML, screenshots and videos.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["colorbar_png", "label_png", "textured_quad"]

_PACKED: list[type] = []
_DPI = 200


def label_png(text: str, rgb: Any, *, fontsize: float = 26.0) -> tuple[bytes, float]:
    """A PNG of ``text`` in bold, coloured ``rgb`` with a thin dark outline.

    Returns:
        ``(png bytes, width / height)``.
    """
    from matplotlib import patheffects
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(0.2 + 0.25 * max(len(text), 1) * fontsize / 26.0, 0.55 * fontsize / 26),
                 dpi=_DPI)
    fig.patch.set_alpha(0.0)
    t = fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=fontsize,
                 fontweight="bold", color=tuple(float(c) for c in list(rgb)[:3]))
    t.set_path_effects([patheffects.withStroke(linewidth=3.0, foreground=(0.15, 0.15, 0.15))])
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", transparent=True, bbox_inches="tight", pad_inches=0.02)
    return _with_aspect(buf.getvalue())


def colorbar_png(vmax: float, label: str) -> tuple[bytes, float]:
    """A vertical colour bar of the sync-error map from 0 to ``vmax``, with its label."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from mrms.palette import error_colormap

    fig = Figure(figsize=(1.6, 3.6), dpi=_DPI)
    fig.patch.set_alpha(0.0)
    ax = fig.add_axes((0.08, 0.05, 0.22, 0.9))
    bar = fig.colorbar(ScalarMappable(Normalize(0.0, float(vmax)), error_colormap()), cax=ax)
    bar.set_label(label, fontsize=12)
    bar.ax.tick_params(labelsize=11)
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", transparent=True, bbox_inches="tight", pad_inches=0.04)
    return _with_aspect(buf.getvalue())


def _with_aspect(png: bytes) -> tuple[bytes, float]:
    from PIL import Image

    with Image.open(io.BytesIO(png)) as img:
        w, h = img.size
    return png, w / max(h, 1)


def textured_quad(width: float, height: float) -> Any:
    """A ``width`` x ``height`` rectangle [m] in the x-z plane, centred, facing -y, with UVs."""
    return _quad_class()(float(width), float(height))


def _quad_class() -> type:
    if _PACKED:
        return _PACKED[0]
    import meshcat.geometry as mg
    import umsgpack

    def pack(array: NDArray[Any], ext: int, typename: str, item: int) -> dict[str, Any]:
        return {"itemSize": item, "type": typename, "normalized": False,
                "array": umsgpack.Ext(ext, np.ascontiguousarray(array).tobytes())}

    class _Quad(mg.Geometry):  # type: ignore[misc]
        def __init__(self, width: float, height: float) -> None:
            super().__init__()
            self.width, self.height = width, height

        def lower(self, object_data: Any = None) -> dict[str, Any]:
            w, h = 0.5 * self.width, 0.5 * self.height
            pos = np.array([[-w, 0, -h], [w, 0, -h], [w, 0, h], [-w, 0, h]], dtype="<f4")
            uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype="<f4")
            index = np.array([0, 1, 2, 0, 2, 3], dtype="<u2")
            return {"uuid": self.uuid, "type": "BufferGeometry",
                    "data": {"attributes": {"position": pack(pos, 0x17, "Float32Array", 3),
                                            "uv": pack(uv, 0x17, "Float32Array", 2)},
                             "index": pack(index, 0x14, "Uint16Array", 1)}}

    _PACKED.append(_Quad)
    return _Quad


def image_material(png: bytes) -> Any:
    """An unlit, transparent material showing ``png``."""
    import meshcat.geometry as mg

    return mg.MeshBasicMaterial(map=mg.ImageTexture(mg.PngImage(png)), transparent=True)
