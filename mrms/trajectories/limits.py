"""A default leader path for any arm: a sinusoid around home inside the limits.

:func:`around_home` moves every joint around its home coordinate with the
largest amplitude (up to the requested one) that keeps the positions inside
the position limits and the speeds inside the velocity limits, each with a
safety ``margin``:

.. math::

    a_k = \\min\\Big(a^{req}_k,\\; \\mu (u_k - c_k),\\; \\mu (c_k - l_k),\\;
          \\mu \\frac{\\bar v_k}{\\omega_k}\\Big)

with the safety margin ``mu`` in ``(0, 1]``. The contract is the closed box:
the extremes ``c_k - a_k >= l_k`` and ``c_k + a_k <= u_k`` hold exactly, in
floating point too (``a_k`` is stepped down by a few ulps where rounding would
put ``c_k + a_k`` one ulp past a limit), so every sampled position lies in
``[l_k, u_k]``; ``|s_dot_k| = a_k omega_k <= mu vbar_k``. ``margin = 1`` uses
the whole range, so the path touches a binding limit; ``margin < 1`` keeps a
gap of ``(1 - mu)`` times the distance from the centre to each finite limit.
:func:`amplitude_budget` returns the per-joint numbers, including which joints
were clipped and by what.

The limits are those of :class:`mrms.robots.arm.Arm` (``lower_limits``,
``upper_limits``, ``velocity_limits``; centre ``s_home``).
"""

from __future__ import annotations

import inspect
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from mrms import _validate as _v
from mrms.errors import ConfigError, DimensionError
from mrms.trajectories._validation import (
    FloatArray,
    arg_key,
    as_float_array,
    broadcast,
    readonly,
    vector,
)
from mrms.trajectories.base import TrajectoryKind, register_kind
from mrms.trajectories.sinusoid import Sinusoid

__all__ = ["AmplitudeBudget", "amplitude_budget", "around_home"]

_log = logging.getLogger(__name__)

MIN_ADMISSIBLE_AMPLITUDE = 1e-9
"""Admissible amplitudes [rad or m] at or below this count as zero (an error)."""

PATTERNS = ("paper", "sin")
"""Phase patterns of :func:`around_home`."""

Pattern = Literal["paper", "sin"]


@dataclass(frozen=True, eq=False)
class AmplitudeBudget:
    """Per-joint amplitudes allowed by the limits (result of :func:`amplitude_budget`).

    Attributes:
        requested: Requested amplitude [rad or m], shape ``(m,)``.
        admissible: Largest amplitude the limits allow, shape ``(m,)``;
            ``inf`` for a joint unbounded in position and velocity.
        amplitude: ``min(requested, admissible)``, shape ``(m,)``.
        binding: Per joint, what set ``amplitude``: ``"requested"``,
            ``"upper"``, ``"lower"`` or ``"velocity"``.
        joint_names: Names of the joints, or ``None``.
    """

    requested: FloatArray
    admissible: FloatArray
    amplitude: FloatArray
    binding: tuple[str, ...]
    joint_names: tuple[str, ...] | None = None

    @property
    def clipped(self) -> tuple[int, ...]:
        """Indices of the joints whose amplitude is below the requested one."""
        return tuple(int(i) for i in np.flatnonzero(self.amplitude < self.requested))

    def describe(self) -> list[str]:
        """One line per clipped joint, e.g. ``"joint[1] ('elbow'): 0.2 -> 0.12 (upper limit)"``."""
        return [f"{_joint(i, self.joint_names)}: {self.requested[i]:.6g} -> "
                f"{self.amplitude[i]:.6g} ({self.binding[i]} limit)" for i in self.clipped]


def _check_path(owner: str, omega: ArrayLike, amplitude: ArrayLike, margin: float) -> None:
    """Range checks of the path parameters of :func:`amplitude_budget` (any shape)."""
    _v.reals(omega, arg_key(owner, "omega"), 0.0, low_open=True)
    _v.reals(amplitude, arg_key(owner, "amplitude"), 0.0)
    _v.real(margin, arg_key(owner, "margin"), 0.0, 1.0, low_open=True)


