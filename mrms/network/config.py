"""The network layer's configuration: the ``[network]`` table as frozen dataclasses.

::

    [network]
    delay = 0.05                  # [s] on every edge; or a table with a kind
    loss = 0.1                    # Bernoulli probability; or a table with a kind
    seed = 0                      # of every random process of the network
    trigger = {threshold = 0.01}  # event-triggered sending (followers)

    [network.schedule]            # which links are up when
    graphs = [[[0, 1], [1, 2]], [[0, 2]]]
    dwell = 0.5                   # [s] per graph
    order = "cyclic"              # or "random" (seeded)
    failures = [{edge = [0, 1], at = 2.0, until = 3.0}]

    [[network.edges]]             # one edge's own channel
    edge = [0, 1]
    delay = {kind = "uniform", min = 0.01, max = 0.03}

Every class checks its fields at construction and names the key path
(``network.schedule.dwell must be ...``); :meth:`NetworkConfig.from_dict` reads
the table (numbers as shorthands: a delay in seconds, a Bernoulli loss
probability) and :meth:`NetworkConfig.to_dict` writes it back. What the layer
does with it is in ``docs/network.md``; the checks that need the team (edges
that exist, a leader that can be reached) are in :mod:`mrms.network.graphs`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.network.models import (
    Delay,
    Loss,
    NoLoss,
    delay_from_value,
    loss_from_value,
)

__all__ = ["ON_DOWN", "ORDERS", "EdgeChannel", "Failure", "NetworkConfig", "Schedule", "Trigger"]

#: How a schedule walks through its graphs.
ORDERS: tuple[str, ...] = ("cyclic", "random")
#: What a receiver does with what it holds when its link goes down.
ON_DOWN: tuple[str, ...] = ("hold", "forget")

EdgePair = tuple[int, int]


def _edge(value: Any, key: str) -> EdgePair:
    if (isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2
            or not all(isinstance(x, int) and not isinstance(x, bool) for x in value)):
        raise ConfigError(f"{key} must be an edge [sender, receiver] of node numbers "
                          f"(0 = the leader), got {value!r}")
    j, i = int(value[0]), int(value[1])
    if j < 0 or i < 1 or i == j:
        raise ConfigError(f"{key} must be an edge [sender, receiver] with sender >= 0, "
                          f"receiver >= 1 (a follower) and sender != receiver, got {[j, i]}")
    return (j, i)


@dataclass(frozen=True)
class Trigger:
    """Event-triggered sending: a sender broadcasts only when it has drifted enough.

    At every step a follower (and the leader if ``leader``) sends its state
    ``x = [q, q̇]`` when ``‖x ⊖ x_sent‖ >= threshold + relative ‖x_sent‖``, where
    ``x_sent`` is the last state it sent and the norm is the Euclidean norm over
    ``[q ⊖ q_sent, q̇ − q̇_sent]`` (joint coordinates [rad or m], velocities
    [rad/s or m/s]). Its first step always sends. ``threshold = relative = 0``
    sends at every step (continuous communication).

    Attributes:
        threshold: Absolute part of the threshold (>= 0).
        relative: Relative part, times the norm of the last sent ``[s, q̇]`` (>= 0).
        leader: Also trigger the leader's broadcasts (default: it sends every step).
    """

    threshold: float = 0.0
    relative: float = 0.0
    leader: bool = False

    def __post_init__(self) -> None:
        k = "network.trigger"
        object.__setattr__(self, "threshold", _v.real(self.threshold, _v.key(k, "threshold"), 0))
        object.__setattr__(self, "relative", _v.real(self.relative, _v.key(k, "relative"), 0))
        object.__setattr__(self, "leader", _v.boolean(self.leader, _v.key(k, "leader")))

    def to_dict(self) -> dict[str, Any]:
        """The TOML table."""
        return {"threshold": self.threshold, "relative": self.relative, "leader": self.leader}


@dataclass(frozen=True)
class Failure:
    """A link that fails at ``at`` [s] and recovers at ``until`` [s] (never if None).

    While it is down nothing crosses it (a message in flight when it goes down is
    lost); what its receiver does meanwhile is :attr:`Schedule.on_down`.
    """

    edge: EdgePair
    at: float
    until: float | None = None

    def __post_init__(self) -> None:
        k = "network.schedule.failures"
        object.__setattr__(self, "edge", _edge(self.edge, _v.key(k, "edge")))
        at = _v.real(self.at, _v.key(k, "at"), 0, unit="s")
        object.__setattr__(self, "at", at)
        if self.until is not None:
            until = _v.real(self.until, _v.key(k, "until"), unit="s")
            if until <= at:
                raise ConfigError(f"{_v.key(k, 'until')} ({until}) must be later than "
                                  f"{_v.key(k, 'at')} ({at})")
            object.__setattr__(self, "until", until)

    def to_dict(self) -> dict[str, Any]:
        """The TOML table (``until`` left out when the link never recovers)."""
        out: dict[str, Any] = {"edge": list(self.edge), "at": self.at}
        if self.until is not None:
            out["until"] = self.until
        return out


@dataclass(frozen=True)
class Schedule:
    """Which of the team's links are up when: switching graphs and link failures.

    Attributes:
        graphs: Each graph is a list of edges ``[sender, receiver]`` of the team's
            topology that are up while the graph is active (weights: the
            topology's). Empty: every link of the topology is up (only
            ``failures`` act).
        dwell: How long each graph stays active [s] (required with ``graphs``).
        order: ``"cyclic"`` (graph 0, 1, ..., K−1, 0, ...) or ``"random"`` (each
            dwell interval picks a graph uniformly at random, seeded by
            ``network.seed``).
        window: Length [s] of the windows over which joint connectivity (the
            union graph having a spanning tree rooted at the leader) is checked;
            default ``len(graphs) * dwell``.
        failures: Links that fail (and recover) at given times.
        on_down: What a receiver does with what it holds when its link goes down:
            ``"hold"`` (default: it keeps using the last message it got, as after a
            loss; the law always uses the newest information a follower has) or
            ``"forget"`` (the edge's terms leave the law until a new message arrives
            after the link is back up: ``a_ij(t) = 0`` while it is down, the model of
            switching-topology consensus).
        allow_disconnected: Run even when some follower is never reachable
            from the leader over the whole run (refused by default).
    """

    graphs: tuple[tuple[EdgePair, ...], ...] = ()
    dwell: float | None = None
    order: str = "cyclic"
    window: float | None = None
    failures: tuple[Failure, ...] = ()
    on_down: str = "hold"
    allow_disconnected: bool = False

    def __post_init__(self) -> None:
        k = "network.schedule"
        graphs = _v.sequence(self.graphs, _v.key(k, "graphs"),
                             "graphs (each a list of edges [sender, receiver])")
        clean: list[tuple[EdgePair, ...]] = []
        for g, graph in enumerate(graphs):
            gk = f"{_v.key(k, 'graphs')}[{g}]"
            graph = _v.sequence(graph, gk, "edges [sender, receiver]")
            edges = tuple(_edge(e, f"{gk}[{n}]") for n, e in enumerate(graph))
            if len(set(edges)) != len(edges):
                raise ConfigError(f"{gk} lists an edge twice: {[list(e) for e in edges]}")
            clean.append(tuple(sorted(edges)))
        object.__setattr__(self, "graphs", tuple(clean))
        if clean:
            if self.dwell is None:
                raise ConfigError(f"{_v.key(k, 'dwell')} is required with graphs: how long "
                                  "each graph stays active [s]")
            object.__setattr__(self, "dwell", _v.real(self.dwell, _v.key(k, "dwell"), 0,
                                                      low_open=True, unit="s"))
        elif self.dwell is not None:
            raise ConfigError(f"{_v.key(k, 'dwell')} needs {_v.key(k, 'graphs')} (the graphs "
                              "to switch between)")
        _v.choice(self.order, _v.key(k, "order"), ORDERS)
        if self.window is not None:
            object.__setattr__(self, "window", _v.real(self.window, _v.key(k, "window"), 0,
                                                       low_open=True, unit="s"))
        fk = _v.key(k, "failures")
        out = [f if isinstance(f, Failure) else _v.from_table(Failure, f, f"{fk}[{n}]")
               for n, f in enumerate(_v.sequence(self.failures, fk, "tables {edge, at, until}"))]
        object.__setattr__(self, "failures", tuple(out))
        _v.choice(self.on_down, _v.key(k, "on_down"), ON_DOWN)
        object.__setattr__(self, "allow_disconnected",
                           _v.boolean(self.allow_disconnected, _v.key(k, "allow_disconnected")))

    @property
    def is_static(self) -> bool:
        """True when every link is up all the time (no graphs, no failures)."""
        return not self.graphs and not self.failures

    @property
    def window_s(self) -> float | None:
        """The connectivity window [s]: ``window``, else one cycle of the graphs (None
        without graphs: the whole run)."""
        if self.window is not None:
            return self.window
        if self.graphs:
            assert self.dwell is not None
            return len(self.graphs) * self.dwell
        return None

    def to_dict(self) -> dict[str, Any]:
        """The TOML table (defaults left out)."""
        out: dict[str, Any] = {}
        if self.graphs:
            out["graphs"] = [[list(e) for e in g] for g in self.graphs]
            out["dwell"] = self.dwell
            out["order"] = self.order
        if self.window is not None:
            out["window"] = self.window
        if self.failures:
            out["failures"] = [f.to_dict() for f in self.failures]
        if self.on_down != "hold":
            out["on_down"] = self.on_down
        if self.allow_disconnected:
            out["allow_disconnected"] = True
        return out


@dataclass(frozen=True)
class EdgeChannel:
    """One edge's own channel, in place of the network's default delay or loss."""

    edge: EdgePair
    delay: Any = None
    loss: Any = None

    def __post_init__(self) -> None:
        k = "network.edges"
        object.__setattr__(self, "edge", _edge(self.edge, _v.key(k, "edge")))
        if self.delay is not None:
            object.__setattr__(self, "delay", delay_from_value(self.delay, _v.key(k, "delay")))
        if self.loss is not None:
            object.__setattr__(self, "loss", loss_from_value(self.loss, _v.key(k, "loss")))
        if self.delay is None and self.loss is None:
            raise ConfigError(f"{_v.key(k, 'edge')} {list(self.edge)}: give its 'delay', "
                              "its 'loss' or both")

    def to_dict(self) -> dict[str, Any]:
        """The TOML table."""
        out: dict[str, Any] = {"edge": list(self.edge)}
        if self.delay is not None:
            out["delay"] = self.delay.to_dict()
        if self.loss is not None:
            out["loss"] = self.loss.to_dict()
        return out


@dataclass(frozen=True)
class NetworkConfig:
    """What every directed edge of the team does to the messages it carries.

    Attributes:
        delay: Default delay of every edge: seconds (constant) or a :class:`Delay`
            / table with a ``kind`` (:mod:`mrms.network.models`).
        loss: Default loss of every edge: a probability (Bernoulli) or a
            :class:`Loss` / table with a ``kind``.
        schedule: Switching graphs and link failures (:class:`Schedule` or table).
        trigger: Event-triggered sending (:class:`Trigger` or table); None: every
            sender sends at every step.
        edges: Per-edge channels (:class:`EdgeChannel` or tables ``{edge, delay,
            loss}``) replacing the defaults on those edges.
        seed: Seed of every random process of the network (per edge and process:
            the same seed gives the same draws whatever else changes).
    """

    delay: Any = 0.0
    loss: Any = field(default_factory=NoLoss)
    schedule: Any = None
    trigger: Any = None
    edges: tuple[EdgeChannel, ...] = ()
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "delay", delay_from_value(self.delay, "network.delay"))
        object.__setattr__(self, "loss", loss_from_value(self.loss, "network.loss"))
        if self.schedule is not None and not isinstance(self.schedule, Schedule):
            object.__setattr__(self, "schedule",
                               _v.from_table(Schedule, self.schedule, "network.schedule"))
        if self.trigger is not None and not isinstance(self.trigger, Trigger):
            object.__setattr__(self, "trigger",
                               _v.from_table(Trigger, self.trigger, "network.trigger"))
        edges = _v.sequence(self.edges, "network.edges", "tables {edge, delay, loss}")
        out = [e if isinstance(e, EdgeChannel)
               else _v.from_table(EdgeChannel, e, f"network.edges[{n}]")
               for n, e in enumerate(edges)]
        seen: dict[EdgePair, int] = {}
        for n, e in enumerate(out):
            if e.edge in seen:
                raise ConfigError(f"network.edges[{n}]: edge {list(e.edge)} is already given in "
                                  f"network.edges[{seen[e.edge]}]")
            seen[e.edge] = n
        object.__setattr__(self, "edges", tuple(out))
        object.__setattr__(self, "seed", _v.integer(self.seed, "network.seed", 0))

    # ------------------------------------------------------------- queries
    def channel(self, edge: EdgePair) -> tuple[Delay, Loss]:
        """The delay and loss models of ``edge`` = (sender, receiver)."""
        for e in self.edges:
            if e.edge == tuple(edge):
                return (e.delay or self.delay, e.loss or self.loss)
        return (self.delay, self.loss)

    @property
    def max_delay(self) -> float:
        """The largest delay any edge can produce [s]."""
        return max([self.delay.bounds[1]] + [e.delay.bounds[1] for e in self.edges
                                             if e.delay is not None])

    @property
    def is_ideal(self) -> bool:
        """True when the network changes nothing: no delay, no loss, no schedule, no
        trigger (the simulator then runs without the layer, bit for bit as before)."""
        delays = [self.delay] + [e.delay for e in self.edges if e.delay is not None]
        losses = [self.loss] + [e.loss for e in self.edges if e.loss is not None]
        return (all(d.is_zero for d in delays) and all(lo.is_none for lo in losses)
                and (self.schedule is None or self.schedule.is_static)
                and self.trigger is None)

    def to_dict(self) -> dict[str, Any]:
        """The ``[network]`` table (round-trips through :meth:`from_dict`)."""
        out: dict[str, Any] = {"delay": self.delay.to_dict(), "loss": self.loss.to_dict(),
                               "seed": self.seed}
        if self.schedule is not None:
            out["schedule"] = self.schedule.to_dict()
        if self.trigger is not None:
            out["trigger"] = self.trigger.to_dict()
        if self.edges:
            out["edges"] = [e.to_dict() for e in self.edges]
        return out

    @classmethod
    def from_dict(cls, data: Any, key: str = "network") -> NetworkConfig:
        """From a ``[network]`` table (unknown keys refused with suggestions)."""
        table = _v.table(data, key)
        if "edges" in table and isinstance(table["edges"], list):
            table["edges"] = tuple(table["edges"])
        return _v.from_table(cls, table, key)

