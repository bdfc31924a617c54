"""Colours of a team: a gold leader, followers by index or by sync error.

All colours are RGB triples in [0, 1]. The leader's gold is kept out of both
follower palettes (index hues run from cyan through blue to magenta; the
error map runs from blue to red), so the leader stands out in every mode.
"""

from __future__ import annotations

import colorsys

import numpy as np
from numpy.typing import NDArray

from mrms.errors import ConfigError

__all__ = ["COLOR_MODES", "LEADER_COLOR", "error_colors", "follower_colors", "rgb_to_int"]

FloatArray = NDArray[np.float64]

#: The leader's colour (gold).
LEADER_COLOR: tuple[float, float, float] = (1.0, 0.72, 0.0)
#: Accepted values of ``color_by``: one colour per follower, the current sync
#: error, or the description's own materials (mesh files and URDF colours).
COLOR_MODES: tuple[str, ...] = ("index", "error", "material")

_HUE_RANGE = (0.50, 0.88)  # cyan -> blue -> violet -> magenta; gold (0.13) is excluded
_ERROR_STOPS = np.array([
    [0.10, 0.35, 0.95],  # small error: blue
    [0.55, 0.25, 0.80],  # violet
    [0.85, 0.10, 0.15],  # large error: red
])


def follower_colors(n: int) -> FloatArray:
    """``n`` distinct follower colours by index, shape ``(n, 3)``."""
    if n < 0:
        raise ConfigError(f"number of followers must be >= 0, got {n}")
    lo, hi = _HUE_RANGE
    hues = [0.5 * (lo + hi)] if n == 1 else list(np.linspace(lo, hi, n))
    return np.array([colorsys.hsv_to_rgb(h, 0.75, 0.85) for h in hues]).reshape(n, 3)


def error_colors(error: FloatArray, vmax: float | None = None) -> FloatArray:
    """Map sync-error norms to colours, blue (0) through violet to red (``vmax``).

    Args:
        error: Non-negative error norms of any shape.
        vmax: Error drawn fully red; default the largest finite value.

    Returns:
        Array of shape ``error.shape + (3,)``.
    """
    err = np.asarray(error, dtype=float)
    if vmax is None:
        finite = err[np.isfinite(err)]
        vmax = float(finite.max()) if finite.size else 1.0
    if not vmax > 0:
        vmax = 1.0
    x = np.clip(np.nan_to_num(err / vmax, nan=1.0, posinf=1.0), 0.0, 1.0)
    pos = x * (len(_ERROR_STOPS) - 1)
    k = np.minimum(pos.astype(int), len(_ERROR_STOPS) - 2)
    frac = (pos - k)[..., None]
    return _ERROR_STOPS[k] * (1.0 - frac) + _ERROR_STOPS[k + 1] * frac


def rgb_to_int(rgb: FloatArray | tuple[float, float, float]) -> int:
    """``0xRRGGBB`` of an RGB triple in [0, 1] (what meshcat materials take).

    Channels are truncated, ``int(255 c)``, as Pinocchio's MeshcatVisualizer
    does, so lines and meshes of one colour get the same integer.
    """
    r, g, b = (int(255 * min(max(float(c), 0.0), 1.0)) for c in list(rgb)[:3])
    return (r << 16) | (g << 8) | b
