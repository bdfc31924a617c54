"""Drawing a :class:`~mrms.team.topology.Topology` with matplotlib.

matplotlib is imported inside :func:`draw_topology`, so importing this module is cheap.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mrms import _validate as _v
from mrms.errors import TopologyError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from mrms.team.topology import Topology

__all__ = ["LAYOUTS", "draw_topology"]

#: Layouts accepted by :meth:`~mrms.team.topology.Topology.draw`.
LAYOUTS: tuple[str, ...] = ("circular", "layered")


def _positions(topology: Topology, layout: str) -> np.ndarray:
    """Node positions, shape ``(n + 1, 2)``, leader first."""
    n = topology.n_followers
    pos = np.zeros((n + 1, 2))
    if layout == "circular":
        angles = np.pi / 2 - 2 * np.pi * np.arange(n + 1) / (n + 1)
        return np.column_stack([np.cos(angles), np.sin(angles)]) * max(1.0, (n + 1) / 4)
    dist = topology.hop_distances  # follower k's hop distance is dist[k - 1]
    for level in range(1, topology.depth() + 1):
        members = [k for k in range(1, n + 1) if dist[k - 1] == level]
        for rank, k in enumerate(members):
            pos[k] = (level, (len(members) - 1) / 2 - rank)
    return pos


def draw_topology(topology: Topology, ax: Axes | None = None, *, layout: str = "layered") -> Figure:
    """Draw ``topology``; see :meth:`~mrms.team.topology.Topology.draw`, which calls this."""
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch

    _v.choice(layout, "Topology.draw layout", LAYOUTS, error=TopologyError)
    n = topology.n_followers
    pos = _positions(topology, layout)
    if ax is None:
        span = np.ptp(pos, axis=0)
        fig = Figure(figsize=(2.0 + 1.6 * span[0], 2.0 + 1.2 * span[1]))
        ax = fig.add_subplot()
    else:
        fig = ax.get_figure()  # type: ignore[assignment]
    from mrms.palette import team_colors

    radius = 13.0  # marker radius [pt]; s is an area in pt^2
    colors = team_colors(n + 1)  # the leader gold, follower i as in the plots and the replay
    nodes = ax.scatter(pos[:, 0], pos[:, 1], s=np.pi * radius**2, c=colors, zorder=3,
                       edgecolors="0.25", linewidths=0.6)
    nodes.set_gid("topology-nodes")
    for k in range(n + 1):
        luminance = float(np.dot(colors[k], [0.299, 0.587, 0.114]))
        ax.text(pos[k, 0], pos[k, 1], "L" if k == 0 else str(k), ha="center", va="center",
                color="0.1" if luminance > 0.55 else "white", fontweight="bold",
                zorder=4)  # fmt: skip
    show_weights = any(w != 1.0 for _, _, w in topology.edges)
    rad = 0.2
    for j, i, w in topology.edges:
        arrow = FancyArrowPatch(
            tuple(pos[j]), tuple(pos[i]), arrowstyle="-|>", mutation_scale=12,
            connectionstyle=f"arc3,rad={rad}", shrinkA=radius, shrinkB=radius,
            color="0.3", zorder=2,
        )  # fmt: skip
        ax.add_patch(arrow)
        if show_weights:
            (dx, dy) = pos[i] - pos[j]
            mid = (pos[i] + pos[j]) / 2 + 0.5 * rad * np.array([dy, -dx])
            box = {"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none"}
            ax.text(mid[0], mid[1], f"{w:g}", ha="center", va="center", fontsize=8, bbox=box)
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.25)
    ax.set_axis_off()
    ax.set_title(f"{n} follower{'s' if n != 1 else ''}, depth {topology.depth()}")
    return fig  # type: ignore[return-value]
