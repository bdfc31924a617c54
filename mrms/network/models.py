"""Per-edge channel models: how long a message takes and whether it arrives.

Two small families, each a frozen dataclass validated at construction and
registered by its ``kind`` (the TOML ``kind`` key):

========================  ====================================================
delay ``kind``            delay of a message sent at time t [s]
========================  ====================================================
``constant``              ``value``
``sinusoid``              ``mean + amplitude sin(2π frequency t + phase)``
``uniform``               drawn per message, uniform in ``[min, max]``
========================  ====================================================

========================  ====================================================
loss ``kind``             which messages are lost
========================  ====================================================
``none``                  none
``bernoulli``             each message independently with probability ``p``
``gilbert-elliott``       a two-state Markov chain per edge (good/bad), one
                          transition per send instant (probabilities
                          ``p_good_bad``, ``p_bad_good``); a message is lost with
                          probability ``loss_good`` or ``loss_bad`` in the state
                          the chain is in (bursty losses)
========================  ====================================================

A model only turns uniform draws into delays or loss flags (:meth:`Delay.sample`,
:meth:`Loss.realize`); the draws themselves come from one random stream per edge
and process (:mod:`mrms.network.processes`), so a run is reproducible per seed.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError

__all__ = [
    "BernoulliLoss",
    "ConstantDelay",
    "Delay",
    "GilbertElliottLoss",
    "Loss",
    "NoLoss",
    "SinusoidDelay",
    "UniformDelay",
    "delay_from_value",
    "delay_kinds",
    "loss_from_value",
    "loss_kinds",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_DELAYS: dict[str, type[Delay]] = {}
_LOSSES: dict[str, type[Loss]] = {}


class _Model(ABC):
    """A channel model of one family (:class:`Delay`, :class:`Loss`): a concrete class
    registers its ``kind`` in the family's registry (``class X(Delay, register=False)``
    keeps it out) and writes itself back as its TOML table."""

    kind: ClassVar[str] = ""
    _registry: ClassVar[dict[str, Any]]
    _family: ClassVar[str]

    def __init_subclass__(cls, register: bool = True, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if register and cls.kind:
            _v.register(cls._registry, cls.kind, cls, f"{cls._family} kind",
                        lambda a, b: a.__qualname__ == b.__qualname__)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": ..., parameters}`` (the TOML table)."""
        model: Any = self  # every concrete model is a frozen dataclass
        return {"kind": self.kind, **asdict(model)}


class Delay(_Model):
    """A delay model (subclasses register their ``kind``)."""

    _registry = _DELAYS
    _family = "delay"

    @property
    @abstractmethod
    def bounds(self) -> tuple[float, float]:
        """(smallest, largest) delay [s] the model can produce."""

    #: True when :meth:`sample` reads its uniform draws.
    random: ClassVar[bool] = False

    @abstractmethod
    def sample(self, t: FloatArray, u: FloatArray) -> FloatArray:
        """Delays [s] of messages sent at times ``t`` [s] given uniform draws ``u`` in [0, 1)."""

    @property
    def is_zero(self) -> bool:
        """True when every message arrives at once."""
        return self.bounds[1] == 0.0


@dataclass(frozen=True)
class ConstantDelay(Delay):
    """The same delay ``value`` [s] for every message."""

    kind: ClassVar[str] = "constant"
    value: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _v.real(self.value, _v.key("network.delay", "value"),
                                                  0, unit="s"))

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.value, self.value)

    def sample(self, t: FloatArray, u: FloatArray) -> FloatArray:
        return np.full(t.shape, self.value)


