"""Figures of a parameter sweep: ``mrms plot SWEEP.csv [--metric NAME]``.

The sweep's CSV (:mod:`mrms.sweep.table`) is read as data: one row per
run, the swept keys as columns. The swept axes come from the sidecar
``SWEEP.csv.sweep.json`` when it is there, else from the columns between
``replica`` and ``seed``.

* **One swept axis**: the metric against the swept value; each seed's run
  as a faint dot, the mean over seeds as a line, and its 95 % confidence
  interval (Student's t over the seeds: mean ± t₀.₉₇₅,ₖ₋₁ · s / √k) as a band.
* **Two swept axes**: a heatmap of the mean over seeds, one cell per grid
  point, the value written in the cell.
* More axes: choose one or two with ``axes=`` (``--axes``); the others are
  pooled (each cell then averages over them too, which the title says).

Only runs with status ``ok`` enter the statistics; a point with diverged or
failed runs says how many (``2/5 failed`` in the cell or next to the dot).
A summary table (``sweep_<metric>.md`` / ``.csv``) lists every point with
its run count, mean, interval and failures.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mrms import _validate as _v
from mrms.analysis._style import (
    DEFAULT_DPI,
    add_legend,
    check_dpi,
    check_formats,
    save_figure,
    save_text,
)
from mrms.errors import ConfigError, ResultFileError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["SweepData", "figure_sweep", "plot_sweep", "read_sweep", "sweep_summary"]

_CONFIDENCE = 0.95
_LOG_METRICS_PREFIX = ("sync_error", "position_error")
_UNITS = {"sync_error_rms_window": "[rad, rad/s]", "sync_error_max_window": "[rad, rad/s]",
          "sync_error_l2_window": "[rad·√s, rad/√s]", "sync_error_final": "[rad, rad/s]",
          "position_error_rms_window": "[rad]", "control_effort_rms": "[N·m]",
          "wall_time_s": "[s]"}


class SweepData:
    """The rows of a sweep CSV, parsed.

    Attributes:
        path: The CSV file.
        axes: The swept keys, in grid order.
        metrics: Metric columns present.
        rows: One dict per run (numbers parsed).
    """

    def __init__(self, path: Path, axes: list[str], metrics: list[str],
                 rows: list[dict[str, Any]]) -> None:
        self.path = path
        self.axes = axes
        self.metrics = metrics
        self.rows = rows

    def values(self, axis: str) -> list[Any]:
        """The distinct values of a swept key, sorted (numbers numerically)."""
        vals = {_key(r[axis]) for r in self.rows}
        return sorted(vals, key=_sort_key)


def _key(v: Any) -> Any:
    """A hashable cell value (JSON lists become tuples)."""
    if isinstance(v, list):
        return tuple(_key(x) for x in v)
    return v


def _sort_key(v: Any) -> tuple[int, Any]:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return (0, float(v))
    return (1, str(v))


def read_sweep(path: str | Path) -> SweepData:
    """Read a sweep CSV (and its sidecar) as data.

    Raises:
        ResultFileError: Not a sweep table (no ``point``/``status`` columns, no rows).
    """
    from mrms.sweep.table import metric_names, parse_cell, read_table, sidecar_path

    path = Path(path)
    if not path.is_file():
        raise ResultFileError(f"{path}: no such sweep table")
    try:
        columns, raw = read_table(path)
    except OSError as exc:
        raise ResultFileError(f"{path}: cannot read the sweep table: {exc}") from exc
    needed = ("point", "replica", "seed", "status")
    missing = [c for c in needed if c not in columns]
    if missing:
        raise ResultFileError(f"{path}: not a sweep table written by `mrms sweep` (no columns "
                              f"{missing}; it has {columns[:8]})")
    if not raw:
        raise ResultFileError(f"{path}: the sweep table holds no finished runs")
    axes: list[str] = []
    side = sidecar_path(path)
    if side.is_file():
        try:
            grid = json.loads(side.read_text()).get("grid") or []
            axes = [str(a[0]) for a in grid if str(a[0]) in columns]
        except (OSError, ValueError, TypeError, IndexError):
            axes = []
    if not axes:
        axes = columns[columns.index("replica") + 1:columns.index("seed")]
    metrics = [m for m in (*metric_names(), "wall_time_s") if m in columns]
    rows = []
    for r in raw:
        row: dict[str, Any] = {k: parse_cell(v) for k, v in r.items()}
        for a in axes:  # list-valued points are written as JSON
            text = r[a]
            if text.startswith("["):
                try:
                    row[a] = json.loads(text)
                except ValueError:
                    pass
        rows.append(row)
    return SweepData(path, axes, metrics, rows)


def _t_quantile(dof: int) -> float:
    from scipy.stats import t

    return float(t.ppf(0.5 + _CONFIDENCE / 2, dof))


def sweep_summary(data: SweepData, metric: str, axes: Sequence[str]) -> list[dict[str, Any]]:
    """Per grid point of ``axes``: runs, ok runs, mean, 95 % interval, min, max of ``metric``."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in data.rows:
        groups.setdefault(tuple(_key(r[a]) for a in axes), []).append(r)
    out = []
    for point in sorted(groups, key=lambda p: tuple(_sort_key(v) for v in p)):
        runs = groups[point]
        vals = np.array([float(r[metric]) for r in runs
                         if r.get("status") == "ok" and isinstance(r.get(metric), (int, float))
                         and math.isfinite(float(r[metric]))])
        k = int(vals.size)
        mean = float(vals.mean()) if k else math.nan
        if k >= 2:
            half = _t_quantile(k - 1) * float(vals.std(ddof=1)) / math.sqrt(k)
            lo, hi = mean - half, mean + half
        else:
            lo = hi = math.nan
        out.append({**dict(zip(axes, point, strict=True)), "runs": len(runs), "ok": k,
                    "failed": len(runs) - k, "mean": mean, "ci95_low": lo, "ci95_high": hi,
                    "min": float(vals.min()) if k else math.nan,
                    "max": float(vals.max()) if k else math.nan})
    return out


