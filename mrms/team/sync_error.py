"""Synchronization errors (11): ``e_i = Σ_j a_ij (q_i ⊖ q_j) + b_i (q_i ⊖ q_l)``.

In matrix form (the paper's E_p, E_v with H = L̄ + B̄ acting per joint):

    E_p = H Q_F − b ⊗ q_l,    E_v = H Q̇_F − b ⊗ q̇_l.

For arms whose configurations are plain joint coordinates (nq = nv) that
is literally the formula. With continuous joints the differences are taken
on the manifold (``pinocchio.difference``), edge by edge.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mrms.robots.arm import Arm
from mrms.team.topology import Topology

__all__ = ["SyncErrors"]

FloatArray = NDArray[np.float64]


class SyncErrors:
    """Evaluates E_p and E_v for one team (allocation-free after construction).

    Args:
        arm: Any arm of the team (they share the joint layout).
        topology: The team's topology.
    """

    def __init__(self, arm: Arm, topology: Topology) -> None:
        self.arm = arm
        self.H = np.ascontiguousarray(topology.H, dtype=float)
        self.b = topology.leader_gains.astype(float)
        self.manifold = arm.nq != arm.nv
        edges = topology.edges
        n = topology.n_followers
        self._recv = np.array([i - 1 for _, i, _ in edges], dtype=np.intp)
        self._send = np.array([j - 1 for j, _, _ in edges], dtype=np.intp)  # -1 = leader
        self._w = np.array([w for _, _, w in edges], dtype=float)[:, None]
        self._diff = np.zeros((len(edges), arm.nv))
        self._bcol = self.b[:, None].copy()
        self._lead = np.zeros((n, arm.nv))
        # manifold: gathered configurations of each edge's ends, and the weighted
        # incidence matrix that sums every edge's difference into its receiver
        self._from_leader = self._send < 0
        self._send_rows = np.where(self._from_leader, 0, self._send)
        self._q_send = np.zeros((len(edges), arm.nq))
        self._q_recv = np.zeros((len(edges), arm.nq))
        self._incidence = np.zeros((n, len(edges)))
        self._incidence[self._recv, np.arange(len(edges))] = self._w[:, 0]

    def position(self, q: FloatArray, q_leader: FloatArray, out: FloatArray) -> FloatArray:
        """E_p, shape ``(n, m)``, from follower configurations ``(n, nq)``."""
        if not self.manifold:
            np.matmul(self.H, q, out=out)
            np.multiply(self._bcol, q_leader, out=self._lead)
            np.subtract(out, self._lead, out=out)
            return out
        # e_i = Σ_{edges j->i} w (q_i ⊖ q_j); the leader is sender -1.
        q_send, q_recv = self._q_send, self._q_recv
        np.take(q, self._send_rows, axis=0, out=q_send)
        q_send[self._from_leader] = q_leader
        np.take(q, self._recv, axis=0, out=q_recv)
        self.arm.difference(q_send, q_recv, out=self._diff)
        np.matmul(self._incidence, self._diff, out=out)
        return out

    def velocity(self, v: FloatArray, v_leader: FloatArray, out: FloatArray) -> FloatArray:
        """E_v, shape ``(n, m)``."""
        np.matmul(self.H, v, out=out)
        np.multiply(self._bcol, v_leader, out=self._lead)
        np.subtract(out, self._lead, out=out)
        return out
