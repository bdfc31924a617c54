"""What the network does independently of the arms' states, realized for one run.

Time is counted in steps of the run (``x = t / dt``): send instants are the
integers ``k = 0 .. n_steps``, and the evaluations of step ``k`` happen at
``k`` (Euler), or at ``k, k + ½, k + ½, k + 1`` (the four RK4 stages). Every
evaluation has a global index ``g`` (``g = k`` for Euler, ``4k + stage`` for RK4).

* :class:`LinkTimeline`: for every edge the time intervals ``[start, end)`` (in
  steps) during which the link is up (the schedule's graphs minus failures).
* :class:`EdgeStreams`: one seeded random stream per edge and process, so that a
  message's delay and loss depend only on ``(network.seed, sender, receiver,
  send step)`` -- not on the chunking, the other edges, the worker process or
  whether the message was actually sent (a trigger that skips a send skips no draw).
* :class:`NetworkPlan`: per chunk of send steps, each edge's transmission status
  and the *events* every evaluation must process, in order: arrivals (edge, send
  step) and resets (with ``schedule.on_down = "forget"``: the link went down, its
  receiver forgets what it held).

A message sent at step ``k`` on edge ``e`` with delay ``τ`` arrives at ``k + τ/dt``;
it is delivered when the link is up at ``k`` and stays up until it arrives, and it
is not lost. Its receiver first sees it at the first evaluation at or after its
arrival (and not before step ``k``'s own first evaluation): delivery is
sample-and-hold on the run's evaluation grid, with a tolerance of
:data:`TOL` steps so that a delay that is a multiple of ``dt`` arrives exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.errors import ConfigError
from mrms.network.config import NetworkConfig, Schedule

__all__ = ["PLAN_CHUNK", "STATUS", "TOL", "Chunk", "EdgeStreams", "LinkTimeline", "NetworkPlan",
           "first_evaluation"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Send steps a loop plans at a time (:meth:`NetworkPlan.chunk`), as the fast loops' tables.
PLAN_CHUNK = 512
#: Tolerance [steps] of every comparison of network times with evaluation times.
TOL = 1e-9
#: Transmission status of a send instant on an edge (:attr:`Chunk.status`).
STATUS = {"down": 0, "delivered": 1, "lost": 2, "dropped": 3}

# spawn keys of the per-edge random streams (kind, sender, receiver)
_DELAY, _STATE, _LOSS, _SCHEDULE = 1, 2, 3, 4


def first_evaluation(x: FloatArray, send: IntArray | None, rk4: bool) -> IntArray:
    """Global index of the first evaluation at time >= ``x`` [steps] (and, with ``send``,
    not before the first evaluation of step ``send``)."""
    if not rk4:
        g = np.ceil(x - TOL).astype(np.int64)
        return g if send is None else np.maximum(g, send)
    half = np.ceil(2.0 * (x - TOL)).astype(np.int64)   # eval times are multiples of 1/2
    r = half // 2
    odd = (half % 2) == 1
    # time r + 1/2: stage 1 of step r; time r: stage 3 of step r - 1 (t + dt), or, for a
    # message sent at step r itself (no delay), stage 0 of step r
    g = np.where(odd, 4 * r + 1, 4 * r - 1)
    if send is not None:
        g = np.where(~odd & (r <= send), 4 * r, g)
    return np.maximum(g, 0)


class LinkTimeline:
    """Up-intervals ``[start, end)`` [steps] of every edge (see the module docstring).

    Args:
        schedule: The network's schedule (None: every link always up).
        edges: The team's edges ``(sender, receiver)`` in topology order.
        dt: The run's step [s].
        n_steps: The run's number of steps.
        seed: ``network.seed`` (random graph order).
    """

    def __init__(self, schedule: Schedule | None, edges: list[tuple[int, int]], dt: float,
                 n_steps: int, seed: int) -> None:
        self.edges = edges
        self.dt = dt
        self.n_steps = n_steps
        E = len(edges)
        self.starts: list[FloatArray] = []
        self.ends: list[FloatArray] = []
        self.sequence: IntArray | None = None
        if schedule is None or not schedule.graphs:
            base = [(np.zeros(1), np.full(1, np.inf)) for _ in range(E)]
        else:
            base = self._switching(schedule, edges, dt, n_steps, seed)
        fails: dict[tuple[int, int], list[tuple[float, float]]] = {}
        for f in (schedule.failures if schedule is not None else ()):
            until = math.inf if f.until is None else f.until / dt
            fails.setdefault(f.edge, []).append((f.at / dt, until))
        for e, (s, t) in enumerate(base):
            for a, b in fails.get(edges[e], []):
                s, t = _subtract(s, t, a, b)
            self.starts.append(s)
            self.ends.append(t)

    def _switching(self, schedule: Schedule, edges: list[tuple[int, int]], dt: float,
                   n_steps: int, seed: int) -> list[tuple[FloatArray, FloatArray]]:
        assert schedule.dwell is not None
        dwell = schedule.dwell / dt                       # [steps]
        K = len(schedule.graphs)
        J = int(math.ceil(n_steps / dwell)) + 1           # intervals covering the run
        if schedule.order == "cyclic":
            seq = np.arange(J, dtype=np.int64) % K
        else:
            rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(
                seed, spawn_key=(_SCHEDULE,))))
            seq = np.minimum((rng.random(J) * K).astype(np.int64), K - 1)
        self.sequence = seq
        self.dwell_steps = dwell
        member = np.zeros((K, len(edges)), dtype=bool)
        index = {e: n for n, e in enumerate(edges)}
        for g, graph in enumerate(schedule.graphs):
            for edge in graph:
                member[g, index[edge]] = True
        out = []
        for e in range(len(edges)):
            up = member[seq, e]
            prev = np.concatenate([[False], up[:-1]])
            nxt = np.concatenate([up[1:], [False]])
            first = np.flatnonzero(up & ~prev)
            last = np.flatnonzero(up & ~nxt)
            starts = first * dwell
            ends = (last + 1) * dwell
            if last.size and last[-1] == J - 1:
                ends[-1] = np.inf
            out.append((starts.astype(float), ends.astype(float)))
        return out

    def up(self, e: int, x: FloatArray) -> NDArray[np.bool_]:
        """Whether edge ``e`` is up at times ``x`` [steps]."""
        return ~np.isnan(self.interval_end(e, x))

    def interval_end(self, e: int, x: FloatArray) -> FloatArray:
        """End [steps] of the up-interval of edge ``e`` containing each time of ``x``,
        NaN where the link is down."""
        s, t = self.starts[e], self.ends[e]
        if s.size == 0:                       # never up
            return np.full(np.shape(x), np.nan)
        idx = np.searchsorted(s, x + TOL, side="right") - 1
        ok = idx >= 0
        end = np.where(ok, t[np.maximum(idx, 0)], np.nan)
        inside = ok & (x < end - TOL)
        return np.where(inside, end, np.nan)

    def down_times(self, e: int) -> FloatArray:
        """Times [steps] at which edge ``e`` goes down (after 0)."""
        t = self.ends[e]
        return t[np.isfinite(t) & (t > TOL)]

    def up_matrix(self, x: FloatArray) -> NDArray[np.bool_]:
        """``(len(x), E)``: which links are up at times ``x`` [steps]."""
        if not self.edges:
            return np.zeros((x.size, 0), dtype=bool)
        return np.stack([self.up(e, x) for e in range(len(self.edges))], axis=1)


def _subtract(s: FloatArray, t: FloatArray, a: float, b: float) -> tuple[FloatArray, FloatArray]:
    """Intervals ``[s, t)`` minus ``[a, b)``."""
    ns, nt = [], []
    for lo, hi in zip(s.tolist(), t.tolist(), strict=True):
        if hi <= a or lo >= b:
            ns.append(lo)
            nt.append(hi)
            continue
        if lo < a:
            ns.append(lo)
            nt.append(a)
        if hi > b:
            ns.append(b)
            nt.append(hi)
    return np.array(ns, dtype=float), np.array(nt, dtype=float)


class EdgeStreams:
    """The random draws of one edge, one stream per process, consumed in send order."""

    def __init__(self, seed: int, edge: tuple[int, int], delay: Any, loss: Any) -> None:
        j, i = edge

        def gen(kind: int) -> np.random.Generator:
            return np.random.Generator(np.random.PCG64(np.random.SeedSequence(
                seed, spawn_key=(kind, j, i))))

        self.delay, self.loss = delay, loss
        self._delay = gen(_DELAY) if delay.random else None
        self._state = gen(_STATE) if not loss.is_none else None
        self._loss = gen(_LOSS) if not loss.is_none else None
        self.channel_state = loss.initial_state()

    def block(self, t: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Delays [s] and loss flags of the messages sent at consecutive times ``t`` [s]."""
        count = t.size
        if self._delay is not None:
            delays = self.delay.sample(t, self._delay.random(count))
        elif self.delay.bounds[0] == self.delay.bounds[1]:   # constant: no sampling
            delays = np.full(count, self.delay.bounds[0])
        else:
            delays = self.delay.sample(t, t)
        if self._loss is None:
            return delays, np.zeros(count, dtype=bool)
        assert self._state is not None
        lost, self.channel_state = self.loss.realize(self._state.random(count),
                                                     self._loss.random(count),
                                                     self.channel_state)
        return delays, lost