def _choose_axes(data: SweepData, axes: Sequence[str] | None) -> list[str]:
    if axes:
        unknown = [a for a in axes if a not in data.axes]
        if unknown or len(axes) > 2 or len(set(axes)) != len(axes):
            raise ConfigError(f"axes must be one or two of the swept keys {data.axes}, "
                              f"got {list(axes)}")
        return list(axes)
    if not data.axes:
        raise ConfigError(f"{data.path}: the sweep has no swept key (only seeds); nothing to "
                          "plot against")
    if len(data.axes) > 2:
        raise ConfigError(f"{data.path}: the sweep has {len(data.axes)} swept keys "
                          f"{data.axes}; choose one or two with --axes KEY[,KEY] (the others "
                          "are pooled)")
    return list(data.axes)


def _check_metric(data: SweepData, metric: str) -> None:
    _v.choice(metric, f"{data.path}: metric", data.metrics)


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def figure_sweep(data: SweepData, metric: str = "sync_error_rms_window",
                 axes: Sequence[str] | None = None) -> Figure:
    """The metric against one swept key (mean and 95 % interval), or a heatmap of two."""
    from matplotlib.figure import Figure

    _check_metric(data, metric)
    chosen = _choose_axes(data, axes)
    summary = sweep_summary(data, metric, chosen)
    pooled = [a for a in data.axes if a not in chosen]
    unit = _UNITS.get(metric, "")
    log = metric.startswith(_LOG_METRICS_PREFIX)
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    if len(chosen) == 1:
        _one_axis(fig, ax, data, summary, chosen[0], metric, unit, log)
    else:
        _heatmap(fig, ax, data, summary, chosen, metric, unit)
    seeds = max(s["runs"] for s in summary)
    what = f"{metric} over {seeds} run{'s' if seeds != 1 else ''} per point"
    if pooled:
        what += f" (pooled over {', '.join(pooled)})"
    fig.suptitle(f"Sweep {data.path.name}: {what}", x=0.01, ha="left", fontsize="medium")
    return fig


def _one_axis(fig: Any, ax: Any, data: SweepData, summary: list[dict[str, Any]], axis: str,
              metric: str, unit: str, log: bool) -> None:
    from mrms.palette import run_colors

    color = run_colors(2)[1]
    values = [s[axis] for s in summary]
    numeric = _numeric(values)
    x = np.array(values, dtype=float) if numeric else np.arange(len(values), dtype=float)
    pos = {v: xi for v, xi in zip(values, x, strict=True)}
    dots = [(pos[_key(r[axis])], float(r[metric])) for r in data.rows
            if r.get("status") == "ok" and isinstance(r.get(metric), (int, float))]
    if dots:
        dx, dy = np.array(dots).T
        ax.plot(dx, dy, "o", ms=3.5, color=color, alpha=0.35, label="one run (seed)")
    mean = np.array([s["mean"] for s in summary])
    lo = np.array([s["ci95_low"] for s in summary])
    hi = np.array([s["ci95_high"] for s in summary])
    ax.plot(x, mean, "-o", color=color, lw=1.8, ms=4, label="mean over seeds")
    if np.any(np.isfinite(lo)):
        ax.fill_between(x, lo, hi, color=color, alpha=0.2, lw=0, label="95 % interval of the mean")
    for s, xi in zip(summary, x, strict=True):
        if s["failed"]:
            ax.annotate(f"{s['failed']}/{s['runs']} failed", (xi, 1.0),
                        xycoords=("data", "axes fraction"), ha="center", va="top",
                        color="tab:red", fontsize="x-small")
    if not numeric:
        ax.set_xticks(x, [str(v) for v in values], rotation=30, ha="right")
    if log and np.all(mean[np.isfinite(mean)] > 0) and np.any(np.isfinite(mean)):
        ax.set_yscale("log")
    ax.set_xlabel(axis)
    ax.set_ylabel(f"{metric} {unit}".strip())
    ax.grid(True, which="both", alpha=0.3)
    add_legend(fig)


