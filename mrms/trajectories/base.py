"""The :class:`Trajectory` base: a leader path in joint coordinates.

A trajectory gives the leader's desired joint coordinates ``s(t)`` with
``m = dof`` entries (one angle [rad] or displacement [m] per joint, i.e. the
arm's ``nv`` coordinates; :mod:`mrms.robots` converts them to Pinocchio
configurations) and their analytic first and second time derivatives.

Concrete trajectories are frozen dataclasses whose ``__init__`` fields are
plain numbers and arrays, so :meth:`Trajectory.to_dict` can write them to
TOML or JSON and :func:`trajectory_from_dict` can rebuild them.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from mrms.errors import ConfigError
from mrms.trajectories._validation import FloatArray

__all__ = ["Trajectory", "trajectory_from_dict"]

_T = TypeVar("_T", bound="Trajectory")

# kind -> class; filled by Trajectory.__init_subclass__. Importing any module
# of this package runs mrms/trajectories/__init__.py first, which imports every
# concrete kind, so the registry is complete whenever this module is usable.
_KINDS: dict[str, type[Trajectory]] = {}


class Trajectory(abc.ABC):
    """Desired leader trajectory ``s(t)`` in joint coordinates.

    Subclasses set the class attribute ``kind`` (the ``"kind"`` key of
    :meth:`to_dict`), are frozen dataclasses, and implement
    :meth:`evaluate_into` and :meth:`sample`.

    Attributes:
        kind: Name of the trajectory family, e.g. ``"sinusoid"``.
        dof: Number of joint coordinates ``m``.
    """

    kind: ClassVar[str]
    dof: int

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("kind")
        if kind is None:
            return
        if kind in _KINDS and _KINDS[kind].__qualname__ != cls.__qualname__:
            raise TypeError(f"trajectory kind {kind!r} is already used by "
                            f"{_KINDS[kind].__qualname__}")
        _KINDS[kind] = cls

    def evaluate(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at time ``t`` [s].

        Args:
            t: Time [s]; any finite number.

        Returns:
            ``(s, s_dot, s_ddot)``, each a new array of shape ``(dof,)``.

        Raises:
            ConfigError: If ``t`` is not finite.
        """
        pos = np.empty(self.dof)
        vel = np.empty(self.dof)
        acc = np.empty(self.dof)
        self.evaluate_into(t, pos, vel, acc)
        return pos, vel, acc

    @abc.abstractmethod
    def evaluate_into(self, t: float, pos: FloatArray, vel: FloatArray,
                      acc: FloatArray) -> None:
        """Write ``s(t)``, ``s_dot(t)``, ``s_ddot(t)`` into the given buffers.

        Allocates no arrays; this is what the simulator calls every step.

        Args:
            t: Time [s]; any finite number.
            pos: Output, float64 of shape ``(dof,)``.
            vel: Output, float64 of shape ``(dof,)``.
            acc: Output, float64 of shape ``(dof,)``.

        Raises:
            ConfigError: If ``t`` is not finite.
            DimensionError: If a buffer does not have shape ``(dof,)``.
        """

    @abc.abstractmethod
    def sample(self, ts: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Vectorized evaluation at many times.

        Args:
            ts: Times [s], shape ``(T,)``, finite.

        Returns:
            ``(s, s_dot, s_ddot)``, each of shape ``(T, dof)``.

        Raises:
            ConfigError: If a time is not finite.
            DimensionError: If ``ts`` is not one-dimensional.
        """

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (floats, ints and nested lists) for TOML or JSON.

        Returns:
            ``{"kind": self.kind, <constructor argument>: <value>, ...}``;
            :func:`trajectory_from_dict` inverts it.
        """
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            if f.init:
                out[f.name] = _plain(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls: type[_T], d: Mapping[str, Any]) -> _T:
        """Rebuild a trajectory of this class from :meth:`to_dict` output.

        Args:
            d: Mapping of constructor arguments; a ``"kind"`` key, if present,
                must equal ``cls.kind``.

        Returns:
            The trajectory.

        Raises:
            ConfigError: On a wrong kind, an unknown key or a missing key.
        """
        if not isinstance(d, Mapping):
            raise ConfigError(f"{cls.__name__}.from_dict: expected a mapping (table); "
                              f"got {type(d).__name__}")
        kwargs = dict(d)
        kind = kwargs.pop("kind", cls.kind)
        if kind != cls.kind:
            raise ConfigError(f"{cls.__name__}.from_dict: 'kind' must be {cls.kind!r}; "
                              f"got {kind!r}")
        params = [f for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
        names = [f.name for f in params]
        for key in kwargs:
            if key not in names:
                raise ConfigError(f"trajectory kind {cls.kind!r}: unknown key {key!r}; "
                                  f"valid keys: {', '.join(['kind', *names])}")
        for f in params:
            required = (f.default is dataclasses.MISSING
                        and f.default_factory is dataclasses.MISSING)
            if required and f.name not in kwargs:
                raise ConfigError(f"trajectory kind {cls.kind!r}: missing key {f.name!r}")
        return cls(**kwargs)


def trajectory_from_dict(d: Mapping[str, Any]) -> Trajectory:
    """Rebuild any trajectory from :meth:`Trajectory.to_dict` output.

    Args:
        d: Mapping with a ``"kind"`` key naming the family and the
            constructor arguments of that family.

    Returns:
        The trajectory.

    Raises:
        ConfigError: If ``"kind"`` is missing or unknown (the message lists
            the kinds), or a key is unknown or missing (the message names it).
    """
    kinds = ", ".join(sorted(_KINDS))
    if not isinstance(d, Mapping):
        raise ConfigError(f"trajectory: expected a mapping (table) with a 'kind' key; "
                          f"got {type(d).__name__}")
    if "kind" not in d:
        raise ConfigError(f"trajectory: missing key 'kind'; valid kinds: {kinds}")
    kind = d["kind"]
    if not isinstance(kind, str) or kind not in _KINDS:
        raise ConfigError(f"trajectory: unknown kind {kind!r}; valid kinds: {kinds}")
    return _KINDS[kind].from_dict(d)


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value

