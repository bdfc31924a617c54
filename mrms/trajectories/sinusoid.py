"""Sinusoidal leader trajectory, including the paper's (Section 5).

.. math::

    s_k(t) = c_k + a_k \\sin(\\omega_k t + \\varphi_k)

The paper's leader (Section 5, Cases 1-4) is ``q1 = 1 + 0.2 sin(w t)``,
``q2 = 1 - 0.2 cos(w t)`` with ``w = 0.5 pi`` (Cases 1-3) or ``0.1 pi`` and
``3 pi`` (Case 4); ``-cos(x) = sin(x - pi/2)`` so joint 2 has phase ``-pi/2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mrms import _validate as _v
from mrms.errors import ConfigError, DimensionError
from mrms.trajectories._validation import (
    FloatArray,
    arg_key,
    as_float_array,
    broadcast,
    check_out,
    check_time,
    check_times,
    readonly,
    require_dof,
    shape_text,
)
from mrms.trajectories.base import Trajectory, TrajectoryKind, register_kind

__all__ = ["Sinusoid"]

PAPER_CENTER = 1.0
"""Centre of both joints of the paper's leader [rad]."""
PAPER_AMPLITUDE = 0.2
"""Amplitude of both joints of the paper's leader [rad]."""
PAPER_OMEGA = 0.5 * math.pi
"""Angular frequency of the paper's leader in Cases 1-3 [rad/s]."""