def _heatmap(fig: Any, ax: Any, data: SweepData, summary: list[dict[str, Any]],
             chosen: list[str], metric: str, unit: str) -> None:
    from matplotlib.colors import LogNorm

    xa, ya = chosen
    xs = sorted({s[xa] for s in summary}, key=_sort_key)
    ys = sorted({s[ya] for s in summary}, key=_sort_key)
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros_like(grid, dtype=int)
    for s in summary:
        i, j = ys.index(s[ya]), xs.index(s[xa])
        grid[i, j] = s["mean"]
        failed[i, j] = s["failed"]
    finite = grid[np.isfinite(grid)]
    norm = None
    if finite.size and np.all(finite > 0) and finite.max() / finite.min() > 20:
        norm = LogNorm(vmin=finite.min(), vmax=finite.max())
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", norm=norm)
    cbar = fig.colorbar(im, ax=ax)
    cbar.set_label(f"mean {metric} {unit}".strip())
    for i in range(len(ys)):
        for j in range(len(xs)):
            text = "no run ok" if not np.isfinite(grid[i, j]) else f"{grid[i, j]:.3g}"
            if failed[i, j]:
                text += f"\n{failed[i, j]} failed"
            shade = im.cmap(im.norm(grid[i, j])) if np.isfinite(grid[i, j]) else (1, 1, 1, 1)
            light = float(np.dot(shade[:3], [0.299, 0.587, 0.114])) > 0.5
            ax.text(j, i, text, ha="center", va="center", fontsize="x-small",
                    color="0.1" if light else "white")
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(xa)
    ax.set_ylabel(ya)


def plot_sweep(path: str | Path, out_dir: str | Path | None = None, *,
               metric: str = "sync_error_rms_window", axes: Sequence[str] | None = None,
               formats: Sequence[str] = ("png",), dpi: int = DEFAULT_DPI) -> list[Path]:
    """Write ``sweep_<metric>.<format>`` and its summary table for a sweep CSV.

    Args:
        path: The sweep's CSV file.
        out_dir: Folder for the files (default ``<csv stem>-plots`` beside the CSV).
        metric: A metric column (``sync_error_rms_window``, ``control_effort_rms``, ...).
        axes: One or two swept keys (default: the sweep's own, if at most two).
        formats: Any of ``"png"``, ``"pdf"``, ``"svg"``.
        dpi: Resolution of raster formats.

    Raises:
        ResultFileError: Not a readable sweep table.
        ConfigError: Unknown metric or axes, bad formats or dpi.
    """
    from mrms.analysis.tables import csv_table, markdown_table

    data = read_sweep(path)
    formats = check_formats(formats)
    dpi = check_dpi(dpi)
    _check_metric(data, metric)
    chosen = _choose_axes(data, axes)
    out = Path(out_dir) if out_dir is not None else data.path.with_name(
        data.path.stem + "-plots")
    out.mkdir(parents=True, exist_ok=True)
    stem = f"sweep_{metric}"
    written = save_figure(figure_sweep(data, metric, chosen), out, stem, formats, dpi)
    summary = sweep_summary(data, metric, chosen)
    header = [*chosen, "runs", "ok", "failed", "mean", "ci95_low", "ci95_high", "min", "max"]
    rows = [[s[h] if not isinstance(s[h], tuple) else list(s[h]) for h in header]
            for s in summary]
    md = (f"# Sweep {data.path.name}: {metric}\n\nMean over the seeds of each point and the "
          f"95 % confidence interval of the mean (Student's t); runs that diverged or failed "
          f"are counted, not averaged.\n\n"
          + markdown_table(header, rows, text_columns=len(chosen)))
    written.append(save_text(out / f"{stem}.md", md))
    written.append(save_text(out / f"{stem}.csv", csv_table(header, rows)))
    return written
