"""Sum-of-sines leader trajectory (a richer excitation than one sinusoid).

.. math::

    s_k(t) = c_k + \\sum_{j=1}^{K} A_{kj} \\sin(\\omega_{kj} t + \\varphi_{kj})
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mrms import _validate as _v
from mrms.errors import DimensionError
from mrms.trajectories._validation import (
    FloatArray,
    arg_key,
    as_float_array,
    broadcast,
    check_out,
    check_time,
    check_times,
    readonly,
    shape_text,
    vector,
)
from mrms.trajectories.base import Trajectory

__all__ = ["MultiSine"]


@dataclass(frozen=True, eq=False, init=False)
class MultiSine(Trajectory):
    """``K`` sines per joint: ``s_k = c_k + sum_j A_kj sin(omega_kj t + phase_kj)``.

    Args:
        center: Centre [rad or m], scalar or shape ``(m,)``.
        amplitudes: Amplitudes [rad or m], shape ``(m, K)``; this fixes ``m``
            and ``K``. Any finite values.
        omegas: Angular frequencies [rad/s], shape ``(K,)`` (shared by all
            joints) or ``(m, K)``; finite numbers > 0.
        phases: Phases [rad], scalar or shape ``(m, K)``.

    Attributes:
        center: Read-only float64 array, shape ``(m,)``.
        amplitudes: Read-only float64 array, shape ``(m, K)``.
        omegas: Read-only float64 array, shape ``(m, K)`` (always expanded).
        phases: Read-only float64 array, shape ``(m, K)``.
        dof: ``m``.
        n_terms: ``K``.

    Note:
        :meth:`evaluate_into` uses two scratch buffers owned by the object,
        so one ``MultiSine`` must not be evaluated from several threads at once.

    Raises:
        ConfigError: Non-numeric or non-finite values, an omega ``<= 0``.
        DimensionError: Shapes that disagree with ``(m,)``, ``(K,)``, ``(m, K)``.
    """

    kind = "multisine"

    center: FloatArray
    amplitudes: FloatArray
    omegas: FloatArray
    phases: FloatArray
    dof: int = field(init=False)
    n_terms: int = field(init=False)
    _aw: FloatArray = field(init=False, repr=False)  # A * omega
    _aww: FloatArray = field(init=False, repr=False)  # A * omega**2
    _scratch: tuple[FloatArray, FloatArray] = field(init=False, repr=False)

    # A hand-written __init__ so arguments are typed ArrayLike, attributes arrays.
    def __init__(self, center: ArrayLike, amplitudes: ArrayLike, omegas: ArrayLike,
                 phases: ArrayLike = 0.0) -> None:
        owner = type(self).__name__
        amp = as_float_array(owner, "amplitudes", amplitudes)
        if amp.ndim != 2 or amp.shape[0] < 1 or amp.shape[1] < 1:
            raise DimensionError(f"{arg_key(owner, 'amplitudes')} must have shape (m, K) with "
                                 f"m >= 1 joints and K >= 1 terms, got shape "
                                 f"{shape_text(amp.shape)}")
        m, k = amp.shape
        _v.reals(amp, arg_key(owner, "amplitudes"))
        c = broadcast(owner, "center", as_float_array(owner, "center", center), (m,))
        _v.reals(c, arg_key(owner, "center"))
        om = as_float_array(owner, "omegas", omegas)
        if om.shape == (k,):
            om = np.broadcast_to(om, (m, k)).copy()
        elif om.shape != (m, k):
            raise DimensionError(f"{arg_key(owner, 'omegas')} must have shape "
                                 f"{shape_text((k,))} or {shape_text((m, k))} to match the "
                                 f"amplitudes, got shape {shape_text(om.shape)}")
        _v.reals(om, arg_key(owner, "omegas"), 0.0, low_open=True)
        ph = broadcast(owner, "phases", as_float_array(owner, "phases", phases), (m, k),
                       allowed=f"a number or an array of shape {shape_text((m, k))}")
        _v.reals(ph, arg_key(owner, "phases"))
        for name, value in (("center", c), ("amplitudes", amp), ("omegas", om),
                            ("phases", ph), ("_aw", amp * om), ("_aww", amp * om * om)):
            object.__setattr__(self, name, readonly(value))
        object.__setattr__(self, "dof", m)
        object.__setattr__(self, "n_terms", k)
        object.__setattr__(self, "_scratch", (np.empty((m, k)), np.empty((m, k))))

    @classmethod
    def random(cls, center: ArrayLike, amplitude_bound: ArrayLike, omega_max: float,
               n_terms: int, seed: int = 0) -> MultiSine:
        """A reproducible random multi-sine with bounded excursion.

        Amplitudes are drawn uniformly in ``[0, amplitude_bound_k / K]`` so
        that ``|s_k - center_k| <= amplitude_bound_k`` and
        ``|s_dot_k| <= amplitude_bound_k * omega_max``; frequencies uniformly
        in ``(0, omega_max]`` (per joint and term), phases in ``[0, 2 pi)``.

        Args:
            center: Centre [rad or m], shape ``(m,)``; fixes ``m``.
            amplitude_bound: Bound on ``|s_k - center_k|`` [rad or m], scalar
                or shape ``(m,)``, finite numbers >= 0.
            omega_max: Largest angular frequency [rad/s], a finite number > 0.
            n_terms: Number of sines per joint ``K >= 1``.
            seed: Seed of :func:`numpy.random.default_rng`.

        Returns:
            The :class:`MultiSine`.

        Raises:
            ConfigError: Out-of-range arguments.
            DimensionError: ``center`` not 1-D or ``amplitude_bound`` of the
                wrong shape.
        """
        owner = f"{cls.__name__}.random"
        c = vector(owner, "center", center)
        m = c.shape[0]
        bound = broadcast(owner, "amplitude_bound",
                          as_float_array(owner, "amplitude_bound", amplitude_bound), (m,))
        _v.reals(bound, arg_key(owner, "amplitude_bound"), 0.0)
        _v.reals(as_float_array(owner, "omega_max", omega_max), arg_key(owner, "omega_max"),
                 0.0, low_open=True)
        n_terms = _v.integer(n_terms, arg_key(owner, "n_terms"), 1)
        rng = np.random.default_rng(seed)
        shape = (m, int(n_terms))
        amplitudes = bound[:, None] / n_terms * rng.random(shape)
        omegas = float(omega_max) * (1.0 - rng.random(shape))  # in (0, omega_max]
        phases = 2.0 * math.pi * rng.random(shape)
        return cls(c, amplitudes, omegas, phases)

    def evaluate_into(self, t: float, pos: FloatArray, vel: FloatArray,
                      acc: FloatArray) -> None:
        """See :meth:`Trajectory.evaluate_into`."""
        t = check_time("MultiSine", t)
        check_out("MultiSine", self.dof, pos, vel, acc)
        angle, sin = self._scratch
        np.multiply(self.omegas, t, out=angle)
        angle += self.phases
        np.sin(angle, out=sin)
        np.cos(angle, out=angle)  # angle now holds cos
        angle *= self._aw
        np.sum(angle, axis=1, out=vel)
        np.multiply(sin, self.amplitudes, out=angle)
        np.sum(angle, axis=1, out=pos)
        pos += self.center
        np.multiply(sin, self._aww, out=angle)
        np.sum(angle, axis=1, out=acc)
        np.negative(acc, out=acc)

    def sample(self, ts: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """See :meth:`Trajectory.sample`."""
        t = check_times("MultiSine", ts)
        angle = t[:, None, None] * self.omegas + self.phases  # (T, m, K)
        sin = np.sin(angle)
        pos = np.sum(sin * self.amplitudes, axis=2) + self.center
        vel = np.sum(np.cos(angle) * self._aw, axis=2)
        acc = -np.sum(sin * self._aww, axis=2)
        return pos, vel, acc