@dataclass(frozen=True)
class SinusoidDelay(Delay):
    """``mean + amplitude sin(2π frequency t + phase)`` [s] for a message sent at t."""

    kind: ClassVar[str] = "sinusoid"
    mean: float = 0.0
    amplitude: float = 0.0
    frequency: float = 1.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        k = "network.delay"
        mean = _v.real(self.mean, _v.key(k, "mean"), 0, unit="s")
        amp = _v.real(self.amplitude, _v.key(k, "amplitude"), 0, unit="s")
        if amp > mean:
            raise ConfigError(f"{_v.key(k, 'amplitude')} ({amp}) must not exceed "
                              f"{_v.key(k, 'mean')} ({mean}): a delay cannot be negative")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "frequency", _v.real(self.frequency, _v.key(k, "frequency"),
                                                      0, low_open=True, unit="Hz"))
        object.__setattr__(self, "phase", _v.real(self.phase, _v.key(k, "phase"), unit="rad"))

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.mean - self.amplitude, self.mean + self.amplitude)

    def sample(self, t: FloatArray, u: FloatArray) -> FloatArray:
        out = np.sin(2.0 * math.pi * self.frequency * t + self.phase)
        out *= self.amplitude
        out += self.mean
        return np.maximum(out, 0.0, out=out)


@dataclass(frozen=True)
class UniformDelay(Delay):
    """A delay drawn for every message, uniform in ``[min, max]`` [s] (messages may overtake)."""

    kind: ClassVar[str] = "uniform"
    random: ClassVar[bool] = True
    min: float = 0.0
    max: float = 0.0

    def __post_init__(self) -> None:
        k = "network.delay"
        lo = _v.real(self.min, _v.key(k, "min"), 0, unit="s")
        hi = _v.real(self.max, _v.key(k, "max"), 0, unit="s")
        if hi < lo:
            raise ConfigError(f"{_v.key(k, 'max')} ({hi}) must be >= {_v.key(k, 'min')} ({lo})")
        object.__setattr__(self, "min", lo)
        object.__setattr__(self, "max", hi)

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.min, self.max)

    def sample(self, t: FloatArray, u: FloatArray) -> FloatArray:
        return self.min + (self.max - self.min) * u


class Loss(_Model):
    """A loss model (subclasses register their ``kind``)."""

    _registry = _LOSSES
    _family = "loss"

    @property
    def is_none(self) -> bool:
        """True when no message is ever lost."""
        return False

    @property
    @abstractmethod
    def rate(self) -> float:
        """The long-run fraction of messages lost."""

    def initial_state(self) -> int:
        """State of the channel before the first message (0 = good)."""
        return 0

    @abstractmethod
    def realize(self, u_state: FloatArray, u_loss: FloatArray, state: int
                ) -> tuple[BoolArray, int]:
        """Loss flags of consecutive messages and the channel state after the last one.

        Args:
            u_state: Uniform draws of the channel's transitions, one per message.
            u_loss: Uniform draws of the losses, one per message.
            state: The channel state before the first of these messages.
        """


@dataclass(frozen=True)
class NoLoss(Loss):
    """Every message arrives."""

    kind: ClassVar[str] = "none"

    @property
    def is_none(self) -> bool:
        return True

    @property
    def rate(self) -> float:
        return 0.0

    def realize(self, u_state: FloatArray, u_loss: FloatArray, state: int
                ) -> tuple[BoolArray, int]:
        return np.zeros(u_loss.shape, dtype=bool), state


@dataclass(frozen=True)
class BernoulliLoss(Loss):
    """Each message is lost independently with probability ``p``."""

    kind: ClassVar[str] = "bernoulli"
    p: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "p", _v.real(self.p, _v.key("network.loss", "p"), 0, 1))

    @property
    def is_none(self) -> bool:
        return self.p == 0.0

    @property
    def rate(self) -> float:
        return self.p

    def realize(self, u_state: FloatArray, u_loss: FloatArray, state: int
                ) -> tuple[BoolArray, int]:
        return u_loss < self.p, state


