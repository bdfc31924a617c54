"""The standard figures of a run, headless (matplotlib's ``Figure``, no pyplot state).

:func:`plot_result` writes them all; each ``figure_*`` function returns one
:class:`matplotlib.figure.Figure` for notebooks and custom layouts:

==================  =========================================================
file                content
==================  =========================================================
``joints``          per joint: positions (left) and velocities (right) of the
                    leader (black, dashed) and every follower
``sync_error``      ‖𝔼(t)‖ and each follower's ‖[e_i^p, e_i^v]‖, log scale
``weights``         ‖θ̂_i‖_F of each follower's compensator and ‖θ̂_l‖_F
``leader_acc``      per joint: the leader's true acceleration and the
                    controller's estimate
``torques``         per joint: follower torques and the leader's (dashed)
==================  =========================================================

Positions are joint coordinates when ``nq == nv``; arms with continuous
joints (``nq > nv``) show their configuration coordinates instead.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mrms.errors import ConfigError
from mrms.results._atomic import atomic_write_bytes

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from mrms.results.result import Result

__all__ = [
    "FIGURES",
    "FORMATS",
    "figure_joints",
    "figure_leader_acc",
    "figure_sync_error",
    "figure_torques",
    "figure_weights",
    "plot_result",
]

#: Image formats :func:`plot_result` writes.
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")
_MAX_POINTS = 4000  # samples drawn per curve (longer runs are strided)
_MAX_LEGEND = 10


def _stride(result: Result) -> slice:
    return slice(None, None, max(1, math.ceil(result.t.size / _MAX_POINTS)))


def _title(result: Result, what: str) -> str:
    md = result.metadata
    ctrl = md.get("controller")
    name = ctrl.get("name", "") if isinstance(ctrl, dict) else (ctrl or "")
    parts = [what, str(md.get("scenario", "") or "")]
    if name:
        parts.append(f"controller {name}")
    title = " — ".join(p for p in parts if p)
    if result.diverged:
        div = md.get("divergence") or {}
        at = div.get("time") if isinstance(div, dict) else None
        title += f" (DIVERGED{f' at t = {at:.3g} s' if isinstance(at, (int, float)) else ''})"
    return title


def _joint_names(result: Result) -> list[str]:
    names = result.metadata.get("joint_names")
    if isinstance(names, list) and len(names) == result.dof:
        return [str(n) for n in names]
    return [f"joint {j + 1}" for j in range(result.dof)]


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "viridis"]
    return [cmap(i if n <= 10 else i / max(n - 1, 1)) for i in range(n)]


def _new_figure(rows: int, cols: int, *, width: float = 10.0, row_height: float = 2.0) -> Figure:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, max(2.6, row_height * rows + 0.8)), layout="constrained")
    fig.subplots(rows, cols, squeeze=False, sharex=True)
    return fig


def _axes(fig: Figure) -> np.ndarray:
    """The axes of a :func:`_new_figure` as a (rows, cols) array."""
    spec = fig.axes[0].get_subplotspec()
    assert spec is not None
    n_rows, n_cols = spec.get_gridspec().get_geometry()
    return np.array(fig.axes, dtype=object).reshape(n_rows, n_cols)


def _follower_lines(ax: Any, t: np.ndarray, y: np.ndarray, colors: list[Any],
                    label: bool) -> None:
    """``y``: (T, n) one column per follower."""
    n = y.shape[1]
    for i in range(n):
        lab = (f"follower {i + 1}" if n <= _MAX_LEGEND else
               (f"followers 1–{n}" if i == 0 else None)) if label else None
        ax.plot(t, y[:, i], color=colors[i], lw=1.1, label=lab)


def figure_joints(result: Result) -> Figure:
    """Positions and velocities per joint: leader dashed, followers solid."""
    s = _stride(result)
    t = result.t[s]
    nq, nv, n = result.q.shape[2], result.dof, result.n_followers
    coords = nq == nv
    rows = max(nq, nv)
    fig = _new_figure(rows, 2)
    ax = _axes(fig)
    colors = _colors(n)
    names = _joint_names(result)
    for k in range(rows):
        if k < nq:
            a = ax[k, 0]
            _follower_lines(a, t, result.q[s, 1:, k], colors, label=k == 0)
            a.plot(t, result.q[s, 0, k], "k--", lw=1.6, label="leader" if k == 0 else None)
            a.set_ylabel(f"{names[k]}\n[rad]" if coords else f"q[{k}]")
        else:
            ax[k, 0].set_visible(False)
        if k < nv:
            a = ax[k, 1]
            _follower_lines(a, t, result.dq[s, 1:, k], colors, label=False)
            a.plot(t, result.dq[s, 0, k], "k--", lw=1.6)
            a.set_ylabel(f"{names[k]}\n[rad/s]")
        else:
            ax[k, 1].set_visible(False)
    ax[0, 0].set_title("position" if coords else "configuration coordinates")
    ax[0, 1].set_title("velocity")
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    fig.legend(*ax[0, 0].get_legend_handles_labels(), loc="outside upper right",
               ncols=min(n + 1, 6), fontsize="small")
    fig.suptitle(_title(result, "Joint trajectories"), x=0.01, ha="left", fontsize="medium")
    return fig


def _positive(y: np.ndarray) -> np.ndarray:
    """Values for a log axis: zeros and negatives raised to a floor below the data."""
    y = np.asarray(y, dtype=float)
    pos = y[np.isfinite(y) & (y > 0)]
    floor = pos.min() * 0.5 if pos.size else 1e-16
    return np.where(np.isfinite(y), np.maximum(y, floor), np.nan)


def figure_sync_error(result: Result) -> Figure:
    """‖𝔼(t)‖ and per-follower ‖[e_i^p, e_i^v]‖ on a log scale."""
    s = _stride(result)
    t = result.t[s]
    n = result.n_followers
    per = np.sqrt(np.sum(result.e_p[s] ** 2, axis=2) + np.sum(result.e_v[s] ** 2, axis=2))
    total = result.sync_error_norm()[s]
    fig = _new_figure(1, 1, row_height=4.0)
    ax = fig.axes[0]
    _follower_lines(ax, t, _positive(per), _colors(n), label=True)
    ax.plot(t, _positive(total), "k-", lw=2.2, label="‖𝔼(t)‖ (all followers)")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("synchronization error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small", ncols=2)
    fig.suptitle(_title(result, "Synchronization error"), x=0.01, ha="left", fontsize="medium")
    return fig


def figure_weights(result: Result) -> Figure:
    """Frobenius norms of the follower compensators' and the leader estimator's weights."""
    s = _stride(result)
    t = result.t[s]
    n = result.n_followers
    fig = _new_figure(2, 1, row_height=2.4)
    ax = _axes(fig)[:, 0]
    thf, thl = result.theta_f_norm[s], result.theta_l_norm[s]
    if np.any(np.isfinite(thf) & (thf != 0)) or np.any(np.isfinite(thl) & (thl != 0)):
        _follower_lines(ax[0], t, thf, _colors(n), label=True)
        ax[0].legend(fontsize="small", ncols=2)
        ax[1].plot(t, thl, color="k", lw=1.4)
    else:
        for a in ax:
            a.text(0.5, 0.5, "this controller has no adaptive networks", ha="center",
                   va="center", transform=a.transAxes, color="0.4")
    ax[0].set_ylabel("$\\|\\hat{\\theta}_i\\|_F$\n(compensators)")
    ax[1].set_ylabel("$\\|\\hat{\\theta}_l\\|_F$\n(leader estimator)")
    ax[1].set_xlabel("t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(_title(result, "Network weight norms"), x=0.01, ha="left", fontsize="medium")
    return fig


def figure_leader_acc(result: Result) -> Figure:
    """The leader's true acceleration and the controller's estimate, per joint."""
    s = _stride(result)
    t = result.t[s]
    nv = result.dof
    fig = _new_figure(nv, 1, width=9.0)
    ax = _axes(fig)[:, 0]
    names = _joint_names(result)
    est = result.leader_acc_est[s]
    has_est = bool(np.any(np.isfinite(est)))
    for j in range(nv):
        ax[j].plot(t, result.leader_acc[s, j], "k-", lw=1.4, label=r"true $\ddot{q}_l$")
        if has_est:
            ax[j].plot(t, est[:, j], color="tab:orange", ls="--", lw=1.4,
                       label=r"estimate $\hat{a}_l$")
        ax[j].set_ylabel(f"{names[j]}\n[rad/s²]")
        ax[j].grid(True, alpha=0.3)
    if not has_est:
        ax[0].text(0.99, 0.95, r"this controller does not estimate $\ddot{q}_l$", ha="right",
                   va="top", transform=ax[0].transAxes, color="0.4", fontsize="small")
    ax[0].legend(fontsize="small", loc="upper left")
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(_title(result, "Leader acceleration: estimate vs truth"), x=0.01, ha="left",
                 fontsize="medium")
    return fig


def figure_torques(result: Result) -> Figure:
    """Applied joint torques per joint: followers solid, leader dashed."""
    s = _stride(result)
    t = result.t[s]
    nv, n = result.dof, result.n_followers
    fig = _new_figure(nv, 1, width=9.0)
    ax = _axes(fig)[:, 0]
    names = _joint_names(result)
    colors = _colors(n)
    for j in range(nv):
        _follower_lines(ax[j], t, result.tau[s, 1:, j], colors, label=j == 0)
        ax[j].plot(t, result.tau[s, 0, j], "k--", lw=1.4, label="leader" if j == 0 else None)
        ax[j].set_ylabel(f"{names[j]}\n[N·m]")
        ax[j].grid(True, alpha=0.3)
    ax[0].legend(fontsize="small", ncols=min(n + 1, 6), loc="upper right")
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(_title(result, "Control torques"), x=0.01, ha="left", fontsize="medium")
    return fig


#: File stem -> figure function, in the order :func:`plot_result` writes them.
FIGURES: dict[str, Callable[[Result], Figure]] = {
    "joints": figure_joints,
    "sync_error": figure_sync_error,
    "weights": figure_weights,
    "leader_acc": figure_leader_acc,
    "torques": figure_torques,
}


def plot_result(result: Result, out_dir: str | Path, formats: Sequence[str] = ("png",), *,
                dpi: int = 120) -> list[Path]:
    """Write the standard figures of ``result`` (see the module docstring).

    Args:
        result: A :class:`mrms.Result` (e.g. ``Result.load("runs/case1")``).
        out_dir: Folder for the files (created).
        formats: Any of ``"png"``, ``"pdf"``, ``"svg"``.
        dpi: Resolution of raster formats.

    Returns:
        The paths written, ``out_dir/<figure>.<format>``, figures in
        :data:`FIGURES` order, formats in the given order. Files are
        written atomically.

    Raises:
        ConfigError: An unknown format, or an empty result.
    """
    formats = tuple(dict.fromkeys(f.lower().lstrip(".") for f in formats))
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ConfigError(f"plot formats must be among {list(FORMATS)}, got {list(formats)}")
    if result.t.size == 0:
        raise ConfigError("the result holds no samples; nothing to plot")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, make in FIGURES.items():
        fig = make(result)
        for fmt in formats:
            buf = io.BytesIO()
            fig.savefig(buf, format=fmt, dpi=dpi, metadata=_metadata(fmt))
            path = out / f"{stem}.{fmt}"
            atomic_write_bytes(path, buf.getvalue())
            _honor_umask(path)
            written.append(path)
    return written


def _honor_umask(path: Path) -> None:
    """Atomic writes create mode 0600 files; figures get the usual 0666 & ~umask."""
    mask = os.umask(0)
    os.umask(mask)
    with contextlib.suppress(OSError):
        os.chmod(path, 0o666 & ~mask)


def _metadata(fmt: str) -> dict[str, Any] | None:
    """Reproducible files: no creation dates in PDF/SVG."""
    if fmt == "pdf":
        return {"CreationDate": None, "ModDate": None}
    if fmt == "svg":
        return {"Date": None}
    return None
