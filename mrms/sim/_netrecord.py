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

__all__ = ["NetworkRecorder", "network_stats"]

FloatArray = NDArray[np.float64]


class NetworkRecorder:
    """Preallocated buffers of the network's arrays (one row per recorded sample)."""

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
        m = self.m
        c = self.counters[:count]
        up = net.plan.timeline.up_matrix(np.asarray(t[:count]) / net.dt).astype(float)
        return {
            "net_held_time": self.held_time[:count].copy(),
            "net_sent": c[:, 0].copy(), "net_lost": c[:, 1].copy(),
            "net_dropped": c[:, 2].copy(), "net_delivered": c[:, 3].copy(),
            "net_used": c[:, 4].copy(), "net_up": up,
            "net_broadcasts": self.broadcasts[:count].copy(),
            "net_e_p": self.e[:count, :, :m].copy(), "net_e_v": self.e[:count, :, m:].copy(),
        }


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
