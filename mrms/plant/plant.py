"""The true plant: an arm's dynamics as the simulator integrates them.

A :class:`Plant` holds a *private copy* of the arm's nominal Pinocchio model
whose inertias the inertial uncertainty models perturb, plus the torque
models (friction, disturbances). Its forward dynamics are

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + τ_extra(t, q, q̇)

solved with Pinocchio's ABA on the perturbed model. The nominal model the
controller sees (``plant.arm.model``) is never modified.

:mod:`mrms.plant.batch` evaluates the same dynamics for a whole team at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.errors import DimensionError
from mrms.plant.uncertainty import Uncertainty
from mrms.robots.arm import Arm

__all__ = ["Plant"]

FloatArray = NDArray[np.float64]


class Plant:
    """True dynamics of one arm: nominal model + composable uncertainty.

    Args:
        arm: The arm (its nominal model is copied, never changed).
        uncertainties: Models applied in order (inertial ones perturb the
            copy; torque ones add a generalized force).
        seed: Seed of this plant's random draws (an int or a
            ``numpy.random.SeedSequence``); plants built with the same seed
            are identical.
    """

    def __init__(
        self,
        arm: Arm,
        uncertainties: Sequence[Uncertainty] = (),
        seed: int | np.random.SeedSequence | None = 0,
    ) -> None:
        import pinocchio as pin

        self.arm = arm
        self.uncertainties = tuple(uncertainties)
        for u in self.uncertainties:
            if not isinstance(u, Uncertainty):
                raise TypeError(f"uncertainties must be Uncertainty models, got {type(u).__name__}")
        rng = np.random.default_rng(seed)
        self.model = pin.Model(arm.model)
        bound = [u.for_arm(arm) for u in self.uncertainties]  # e.g. the payload's tip frame
        for u in bound:
            if u.is_inertial:
                u.perturb_model(self.model, rng)
        self._torque_models = [(u, u.prepare(arm.nv, rng)) for u in bound if u.has_torque]
        self.data = self.model.createData()
        self._extra = np.zeros(arm.nv)
        self._tau = np.zeros(arm.nv)

    @property
    def nq(self) -> int:
        """Configuration size."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Degrees of freedom."""
        return int(self.model.nv)

    @property
    def torque_models(self) -> tuple[tuple[Uncertainty, Any], ...]:
        """The torque models bound to this plant: ``(model, state)`` pairs, in order.

        ``state`` is what :meth:`Uncertainty.prepare` drew for this plant (e.g. the
        friction coefficients); :class:`mrms.plant.batch.PlantBatch` stacks them.
        """
        return tuple(self._torque_models)

    @property
    def has_torque_models(self) -> bool:
        """True when friction or disturbance torques are present."""
        return bool(self._torque_models)

    def extra_torque(
        self, t: float, q: FloatArray, v: FloatArray, out: FloatArray | None = None
    ) -> FloatArray:
        """Generalized force of the torque models at (t, q, v) [N·m], shape ``(nv,)``."""
        if out is None:
            out = np.zeros(self.nv)
        else:
            out[:] = 0.0
        for model, state in self._torque_models:
            model.torque(state, t, q, v, out)
        return out

    def forward_dynamics(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> FloatArray:
        """Joint accelerations of the true plant [rad/s²], shape ``(nv,)``.

        Args:
            t: Time [s] (used by disturbances).
            q: Configuration, shape ``(nq,)``.
            v: Velocity, shape ``(nv,)``.
            tau: Applied joint torque [N·m], shape ``(nv,)``.
        """
        import pinocchio as pin

        if self._torque_models:
            self.extra_torque(t, q, v, self._extra)
            np.add(tau, self._extra, out=self._tau)
            return pin.aba(self.model, self.data, q, v, self._tau)
        return pin.aba(self.model, self.data, q, v, tau)

    def inverse_dynamics(self, t: float, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """Torque [N·m] that produces acceleration ``a`` on the true plant."""
        import pinocchio as pin

        tau = np.array(pin.rnea(self.model, self.data, q, v, a))
        if self._torque_models:
            tau -= self.extra_torque(t, q, v)
        return tau

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """The true plant's joint-space inertia matrix, shape ``(nv, nv)``."""
        import pinocchio as pin

        M = np.array(pin.crba(self.model, self.data, q))
        return np.triu(M) + np.triu(M, 1).T

    def check_state(self, q: FloatArray, v: FloatArray) -> None:
        """Raise :class:`DimensionError` unless ``q``/``v`` fit this plant."""
        if np.shape(q) != (self.nq,) or np.shape(v) != (self.nv,):
            raise DimensionError(
                f"plant of arm {self.arm.name!r} needs q of shape ({self.nq},) and v of shape "
                f"({self.nv},), got {np.shape(q)} and {np.shape(v)}"
            )

    def describe(self) -> list[dict[str, Any]]:
        """The uncertainty models as dictionaries (for result metadata)."""
        return [u.to_dict() for u in self.uncertainties]
