"""The controller interface shared by every synchronization law.

A controller maps the team's current state (follower configurations and
velocities, the synchronization errors, what the leader broadcasts) to one
torque per follower joint, and, for adaptive laws, to the time derivative
of its adaptive state (network weights). The simulator integrates that
state together with the arms, so a controller is a pure function of
(time, team state, adaptive state) except where a law documents otherwise
(the distributed mode's warm-started Jacobi sweeps).

Shapes (``n`` followers, ``m`` joints per arm, see ``docs/conventions.md``):
``q`` ``(n, nq)``, ``v``/``e_p``/``e_v``/``tau`` ``(n, m)``, leader vectors
``(m,)`` (``(nq,)`` for its configuration).

Fast path: :meth:`Controller.kernel` binds the law once to fixed arrays that
the simulator refills in place and returns a :class:`~mrms.control.kernel.Kernel`
(the written interface between laws and fast loops, :mod:`mrms.control.kernel`).
The default is :class:`~mrms.control.kernel.ComputeKernel` (:meth:`compute` on the
bound arrays); a law may return a faster one (no per-call checks, views or
allocations).
"""

from __future__ import annotations

import dataclasses
import inspect
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.kernel import Kernel
    from mrms.team.team import Team

__all__ = ["Controller", "ReceivedLeader", "RunContext", "TeamState", "controller_class",
           "controller_from_dict", "controller_names"]

FloatArray = NDArray[np.float64]


@dataclass
class TeamState:
    """What a controller sees at one instant (arrays are views; do not keep them).

    Attributes:
        t: Time [s].
        q: Follower configurations, ``(n, nq)``.
        v: Follower velocities, ``(n, m)``.
        s: Follower joint coordinates, ``(n, m)``.
        q_leader: Leader configuration, ``(nq,)``.
        v_leader: Leader velocity, ``(m,)``.
        s_leader: Leader joint coordinates, ``(m,)``.
        a_leader: The leader's true acceleration, ``(m,)`` (only the ``oracle``
            and ``conventional`` laws may use it).
        e_p: Position synchronization errors (11), ``(n, m)``.
        e_v: Velocity synchronization errors (11), ``(n, m)``.
        e: Optional ``[E_p, E_v]`` side by side, ``(n, 2m)``, when the caller
            holds both in one array (``e_p`` and ``e_v`` are then its halves).
        leader_rx: With a network layer (:mod:`mrms.network`): what each follower
            holds of the leader's broadcast (:class:`ReceivedLeader`); a law's own
            use of the leader's state (the neuro law's estimator input and
            feed-forward ``b_i â_l``) then reads it instead of ``q_leader``/``v_leader``.
            None: every follower sees the leader's live state.
    """

    t: float
    q: FloatArray
    v: FloatArray
    s: FloatArray
    q_leader: FloatArray
    v_leader: FloatArray
    s_leader: FloatArray
    a_leader: FloatArray
    e_p: FloatArray
    e_v: FloatArray
    e: FloatArray | None = None
    leader_rx: ReceivedLeader | None = None


@dataclass
class ReceivedLeader:
    """What every follower holds of the leader's broadcast (network layer).

    Attributes:
        q: ``(n, nq)`` the leader configuration follower i last received.
        v: ``(n, m)`` the leader velocity it last received.
        gain: ``(n,)`` the leader gain ``b_i`` where follower i holds a leader
            message, 0 where it holds none (no leader edge, nothing arrived yet, or
            the link is down): the term ``b_i (…)`` of a follower is then left out.
    """

    q: FloatArray
    v: FloatArray
    gain: FloatArray


@dataclass(frozen=True)
class RunContext:
    """What a law may know of the run it is bound for, besides the team.

    The simulator sets :attr:`Controller.run_context` before :meth:`Controller.bind`;
    laws with arm-aware defaults derive their unset settings from it
    (:mod:`mrms.control.tuning`). Every field may be None (not known).

    Attributes:
        trajectory: The leader's desired trajectory.
        dt: Integration step [s].
        duration: Simulated time [s].
        initial_offset: Followers' initial position offset [rad].
        initial_velocity: Followers' initial velocity offset [rad/s].
        initial_seed: Seed of the followers' initial offsets (:mod:`mrms.team.start`).
    """

    trajectory: Any = None
    dt: float | None = None
    duration: float | None = None
    initial_offset: float | None = None
    initial_velocity: float | None = None
    initial_seed: int | None = None


# name -> law; filled by Controller.__init_subclass__. mrms/control/__init__.py imports
# every built-in law, and importing any module of this package runs it first, so the
# registry is complete whenever this module is usable.
_REGISTRY: dict[str, type[Controller]] = {}


