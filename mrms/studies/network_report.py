"""Tables (CSV, Markdown) and plots of the network studies (:mod:`mrms.studies.network`)."""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mrms.results._atomic import atomic_write_bytes, atomic_write_text
from mrms.studies.network import NETWORK_COLUMNS, largest_synchronized_delay
from mrms.studies.report import CELL_FORMATS, cell, read_rows, write_rows

__all__ = ["network_markdown", "plot_network", "read_network_csv", "write_network_csv",
           "write_network_outputs"]

_X = {"delay": "delay [s]", "loss": "loss probability", "dwell": "dwell [s]",
      "trigger": "threshold"}
_INTEGRATOR = {"rk4": "RK4", "euler": "semi-implicit Euler"}
_THEORY = {"delay": "linear theory", "loss": "linear theory at the mean age", "dwell": "theory",
           "trigger": "bound B(δ)"}
_MD: tuple[tuple[str, str], ...] = (
    ("scenario", "scenario"), ("variant", "variant"), ("x", "x"), ("sync_rms", "RMS ‖𝔼‖"),
    ("theory", "theory"), ("theory_total", "theory ⊕ RMS at 0"),
    ("deviation_max", "max ‖𝔼 − 𝔼(δ = 0)‖"), ("sync_max", "max ‖𝔼‖"),
    ("synchronized", "synchronized"),
    ("messages_per_s", "messages/s"), ("lost_fraction", "lost"), ("age_mean_s", "mean age [s]"),
    ("age_max_s", "max age [s]"), ("diverged", "diverged"), ("wall_s", "wall [s]"),
)


def write_network_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write ``rows`` with the columns :data:`NETWORK_COLUMNS`."""
    return write_rows(rows, list(NETWORK_COLUMNS), path)


def read_network_csv(path: str | Path) -> list[dict[str, Any]]:
    """Rows written by :func:`write_network_csv`, numbers and flags parsed back."""
    return read_rows(path, text=("study", "scenario", "controller", "variant", "integrator"),
                     flags=("synchronized", "diverged", "jointly_connected"))


#: The network table's cell formats: the scaling table's, a fraction as a percentage,
#: message rates to 4 digits.
_FORMATS = {**CELL_FORMATS, "lost_fraction": lambda v: f"{100 * v:.3g} %",
            "messages_per_s": lambda v: f"{v:.4g}"}


def _cell(key: str, v: Any) -> str:
    return "—" if v is None else cell(key, v, _FORMATS)


def network_markdown(rows: Sequence[dict[str, Any]], study: str, *, command: str = "") -> str:
    """The study's Markdown: settings, the regenerating command, findings, the table."""
    lines = [f"### Network study: {study}", ""]
    if rows:
        r0 = rows[0]
        tols = ", ".join(sorted({f"{r['scenario']}: RMS ‖𝔼‖ <= {r['tolerance']:.3g}"
                                 for r in rows}))
        integ = "/".join(sorted({_INTEGRATOR.get(str(r["integrator"]), str(r["integrator"]))
                                  for r in rows}))
        lines += [f"{r0['duration_s']:g} s runs at dt = {r0['dt_s']:g} s ({integ}), metrics over "
                  f"the second half; synchronized: the verdict ({tols}).", ""]
    if command:
        lines += [f"Regenerate: `{command}`", ""]
    if study == "delay":
        for sc in sorted({r["scenario"] for r in rows}):
            lo, hi = largest_synchronized_delay(rows, sc)
            if lo is None:
                lines.append(f"- {sc}: not synchronized at any delay tried.")
            elif hi is None:
                lines.append(f"- {sc}: synchronized at every delay tried (up to {lo:g} s).")
            else:
                lines.append(f"- {sc}: the largest delay seen synchronized is {lo:.4g} s; "
                             f"{hi:.4g} s is not.")
        lines.append("")
    optional = ("theory", "theory_total", "deviation_max")
    cols = [c for c in _MD if c[0] not in optional or any(
        isinstance(r.get(c[0]), float) and not math.isnan(r[c[0]]) for r in rows)]
    heads = {"x": _X[study], "theory": _THEORY[study]}
    lines.append("| " + " | ".join(heads.get(k, h) for k, h in cols) + " |")
    lines.append("|" + "|".join("---" for _ in cols) + "|")
    for r in sorted(rows, key=lambda r: (r["scenario"], r["variant"], r["x"])):
        lines.append("| " + " | ".join(_cell(k, r.get(k)) for k, _ in cols) + " |")
    return "\n".join(lines) + "\n"