@dataclass(frozen=True, eq=False, init=False)
class Sinusoid(Trajectory):
    """One sinusoid per joint: ``s_k = center_k + amplitude_k sin(omega_k t + phase_k)``.

    Args:
        center: Centre of each joint [rad or m], scalar or shape ``(m,)``.
        amplitude: Amplitude [rad or m], scalar or shape ``(m,)``; any finite
            value (a negative amplitude is a phase shift of pi).
        omega: Angular frequency [rad/s], scalar or shape ``(m,)``, > 0.
        phase: Phase [rad], scalar or shape ``(m,)``.
        dof: Number of joints ``m``; only needed when all four arguments are
            scalars (default then 1). Otherwise ``m`` is the length of the
            array arguments and scalars are broadcast to it.

    Attributes:
        center: Read-only float64 array, shape ``(m,)``.
        amplitude: Read-only float64 array, shape ``(m,)``.
        omega: Read-only float64 array, shape ``(m,)``.
        phase: Read-only float64 array, shape ``(m,)``.
        dof: ``m``.

    Raises:
        ConfigError: Non-numeric or non-finite values, ``omega <= 0``, bad ``dof``.
        DimensionError: Array arguments whose shapes disagree with each other
            or with ``dof``.
    """

    kind = "sinusoid"

    center: FloatArray
    amplitude: FloatArray
    omega: FloatArray
    phase: FloatArray
    dof: int
    _aw: FloatArray = field(init=False, repr=False)  # amplitude * omega
    _naww: FloatArray = field(init=False, repr=False)  # -amplitude * omega**2

    # A hand-written __init__ (rather than __post_init__) so that the
    # arguments are typed ArrayLike while the attributes are typed arrays.
    def __init__(self, center: ArrayLike, amplitude: ArrayLike, omega: ArrayLike,
                 phase: ArrayLike = 0.0, *, dof: int | None = None) -> None:
        owner = type(self).__name__
        args = {"center": center, "amplitude": amplitude, "omega": omega, "phase": phase}
        arrays = {n: as_float_array(owner, n, v) for n, v in args.items()}
        for n, arr in arrays.items():
            if arr.ndim > 1:
                raise DimensionError(f"{arg_key(owner, n)} must be a number or a 1-D array of "
                                     f"shape (m,), got shape {shape_text(arr.shape)}")
        sizes = [arr.shape[0] for arr in arrays.values() if arr.ndim == 1]
        if dof is not None:
            m = require_dof(owner, dof)
        else:
            m = sizes[0] if sizes else 1
            if m < 1:
                raise DimensionError(f"{owner}: the array arguments must have shape (m,) "
                                     f"with m >= 1 joints, got shape (0,)")
        for n, arr in arrays.items():
            full = broadcast(owner, n, arr, (m,))
            _v.reals(full, arg_key(owner, n), *((0.0,) if n == "omega" else ()),
                     low_open=n == "omega")
            object.__setattr__(self, n, readonly(full))
        object.__setattr__(self, "dof", m)
        object.__setattr__(self, "_aw", readonly(self.amplitude * self.omega))
        object.__setattr__(self, "_naww", readonly(-self.amplitude * self.omega**2))

    @classmethod
    def paper(cls, omega: float = PAPER_OMEGA) -> Sinusoid:
        """The paper's two-joint leader (Section 5).

        ``q1 = 1 + 0.2 sin(omega t)``, ``q2 = 1 - 0.2 cos(omega t)``, hence
        ``q1_dot = 0.2 omega cos(omega t)``, ``q2_dot = 0.2 omega sin(omega t)``.

        Args:
            omega: Angular frequency [rad/s]: ``0.5 pi`` in Cases 1-3,
                ``0.1 pi`` and ``3 pi`` in Case 4.

        Returns:
            A two-joint :class:`Sinusoid` with phases ``(0, -pi/2)``.
        """
        return cls.paper_like([PAPER_CENTER, PAPER_CENTER], PAPER_AMPLITUDE, omega)

    @classmethod
    def paper_like(cls, center: ArrayLike, amplitude: ArrayLike = PAPER_AMPLITUDE,
                   omega: ArrayLike = PAPER_OMEGA, *, dof: int | None = None) -> Sinusoid:
        """The paper's pattern generalised to ``m`` joints.

        Joint 1 follows ``c + a sin(omega t)``, joint 2 ``c - a cos(omega t)``,
        joint 3 ``sin`` again, and so on (phases ``0, -pi/2, 0, -pi/2, ...``).

        Args:
            center: Centre [rad or m], scalar or shape ``(m,)``.
            amplitude: Amplitude [rad or m], scalar or shape ``(m,)``.
            omega: Angular frequency [rad/s], scalar or shape ``(m,)``, > 0.
            dof: Number of joints if all the other arguments are scalars.

        Returns:
            The :class:`Sinusoid`.
        """
        probe = cls(center, amplitude, omega, 0.0, dof=dof)
        phase = np.where(np.arange(probe.dof) % 2 == 0, 0.0, -0.5 * math.pi)
        return cls(probe.center, probe.amplitude, probe.omega, phase)

    def evaluate_into(self, t: float, pos: FloatArray, vel: FloatArray,
                      acc: FloatArray) -> None:
        """See :meth:`Trajectory.evaluate_into`."""
        t = check_time("Sinusoid", t)
        check_out("Sinusoid", self.dof, pos, vel, acc)
        np.multiply(self.omega, t, out=pos)  # angle
        pos += self.phase
        np.cos(pos, out=vel)
        np.sin(pos, out=pos)
        vel *= self._aw
        np.multiply(pos, self._naww, out=acc)
        pos *= self.amplitude
        pos += self.center

    def sample(self, ts: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """See :meth:`Trajectory.sample`."""
        t = check_times("Sinusoid", ts)
        angle = t[:, None] * self.omega + self.phase
        sin = np.sin(angle)
        return (sin * self.amplitude + self.center, np.cos(angle) * self._aw,
                sin * self._naww)


def _paper_kind(params: dict[str, Any], arm: Any) -> Sinusoid:
    """``kind = "paper"``: :meth:`Sinusoid.paper` (``omega`` [rad/s]), for 2-joint arms."""
    omega = _v.real(params.get("omega", PAPER_OMEGA), _v.key("paper", "omega"), 0.0,
                    low_open=True)
    if arm is not None and arm.nv != 2:
        raise ConfigError(f"trajectory kind 'paper' is for 2-joint arms; {arm.name} has "
                          f"{arm.nv} joints (use kind 'around-home')")
    return Sinusoid.paper(omega=omega)


register_kind(TrajectoryKind(
    name="paper", keys=("omega",), required=(), build=_paper_kind,
    description="the paper's 2-joint leader (Sinusoid.paper)"))