@dataclass(frozen=True)
class GilbertElliottLoss(Loss):
    """Bursty losses: a good/bad Markov chain per edge, one transition per send instant.

    In the good state a message is lost with probability ``loss_good``, in the bad
    state with ``loss_bad``. The chain starts good; it moves good → bad with
    probability ``p_good_bad`` and bad → good with ``p_bad_good`` before each
    message, so bad bursts last ``1 / p_bad_good`` send instants on average and the
    long-run loss rate is ``(p_bad_good loss_good + p_good_bad loss_bad) /
    (p_good_bad + p_bad_good)``.
    """

    kind: ClassVar[str] = "gilbert-elliott"
    p_good_bad: float = 0.0
    p_bad_good: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        k = "network.loss"
        for name in ("p_good_bad", "loss_good", "loss_bad"):
            object.__setattr__(self, name, _v.real(getattr(self, name), _v.key(k, name), 0, 1))
        object.__setattr__(self, "p_bad_good", _v.real(self.p_bad_good, _v.key(k, "p_bad_good"),
                                                       0, 1, low_open=True))

    @property
    def is_none(self) -> bool:
        return self.loss_good == 0.0 and (self.p_good_bad == 0.0 or self.loss_bad == 0.0)

    @property
    def rate(self) -> float:
        pgb, pbg = self.p_good_bad, self.p_bad_good
        return (pbg * self.loss_good + pgb * self.loss_bad) / (pgb + pbg)

    def realize(self, u_state: FloatArray, u_loss: FloatArray, state: int
                ) -> tuple[BoolArray, int]:
        # One transition per message: from good the chain goes bad when u < p_good_bad,
        # from bad it stays bad when u >= p_bad_good. Where both rules give the same
        # state (u between the two probabilities) the draw sets the state whatever it
        # was; below both it toggles the state, above both it keeps it. So the state is
        # the last set value XOR the parity of the toggles since -- vectorized, exactly
        # the sequential chain.
        pgb, pbg = self.p_good_bad, self.p_bad_good
        if u_state.size == 0:
            return np.zeros(0, dtype=bool), state
        from_good = u_state < pgb
        from_bad = u_state >= pbg
        sets = from_good == from_bad
        toggles = from_good & ~from_bad
        k = np.arange(u_state.size)
        last = np.maximum.accumulate(np.where(sets, k, -1))
        parity = np.cumsum(toggles)
        base = np.where(last >= 0, from_good[np.maximum(last, 0)], bool(state))
        since: NDArray[np.int64] = parity - np.where(last >= 0, parity[np.maximum(last, 0)], 0)
        bad = base ^ (since % 2 == 1)
        return u_loss < np.where(bad, self.loss_bad, self.loss_good), int(bad[-1])


def delay_kinds() -> tuple[str, ...]:
    """The registered delay kinds."""
    return tuple(_DELAYS)


def loss_kinds() -> tuple[str, ...]:
    """The registered loss kinds."""
    return tuple(_LOSSES)


def _from_table(registry: dict[str, Any], value: Any, key: str, what: str,
                default: str) -> Any:
    table = _v.table(value, key)
    kind = _v.choice(table.pop("kind", default), _v.join(key, "kind"), tuple(registry))
    cls = registry[kind]
    return _v.from_table(cls, table, key, where=f"for {what} kind {kind!r}")


def delay_from_value(value: Any, key: str = "network.delay") -> Delay:
    """A :class:`Delay` from a number [s] (constant), a table with a ``kind`` (default
    ``"constant"``) or a Delay."""
    out: Delay = _from_value(value, key, Delay, ConstantDelay, _DELAYS, "delay", "constant",
                             "a delay in seconds")
    return out


def loss_from_value(value: Any, key: str = "network.loss") -> Loss:
    """A :class:`Loss` from a probability (Bernoulli), a table with a ``kind`` (default
    ``"bernoulli"``) or a Loss."""
    out: Loss = _from_value(value, key, Loss, BernoulliLoss, _LOSSES, "loss", "bernoulli",
                            "a loss probability")
    return out


def _from_value(value: Any, key: str, base: type, plain: Callable[[float], Any],
                registry: dict[str, Any], what: str, default: str, number: str) -> Any:
    """``value`` itself (a ``base``), ``plain(value)`` for a number, or a table."""
    if isinstance(value, base):
        return value
    if _v.is_real(value):
        with _v.scope(key):
            return plain(value)
    if not isinstance(value, dict):
        raise ConfigError(f"{key} must be {number} or a table with a 'kind' "
                          f"({list(registry)}), got {value!r}")
    return _from_table(registry, value, key, what, default)

