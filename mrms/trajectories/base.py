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
import inspect
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.trajectories._validation import FloatArray

__all__ = [
    "Trajectory",
    "TrajectoryKind",
    "check_trajectory_dict",
    "register_kind",
    "trajectory_from_dict",
    "trajectory_kinds",
]

_T = TypeVar("_T", bound="Trajectory")


@dataclasses.dataclass(frozen=True)
class TrajectoryKind:
    """One ``kind`` of an experiment's ``trajectory`` table (see :func:`register_kind`).

    Attributes:
        name: The ``kind`` value.
        keys: The table's other keys (constructor arguments), in order.
        required: The keys that must be given.
        build: ``build(params, arm)`` makes the trajectory from the table without
            ``kind`` (``arm``: the leader's :class:`~mrms.robots.Arm`, or None).
        needs_arm: ``build`` needs the arm (home pose, limits).
        check: For kinds that need the arm: ``check(params)`` validates what can
            be validated without it (None: nothing).
        description: One line for messages and listings.
    """

    name: str
    keys: tuple[str, ...]
    required: tuple[str, ...]
    build: Callable[[dict[str, Any], Any], Trajectory]
    needs_arm: bool = False
    check: Callable[[dict[str, Any]], None] | None = None
    description: str = ""


# kind -> how to build it; filled by Trajectory.__init_subclass__ (one entry per
# concrete class) and by register_kind (recipes such as "paper" and "around-home").
# Importing any module of this package runs mrms/trajectories/__init__.py first, which
# imports every module that registers a kind, so the registry is complete whenever this
# module is usable.
_KINDS: dict[str, TrajectoryKind] = {}


def register_kind(kind: TrajectoryKind) -> None:
    """Add a trajectory kind (a recipe on top of the classes, e.g. ``"paper"``).

    Raises:
        TypeError: ``kind.name`` is taken by another class or recipe.
    """
    _v.register(_KINDS, kind.name, kind, "trajectory kind",
                lambda a, b: a.description == b.description)


def trajectory_kinds() -> dict[str, TrajectoryKind]:
    """Every registered kind, sorted by name.

    >>> list(trajectory_kinds())
    ['around-home', 'multisine', 'paper', 'sinusoid', 'viapoints']
    """
    return {k: _KINDS[k] for k in sorted(_KINDS)}


def _class_kind(cls: type[Trajectory]) -> TrajectoryKind:
    params = [p for p in inspect.signature(cls.__init__).parameters.values()
              if p.name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    return TrajectoryKind(
        name=cls.kind, keys=tuple(p.name for p in params),
        required=tuple(p.name for p in params if p.default is inspect.Parameter.empty),
        build=lambda params, arm: cls(**params),
        description=f"{cls.__module__}.{cls.__qualname__}",
    )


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

    def __init_subclass__(cls, register: bool = True, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if register and cls.__dict__.get("kind") is not None:
            register_kind(_class_kind(cls))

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
        key = cls.__name__
        data = _v.table(d, key)
        kind = data.setdefault("kind", cls.kind)
        if kind != cls.kind:
            raise ConfigError(f"{key}.kind must be {cls.kind!r}, got {kind!r}")
        out = trajectory_from_dict(data, key=key)
        assert isinstance(out, cls)
        return out


def _params(d: Mapping[str, Any], key: str) -> tuple[TrajectoryKind, dict[str, Any]]:
    """The registered kind of table ``d`` and its other keys, validated."""
    if not isinstance(d, Mapping):
        raise ConfigError(f"{key} must be a table with a 'kind' key, got {type(d).__name__}")
    kinds = trajectory_kinds()
    if "kind" not in d:
        raise ConfigError(f"{key}: missing key 'kind'; valid kinds: {list(kinds)}")
    kind = kinds[_v.choice(d["kind"], _v.join(key, "kind"), kinds)]
    params = {k: v for k, v in d.items() if k != "kind"}
    _v.known_keys(params, key, ("kind", *kind.keys), where=f"for kind {kind.name!r}")
    _v.required_keys(params, key, kind.required, where=f"for kind {kind.name!r}")
    return kind, params


def trajectory_from_dict(d: Mapping[str, Any], arm: Any = None, *,
                         key: str = "trajectory") -> Trajectory:
    """Build a trajectory from its table: :meth:`Trajectory.to_dict` output or a recipe.

    Args:
        d: Mapping with a ``"kind"`` key (one of :func:`trajectory_kinds`: the classes'
            kinds and recipes such as ``"paper"`` and ``"around-home"``) and that
            kind's other keys.
        arm: The leader's arm, for kinds that need it (``"around-home"``) or check
            it (``"paper"``: two joints).
        key: Key path of the table in messages.

    Returns:
        The trajectory.

    Raises:
        ConfigError: ``"kind"`` missing or unknown (the message lists every kind and
            suggests the closest), a key unknown or missing, a bad value (named by its
            key path), or a kind that needs an arm without one.

    Example:
        >>> traj = trajectory_from_dict({"kind": "paper", "omega": 1.0})
        >>> traj.dof, traj.kind
        (2, 'sinusoid')
        >>> trajectory_from_dict({"kind": "sinusiod"})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        mrms.errors.ConfigError: trajectory.kind must be one of [...], got 'sinusiod' (did...
    """
    kind, params = _params(d, key)
    if kind.needs_arm and arm is None:
        raise ConfigError(f"{key}: kind {kind.name!r} is built from the leader's arm "
                          "(home pose and limits); pass the arm")
    with _v.at(key):
        return kind.build(params, arm)


def check_trajectory_dict(d: Mapping[str, Any], *, key: str = "trajectory") -> None:
    """Every check of :func:`trajectory_from_dict` that needs no arm.

    Raises:
        ConfigError: As :func:`trajectory_from_dict`.
    """
    kind, params = _params(d, key)
    with _v.at(key):
        if not kind.needs_arm:
            kind.build(params, None)
        elif kind.check is not None:
            kind.check(params)
def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value

