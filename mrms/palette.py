"""The team's colours, one palette for plots, topology drawings and the replay.

The leader is gold everywhere; follower ``i`` (1-based) has the same colour
in every figure, in ``Topology.draw()`` and in the Meshcat replay:
``follower_colors(n)[i - 1]``. Follower hues run from green (125°) through
cyan, blue and violet to pink (325°), at least 75° from the leader's gold
(43°), so the leader stands out in every view.
The sync-error map (the replay's ``color_by="error"`` and its colour bar)
runs from blue (0) through violet to red (the run's maximum).

All colours are RGB triples in [0, 1]; nothing heavy is imported here
(:func:`error_colormap` imports matplotlib when called).
"""

from __future__ import annotations

import colorsys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError

__all__ = [
    "ERROR_STOPS",
    "LEADER_COLOR",
    "error_colormap",
    "error_colors",
    "follower_colors",
    "rgb_to_hex",
    "rgb_to_int",
    "run_colors",
    "team_colors",
]

FloatArray = NDArray[np.float64]

#: The leader's colour (gold).
LEADER_COLOR: tuple[float, float, float] = (1.0, 0.72, 0.0)
#: Follower hues as fractions of a turn: 125° (green) to 325° (pink); gold is 43°.
_HUE_RANGE = (125.0 / 360.0, 325.0 / 360.0)
_SATURATION, _VALUE = 0.78, 0.82
#: The sync-error map: small error blue, then violet, large error red.
ERROR_STOPS = np.array([
    [0.10, 0.35, 0.95],
    [0.55, 0.25, 0.80],
    [0.85, 0.10, 0.15],
])


def follower_colors(n: int) -> FloatArray:
    """``n`` distinct follower colours by index, shape ``(n, 3)``.

    Hues are spread evenly over the follower range (one follower is blue), so
    neighbours differ by ``200° / (n - 1)``: 67° for 4 followers, 29° for 8.
    """
    n = _v.integer(n, "number of followers", 0)
    lo, hi = _HUE_RANGE
    hues = [0.6] if n == 1 else list(np.linspace(lo, hi, int(n)))
    return np.array([colorsys.hsv_to_rgb(h, _SATURATION, _VALUE) for h in hues]).reshape(n, 3)


def team_colors(n_arms: int) -> FloatArray:
    """Gold leader, then the followers' colours; shape ``(n_arms, 3)``."""
    if isinstance(n_arms, bool) or not isinstance(n_arms, (int, np.integer)) or n_arms < 1:
        raise ConfigError(f"a team has at least one arm (the leader), got {n_arms!r}")
    return np.vstack([np.array(LEADER_COLOR)[None], follower_colors(int(n_arms) - 1)])


#: Colours of whole runs in comparisons (Okabe-Ito, colour-blind safe; no yellow).
_RUN_COLORS = ("#000000", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9")


def run_colors(n: int) -> FloatArray:
    """``n`` colours for runs compared side by side (``mrms compare``), shape ``(n, 3)``.

    The first seven are the Okabe-Ito colours (black first); more runs cycle
    through them with lighter shades.
    """
    n = _v.integer(n, "number of runs", 0)
    base = np.array([[int(h[k:k + 2], 16) / 255.0 for k in (1, 3, 5)] for h in _RUN_COLORS])
    out = np.empty((int(n), 3))
    for k in range(int(n)):
        shade = k // len(base)
        out[k] = base[k % len(base)] + (1.0 - base[k % len(base)]) * min(0.6, 0.3 * shade)
    return out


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
    pos = x * (len(ERROR_STOPS) - 1)
    k = np.minimum(pos.astype(int), len(ERROR_STOPS) - 2)
    frac = (pos - k)[..., None]
    return ERROR_STOPS[k] * (1.0 - frac) + ERROR_STOPS[k + 1] * frac


def error_colormap() -> Any:
    """The sync-error map as a matplotlib colormap (for colour bars)."""
    from matplotlib.colors import LinearSegmentedColormap

    return LinearSegmentedColormap.from_list("mrms-sync-error", [tuple(c) for c in ERROR_STOPS])


def rgb_to_int(rgb: FloatArray | tuple[float, float, float]) -> int:
    """``0xRRGGBB`` of an RGB triple in [0, 1] (what meshcat materials take).

    Channels are truncated, ``int(255 c)``, as Pinocchio's MeshcatVisualizer
    does, so lines and meshes of one colour get the same integer.
    """
    r, g, b = (int(255 * min(max(float(c), 0.0), 1.0)) for c in list(rgb)[:3])
    return (r << 16) | (g << 8) | b


def rgb_to_hex(rgb: FloatArray | tuple[float, float, float]) -> str:
    """``"#rrggbb"`` of an RGB triple in [0, 1]."""
    return f"#{rgb_to_int(rgb):06x}"
