"""The network layer during a run: what each receiver holds, evaluation by evaluation.

:class:`NetworkRuntime` is the state-dependent half of the layer (the other half,
:class:`~mrms.network.processes.NetworkPlan`, needs no state). The simulator's
Python loops call, in this order:

1. :meth:`NetworkRuntime.send` at the first evaluation of step ``k``, with the
   step's state: every sender decides (trigger) whether it broadcasts; a
   broadcast is the sample ``[q, q̇]`` (and, in distributed consensus, the τ3 of
   the previous step's first evaluation);
2. :meth:`NetworkRuntime.deliver` at every evaluation ``g``: the arrivals and
   resets of that evaluation (a receiver keeps the newest sample it got: by send
   time, so an overtaken message is discarded; a reset forgets it);
3. :meth:`NetworkRuntime.errors` (the synchronization errors (11) from what the
   receivers hold), :meth:`NetworkRuntime.leader` (what each follower holds of
   the leader) and :attr:`NetworkRuntime.tau3` (neighbours' τ3 as received);
4. :meth:`NetworkRuntime.after_first` after the first evaluation of a step, with
   the followers' τ3 of that evaluation (what the next broadcast carries).

Everything lives in flat arrays over edges (``held``, ``held_x``) and over
(history slot, arm) for the senders' samples (``ring``); the compiled loop
(:mod:`mrms.sim._native`) implements the same steps on the same layout.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.network.config import NetworkConfig
from mrms.network.processes import Chunk, NetworkPlan

__all__ = ["COUNTERS", "NetworkRuntime"]

FloatArray = NDArray[np.float64]

#: Per-edge counters, in the order of :attr:`NetworkRuntime.counters` rows.
COUNTERS: tuple[str, ...] = ("sent", "lost", "dropped", "delivered", "used")


class NetworkRuntime:
    """The receivers' side of the network for one run (see the module docstring).

    Args:
        config: The network configuration.
        team: The team (its topology's edges, in order, are the network's edges).
        dt: Step [s].
        n_steps: Number of steps.
        rk4: Four evaluations per step (else one).
        distributed: The law exchanges τ3 (distributed consensus).
    """

    def __init__(self, config: NetworkConfig, team: Any, dt: float, n_steps: int, rk4: bool,
                 distributed: bool) -> None:
        topo = team.topology
        self.arm = team.leader
        n, m, nq = team.n_followers, team.nv, team.nq
        self.n, self.m, self.nq = n, m, nq
        self.manifold = nq != m
        edges = [(j, i) for j, i, _ in topo.edges]
        self.plan = NetworkPlan(config, edges, dt, n_steps, rk4)
        self.config = config
        self.dt = dt
        self.stages = 4 if rk4 else 1
        E = len(edges)
        self.E = E
        self.sender = np.array([j for j, _ in edges], dtype=np.intp)     # team row, 0 = leader
        self.receiver = np.array([i for _, i in edges], dtype=np.intp)   # team row 1..n
        self.weight = np.array([w for _, _, w in topo.edges], dtype=float)
        self.R = R = self.plan.ring
        self.distributed = distributed
        self.ring = np.zeros((R, n + 1, nq + m))
        self.ring_t3 = np.zeros((R, n + 1, m))
        self.ring_sent = np.zeros((R, n + 1), dtype=bool)
        self.held = np.full(E, -1, dtype=np.int64)
        self.held_x = np.zeros((E, nq + m))
        self.held_t3 = np.zeros((E, m))
        self.held_x[:, :nq] = self.arm.q_home
        trig = config.trigger
        self.trigger = trig
        triggered = np.zeros(n + 1, dtype=bool)
        if trig is not None:
            triggered[1:] = True
            triggered[0] = trig.leader
        self.triggered = triggered
        self.last_x = np.zeros((n + 1, nq + m))
        self.has_sent = np.zeros(n + 1, dtype=bool)
        self.tau3_last = np.zeros((n, m))
        #: (5, E) counters: sent (transmissions), lost, dropped in flight, delivered, used
        self.counters = np.zeros((len(COUNTERS), E), dtype=np.int64)
        #: (n + 1,) broadcasts of every sender
        self.broadcasts = np.zeros(n + 1, dtype=np.int64)
        # delays of delivered messages [steps] and ages of the held samples at the first
        # evaluation of every step [steps]
        self.delay_sum = np.zeros(E)
        self.delay_min = np.full(E, np.inf)
        self.delay_max = np.zeros(E)
        self.age_sum = np.zeros(E)
        self.age_max = np.zeros(E)
        self.age_count = np.zeros(E, dtype=np.int64)
        # what the law reads
        self._inc = np.zeros((n, E))
        self._inc[self.receiver - 1, np.arange(E)] = self.weight
        self._diff = np.zeros((E, 2 * m))
        self._mask = np.zeros((E, 1))
        self.lead_edges = np.flatnonzero(self.sender == 0)
        self.foll_edges = np.flatnonzero(self.sender != 0)
        #: what each follower holds of the leader: configuration, velocity, gain b_i (0
        #: where it holds nothing); see :class:`mrms.control.base.ReceivedLeader`
        self.leader_q = np.tile(self.arm.q_home, (n, 1))
        self.leader_v = np.zeros((n, m))
        self.leader_gain = np.zeros(n)
        #: ``(n_follower_edges, m)`` τ3 of each follower edge's sender as received (0: none)
        self.tau3 = np.zeros((len(self.foll_edges), m))
        self._chunk: Chunk | None = None
        self._g0 = 0
        self._q_home = np.asarray(self.arm.q_home, dtype=float)
        self._s_home = np.asarray(self.arm.s_home, dtype=float)

    # ----------------------------------------------------------- per chunk
    def begin_chunk(self, k0: int, count: int) -> Chunk:
        """Plan the send steps ``k0 .. k0 + count - 1`` (call before their evaluations)."""
        self._chunk = self.plan.chunk(k0, count)
        self._g0 = k0 * self.stages
        return self._chunk

    # ------------------------------------------------------------ per step
    def _coords(self, q: FloatArray) -> FloatArray:
        if not self.manifold:
            return q
        return self._s_home + self.arm.difference(self._q_home, q)

    def send(self, k: int, Y: FloatArray) -> None:
        """Broadcasts of step ``k`` from the step's state ``Y`` ``(n + 1, nq + nv)``."""
        chunk = self._chunk
        assert chunk is not None
        nq = self.nq
        flags = np.ones(self.n + 1, dtype=bool)
        trig = self.trigger
        if trig is not None:
            rows = self.triggered
            x, last = Y[rows], self.last_x[rows]
            dq = self.arm.difference(last[:, :nq], x[:, :nq])
            dv = x[:, nq:] - last[:, nq:]
            d = np.sqrt(np.sum(dq * dq, axis=1) + np.sum(dv * dv, axis=1))
            bound = trig.threshold
            if trig.relative:
                s = self._coords(last[:, :nq])
                bound = bound + trig.relative * np.sqrt(np.sum(s * s, axis=1) + np.sum(
                    last[:, nq:] ** 2, axis=1))
            flags[rows] = ~self.has_sent[rows] | (d >= bound)
        slot = k % self.R
        self.ring[slot] = Y
        if self.distributed:
            self.ring_t3[slot, 1:] = self.tau3_last
        self.ring_sent[slot] = flags
        self.last_x[flags] = Y[flags]
        self.has_sent |= flags
        self.broadcasts += flags
        st = chunk.status[k - chunk.k0]
        f = flags[self.sender]
        c = self.counters
        c[0] += f & (st != 0)
        c[1] += f & (st == 2)
        c[2] += f & (st == 3)

    def deliver(self, g: int) -> None:
        """Process the arrivals and resets of evaluation ``g`` (global index)."""
        chunk = self._chunk
        assert chunk is not None
        lo, hi = chunk.ev_ptr[g - self._g0], chunk.ev_ptr[g - self._g0 + 1]
        if lo == hi:
            return
        R, held, sender = self.R, self.held, self.sender
        c = self.counters
        for idx in range(int(lo), int(hi)):
            e = int(chunk.ev_edge[idx])
            k = int(chunk.ev_send[idx])
            if k < 0:
                held[e] = -1
                continue
            s = sender[e]
            slot = k % R
            if not self.ring_sent[slot, s]:
                continue
            c[3, e] += 1
            d = float(chunk.ev_delay[idx])
            self.delay_sum[e] += d
            if d < self.delay_min[e]:
                self.delay_min[e] = d
            if d > self.delay_max[e]:
                self.delay_max[e] = d
            if k > held[e]:
                held[e] = k
                self.held_x[e] = self.ring[slot, s]
                if self.distributed:
                    self.held_t3[e] = self.ring_t3[slot, s]
                c[4, e] += 1

    def ages(self, k: int) -> None:
        """Accumulate the age of what every edge holds at the first evaluation of step ``k``."""
        ok = self.held >= 0
        age = (k - self.held).astype(float)
        self.age_sum += np.where(ok, age, 0.0)
        np.maximum(self.age_max, np.where(ok, age, 0.0), out=self.age_max)
        self.age_count += ok

    def after_first(self, tau3: FloatArray | None) -> None:
        """The followers' τ3 of step k's first evaluation (sent with step k + 1)."""
        if self.distributed and tau3 is not None:
            self.tau3_last[...] = tau3

    # ----------------------------------------------------- what the law reads
    def errors(self, Y: FloatArray, out: FloatArray) -> FloatArray:
        """(11) from what arrived: ``e_i = Σ_{held e: j → i} w_e (x_i ⊖ x̂_e)``, ``(n, 2m)``.

        ``Y``: ``(n + 1, nq + nv)`` the state being evaluated (receivers' own, live).
        """
        nq, m = self.nq, self.m
        xr = Y[self.receiver]
        hx = self.held_x
        diff = self._diff
        if self.manifold:
            self.arm.difference(hx[:, :nq], xr[:, :nq], out=diff[:, :m])
        else:
            np.subtract(xr[:, :nq], hx[:, :nq], out=diff[:, :m])
        np.subtract(xr[:, nq:], hx[:, nq:], out=diff[:, m:])
        mask = self._mask
        mask[:, 0] = self.held >= 0
        np.multiply(diff, mask, out=diff)
        np.matmul(self._inc, diff, out=out)
        return out

    def leader(self) -> None:
        """Refill :attr:`leader_q`, :attr:`leader_v`, :attr:`leader_gain` from the held
        leader samples."""
        nq = self.nq
        for e in self.lead_edges.tolist():
            r = self.receiver[e] - 1
            if self.held[e] >= 0:
                self.leader_q[r] = self.held_x[e, :nq]
                self.leader_v[r] = self.held_x[e, nq:]
                self.leader_gain[r] = self.weight[e]
            else:
                self.leader_gain[r] = 0.0

    def exchange(self) -> None:
        """Refill :attr:`tau3` (0 on edges that hold nothing)."""
        fe = self.foll_edges
        ok = (self.held[fe] >= 0)[:, None]
        np.multiply(self.held_t3[fe], ok, out=self.tau3)

    # --------------------------------------------------------------- records
    def held_time(self) -> FloatArray:
        """``(E,)`` send time [s] of what every edge holds (NaN: nothing)."""
        return np.where(self.held >= 0, self.held * self.dt, np.nan)