def amplitude_budget(
    center: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    velocity_limit: ArrayLike,
    *,
    omega: ArrayLike = 0.5 * math.pi,
    amplitude: ArrayLike = 0.2,
    margin: float = 0.8,
    joint_names: Sequence[str] | None = None,
) -> AmplitudeBudget:
    """Amplitudes that keep a sinusoid around ``center`` inside the limits.

    Args:
        center: Centre (the arm's home coordinates) [rad or m], shape ``(m,)``.
        lower: Lower position limits, scalar or shape ``(m,)``; ``-inf`` or
            NaN means unbounded below.
        upper: Upper position limits, scalar or shape ``(m,)``; ``+inf`` or
            NaN means unbounded above.
        velocity_limit: Speed limits [rad/s or m/s], scalar or shape ``(m,)``,
            >= 0; ``inf`` or NaN means unbounded.
        omega: Angular frequency [rad/s], scalar or shape ``(m,)``, > 0.
        amplitude: Requested amplitude, scalar or shape ``(m,)``, >= 0.
        margin: Fraction of each limit that may be used, in ``(0, 1]``;
            ``1`` lets the extremes ``c +- a`` reach the limits.
        joint_names: Joint names for messages, ``m`` of them.

    Returns:
        The :class:`AmplitudeBudget`; ``center +- amplitude`` lies in
        ``[lower, upper]`` exactly (in floating point).

    Raises:
        ConfigError: Non-finite centre, out-of-range ``omega``, ``amplitude``,
            ``margin`` or ``velocity_limit``, ``lower > upper``, a centre at or
            outside its limits, or an admissible amplitude of ~0 (the message
            names the joint and its limits).
        DimensionError: Shapes that disagree with ``center``.
    """
    owner = "around_home"
    c = vector(owner, "center", center)
    m = c.shape[0]
    _v.reals(c, arg_key(owner, "center"))

    def vec(name: str, value: ArrayLike) -> FloatArray:
        return broadcast(owner, name, as_float_array(owner, name, value), (m,))

    lo = np.where(np.isnan(low := vec("lower", lower)), -np.inf, low)
    up = np.where(np.isnan(high := vec("upper", upper)), np.inf, high)
    vlim = np.where(np.isnan(v := vec("velocity_limit", velocity_limit)), np.inf, v)
    om = vec("omega", omega)
    req = vec("amplitude", amplitude)
    _check_path(owner, om, req, margin)
    if np.any(vlim < 0.0):
        i = int(np.argmax(vlim < 0.0))
        key = arg_key(owner, "velocity_limit")
        raise ConfigError(f"{key} must be >= 0 (inf or NaN for unbounded), got "
                          f"{key}[{i}] = {float(vlim[i])!r}")
    names = None if joint_names is None else tuple(str(n) for n in joint_names)
    if names is not None and len(names) != m:
        raise DimensionError(f"{arg_key(owner, 'joint_names')} must have {m} entries (one "
                             f"per joint of the centre), got {len(names)}")

    for i in range(m):
        limits = f"[lower={float(lo[i])!r}, upper={float(up[i])!r}]"
        if lo[i] > up[i]:
            raise ConfigError(f"{owner}: {_joint(i, names)} has lower > upper: {limits}")
        if not lo[i] < c[i] < up[i]:
            raise ConfigError(f"{owner}: {_joint(i, names)} centre {float(c[i])!r} is not "
                              f"strictly inside its limits {limits}")

    bounds = np.stack([margin * (up - c), margin * (c - lo), margin * vlim / om])  # (3, m)
    admissible = bounds.min(axis=0)
    tiny = np.flatnonzero(admissible <= MIN_ADMISSIBLE_AMPLITUDE)
    if tiny.size:
        i = int(tiny[0])
        raise ConfigError(
            f"{owner}: {_joint(i, names)} admits amplitude ~0 "
            f"({admissible[i]:.3g} <= {MIN_ADMISSIBLE_AMPLITUDE:g}): centre "
            f"{float(c[i])!r}, limits [lower={float(lo[i])!r}, upper={float(up[i])!r}], "
            f"velocity_limit={float(vlim[i])!r}, omega={float(om[i])!r}, "
            f"margin={margin!r}; move the centre away from the limits or check the "
            f"velocity limit")
    amp = _inside(c, np.minimum(req, admissible), lo, up)
    kinds = ("upper", "lower", "velocity")
    binding = tuple("requested" if req[i] <= admissible[i]
                    else kinds[int(np.argmin(bounds[:, i]))] for i in range(m))
    return AmplitudeBudget(requested=readonly(req), admissible=readonly(admissible),
                           amplitude=readonly(amp), binding=binding, joint_names=names)


