"""Checks of a network against its team: edges that exist, a leader that can be reached.

* :func:`check_edges`: every edge the network names (schedule graphs, failures,
  per-edge channels) must be an edge of the team's topology; the message lists them.
* :func:`connectivity`: joint connectivity of a switching schedule. The run is cut
  into windows of ``network.schedule.window`` seconds (default: one cycle of the
  graphs); a window is *connected* when the union of the links up at some time in
  it has a directed spanning tree rooted at the leader. Switching consensus
  results (Jadbabaie, Lin & Morse 2003; Ren & Beard 2005; for second order, e.g.
  Qin, Zheng & Gao 2011) need every window of some finite length connected
  ("uniformly jointly connected"), not every graph. Also reported: the fraction
  of the run during which the graph of the moment has a spanning tree.
* :func:`refuse_unreachable`: a schedule under which some follower never hears
  from the leader, directly or through others, over the whole run is refused
  (``allow_disconnected = true`` runs it anyway, flagged).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mrms.errors import ConfigError
from mrms.network.config import NetworkConfig
from mrms.network.processes import TOL, LinkTimeline
from mrms.team.topology import unreachable_followers

__all__ = ["check_edges", "connectivity", "refuse_unreachable"]


def check_edges(config: NetworkConfig, topology: Any) -> None:
    """Refuse a network that names an edge the team's topology does not have.

    Raises:
        ConfigError: Naming the key and the edge, with the topology's edges.
    """
    have = {(j, i) for j, i, _ in topology.edges}
    listed = sorted([j, i] for j, i in have)

    def check(edge: tuple[int, int], key: str) -> None:
        if tuple(edge) not in have:
            raise ConfigError(f"{key}: the team's topology has no edge {list(edge)} "
                              f"(sender -> receiver); its edges: {listed}")

    sched = config.schedule
    if sched is not None:
        for g, graph in enumerate(sched.graphs):
            for n, e in enumerate(graph):
                check(e, f"network.schedule.graphs[{g}][{n}]")
        for n, f in enumerate(sched.failures):
            check(f.edge, f"network.schedule.failures[{n}].edge")
    for n, ch in enumerate(config.edges):
        check(ch.edge, f"network.edges[{n}].edge")


def _pieces(timeline: LinkTimeline, end: float) -> tuple[np.ndarray, np.ndarray]:
    """Breakpoints ``(P + 1,)`` [steps] of the constant pieces of the graph over
    ``[0, end]`` and the ``(P, E)`` links up on each."""
    points = [np.array([0.0, end])]
    for e in range(len(timeline.edges)):
        for arr in (timeline.starts[e], timeline.ends[e]):
            points.append(arr[np.isfinite(arr) & (arr > 0) & (arr < end)])
    bps = np.unique(np.concatenate(points))
    mid = 0.5 * (bps[:-1] + bps[1:])
    return bps, timeline.up_matrix(mid)


def _unreachable(n: int, edges: list[tuple[int, int]], mask: np.ndarray,
                 cache: dict[bytes, list[int]]) -> list[int]:
    key = np.packbits(mask).tobytes()
    if key not in cache:
        cache[key] = unreachable_followers(n, [edges[e] for e in np.flatnonzero(mask)])
    return cache[key]


def connectivity(config: NetworkConfig, topology: Any, timeline: LinkTimeline,
                 duration: float) -> dict[str, Any]:
    """The joint-connectivity report of the run (module docstring).

    Returns:
        ``window_s``, ``windows``, ``windows_connected``, ``jointly_connected``,
        ``first_disconnected_window_s`` ([t0, t1] or None) and
        ``unreachable_in_that_window``, ``connected_time_fraction``,
        ``union_connected`` and ``unreachable_over_run`` (followers that never
        hear from the leader).
    """
    n = topology.n_followers
    edges = timeline.edges
    dt = timeline.dt
    end = duration / dt
    bps, up = _pieces(timeline, end)
    cache: dict[bytes, list[int]] = {}
    lengths = np.diff(bps)
    inst = np.array([not _unreachable(n, edges, up[p], cache) for p in range(up.shape[0])])
    frac = float(np.sum(lengths[inst]) / end) if end > 0 else 1.0
    sched = config.schedule
    window = sched.window_s if sched is not None else None
    W = (window / dt) if window is not None else end
    if W >= end - TOL:
        starts = np.array([0.0])
        W = end
    else:
        starts = np.arange(0.0, end - W + TOL, W)
    n_conn = 0
    first: list[float] | None = None
    first_missing: list[int] = []
    for w0 in starts.tolist():
        w1 = w0 + W
        over = (bps[:-1] < w1 - TOL) & (bps[1:] > w0 + TOL)
        union = np.any(up[over], axis=0) if over.any() else np.zeros(len(edges), dtype=bool)
        missing = _unreachable(n, edges, union, cache)
        if not missing:
            n_conn += 1
        elif first is None:
            first = [w0 * dt, w1 * dt]
            first_missing = missing
    whole = np.any(up, axis=0) if up.size else np.zeros(len(edges), dtype=bool)
    never = _unreachable(n, edges, whole, cache)
    return {
        "window_s": float(W * dt),
        "windows": int(starts.size),
        "windows_connected": int(n_conn),
        "jointly_connected": bool(n_conn == starts.size),
        "first_disconnected_window_s": first,
        "unreachable_in_that_window": first_missing,
        "connected_time_fraction": frac,
        "union_connected": not never,
        "unreachable_over_run": never,
    }


def refuse_unreachable(config: NetworkConfig, report: dict[str, Any]) -> None:
    """Refuse a run in which some follower never hears from the leader.

    Raises:
        ConfigError: Naming the followers, unless ``schedule.allow_disconnected``.
    """
    never = report["unreachable_over_run"]
    sched = config.schedule
    if never and not (sched is not None and sched.allow_disconnected):
        raise ConfigError(
            f"network.schedule: followers {never} never receive anything from the leader, "
            "directly or through other followers, over the whole run (no path from the "
            "leader in the union of every link that is ever up, failures included), so they "
            "cannot synchronize; add links to the schedule's graphs, or set "
            "network.schedule.allow_disconnected = true to run it anyway")
