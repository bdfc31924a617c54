"""Runs side by side: ``mrms compare A B [...]`` and ``mrms plot A B``.

:func:`compare_runs` writes into one folder:

=========================  ====================================================
``compare_sync_error``     ‖𝔼(t)‖ of every run, log scale, one colour per run
``compare_joint_errors``   per joint j: √(Σ_i e_{i,j}^p²), the followers'
                           position sync error at that joint, every run
                           (runs with the same joint count only)
``compare.md``/``.csv``    every summary metric of every run side by side, and
                           the ratio of each run's value to the first run's
=========================  ====================================================

Runs are labelled by their folder names (made unique). A run that diverged
is marked in the legend and the table. Colours come from
:func:`mrms.palette.run_colors`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mrms.analysis._style import (
    DEFAULT_DPI,
    add_legend,
    check_dpi,
    check_formats,
    new_figure,
    positive,
    save_figure,
    save_text,
    stride,
)
from mrms.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from mrms.results.result import Result

__all__ = ["COMPARE_FILES", "compare_runs", "comparison_table", "figure_compare_joint_errors",
           "figure_compare_sync_error", "run_labels"]

#: Stems of the figures and names of the tables :func:`compare_runs` writes.
COMPARE_FILES: tuple[str, ...] = ("compare_sync_error", "compare_joint_errors", "compare.md",
                                  "compare.csv")
_MAX_RUNS = 64
# Summary entries that are settings or bookkeeping, not outcomes: shown, never divided.
_NO_RATIO = {"n_followers", "dof", "dt_s", "duration_s", "diverged"}


def run_labels(paths: Sequence[str | Path]) -> list[str]:
    """Short unique labels: folder names, with parent folders added where they clash."""
    parts = [Path(p).resolve().parts for p in paths]
    distinct = len(set(parts))
    depth = 1
    while True:
        labels = ["/".join(p[-depth:]) for p in parts]
        if len(set(labels)) == distinct or depth >= max(len(p) for p in parts):
            break
        depth += 1
    seen: dict[str, int] = {}
    out = []
    for lab in labels:  # the same folder twice: number the repeats
        seen[lab] = seen.get(lab, 0) + 1
        out.append(lab if seen[lab] == 1 else f"{lab} ({seen[lab]})")
    return out


def _check(results: Sequence[Result], labels: Sequence[str]) -> None:
    if len(results) < 2:
        raise ConfigError(f"compare needs at least two runs, got {len(results)}")
    if len(results) > _MAX_RUNS:
        raise ConfigError(f"compare takes at most {_MAX_RUNS} runs, got {len(results)}")
    if len(labels) != len(results):
        raise ConfigError(f"{len(labels)} labels for {len(results)} runs")
    for lab, r in zip(labels, results, strict=True):
        if r.t.size == 0:
            raise ConfigError(f"run {lab} holds no samples; nothing to compare")


def _label(lab: str, r: Result) -> str:
    return f"{lab} (DIVERGED)" if r.diverged else lab


def figure_compare_sync_error(results: Sequence[Result], labels: Sequence[str]) -> Figure:
    """‖𝔼(t)‖ of every run on one log axis."""
    from mrms.palette import run_colors

    _check(results, labels)
    colors = run_colors(len(results))
    fig = new_figure(1, 1, row_height=4.0)
    ax = fig.axes[0]
    for k, (lab, r) in enumerate(zip(labels, results, strict=True)):
        s = stride(r)
        ax.plot(r.t[s], positive(r.sync_error_norm()[s]), color=colors[k], lw=1.6,
                label=_label(lab, r))
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖𝔼(t)‖ (all followers) [rad, rad/s]")
    ax.grid(True, which="both", alpha=0.3)
    add_legend(fig)
    fig.suptitle(f"Synchronization error of {len(results)} runs", x=0.01, ha="left",
                 fontsize="medium")
    return fig


def figure_compare_joint_errors(results: Sequence[Result], labels: Sequence[str]) -> Figure:
    """Per joint: the followers' position sync error norm of every run.

    Runs whose joint count differs from the first run's are left out (named
    in the figure).
    """
    from mrms.analysis._style import joint_units
    from mrms.palette import run_colors

    _check(results, labels)
    nv = results[0].dof
    same = [k for k, r in enumerate(results) if r.dof == nv]
    skipped = [labels[k] for k in range(len(results)) if k not in same]
    colors = run_colors(len(results))
    fig = new_figure(nv, 1, width=9.0)
    axes = [a for a in fig.axes]
    names = results[0].metadata.get("joint_names")
    names = names if isinstance(names, list) and len(names) == nv else [
        f"joint {j + 1}" for j in range(nv)]
    units = joint_units(results[0])
    for k in same:
        r = results[k]
        s = stride(r)
        err = np.sqrt(np.sum(r.e_p[s] ** 2, axis=1))  # (T, nv): over followers
        for j in range(nv):
            axes[j].plot(r.t[s], positive(err[:, j]), color=colors[k], lw=1.3,
                         label=_label(labels[k], r) if j == 0 else None)
    for j, ax in enumerate(axes):
        ax.set_yscale("log")
        ax.set_ylabel(f"{names[j]}\n‖e_p‖ [{units[j][0]}]")
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    if skipped:
        axes[0].text(1.0, 1.02, f"not shown (other joint count): {', '.join(skipped)}",
                     ha="right", va="bottom", transform=axes[0].transAxes, color="0.4",
                     fontsize="small")
    add_legend(fig)
    fig.suptitle("Followers' position synchronization error per joint", x=0.01, ha="left",
                 fontsize="medium")
    return fig


def _value(v: Any) -> Any:
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, (int, float)):
        return float(v)
    return None  # lists and tables are not compared


def comparison_table(results: Sequence[Result], labels: Sequence[str]
                     ) -> tuple[list[str], list[list[Any]]]:
    """(header, rows): one row per summary metric, one column per run, then ratios to run 1.

    Ratios are ``value_k / value_1`` for numeric outcomes (NaN where run 1's
    value is 0 or missing); settings such as ``dt_s`` get no ratio.
    """
    _check(results, labels)
    summaries = [r.summary() for r in results]
    keys: list[str] = []
    for s in summaries:
        keys += [k for k, v in s.items() if k not in keys and _value(v) is not None]
    header = ["metric", *labels, *[f"{lab} / {labels[0]}" for lab in labels[1:]]]
    rows: list[list[Any]] = []
    for key in keys:
        values = [_value(s.get(key)) for s in summaries]
        ratios: list[Any] = []
        for v in values[1:]:
            base = values[0]
            if (key in _NO_RATIO or isinstance(base, (bool, str)) or isinstance(v, (bool, str))
                    or base is None or v is None):
                ratios.append("")
            elif base == 0 or not math.isfinite(base):
                ratios.append(math.nan)
            else:
                ratios.append(v / base)
        rows.append([key, *["" if v is None else v for v in values], *ratios])
    return header, rows


def compare_runs(results: Sequence[Result], out_dir: str | Path, *,
                 labels: Sequence[str] | None = None, formats: Sequence[str] = ("png",),
                 dpi: int = DEFAULT_DPI) -> list[Path]:
    """Write the comparison figures and tables of ``results`` into ``out_dir``.

    Args:
        results: Two or more :class:`mrms.Result` objects (the first is the reference
            of the ratios).
        out_dir: Folder for the files (created).
        labels: One label per run (default ``run 1``, ``run 2``, ...).
        formats: Any of ``"png"``, ``"pdf"``, ``"svg"``.
        dpi: Resolution of raster formats.

    Returns:
        The paths written: the figures (each format) then ``compare.md`` and ``compare.csv``.

    Raises:
        ConfigError: Fewer than two runs, an empty run, bad formats or dpi.
    """
    from mrms.analysis.tables import csv_table, markdown_table

    labels = list(labels) if labels is not None else [f"run {k + 1}" for k in range(len(results))]
    _check(results, labels)
    formats = check_formats(formats)
    dpi = check_dpi(dpi)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = save_figure(figure_compare_sync_error(results, labels), out, COMPARE_FILES[0],
                          formats, dpi)
    written += save_figure(figure_compare_joint_errors(results, labels), out, COMPARE_FILES[1],
                           formats, dpi)
    header, rows = comparison_table(results, labels)
    runs = "\n".join(f"- **{lab}**: scenario {r.metadata.get('scenario') or '?'}, "
                     f"{r.n_followers} followers, {r.dof} joints"
                     f"{', DIVERGED' if r.diverged else ''}"
                     for lab, r in zip(labels, results, strict=True))
    md = (f"# Comparison of {len(results)} runs\n\n{runs}\n\n"
          f"Ratios are each run's value divided by {labels[0]}'s.\n\n"
          + markdown_table(header, rows, text_columns=1))
    written.append(save_text(out / COMPARE_FILES[2], md))
    written.append(save_text(out / COMPARE_FILES[3], csv_table(header, rows)))
    return written
