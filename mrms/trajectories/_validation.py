"""Conversions and shape checks shared by the trajectory classes (internal).

Range checks are :mod:`mrms._validate`'s; the key of an argument is
``Owner.name`` (:func:`arg_key`), or under the experiment's ``trajectory``
scope ``trajectory.name``. Bad values raise :class:`ConfigError`, bad shapes
:class:`DimensionError`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError, DimensionError

__all__: list[str] = []

FloatArray = NDArray[np.float64]


def arg_key(owner: str, name: str) -> str:
    """The key path of argument ``name`` of ``owner`` (``"Sinusoid.omega"``; under an
    active :func:`mrms._validate.scope`, e.g. ``"trajectory.omega"``)."""
    return _v.key(owner, name)


def as_float_array(owner: str, name: str, value: ArrayLike) -> FloatArray:
    """Convert ``value`` to a fresh float64 array (NaN and inf pass: limits may be
    unbounded; range checks are :func:`mrms._validate.reals`) or raise ConfigError."""
    return _v.array(value, arg_key(owner, name))


def vector(owner: str, name: str, value: ArrayLike, minimum: int = 1,
           what: str = "m,) with m >= 1") -> FloatArray:
    """A 1-D float array of at least ``minimum`` entries (shape ``(what``)."""
    arr = as_float_array(owner, name, value)
    if arr.ndim != 1 or arr.shape[0] < minimum:
        raise DimensionError(f"{arg_key(owner, name)} must have shape ({what}, got shape "
                             f"{shape_text(arr.shape)}")
    return arr


def shape_text(shape: tuple[int, ...]) -> str:
    """``(2,)`` / ``(2, 3)`` as text for messages."""
    return "(" + ", ".join(str(n) for n in shape) + ("," if len(shape) == 1 else "") + ")"


def broadcast(owner: str, name: str, arr: FloatArray, shape: tuple[int, ...],
              *, allowed: str | None = None) -> FloatArray:
    """Broadcast a scalar to ``shape``; otherwise the shape must match exactly.

    Args:
        owner: Class or function name for the message.
        name: Parameter name.
        arr: The converted array.
        shape: Required shape.
        allowed: Text describing the accepted shapes, if not "a number or ``shape``".
    """
    if arr.ndim == 0:
        return np.full(shape, float(arr))
    if arr.shape != shape:
        what = allowed or f"a number or an array of shape {shape_text(shape)}"
        raise DimensionError(f"{arg_key(owner, name)} must be {what}, got shape "
                             f"{shape_text(arr.shape)}")
    return arr


def require_dof(owner: str, dof: object) -> int:
    """Check an explicit number of joints (a positive int)."""
    return _v.integer(dof, arg_key(owner, "dof"), 1)


def readonly(arr: FloatArray) -> FloatArray:
    """Make ``arr`` read-only (the owning dataclass is frozen) and return it."""
    arr.setflags(write=False)
    return arr


def check_time(owner: str, t: float) -> float:
    """Return ``t`` as a float; ConfigError if it is not a finite number (every step:
    cheaper than :func:`mrms._validate.real`)."""
    try:
        tf = float(t)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{owner}: time t must be a finite number, got {t!r}") from exc
    if not math.isfinite(tf):
        raise ConfigError(f"{owner}: time t must be a finite number, got {tf!r}")
    return tf


def check_times(owner: str, ts: ArrayLike) -> FloatArray:
    """Validate a 1-D array of finite sample times, shape ``(T,)``."""
    arr = as_float_array(owner, "ts", ts)
    if arr.ndim != 1:
        raise DimensionError(f"{arg_key(owner, 'ts')} must be a 1-D array of times, shape (T,), "
                             f"got shape {shape_text(arr.shape)}")
    _v.reals(arr, arg_key(owner, "ts"), empty=True)
    return arr


def check_out(owner: str, dof: int, pos: FloatArray, vel: FloatArray,
              acc: FloatArray) -> None:
    """Check the output buffers of ``evaluate_into`` (cheap: shapes only)."""
    for name, buf in (("pos", pos), ("vel", vel), ("acc", acc)):
        if buf.shape != (dof,):
            raise DimensionError(f"{owner}.evaluate_into: {name} must have shape "
                                 f"{shape_text((dof,))}, got {shape_text(buf.shape)}")