def plot_network(rows: Sequence[dict[str, Any]], study: str, path: str | Path) -> Path:
    """The study's figure (Agg backend): error against the swept setting, the theory
    where there is one, the tolerance; for the trigger, messages/s against error too."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        key = (r["scenario"], "constant" if r["variant"] == "bisection" else r["variant"])
        groups.setdefault(key, []).append(r)
    ncols = 2 if study == "trigger" else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6.5 * ncols, 4.2), squeeze=False)
    ax = axes[0][0]
    ykey = "deviation_max" if study == "trigger" else "sync_rms"
    for k, ((sc, var), rs) in enumerate(sorted(groups.items())):
        rs = sorted(rs, key=lambda r: r["x"])
        if study == "trigger":
            rs = [r for r in rs if r["x"] > 0]
        xs = [max(r["x"], _floor(study)) for r in rs]
        ax.plot(xs, [max(r[ykey], 1e-6) for r in rs], "o-", color=f"C{k}",
                label=f"{sc}, {var}")
        # delay, loss: the linear theory plus the error without a network (theory_total);
        # trigger: the oracle law's a-priori bound, drawn once
        tkey = "theory" if study == "trigger" else "theory_total"
        th = [(x, r[tkey]) for x, r in zip(xs, rs, strict=True) if _positive(r.get(tkey))]
        if th and (study != "trigger" or k == 0):
            ax.plot(*zip(*th, strict=True), "--", color="k" if study == "trigger" else f"C{k}",
                    label="a-priori bound B(δ) (oracle law)" if study == "trigger"
                    else f"{sc}, {var}: {_THEORY[study]} ⊕ RMS at 0")
        if study != "trigger":
            ax.axhline(rs[0]["tolerance"], color=f"C{k}", lw=0.8, ls=":")
    if study in ("delay", "dwell", "trigger"):
        ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(_X[study] + (" (0 drawn at the left edge)" if study != "loss" else ""))
    ax.set_ylabel("max ‖𝔼 − 𝔼(δ = 0)‖ over the run" if study == "trigger"
                  else "windowed RMS ‖𝔼‖ (dotted: tolerance)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    if study == "trigger":
        ax2 = axes[0][1]
        for k, ((_sc, var), rs) in enumerate(sorted(groups.items())):
            rs = sorted(rs, key=lambda r: r["x"])
            ax2.plot([r["messages_per_s"] for r in rs], [r["sync_rms"] for r in rs], "o-",
                     color=f"C{k}", label=var)
            for r in rs:
                ax2.annotate(f"{r['x']:g}", (r["messages_per_s"], r["sync_rms"]), fontsize=7)
        ax2.set_yscale("log")
        ax2.legend(fontsize=7)
        ax2.set_xscale("log")
        ax2.set_xlabel("messages per second (all edges)")
        ax2.set_ylabel("windowed RMS ‖𝔼‖")
        ax2.set_title("error against message rate (labels: threshold)", fontsize=9)
        ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    path = Path(path)
    atomic_write_bytes(path, buf.getvalue())
    return path


def _positive(v: Any) -> bool:
    return isinstance(v, float) and math.isfinite(v) and v > 0


def _floor(study: str) -> float:
    return {"delay": 1e-4, "dwell": 1e-4, "trigger": 3e-5, "loss": 0.0}[study]


def write_network_outputs(rows: Sequence[dict[str, Any]], out: str | Path, study: str, *,
                          command: str) -> dict[str, Path]:
    """``OUT/network-STUDY.csv``, ``.md`` and ``.png``; returns their paths."""
    out = Path(out)
    name = f"network-{study}"
    paths = {"csv": write_network_csv(rows, out / f"{name}.csv")}
    md = out / f"{name}.md"
    atomic_write_text(md, network_markdown(rows, study, command=command))
    paths["md"] = md
    paths["png"] = plot_network(rows, study, out / f"{name}.png")
    return paths
