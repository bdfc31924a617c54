"""The standard figures of a run, headless (matplotlib's ``Figure``, no pyplot state).

:func:`plot_result` writes them all plus the per-follower metric table;
each ``figure_*`` function returns one :class:`matplotlib.figure.Figure`
for notebooks and custom layouts:

==================  =========================================================
file                content
==================  =========================================================
``joints``          per joint: positions (left) and velocities (right) of the
                    leader (gold, dashed) and every follower
``sync_error``      ‖𝔼(t)‖ and each follower's ‖[e_i^p, e_i^v]‖, log scale
``weights``         ‖θ̂_i‖_F of each follower's compensator and ‖θ̂_l‖_F
``leader_acc``      per joint: the leader's true acceleration and the
                    controller's estimate
``torques``         per joint: follower torques and the leader's (dashed)
``topology``        the communication graph, nodes in the team's colours
``metrics.md/csv``  per follower: RMS / max / final ‖[e_i^p, e_i^v]‖, RMS
                    ‖e_i^p‖ and control effort, plus the team's ‖𝔼‖
==================  =========================================================

Every axis carries its unit (rad or m, N·m or N from the joint kinds the run
recorded), legends sit outside the data on the right, and colours come from
:mod:`mrms.palette`: follower ``i`` has the same colour here, in the topology
drawing and in the replay; the leader is gold. Positions are joint
coordinates when ``nq == nv``; arms with continuous joints (``nq > nv``)
show their configuration coordinates instead.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mrms.analysis._style import (
    DEFAULT_DPI,
    FORMATS,
    MAX_LEGEND,
    add_legend,
    check_dpi,
    check_formats,
    follower_line_colors,
    joint_units,
    leader_style,
    new_figure,
    positive,
    save_figure,
    save_text,
    stride,
    title,
)
from mrms.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from mrms.results.result import Result

__all__ = [
    "FIGURES",
    "FORMATS",
    "TABLES",
    "figure_joints",
    "figure_leader_acc",
    "figure_sync_error",
    "figure_topology",
    "figure_torques",
    "figure_weights",
    "plot_result",
    "write_follower_tables",
]

#: Table files :func:`plot_result` writes beside the figures.
TABLES: tuple[str, ...] = ("metrics.md", "metrics.csv")
#: Unit of the synchronization error norm (it stacks positions and velocities).
SYNC_UNIT = "[rad, rad/s]"


def _joint_names(result: Result) -> list[str]:
    names = result.metadata.get("joint_names")
    if isinstance(names, list) and len(names) == result.dof:
        return [str(n) for n in names]
    return [f"joint {j + 1}" for j in range(result.dof)]


def _axes(fig: Figure) -> np.ndarray:
    """The axes of a :func:`new_figure` as a (rows, cols) array."""
    spec = fig.axes[0].get_subplotspec()
    assert spec is not None
    n_rows, n_cols = spec.get_gridspec().get_geometry()
    return np.array(fig.axes, dtype=object).reshape(n_rows, n_cols)


def _follower_lines(ax: Any, t: np.ndarray, y: np.ndarray, colors: list[Any],
                    label: bool) -> None:
    """``y``: (T, n) one column per follower."""
    n = y.shape[1]
    for i in range(n):
        lab = (f"follower {i + 1}" if n <= MAX_LEGEND else
               (f"followers 1–{n}" if i == 0 else None)) if label else None
        ax.plot(t, y[:, i], color=colors[i], lw=1.1, label=lab)


def figure_joints(result: Result) -> Figure:
    """Positions and velocities per joint: leader dashed gold, followers solid."""
    s = stride(result)
    t = result.t[s]
    nq, nv, n = result.q.shape[2], result.dof, result.n_followers
    coords = nq == nv
    rows = max(nq, nv)
    fig = new_figure(rows, 2)
    ax = _axes(fig)
    colors = follower_line_colors(n)
    names = _joint_names(result)
    units = joint_units(result)
    for k in range(rows):
        if k < nq:
            a = ax[k, 0]
            _follower_lines(a, t, result.q[s, 1:, k], colors, label=k == 0)
            a.plot(t, result.q[s, 0, k], label="leader" if k == 0 else None, **leader_style())
            a.set_ylabel(f"{names[k]}\n[{units[k][0]}]" if coords else f"q[{k}]\n[–]")
        else:
            ax[k, 0].set_visible(False)
        if k < nv:
            a = ax[k, 1]
            _follower_lines(a, t, result.dq[s, 1:, k], colors, label=False)
            a.plot(t, result.dq[s, 0, k], **leader_style())
            a.set_ylabel(f"{names[k]}\n[{units[k][1]}]")
        else:
            ax[k, 1].set_visible(False)
    ax[0, 0].set_title("position" if coords else "configuration coordinates")
    ax[0, 1].set_title("velocity")
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    add_legend(fig)
    fig.suptitle(title(result, "Joint trajectories"), x=0.01, ha="left", fontsize="medium")
    return fig


def figure_sync_error(result: Result) -> Figure:
    """‖𝔼(t)‖ and per-follower ‖[e_i^p, e_i^v]‖ on a log scale."""
    s = stride(result)
    t = result.t[s]
    n = result.n_followers
    per = np.sqrt(np.sum(result.e_p[s] ** 2, axis=2) + np.sum(result.e_v[s] ** 2, axis=2))
    total = result.sync_error_norm()[s]
    fig = new_figure(1, 1, row_height=4.0)
    ax = fig.axes[0]
    _follower_lines(ax, t, positive(per), follower_line_colors(n), label=True)
    ax.plot(t, positive(total), "k-", lw=2.2, label="‖𝔼(t)‖ (all followers)")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"synchronization error ‖[e_p, e_v]‖ {SYNC_UNIT}")
    ax.grid(True, which="both", alpha=0.3)
    add_legend(fig)
    fig.suptitle(title(result, "Synchronization error"), x=0.01, ha="left", fontsize="medium")
    return fig


def figure_weights(result: Result) -> Figure:
    """Frobenius norms of the follower compensators' and the leader estimator's weights."""
    s = stride(result)
    t = result.t[s]
    n = result.n_followers
    fig = new_figure(2, 1, row_height=2.4)
    ax = _axes(fig)[:, 0]
    thf, thl = result.theta_f_norm[s], result.theta_l_norm[s]
    effort, acc = joint_units(result)[0][3], joint_units(result)[0][2]
    if np.any(np.isfinite(thf) & (thf != 0)) or np.any(np.isfinite(thl) & (thl != 0)):
        _follower_lines(ax[0], t, thf, follower_line_colors(n), label=True)
        ax[1].plot(t, thl, color="k", lw=1.4, label="leader estimator")
        add_legend(fig)
    else:
        for a in ax:
            a.text(0.5, 0.5, "this controller has no adaptive networks", ha="center",
                   va="center", transform=a.transAxes, color="0.4")
    # The features are dimensionless Gaussians, so the weights carry the output's unit.
    ax[0].set_ylabel(f"$\\|\\hat{{\\theta}}_i\\|_F$ [{effort}]\n(compensators)")
    ax[1].set_ylabel(f"$\\|\\hat{{\\theta}}_l\\|_F$ [{acc}]\n(leader estimator)")
    ax[1].set_xlabel("t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(title(result, "Network weight norms"), x=0.01, ha="left", fontsize="medium")
    return fig


def figure_leader_acc(result: Result) -> Figure:
    """The leader's true acceleration and the controller's estimate, per joint."""
    s = stride(result)
    t = result.t[s]
    nv = result.dof
    fig = new_figure(nv, 1, width=9.0)
    ax = _axes(fig)[:, 0]
    names = _joint_names(result)
    units = joint_units(result)
    est = result.leader_acc_est[s]
    has_est = bool(np.any(np.isfinite(est)))
    # the summary's relative errors over the second half (issue 14), raw and without the
    # offset the estimator shares with the compensators
    rel = result.leader_estimate_error() if has_est else [None] * nv
    unb = result.leader_estimate_error(unbiased=True) if has_est else [None] * nv
    for j in range(nv):
        ax[j].plot(t, result.leader_acc[s, j], "k-", lw=1.4,
                   label=r"true $\ddot{q}_l$" if j == 0 else None)
        if has_est:
            ax[j].plot(t, est[:, j], color="tab:orange", ls="--", lw=1.4,
                       label=r"estimate $\hat{a}_l$" if j == 0 else None)
            if rel[j] is not None:
                ax[j].text(0.99, 0.05, f"relative error (2nd half) {rel[j]:.3g}, "
                           f"without offset {unb[j]:.3g}", ha="right", va="bottom",
                           transform=ax[j].transAxes, color="0.3", fontsize="x-small")
        ax[j].set_ylabel(f"{names[j]}\n[{units[j][2]}]")
        ax[j].grid(True, alpha=0.3)
    if not has_est:
        ax[0].text(1.0, 1.02, r"this controller does not estimate $\ddot{q}_l$", ha="right",
                   va="bottom", transform=ax[0].transAxes, color="0.4", fontsize="small")
    add_legend(fig)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title(result, "Leader acceleration: estimate vs truth"), x=0.01, ha="left",
                 fontsize="medium")
    return fig


def figure_torques(result: Result) -> Figure:
    """Applied joint torques per joint: followers solid, leader dashed gold."""
    s = stride(result)
    t = result.t[s]
    nv, n = result.dof, result.n_followers
    fig = new_figure(nv, 1, width=9.0)
    ax = _axes(fig)[:, 0]
    names = _joint_names(result)
    units = joint_units(result)
    colors = follower_line_colors(n)
    for j in range(nv):
        _follower_lines(ax[j], t, result.tau[s, 1:, j], colors, label=j == 0)
        ax[j].plot(t, result.tau[s, 0, j], label="leader" if j == 0 else None, **leader_style())
        ax[j].set_ylabel(f"{names[j]}\n[{units[j][3]}]")
        ax[j].grid(True, alpha=0.3)
    add_legend(fig)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title(result, "Control torques"), x=0.01, ha="left", fontsize="medium")
    return fig


def figure_topology(result: Result) -> Figure:
    """The run's communication graph (``metadata["topology"]``) in the team's colours."""
    from matplotlib.figure import Figure

    from mrms.team.topology import Topology

    data = result.metadata.get("topology")
    if isinstance(data, dict):
        try:
            fig = Topology.from_dict(data).draw()
        except Exception:  # a malformed record: say so instead of failing the other plots
            data = None
        else:
            ax = fig.axes[0]
            ax.set_title(f"{title(result, 'Communication topology')}\n{ax.get_title()}",
                         fontsize="medium")
            return fig
    fig = Figure(figsize=(4.0, 3.0))
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.text(0.5, 0.5, "the result records no topology", ha="center", va="center",
            transform=ax.transAxes, color="0.4")
    return fig


#: File stem -> figure function, in the order :func:`plot_result` writes them.
FIGURES: dict[str, Callable[[Result], Figure]] = {
    "joints": figure_joints,
    "sync_error": figure_sync_error,
    "weights": figure_weights,
    "leader_acc": figure_leader_acc,
    "torques": figure_torques,
    "topology": figure_topology,
}


def write_follower_tables(result: Result, out_dir: str | Path) -> list[Path]:
    """``metrics.md`` and ``metrics.csv``: each follower's metrics and the team's."""
    from mrms.analysis.tables import FOLLOWER_METRICS, csv_table, follower_rows, markdown_table

    out = Path(out_dir)
    header, rows = follower_rows(result)
    md = (f"# {title(result, 'Per-follower metrics')}\n\n"
          f"Window: the second half of the run (t ≥ {0.5 * float(result.t[-1]):.4g} s).\n\n"
          + markdown_table(header, rows, FOLLOWER_METRICS))
    return [save_text(out / TABLES[0], md), save_text(out / TABLES[1], csv_table(header, rows))]


def plot_result(result: Result, out_dir: str | Path, formats: Sequence[str] = ("png",), *,
                dpi: int = DEFAULT_DPI, tables: bool = True) -> list[Path]:
    """Write the standard figures and the metric tables of ``result`` (module docstring).

    Args:
        result: A :class:`mrms.Result` (e.g. ``Result.load("runs/case1")``).
        out_dir: Folder for the files (created).
        formats: Any of ``"png"``, ``"pdf"``, ``"svg"``.
        dpi: Resolution of raster formats [dots per inch].
        tables: Also write ``metrics.md`` and ``metrics.csv``.

    Returns:
        The paths written, ``out_dir/<figure>.<format>``, figures in
        :data:`FIGURES` order, formats in the given order, then the tables.
        Files are written atomically.

    Raises:
        ConfigError: An unknown format, a bad dpi, or an empty result.
    """
    formats = check_formats(formats)
    dpi = check_dpi(dpi)
    if result.t.size == 0:
        raise ConfigError("the result holds no samples; nothing to plot")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, make in FIGURES.items():
        written += save_figure(make(result), out, stem, formats, dpi)
    if tables:
        written += write_follower_tables(result, out)
    return written