@dataclass
class Chunk:
    """The network's state-independent part for the send steps ``k0 .. k0 + count - 1``.

    Attributes:
        k0: First send step.
        count: Number of steps.
        status: ``(count, E)`` int8 transmission status of each send instant
            (:data:`STATUS`: 0 link down, 1 delivered, 2 lost, 3 dropped in flight).
        delay: ``(count, E)`` the delay [steps] a message sent then would have.
        ev_ptr: ``(count * S + 1,)`` events of local evaluation ``g - g0`` are
            ``ev_ptr[g - g0] .. ev_ptr[g - g0 + 1] - 1`` (S = evaluations per step).
        ev_edge, ev_send: ``(N,)`` event edge and send step (-1: a reset).
        ev_delay: ``(N,)`` the arrival's delay [steps] (0 for resets).
    """

    k0: int
    count: int
    status: NDArray[np.int8]
    delay: FloatArray
    ev_ptr: IntArray
    ev_edge: IntArray
    ev_send: IntArray
    ev_delay: FloatArray


class NetworkPlan:
    """The state-independent network of one run, chunk by chunk (module docstring).

    Args:
        config: The network configuration.
        edges: The team's edges ``(sender, receiver)`` in topology order.
        dt: The run's step [s].
        n_steps: Its number of steps.
        rk4: Four evaluations per step (RK4) or one (Euler).

    Raises:
        ConfigError: A dwell shorter than the step.
    """

    def __init__(self, config: NetworkConfig, edges: list[tuple[int, int]], dt: float,
                 n_steps: int, rk4: bool) -> None:
        sched = config.schedule
        if sched is not None and sched.graphs:
            assert sched.dwell is not None
            if sched.dwell < dt * (1.0 - 1e-9):
                raise ConfigError(f"network.schedule.dwell ({sched.dwell} s) must be at least "
                                  f"sim.dt ({dt} s)")
        self.config = config
        self.edges = edges
        self.dt = dt
        self.n_steps = n_steps
        self.rk4 = rk4
        self.stages = 4 if rk4 else 1
        self.timeline = LinkTimeline(sched, edges, dt, n_steps, config.seed)
        self.streams = [EdgeStreams(config.seed, e, *config.channel(e)) for e in edges]
        self._always_up = [self.timeline.starts[e].size == 1 and self.timeline.starts[e][0] <= 0
                           and np.isinf(self.timeline.ends[e][0]) for e in range(len(edges))]
        #: samples each sender keeps: enough for the longest delay, and never more than
        #: the run has steps (a message delayed past the end never arrives): memory is
        #: bounded by the run whatever delay the configuration declares
        self.ring = min(int(math.ceil(config.max_delay / dt)), n_steps) + 3
        E = len(edges)
        self._pend = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                      np.zeros(0, np.int64))
        resets_g, resets_e, resets_x = [], [], []
        forget = sched is not None and sched.on_down == "forget"
        for e in range(E if forget else 0):
            d = self.timeline.down_times(e)
            if d.size:
                resets_x.append(d)
                resets_e.append(np.full(d.size, e, dtype=np.int64))
                resets_g.append(first_evaluation(d, None, rk4))
        if resets_x:
            g, ed, x = (np.concatenate(resets_g), np.concatenate(resets_e),
                        np.concatenate(resets_x))
            order = np.argsort(g, kind="stable")
            self._resets = (g[order], ed[order], x[order])
        else:
            self._resets = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        self._next = 0

    def chunk(self, k0: int, count: int) -> Chunk:
        """The :class:`Chunk` of send steps ``k0 .. k0 + count - 1`` (chunks in order)."""
        if k0 != self._next:
            raise ValueError(f"network chunks must come in order: expected step {self._next}, "
                             f"got {k0}")
        self._next = k0 + count
        E, S = len(self.edges), self.stages
        ks = np.arange(k0, k0 + count, dtype=np.int64)
        kf = ks.astype(float)
        delay = np.empty((count, E))
        lost = np.zeros((count, E), dtype=bool)
        end = np.full((count, E), np.inf)
        t = kf * self.dt
        for e, stream in enumerate(self.streams):
            d_s, lost[:, e] = stream.block(t)
            delay[:, e] = d_s
            if not self._always_up[e]:
                end[:, e] = self.timeline.interval_end(e, kf)
        delay /= self.dt                                     # [steps]
        x = kf[:, None] + delay                              # arrival [steps]
        down = np.isnan(end)
        flight = x < end - TOL
        status = np.where(down, 0, np.where(lost, 2, np.where(flight, 1, 3))).astype(np.int8)
        cols, rows = np.nonzero((status == 1).T)
        nk, nx = ks[rows], x[rows, cols]
        ng = first_evaluation(nx, nk, self.rk4)
        g0, g1 = k0 * S, (k0 + count) * S
        # events of this chunk's evaluations and those still pending, sorted by
        # (evaluation, time); the pending ones stay sorted for the next chunk
        pe, pk, px, pg = self._pend
        ee = np.concatenate([pe, cols.astype(np.int64)])
        ek, ex, eg = np.concatenate([pk, nk]), np.concatenate([px, nx]), np.concatenate([pg, ng])
        rg, re_, rx = self._resets
        lo, hi = np.searchsorted(rg, g0), np.searchsorted(rg, g1)
        if hi > lo:   # resets first: among events of one evaluation at one time they come first
            ee = np.concatenate([re_[lo:hi], ee])
            ek = np.concatenate([np.full(hi - lo, -1, dtype=np.int64), ek])
            ex, eg = np.concatenate([rx[lo:hi], ex]), np.concatenate([rg[lo:hi], eg])
        by_time = np.argsort(ex, kind="stable")
        order = by_time[np.argsort(eg[by_time], kind="stable")]
        eg, ee, ek, ex = eg[order], ee[order], ek[order], ex[order]
        split = int(np.searchsorted(eg, g1))
        self._pend = (ee[split:], ek[split:], ex[split:], eg[split:])
        eg, ee, ek, ex = eg[:split], ee[:split], ek[:split], ex[:split]
        ed = np.where(ek >= 0, ex - ek, 0.0)
        ptr = np.searchsorted(eg, np.arange(g0, g1 + 1), side="left").astype(np.int64)
        return Chunk(k0=k0, count=count, status=status, delay=delay, ev_ptr=ptr,
                     ev_edge=ee, ev_send=ek, ev_delay=ed)
