"""Figures of the reproduction (counterparts of the paper's Figures 1-24)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mrms.results.result import Result

__all__ = ["plot_joint", "plot_kp_residuals", "plot_topology"]


def plot_joint(result: Result, joint: int, quantity: str, title: str, path: Path) -> None:
    """Joint ``joint`` (0-based) position or velocity of all arms; leader dashed."""
    from matplotlib.figure import Figure

    data = result.q if quantity == "position" else result.dq
    fig = Figure(figsize=(6.5, 3.8))
    ax = fig.add_subplot(1, 1, 1)
    for i in range(1, data.shape[1]):
        ax.plot(result.t, data[:, i, joint], lw=1.1, label=f"follower {i}")
    ax.plot(result.t, data[:, 0, joint], "k--", lw=1.6, label="leader")
    unit = "rad" if quantity == "position" else "rad/s"
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"joint {joint + 1} {quantity} [{unit}]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_kp_residuals(results: Sequence[tuple[float, Result]], path: Path, title: str) -> None:
    """Figure 7: joint-1 position sync error over the second half, one curve per Kp."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    cmap = colormaps["plasma"]
    for k, (kp, res) in enumerate(results):
        mask = res.window_mask()
        e1 = np.sqrt(np.sum(res.e_p[mask, :, 0] ** 2, axis=1))
        ax.plot(res.t[mask], e1, color=cmap(k / max(len(results) - 1, 1)), lw=1.0,
                label=f"Kp={kp:g}")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖joint-1 position sync errors‖ [rad]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    if results:
        ax.legend(fontsize=6, ncol=4)
    else:  # none of the Kp runs exists (failed, or left out with `only`)
        ax.text(0.5, 0.5, "no Table 1 run to show", ha="center", va="center",
                transform=ax.transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_topology(preset: str, path: Path) -> None:
    """Figures 2 and 8: the communication graph."""
    from mrms.team.topology import Topology

    fig = Topology.preset(preset).draw()
    fig.savefig(path, dpi=110)
