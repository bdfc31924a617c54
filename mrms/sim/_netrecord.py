"""Recording what the network layer did during a run (:mod:`mrms.network.runtime`).

:class:`NetworkRecorder` holds the :data:`mrms.results.network.NETWORK_KEYS` arrays,
one row per recorded sample; :func:`network_stats` condenses the runtime's counters at
the end of a run into ``metadata["network"]``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.network.runtime import NetworkRuntime

__all__ = ["SOURCES", "NetworkRecorder", "network_bytes", "network_rows", "network_stats"]

FloatArray = NDArray[np.float64]


#: Which recorder buffer each result array is made from (``net_up`` from the times).
SOURCES: dict[str, str] = {
    "net_held_time": "held_time", "net_sent": "counters", "net_lost": "counters",
    "net_dropped": "counters", "net_delivered": "counters", "net_used": "counters",
    "net_up": "t", "net_broadcasts": "broadcasts", "net_e_p": "e", "net_e_v": "e"}
_COUNTER = {"net_sent": 0, "net_lost": 1, "net_dropped": 2, "net_delivered": 3, "net_used": 4}


def network_rows(key: str, rows: FloatArray, net: NetworkRuntime, m: int) -> FloatArray:
    """Rows of the result array ``key`` (:data:`NETWORK_KEYS`) from the same rows of its
    recorder buffer :data:`SOURCES` ``[key]`` (the recorded times for ``net_up``); a new
    array. Row by row, so a streamed recording builds its arrays a block at a time."""
    if key == "net_up":
        return net.plan.timeline.up_matrix(np.asarray(rows) / net.dt).astype(float)
    if key in _COUNTER:
        return rows[:, _COUNTER[key]].copy()
    if key == "net_e_p":
        return rows[:, :, :m].copy()
    if key == "net_e_v":
        return rows[:, :, m:].copy()
    return np.array(rows)


class NetworkRecorder:
    """Preallocated buffers of the network's arrays (one row per recorded sample)."""

    #: the buffers, in the order a streamed recording writes them
    BUFFERS = ("held_time", "counters", "broadcasts", "e")

    def __init__(self, n_rec: int, E: int, n: int, m: int) -> None:
        self.held_time = np.zeros((n_rec, E))
        self.counters = np.zeros((n_rec, 5, E))
        self.broadcasts = np.zeros((n_rec, n + 1))
        self.e = np.zeros((n_rec, n, 2 * m))
        self.m = m

    def record(self, k: int, net: NetworkRuntime, e_law: FloatArray) -> None:
        """Sample ``k`` from the runtime's state and the law's errors ``(n, 2m)``."""
        self.held_time[k] = net.held_time()
        self.counters[k] = net.counters
        self.broadcasts[k] = net.broadcasts
        self.e[k] = e_law

    def arrays(self, count: int, t: FloatArray, net: NetworkRuntime) -> dict[str, FloatArray]:
        """The :data:`NETWORK_KEYS` arrays of the first ``count`` samples at times ``t``."""
        return {key: network_rows(key, t[:count] if src == "t" else getattr(self, src)[:count],
                                  net, self.m)
                for key, src in SOURCES.items()}


def network_bytes(n_samples: int, E: int, n: int, m: int) -> int:
    """Bytes of the recorder's buffers for ``n_samples`` samples (``E`` edges)."""
    return 8 * n_samples * (6 * E + n + 1 + 2 * n * m)


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def network_stats(net: NetworkRuntime, duration: float, connectivity: dict[str, Any]
                  ) -> dict[str, Any]:
    """``metadata["network"]``: the configuration, totals, per edge, connectivity.

    Args:
        net: The runtime at the end of the run.
        duration: Simulated time [s] the counts cover.
        connectivity: :func:`mrms.network.graphs.connectivity` of the run.
    """
    dt = net.dt
    c = net.counters
    sent, lost, dropped, delivered, used = (int(x) for x in c.sum(axis=1))
    per_s = (lambda x: x / duration) if duration > 0 else (lambda x: float("nan"))
    dsum = float(net.delay_sum.sum())
    dmin = float(net.delay_min.min()) if net.E else float("inf")
    asum, acount = float(net.age_sum.sum()), int(net.age_count.sum())
    edges = []
    for e in range(net.E):
        de, ac = int(c[3, e]), int(net.age_count[e])
        edges.append({
            "edge": [int(net.sender[e]), int(net.receiver[e])],
            "sent": int(c[0, e]), "lost": int(c[1, e]), "dropped": int(c[2, e]),
            "delivered": de, "used": int(c[4, e]),
            "lost_fraction": _num(c[1, e] / c[0, e]) if c[0, e] else None,
            "delay_mean_s": _num(net.delay_sum[e] / de * dt) if de else None,
            "delay_max_s": _num(net.delay_max[e] * dt) if de else None,
            "age_mean_s": _num(net.age_sum[e] / ac * dt) if ac else None,
            "age_max_s": _num(net.age_max[e] * dt) if ac else None,
        })
    return {
        "config": net.config.to_dict(),
        "model": "sample-and-hold",
        "duration_s": duration,
        "messages": {
            "sent": sent, "per_second": per_s(sent), "lost": lost, "dropped": dropped,
            "delivered": delivered, "stale": delivered - used,
            "lost_fraction": (lost / sent) if sent else None,
            "undelivered_fraction": ((sent - delivered) / sent) if sent else None,
        },
        "broadcasts": {"total": int(net.broadcasts.sum()),
                       "per_second": per_s(float(net.broadcasts.sum())),
                       "per_sender": [int(b) for b in net.broadcasts]},
        "delay_s": {"mean": (dsum / delivered * dt) if delivered else None,
                    "min": _num(dmin * dt) if delivered else None,
                    "max": _num(float(net.delay_max.max()) * dt) if delivered else None},
        "age_s": {"mean": (asum / acount * dt) if acount else None,
                  "max": _num(float(net.age_max.max()) * dt) if acount else None},
        "edges": edges,
        "connectivity": connectivity,
    }
