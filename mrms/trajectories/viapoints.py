"""Smooth rest-to-rest trajectory through via points.

Construction (piecewise quintic Hermite):

1. Knot velocities ``v_i`` and accelerations ``a_i`` at the *interior* via
   points are those of the C² cubic spline through the points with zero end
   velocities (``scipy.interpolate.CubicSpline(bc_type="clamped")``).
2. At the first and last via point ``v = a = 0``.
3. Each segment ``[t_i, t_{i+1}]`` is the unique quintic matching position,
   velocity and acceleration at both ends.

Neighbouring segments share ``p, v, a`` at every knot, so the trajectory is
C² and starts and ends at rest with zero acceleration. (The clamped cubic
spline alone is C² with zero end velocity but *nonzero* end acceleration,
hence the quintic segments.) With two via points this is the classic
minimum-jerk rest-to-rest quintic. Outside ``[t_0, t_K]`` the trajectory
holds its end point with zero velocity and acceleration.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mrms import _validate as _v
from mrms.errors import ConfigError, DimensionError
from mrms.trajectories._validation import (
    FloatArray,
    arg_key,
    as_float_array,
    check_out,
    check_time,
    check_times,
    readonly,
    shape_text,
    vector,
)
from mrms.trajectories.base import Trajectory

__all__ = ["ViaPoints"]

_Rows = tuple[tuple[FloatArray, ...], ...]


@dataclass(frozen=True, eq=False, init=False)
class ViaPoints(Trajectory):
    """C² rest-to-rest trajectory through ``K`` via points (see module docstring).

    Args:
        times: Via-point times [s], shape ``(K,)``, finite, strictly
            increasing, ``K >= 2``.
        points: Via points in joint coordinates [rad or m], shape ``(K, m)``.

    Attributes:
        times: Read-only float64 array, shape ``(K,)``.
        points: Read-only float64 array, shape ``(K, m)``.
        dof: ``m``.

    Raises:
        ConfigError: Non-finite values, times not strictly increasing.
        DimensionError: Fewer than 2 points, or shapes that disagree.
    """

    kind = "viapoints"

    times: FloatArray
    points: FloatArray
    dof: int = field(init=False)
    # Polynomial coefficients per segment in tau = t - t_i, highest degree
    # first (Horner order): position (S, 6, m), velocity (S, 5, m),
    # acceleration (S, 4, m), with S = K - 1 segments.
    _coef: tuple[FloatArray, FloatArray, FloatArray] = field(init=False, repr=False)
    _rows: tuple[_Rows, _Rows, _Rows] = field(init=False, repr=False)  # views of _coef
    _tlist: list[float] = field(init=False, repr=False)

    # A hand-written __init__ so arguments are typed ArrayLike, attributes arrays.
    def __init__(self, times: ArrayLike, points: ArrayLike) -> None:
        owner = type(self).__name__
        t = vector(owner, "times", times, 2, "K,) with K >= 2 via points")
        p = as_float_array(owner, "points", points)
        k = t.shape[0]
        if p.ndim != 2 or p.shape[0] != k or p.shape[1] < 1:
            raise DimensionError(f"{arg_key(owner, 'points')} must have shape ({k}, m) (one "
                                 f"row per time, m >= 1 joints), got shape "
                                 f"{shape_text(p.shape)}")
        _v.reals(t, arg_key(owner, "times"))
        _v.reals(p, arg_key(owner, "points"))
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            key = arg_key(owner, "times")
            raise ConfigError(f"{key} must be strictly increasing, got {key}[{i}] = "
                              f"{float(t[i])!r} >= {key}[{i + 1}] = {float(t[i + 1])!r}")
        coef = _quintic_coefficients(t, p)
        dcoef = coef[:, :-1] * np.arange(5, 0, -1)[None, :, None]
        ddcoef = dcoef[:, :-1] * np.arange(4, 0, -1)[None, :, None]
        coefs = (readonly(coef), readonly(dcoef), readonly(ddcoef))
        object.__setattr__(self, "times", readonly(t))
        object.__setattr__(self, "points", readonly(p))
        object.__setattr__(self, "dof", p.shape[1])
        object.__setattr__(self, "_coef", coefs)
        object.__setattr__(self, "_rows", tuple(
            tuple(tuple(c[s, d] for d in range(c.shape[1])) for s in range(k - 1))
            for c in coefs))
        object.__setattr__(self, "_tlist", t.tolist())

    @property
    def duration(self) -> float:
        """``times[-1] - times[0]`` [s]."""
        return float(self.times[-1] - self.times[0])

    def evaluate_into(self, t: float, pos: FloatArray, vel: FloatArray,
                      acc: FloatArray) -> None:
        """See :meth:`Trajectory.evaluate_into`."""
        t = check_time("ViaPoints", t)
        check_out("ViaPoints", self.dof, pos, vel, acc)
        tl = self._tlist
        if t <= tl[0] or t >= tl[-1]:
            np.copyto(pos, self.points[0] if t <= tl[0] else self.points[-1])
            vel.fill(0.0)
            acc.fill(0.0)
            return
        seg = bisect.bisect_right(tl, t) - 1
        tau = t - tl[seg]
        for out, rows in zip((pos, vel, acc), self._rows, strict=True):
            r = rows[seg]
            np.copyto(out, r[0])
            for row in r[1:]:
                out *= tau
                out += row

    def sample(self, ts: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """See :meth:`Trajectory.sample`."""
        t = check_times("ViaPoints", ts)
        seg = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0,
                      self.times.shape[0] - 2)
        tau = (t - self.times[seg])[:, None]
        before = (t <= self.times[0])[:, None]
        after = (t >= self.times[-1])[:, None]
        outs = []
        for c in self._coef:
            cs = c[seg]  # (T, degree + 1, m)
            out = cs[:, 0].copy()
            for d in range(1, c.shape[1]):
                out *= tau
                out += cs[:, d]
            outs.append(out)
        pos, vel, acc = outs
        pos = np.where(before, self.points[0], np.where(after, self.points[-1], pos))
        vel = np.where(before | after, 0.0, vel)
        acc = np.where(before | after, 0.0, acc)
        return pos, vel, acc


def _quintic_coefficients(t: FloatArray, p: FloatArray) -> FloatArray:
    """Quintic Hermite coefficients, shape ``(K-1, 6, m)``, highest degree first."""
    k, m = p.shape
    v = np.zeros((k, m))
    a = np.zeros((k, m))
    if k > 2:
        from scipy.interpolate import CubicSpline  # here: scipy.interpolate costs ~1 s to import

        spline = CubicSpline(t, p, axis=0, bc_type="clamped")
        v[1:-1] = spline(t[1:-1], 1)
        a[1:-1] = spline(t[1:-1], 2)
    h = np.diff(t)[:, None]
    p0, p1, v0, v1, a0, a1 = p[:-1], p[1:], v[:-1], v[1:], a[:-1], a[1:]
    dp = p1 - p0
    c0 = p0
    c1 = v0
    c2 = 0.5 * a0
    c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h**2) / (2.0 * h**3)
    c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h**2) / (
        2.0 * h**4)
    c5 = (12.0 * dp - 6.0 * (v1 + v0) * h - (a0 - a1) * h**2) / (2.0 * h**5)
    return np.stack([c5, c4, c3, c2, c1, c0], axis=1)
