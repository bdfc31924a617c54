"""Argument checks shared by the trajectory classes (internal).

Every helper names the owning class and the parameter in its message, gives
the valid range or the expected shape, and raises :class:`ConfigError` for
bad values or :class:`DimensionError` for bad shapes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mrms.errors import ConfigError, DimensionError

__all__: list[str] = []

FloatArray = NDArray[np.float64]


def as_float_array(owner: str, name: str, value: ArrayLike) -> FloatArray:
    """Convert ``value`` to a fresh float64 array or raise ConfigError."""
    if isinstance(value, (str, bytes)):
        raise ConfigError(f"{owner}: {name!r} must be numeric; got the string {value!r}")
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{owner}: {name!r} must be numeric (a number or an array of "
                          f"numbers); got {value!r}") from exc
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
        allowed: Text describing the accepted shapes, if not "a scalar or ``shape``".
    """
    if arr.ndim == 0:
        return np.full(shape, float(arr))
    if arr.shape != shape:
        what = allowed or f"a scalar or an array of shape {shape_text(shape)}"
        raise DimensionError(f"{owner}: {name!r} must be {what}; got shape "
                             f"{shape_text(arr.shape)}")
    return arr


def require_finite(owner: str, name: str, arr: FloatArray) -> None:
    """Raise ConfigError naming the first non-finite entry."""
    bad = ~np.isfinite(arr)
    if bad.any():
        raise ConfigError(f"{owner}: {name!r} must be finite; got "
                          f"{_first(name, arr, bad)}")


def require_positive(owner: str, name: str, arr: FloatArray) -> None:
    """Raise ConfigError unless every entry is finite and > 0."""
    bad = ~(np.isfinite(arr) & (arr > 0.0))
    if bad.any():
        raise ConfigError(f"{owner}: {name!r} must be finite and > 0 (valid range "
                          f"(0, inf)); got {_first(name, arr, bad)}")


def require_nonnegative(owner: str, name: str, arr: FloatArray) -> None:
    """Raise ConfigError unless every entry is finite and >= 0."""
    bad = ~(np.isfinite(arr) & (arr >= 0.0))
    if bad.any():
        raise ConfigError(f"{owner}: {name!r} must be finite and >= 0 (valid range "
                          f"[0, inf)); got {_first(name, arr, bad)}")


def require_dof(owner: str, dof: object) -> int:
    """Check an explicit number of joints (a positive int)."""
    if isinstance(dof, bool) or not isinstance(dof, (int, np.integer)) or dof < 1:
        raise ConfigError(f"{owner}: 'dof' must be an integer >= 1; got {dof!r}")
    return int(dof)


def readonly(arr: FloatArray) -> FloatArray:
    """Make ``arr`` read-only (the owning dataclass is frozen) and return it."""
    arr.setflags(write=False)
    return arr


def check_time(owner: str, t: float) -> float:
    """Return ``t`` as a float; ConfigError if it is not a finite number."""
    try:
        tf = float(t)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{owner}: time 't' must be a finite number; got {t!r}") from exc
    if not math.isfinite(tf):
        raise ConfigError(f"{owner}: time 't' must be a finite number; got {tf!r}")
    return tf


def check_times(owner: str, ts: ArrayLike) -> FloatArray:
    """Validate a 1-D array of finite sample times, shape ``(T,)``."""
    arr = as_float_array(owner, "ts", ts)
    if arr.ndim != 1:
        raise DimensionError(f"{owner}: 'ts' must be a 1-D array of times, shape (T,); "
                             f"got shape {shape_text(arr.shape)}")
    require_finite(owner, "ts", arr)
    return arr


def check_out(owner: str, dof: int, pos: FloatArray, vel: FloatArray,
              acc: FloatArray) -> None:
    """Check the output buffers of ``evaluate_into`` (cheap: shapes only)."""
    for name, buf in (("pos", pos), ("vel", vel), ("acc", acc)):
        if buf.shape != (dof,):
            raise DimensionError(f"{owner}.evaluate_into: {name!r} must have shape "
                                 f"{shape_text((dof,))}; got {shape_text(buf.shape)}")


def _first(name: str, arr: FloatArray, bad: NDArray[np.bool_]) -> str:
    if arr.ndim == 0:
        return f"{name} = {float(arr)!r}"
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    where = ", ".join(str(i) for i in idx)
    return f"{name}[{where}] = {float(arr[idx])!r}"
