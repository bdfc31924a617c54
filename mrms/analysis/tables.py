"""Tables of metrics: one run's followers, or several runs side by side (Markdown and CSV).

Numbers are written with 4 significant digits in Markdown and with ``repr``
(full precision) in CSV; NaN and infinity as ``nan`` / ``inf``.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from mrms.results.result import Result

__all__ = ["FOLLOWER_METRICS", "follower_rows", "markdown_table", "csv_table"]

#: Per-follower metrics (keys of :meth:`mrms.Result.per_follower_metrics`) with units.
FOLLOWER_METRICS: dict[str, str] = {
    "sync_error_rms_window": "RMS ‖[e_p, e_v]‖, 2nd half [rad, rad/s]",
    "sync_error_max_window": "max ‖[e_p, e_v]‖, 2nd half [rad, rad/s]",
    "sync_error_final": "final ‖[e_p, e_v]‖ [rad, rad/s]",
    "position_error_rms_window": "RMS ‖e_p‖, 2nd half [rad]",
    "control_effort_rms": "RMS ‖τ‖, 2nd half [N·m]",
}


def follower_rows(result: Result) -> tuple[list[str], list[list[Any]]]:
    """(header, rows): one row per follower, then one for the whole team.

    The team row holds :meth:`mrms.Result.metrics` (the norm over all followers).
    """
    per = result.per_follower_metrics()
    arms = result.metadata.get("arms")
    names = arms[1:] if isinstance(arms, list) and len(arms) == result.n_followers + 1 \
        else [""] * result.n_followers
    header = ["follower", "arm", *FOLLOWER_METRICS]
    rows: list[list[Any]] = []
    for i in range(result.n_followers):
        rows.append([str(i + 1), str(names[i]), *(float(per[k][i]) for k in FOLLOWER_METRICS)])
    team = result.metrics()
    rows.append(["all", "team ‖𝔼‖", *(float(team.get(k, math.nan)) if k in team else math.nan
                                     for k in FOLLOWER_METRICS)])
    return header, rows


def _md_cell(value: Any) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.4g}"
    return str(value).replace("|", "\\|")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]],
                   labels: dict[str, str] | None = None, text_columns: int = 2) -> str:
    """A GitHub-flavoured Markdown table; ``labels`` renames header cells.

    The first ``text_columns`` columns are left-aligned, the others right-aligned.
    """
    labels = labels or {}
    head = [labels.get(h, h) for h in header]
    lines = ["| " + " | ".join(_md_cell(h) for h in head) + " |",
             "|" + "|".join("---:" if k >= text_columns else ":---"
                            for k in range(len(head))) + "|"]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def csv_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """CSV text with full-precision floats."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([repr(c) if isinstance(c, float) else c for c in row])
    return buf.getvalue()
