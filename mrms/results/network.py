"""What the network did, as a result holds it: array keys and shapes, the summary entry.

Arrays (``T`` recorded samples, ``E`` edges in topology order, ``n`` followers),
stored in :attr:`mrms.results.Result.network` and ``result.npz`` under these keys:

=====================  =========  ====================================================
key                    shape      meaning
=====================  =========  ====================================================
``net_held_time``      (T, E)     send time [s] of the sample each receiver holds
                                  (NaN: it holds none); ``t − net_held_time`` is the
                                  age of what the law used
``net_sent``           (T, E)     messages put on the edge so far (cumulative)
``net_lost``           (T, E)     of these, lost by the loss model
``net_dropped``        (T, E)     of these, dropped because the link went down in flight
``net_delivered``      (T, E)     of these, arrived
``net_used``           (T, E)     of the arrived, newer than what the receiver held
``net_up``             (T, E)     1 where the link is up, else 0
``net_broadcasts``     (T, n+1)   broadcasts of each sender so far (leader first)
``net_e_p``            (T, n, nv) position errors (11) the law computed from what
                                  arrived (``e_p`` holds the true errors of the states)
``net_e_v``            (T, n, nv) velocity errors the law computed
=====================  =========  ====================================================

``metadata["network"]`` (written by the simulator, :mod:`mrms.sim._netrecord`) holds
the configuration, the totals, the per-edge counts and the connectivity report;
:func:`network_summary` is the part that goes into ``summary.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["NETWORK_KEYS", "network_columns", "network_shapes", "network_summary"]

FloatArray = NDArray[np.float64]

#: Keys of the network's recorded arrays (module docstring), in file order.
NETWORK_KEYS: tuple[str, ...] = ("net_held_time", "net_sent", "net_lost", "net_dropped",
                                 "net_delivered", "net_used", "net_up", "net_broadcasts",
                                 "net_e_p", "net_e_v")


def network_summary(stats: dict[str, Any]) -> dict[str, Any]:
    """The ``summary.json`` entry of a run with a network (from ``metadata["network"]``)."""
    msg, conn = stats.get("messages", {}), stats.get("connectivity", {})
    warnings = []
    if conn and not conn.get("jointly_connected", True):
        w = conn.get("first_disconnected_window_s")
        warnings.append(
            f"not jointly connected: {conn.get('windows', 0) - conn.get('windows_connected', 0)}"
            f" of {conn.get('windows', 0)} windows of {conn.get('window_s', 0):g} s have no "
            f"spanning tree rooted at the leader (first [{w[0]:g}, {w[1]:g}) s, followers "
            f"{conn.get('unreachable_in_that_window')} unreachable)" if w else
            "not jointly connected")
    if conn and not conn.get("union_connected", True):
        warnings.append(f"followers {conn.get('unreachable_over_run')} never hear from the "
                        "leader over the whole run")
    return {
        "messages_per_s": msg.get("per_second"),
        "broadcasts_per_s": stats.get("broadcasts", {}).get("per_second"),
        "sent": msg.get("sent"),
        "lost_fraction": msg.get("lost_fraction"),
        "undelivered_fraction": msg.get("undelivered_fraction"),
        "delay_mean_s": stats.get("delay_s", {}).get("mean"),
        "delay_max_s": stats.get("delay_s", {}).get("max"),
        "age_mean_s": stats.get("age_s", {}).get("mean"),
        "age_max_s": stats.get("age_s", {}).get("max"),
        "jointly_connected": conn.get("jointly_connected"),
        "connected_time_fraction": conn.get("connected_time_fraction"),
        "warnings": warnings,
    }


def network_columns(summary: dict[str, Any] | None = None) -> dict[str, Any]:
    """A run's network as table cells: ``net_<key>`` for every key of
    :func:`network_summary` except ``warnings`` (in its order), e.g. ``net_messages_per_s``,
    ``net_lost_fraction``, ``net_delay_max_s``, ``net_jointly_connected``.

    ``summary``: the run's ``summary()["network"]``; None (no network, or an ideal one
    that did not run): the same keys, every value None. ``network_columns().keys()`` are
    the sweep table's network columns (:mod:`mrms.sweep.table`).
    """
    names = [k for k in network_summary({}) if k != "warnings"]
    return {f"net_{k}": (summary or {}).get(k) for k in names}


def network_shapes(T: int, n: int, m: int, arrays: dict[str, FloatArray]) -> dict[str, tuple]:
    """The shape every :data:`NETWORK_KEYS` array must have (``E`` read from ``net_sent``)."""
    sent = arrays.get("net_sent")
    E = sent.shape[1] if sent is not None and sent.ndim == 2 else -1
    edge = (T, E)
    return {"net_held_time": edge, "net_sent": edge, "net_lost": edge, "net_dropped": edge,
            "net_delivered": edge, "net_used": edge, "net_up": edge, "net_broadcasts": (T, n + 1),
            "net_e_p": (T, n, m), "net_e_v": (T, n, m)}
