"""What every mrms figure shares: palette, units, legends outside the data, file writing.

matplotlib is imported inside the functions. Figures are ``matplotlib.figure.Figure``
objects (no pyplot state), written atomically with reproducible PDF/SVG metadata.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mrms.errors import ConfigError
from mrms.palette import LEADER_COLOR, follower_colors
from mrms.results._atomic import atomic_write_bytes, atomic_write_text

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from mrms.results.result import Result

__all__ = ["DEFAULT_DPI", "FORMATS", "MAX_LEGEND", "add_legend", "check_formats", "check_dpi",
           "follower_line_colors", "joint_units", "leader_style", "new_figure",
           "positive", "save_figure", "save_text", "stride", "title"]

#: Image formats figures are written in.
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")
#: Resolution of raster figures [dots per inch].
DEFAULT_DPI = 150
#: Followers listed one by one in a legend; more share one entry.
MAX_LEGEND = 10
_MAX_POINTS = 4000  # samples drawn per curve (longer runs are strided)
_MAX_DPI = 1200

_UNITS = {  # joint kind -> (position, velocity, acceleration, effort)
    "revolute": ("rad", "rad/s", "rad/s²", "N·m"),
    "continuous": ("rad", "rad/s", "rad/s²", "N·m"),
    "prismatic": ("m", "m/s", "m/s²", "N"),
}


def check_formats(formats: Sequence[str]) -> tuple[str, ...]:
    """Normalised formats (lower case, no dot, no repeats); ConfigError for unknown ones."""
    if isinstance(formats, str):
        formats = (formats,)
    out = tuple(dict.fromkeys(str(f).lower().lstrip(".") for f in formats))
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ConfigError(f"plot formats must be among {list(FORMATS)}, got {list(out)}")
    return out


def check_dpi(dpi: Any) -> int:
    """A resolution in (0, 1200] dots per inch."""
    if isinstance(dpi, bool) or not isinstance(dpi, (int, float)) or not (
            math.isfinite(dpi) and 0 < dpi <= _MAX_DPI):
        raise ConfigError(f"dpi must be a number in (0, {_MAX_DPI}], got {dpi!r}")
    return int(round(dpi))


def stride(result: Result) -> slice:
    """Every k-th sample so that a curve has at most 4000 points."""
    return slice(None, None, max(1, math.ceil(result.t.size / _MAX_POINTS)))


def title(result: Result, what: str) -> str:
    """``what — scenario — controller NAME`` plus a DIVERGED flag."""
    md = result.metadata
    ctrl = md.get("controller")
    name = ctrl.get("name", "") if isinstance(ctrl, dict) else (ctrl or "")
    parts = [what, str(md.get("scenario", "") or "")]
    if name:
        parts.append(f"controller {name}")
    text = " — ".join(p for p in parts if p)
    if result.diverged:
        div = md.get("divergence") or {}
        at = None
        if isinstance(div, dict):
            at = div.get("time_s", div.get("time"))
        text += f" (DIVERGED{f' at t = {at:.3g} s' if isinstance(at, (int, float)) else ''})"
    return text


def joint_units(result: Result) -> list[tuple[str, str, str, str]]:
    """(position, velocity, acceleration, effort) units of each joint (radians if unknown)."""
    kinds = result.metadata.get("joint_kinds")
    if not (isinstance(kinds, list) and len(kinds) == result.dof):
        kinds = ["revolute"] * result.dof
    return [_UNITS.get(str(k), _UNITS["revolute"]) for k in kinds]


def follower_line_colors(n: int) -> list[tuple[float, float, float]]:
    """The palette's follower colours (same as the replay and the topology drawing)."""
    return [tuple(map(float, c)) for c in follower_colors(n)]  # type: ignore[misc]


def leader_style() -> dict[str, Any]:
    """Line style of the leader: gold (the palette's), dashed."""
    return {"color": LEADER_COLOR, "ls": "--", "lw": 1.8}


def new_figure(rows: int, cols: int, *, width: float = 10.0, row_height: float = 2.0,
               sharex: bool = True) -> Figure:
    """A constrained-layout figure with a (rows, cols) grid of axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, max(2.6, row_height * rows + 0.8)), layout="constrained")
    fig.subplots(rows, cols, squeeze=False, sharex=sharex)
    return fig


def add_legend(fig: Figure, handles: Sequence[Any] | None = None,
               labels: Sequence[str] | None = None, **kwargs: Any) -> Any:
    """One legend for the figure, outside the axes on the right (never over the data)."""
    if handles is None or labels is None:
        seen: dict[str, Any] = {}
        for ax in fig.axes:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                seen.setdefault(lab, h)
        labels, handles = list(seen), list(seen.values())
    if not labels:
        return None
    opts: dict[str, Any] = {"loc": "outside right upper", "fontsize": "small", "frameon": False}
    opts.update(kwargs)
    return fig.legend(list(handles), list(labels), **opts)


def _metadata(fmt: str) -> dict[str, Any] | None:
    """Reproducible files: no creation dates in PDF/SVG."""
    if fmt == "pdf":
        return {"CreationDate": None, "ModDate": None}
    if fmt == "svg":
        return {"Date": None}
    return None


def save_figure(fig: Figure, out_dir: Path, stem: str, formats: Sequence[str],
                dpi: int) -> list[Path]:
    """Write ``fig`` as ``out_dir/stem.<format>`` for each format (atomically)."""
    written = []
    for fmt in formats:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=_metadata(fmt))
        path = out_dir / f"{stem}.{fmt}"
        atomic_write_bytes(path, buf.getvalue())
        written.append(path)
    return written


def save_text(path: Path, text: str) -> Path:
    """Write a table atomically, with the usual permissions."""
    atomic_write_text(path, text)
    return path


def positive(y: np.ndarray) -> np.ndarray:
    """Values for a log axis: zeros and negatives raised to a floor below the data."""
    y = np.asarray(y, dtype=float)
    pos = y[np.isfinite(y) & (y > 0)]
    floor = pos.min() * 0.5 if pos.size else 1e-16
    return np.where(np.isfinite(y), np.maximum(y, floor), np.nan)