class Controller(ABC):
    """Base class of the follower synchronization laws.

    A concrete law sets :attr:`name` (it is then registered: experiments,
    ``--set controller=NAME`` and :func:`controller_from_dict` find it) and,
    usually, :attr:`config_class`: a frozen dataclass of its parameters, validated
    on construction, which :meth:`from_dict` builds from the ``controller`` table.
    A new law is one module plus one import in ``mrms/control/__init__.py``
    (``class Law(Controller, register=False)`` keeps a class out of the registry).
    """

    #: Registry name used by configs and ``--set controller=NAME``.
    name: ClassVar[str] = ""
    #: Frozen dataclass of the law's parameters (None: the constructor's keywords).
    config_class: ClassVar[type[Any] | None] = None
    #: True when :meth:`compute` reads :attr:`TeamState.leader_rx` (what a network layer
    #: delivered of the leader's broadcast). Its :meth:`kernel` need not: whenever a
    #: network layer runs, the Python fast loop (:mod:`mrms.sim._fast`) runs such a law's
    #: :meth:`compute` (a :class:`~mrms.control.kernel.ComputeKernel`) on the
    #: :meth:`initial_state` layout. Laws that read only the errors ``e_p``/``e_v`` (and
    #: the neighbours' τ3 through their solver) keep their kernels under a network.
    reads_received_leader: ClassVar[bool] = False

    def __init_subclass__(cls, register: bool = True, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("name")
        if not name or not register:
            return
        _v.register(_REGISTRY, name, cls, "controller name",
                    lambda a, b: (a.__module__, a.__qualname__) == (b.__module__,
                                                                    b.__qualname__))

    def __init__(self) -> None:
        self.team: Team | None = None
        #: The run this law is bound for (set by the simulator before :meth:`bind`).
        self.run_context: RunContext | None = None
        # (settings, team, run_context) objects the last derivation was made for, and its
        # outcome (see :meth:`_derived_settings`)
        self._derived: tuple[tuple[Any, Any, Any], Any] | None = None

    @classmethod
    def parameters(cls) -> dict[str, Any]:
        """The law's parameters and their defaults (the ``controller`` table's keys)."""
        if cls.config_class is not None:
            return {f.name: (None if f.default is dataclasses.MISSING else f.default)
                    for f in dataclasses.fields(cls.config_class)
                    if f.init and not f.name.startswith("_")}
        return {p.name: (None if p.default is inspect.Parameter.empty else p.default)
                for p in inspect.signature(cls).parameters.values()
                if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}

    @classmethod
    def from_dict(cls, params: Mapping[str, Any], *, key: str = "controller") -> Controller:
        """The law from its table's parameters (``name`` left out), validated.

        Raises:
            ConfigError: An unknown key (with the closest valid one) or a bad value,
                named by its key path (``controller.kp``).
        """
        if cls.config_class is not None:
            return cls(_v.from_table(cls.config_class, params, key,  # type: ignore[call-arg]
                                     where=f"for {cls.name!r}"))
        _v.known_keys(params, key, cls.parameters(), where=f"for {cls.name!r}")
        with _v.at(key):
            return cls(**{k: (tuple(v) if isinstance(v, list) else v)
                          for k, v in params.items()})

    def bind(self, team: Team) -> None:
        """Attach to a team: check dimensions and allocate workspaces."""
        self.team = team

    def _derived_settings(self, settings: Any, team: Team) -> Any:
        """``tuning.resolve_config(settings, team, self.run_context)``, once per run.

        The simulator binds a law when it is built and again at every ``run()`` (fresh
        workspaces); the derivation depends only on the settings, the team and the run
        context, all three frozen, so a re-bind with the *same three objects* reuses
        the outcome instead of deriving it again (about 0.2 s for ``panda9``, more than
        its whole 2 s Euler loop; issue 20). A different object, even an equal one,
        derives afresh.
        """
        from mrms.control.tuning import resolve_config

        key = (settings, team, self.run_context)
        cached = self._derived
        if cached is None or any(a is not b for a, b in zip(cached[0], key, strict=True)):
            cached = self._derived = (key, resolve_config(settings, team, self.run_context))
        return cached[1]

    def initial_state(self) -> dict[str, FloatArray]:
        """Initial adaptive state (arrays integrated with the arms); empty by default."""
        return {}

    @abstractmethod
    def compute(
        self,
        state: TeamState,
        adaptive: dict[str, FloatArray],
        tau: FloatArray,
        d_adaptive: dict[str, FloatArray],
    ) -> None:
        """Write follower torques [N·m] into ``tau`` (n, m) and state derivatives.

        Args:
            state: The team's state at this instant.
            adaptive: Current adaptive state (same keys as :meth:`initial_state`).
            tau: Output, ``(n, m)``.
            d_adaptive: Output time derivatives, same keys and shapes as ``adaptive``.
        """

    def kernel(
        self,
        state: TeamState,
        adaptive: dict[str, FloatArray],
        tau: FloatArray,
        d_adaptive: dict[str, FloatArray],
        *,
        threads: int = 1,
        acceleration: FloatArray | None = None,
    ) -> Kernel | None:
        """:meth:`compute` bound to these arrays, as a :class:`~mrms.control.kernel.Kernel`.

        ``kernel.evaluate(t)`` has the effect of ``compute(state, adaptive, tau,
        d_adaptive)`` for the *current contents* of the arrays given here (the
        caller refills ``state``'s arrays and ``adaptive`` in place before each
        call; ``state.t`` may be stale, use ``t``). ``threads`` is the number of
        OpenMP threads batched Pinocchio calls may use. The default is a
        :class:`~mrms.control.kernel.ComputeKernel`.

        ``acceleration``: an ``(n, m)`` array; a law whose torque is one nominal
        RNEA, ``τ_i = RNEA0(q_i, q̇_i, a_i)``, may then write the commanded
        accelerations ``a_i`` there and leave ``tau`` to the caller (who batches
        that RNEA with others); ``state.a_leader`` is not available to it then.
        A law that cannot returns None for such a request (the default).
        """
        if acceleration is not None:
            return None
        from mrms.control.kernel import ComputeKernel

        return ComputeKernel(self, state, adaptive, tau, d_adaptive)

    def kernel_state(self, adaptive: dict[str, FloatArray]) -> dict[str, FloatArray]:
        """The adaptive state in the layout :meth:`kernel` integrates (default: as is).

        A law may hold fewer numbers than :meth:`initial_state` (e.g. only the
        non-zero blocks of block-diagonal weights); :meth:`kernel` is then given
        arrays of these shapes, and :meth:`project` and
        :meth:`leader_acceleration_estimate` must accept them, with the same
        Frobenius norms.
        """
        return adaptive

    def project(self, adaptive: dict[str, FloatArray]) -> None:  # noqa: B027 - optional hook
        """Bring the adaptive state back into its admissible set after a step (default: none)."""

    def leader_acceleration_estimate(
        self, state: TeamState, adaptive: dict[str, FloatArray]
    ) -> FloatArray:
        """The law's estimate of the leader's acceleration, ``(m,)`` (NaN if none)."""
        return np.full(state.v_leader.shape, np.nan)

    def derives_settings(self) -> bool:
        """True when binding derives settings from the team and trajectory
        (:func:`mrms.control.tuning.resolve_config`), which holds memory of its own while
        it runs (:func:`mrms.sim.simulator.setup_bytes`); False by default."""
        return False

    def friction_cancelled(self) -> float:
        """The fraction of the plants' joint-friction torque the law cancels exactly (0: none,
        the default; the oracle, which computes with the true plant: 1). The step check of
        :mod:`mrms.sim._stiffness` scales the followers' friction damping by ``|1 - it|``."""
        return 0.0

    def describe(self) -> dict[str, Any]:
        """Parameters for the result metadata."""
        return {"name": self.name}

    def to_config(self) -> dict[str, Any]:
        """The ``controller`` table of an experiment file that builds this controller again.

        Recorded as ``metadata["controller_config"]`` (``mrms config show DIR``).
        The default is :meth:`describe`, whose keys are the constructor's.
        """
        return self.describe()

def controller_names() -> tuple[str, ...]:
    """Names of every registered law (``controller.name``), sorted.

    >>> controller_names()
    ('conventional', 'neuro', 'oracle', 'pd')
    """
    return tuple(sorted(_REGISTRY))


def controller_class(name: Any, *, key: str = "controller.name") -> type[Controller]:
    """The registered law called ``name``.

    Raises:
        ConfigError: Unknown name; the message lists every law and suggests the closest.
    """
    return _REGISTRY[_v.choice(name, key, controller_names())]


def controller_from_dict(spec: Mapping[str, Any], *, key: str = "controller") -> Controller:
    """A law from its table ``{"name": NAME, ...parameters}`` (see :meth:`Controller.from_dict`).

    >>> law = controller_from_dict({"name": "pd", "kp": 3.0})
    >>> law.name, law.config.kp, law.config.kv     # kv None: derived when bound
    ('pd', 3.0, None)
    >>> controller_from_dict({"name": "pd", "kpp": 3.0})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mrms.errors.ConfigError: controller: unknown key 'kpp' (did you mean 'kp'?) for 'pd'; ...
    """
    spec = _v.table(spec, key)
    if "name" not in spec:
        raise ConfigError(f"{key}: missing key 'name'; laws: {list(controller_names())}")
    cls = controller_class(spec.pop("name"), key=_v.join(key, "name"))
    return cls.from_dict(spec, key=key)