def around_home(
    center: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    velocity_limit: ArrayLike,
    *,
    omega: ArrayLike = 0.5 * math.pi,
    amplitude: ArrayLike = 0.2,
    margin: float = 0.8,
    pattern: Pattern = "paper",
    joint_names: Sequence[str] | None = None,
) -> Sinusoid:
    """The default leader path for any arm: a sinusoid around ``center``.

    Amplitudes come from :func:`amplitude_budget` (same arguments; call it to
    see which joints were clipped and by which limit). Clipped joints are
    also logged at DEBUG level on the ``mrms.trajectories.limits`` logger.

    Args:
        center: Centre, usually ``arm.s_home`` [rad or m], shape ``(m,)``.
        lower: Lower position limits, scalar or ``(m,)``; ``-inf``/NaN = none.
        upper: Upper position limits, scalar or ``(m,)``; ``+inf``/NaN = none.
        velocity_limit: Speed limits, scalar or ``(m,)``; ``inf``/NaN = none.
        omega: Angular frequency [rad/s], scalar or ``(m,)``, > 0.
        amplitude: Requested amplitude, scalar or ``(m,)``, >= 0.
        margin: Fraction of each limit that may be used, in ``(0, 1]``;
            ``1`` lets the path touch the limits.
        pattern: ``"paper"``: phases ``0, -pi/2, 0, ...`` (joint 1 sin, joint 2
            -cos, ... as in the paper); ``"sin"``: all phases 0.
        joint_names: Joint names for messages, ``m`` of them.

    Returns:
        A :class:`Sinusoid` whose positions stay in ``[lower, upper]``
        (closed: with ``margin=1`` a binding limit is reached) and
        whose speeds stay within ``margin * velocity_limit`` for all time.

    Raises:
        ConfigError: See :func:`amplitude_budget`; also an unknown ``pattern``.
        DimensionError: See :func:`amplitude_budget`.
    """
    _v.choice(pattern, arg_key("around_home", "pattern"), PATTERNS)
    budget = amplitude_budget(center, lower, upper, velocity_limit, omega=omega,
                              amplitude=amplitude, margin=margin, joint_names=joint_names)
    for line in budget.describe():
        _log.debug("around_home: amplitude of %s", line)
    c = np.asarray(center, dtype=np.float64)
    if pattern == "paper":
        return Sinusoid.paper_like(c, budget.amplitude, omega)
    return Sinusoid(c, budget.amplitude, omega, 0.0)


def _inside(c: FloatArray, amp: FloatArray, lo: FloatArray, up: FloatArray) -> FloatArray:
    """``amp`` stepped down until ``c - amp >= lo`` and ``c + amp <= up`` in floating point.

    ``c + margin * (up - c)`` can round one ulp past ``up`` (e.g. with
    ``margin = 1``); the step starts at one ulp of the larger term and doubles,
    so a handful of passes suffice (``amp = 0`` is always inside, the centre
    being strictly inside its limits).
    """
    step = np.spacing(np.maximum(np.abs(c), amp))
    for _ in range(64):
        over = (c + amp > up) | (c - amp < lo)
        if not over.any():
            return amp
        amp = np.where(over, np.maximum(amp - step, 0.0), amp)
        step = 2.0 * step
    raise AssertionError("around_home: amplitude did not fit the limits")  # pragma: no cover


def _joint(i: int, names: tuple[str, ...] | None) -> str:
    """``joint[2]`` or ``joint[2] ('elbow')`` (0-based index) for messages."""
    return f"joint[{i}]" if names is None else f"joint[{i}] ({names[i]!r})"


_AROUND_HOME_DEFAULTS = {k: p.default for k, p in inspect.signature(around_home).parameters.items()
                         if k in ("omega", "amplitude", "margin")}


def _around_home_kind(params: dict[str, Any], arm: Any) -> Sinusoid:
    """``kind = "around-home"``: :func:`around_home` of the leader's arm."""
    return around_home(arm.s_home, arm.lower_limits, arm.upper_limits, arm.velocity_limits,
                       joint_names=list(arm.joint_names), **params)


register_kind(TrajectoryKind(
    name="around-home", keys=("omega", "amplitude", "margin"), required=(),
    build=_around_home_kind, needs_arm=True,
    check=lambda p: _check_path("around_home", **{**_AROUND_HOME_DEFAULTS, **p}),
    description="a sinusoid around the arm's home inside its limits (around_home)"))
