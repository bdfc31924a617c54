"""Tables (CSV, Markdown) and plots of the scaling studies."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from mrms.errors import ResultFileError
from mrms.results._atomic import atomic_write_bytes, atomic_write_text
from mrms.studies.scaling import COLUMNS

__all__ = ["CELL_FORMATS", "cell", "markdown_table", "output_paths", "plot_rows", "read_csv",
           "read_rows", "write_csv", "write_outputs", "write_rows"]

_MD_COLUMNS: tuple[tuple[str, str], ...] = (
    ("arm", "arm"), ("dof", "DOF"), ("n_followers", "n"), ("topology", "topology"),
    ("controller", "law"), ("sync_rms", "RMS ‖𝔼‖"), ("sync_rms_per_entry", "RMS per entry"),
    ("sync_max", "max ‖𝔼‖"), ("tracking_rms_rad", "RMS q_i − q_l [rad]"),
    ("tracking_max_rad", "max abs(q_i − q_l) [rad]"), ("wall_s", "wall [s]"),
    ("diverged", "diverged"),
)


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write ``rows`` with the columns :data:`~mrms.studies.scaling.COLUMNS`."""
    return write_rows(rows, COLUMNS, path)


def write_rows(rows: Sequence[dict[str, Any]], columns: Sequence[str], path: str | Path) -> Path:
    """Write ``rows`` as CSV with ``columns`` (missing entries empty), atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k, "") for k in columns})
    path = Path(path)
    atomic_write_text(path, buf.getvalue())
    return path


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a table written by :func:`write_csv`, numbers parsed back."""
    return read_rows(path, text=("study", "arm", "topology", "controller"),
                     ints=("dof", "n_followers"), flags=("diverged",))


def read_rows(path: str | Path, *, text: Collection[str], ints: Collection[str] = (),
              flags: Collection[str] = ()) -> list[dict[str, Any]]:
    """Rows of a CSV table written by :func:`write_rows`, cells parsed back: the
    ``text`` columns as strings, ``ints`` as integers, ``flags`` as booleans (``True``
    / ``False``), every other column as a float. An empty cell (an entry the row did not
    have) is ``None``, or NaN in a float column.

    Raises:
        ResultFileError: a cell that is not what its column holds (file, line, column).
    """
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.DictReader(f)
        for raw in reader:
            if None in raw or None in raw.values():
                raise ResultFileError(f"{path}: line {reader.line_num} does not have one cell "
                                      f"per column of the header ({len(reader.fieldnames or ())})")
            row: dict[str, Any] = {}
            for k, v in raw.items():
                kind = "text" if k in text else "int" if k in ints else \
                    "flag" if k in flags else "float"
                try:
                    row[k] = _cell(v, kind)
                except ValueError:
                    raise ResultFileError(f"{path}: line {reader.line_num}, column {k!r}: "
                                          f"{v!r} is not {_KINDS[kind]}") from None
            rows.append(row)
    return rows


_KINDS = {"int": "an integer", "flag": "True or False", "float": "a number"}


def _cell(v: str, kind: str) -> Any:
    if kind == "text":
        return v
    if v == "":
        return math.nan if kind == "float" else None
    if kind == "int":
        return int(v)
    if kind == "flag":
        if v not in ("True", "False"):
            raise ValueError(v)
        return v == "True"
    return float(v)


#: Cell formats of the scaling table's float columns (else 3 significant digits).
CELL_FORMATS: dict[str, Callable[[float], str]] = {"wall_s": lambda v: f"{v:.1f}"}


def cell(key: str, value: Any,
         formats: Mapping[str, Callable[[float], str]] = CELL_FORMATS) -> str:
    """A Markdown table cell of column ``key``: booleans as yes/no, NaN as "—", other
    floats as ``formats[key]`` writes them (3 significant digits if it has no entry),
    anything else as ``str``."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return "—"
        write = formats.get(key)
        return write(value) if write is not None else f"{value:.3g}"
    return str(value)


def markdown_table(rows: Sequence[dict[str, Any]], *, title: str = "",
                   command: str = "") -> str:
    """A Markdown table of ``rows`` (one line per case), with the regenerating command."""
    lines = []
    if title:
        lines += [f"### {title}", ""]
    if rows:
        r0 = rows[0]
        lines += [f"{r0['duration_s']:g} s at dt = {r0['dt_s']:g} s (RK4), metrics over the "
                  "second half.", ""]
    if command:
        lines += [f"Regenerate: `{command}`", ""]
    lines.append("| " + " | ".join(h for _, h in _MD_COLUMNS) + " |")
    lines.append("|" + "|".join("---" for _ in _MD_COLUMNS) + "|")
    for row in rows:
        lines.append("| " + " | ".join(cell(k, row.get(k, "")) for k, _ in _MD_COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def plot_rows(rows: Sequence[dict[str, Any]], path: str | Path, *, x: str) -> Path:
    """Residual error and wall time against ``x`` (``"dof"`` or ``"n_followers"``), log-log.

    One line per (topology, law); the oracle's errors (zero up to rounding,
    ~1e-15) are left out of the error panels so they keep a useful scale.
    Uses matplotlib's Agg backend (headless).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["topology"], row["controller"]), []).append(row)
    colors = {g: f"C{k}" for k, g in enumerate(sorted(groups))}   # same colour in every panel
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    panels = (("sync_rms", "windowed RMS ‖𝔼‖"), ("tracking_rms_rad", "RMS q_i − q_l [rad]"),
              ("wall_s", "wall time [s]"))
    for ax, (key, label) in zip(axes, panels, strict=True):
        for (topo, ctrl), rs in sorted(groups.items()):
            if ctrl == "oracle" and key != "wall_s":
                continue
            rs = sorted(rs, key=lambda r: r[x])
            ys = [max(r[key], 1e-16) for r in rs]
            ax.plot([r[x] for r in rs], ys, marker="o", color=colors[(topo, ctrl)],
                    label=f"{ctrl}, {topo}")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("DOF (chain-N)" if x == "dof" else "followers n")
        ax.set_title(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[2].legend(fontsize=7)
    axes[0].text(0.02, 0.02, "oracle: ~1e-15, not shown", transform=axes[0].transAxes, fontsize=7)
    fig.tight_layout()
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def output_paths(out: str | Path, name: str) -> dict[str, Path]:
    """The files :func:`write_outputs` writes: ``OUT/NAME.csv``, ``.md`` and ``.png``."""
    return {ext: Path(out) / f"{name}.{ext}" for ext in ("csv", "md", "png")}


def write_outputs(rows: Sequence[dict[str, Any]], out: str | Path, name: str, *, x: str,
                  title: str, command: str) -> dict[str, Path]:
    """``OUT/NAME.csv``, ``OUT/NAME.md`` and ``OUT/NAME.png``; returns their paths."""
    out = Path(out)
    paths = {"csv": write_csv(rows, out / f"{name}.csv")}
    md = out / f"{name}.md"
    atomic_write_text(md, markdown_table(rows, title=title, command=command))
    paths["md"] = md
    paths["png"] = plot_rows(rows, out / f"{name}.png", x=x)
    return paths
