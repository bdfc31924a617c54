"""Baseline laws on the controller interface: ``pd``, ``conventional``, ``oracle``.

All three share the consensus feedback ``T2 = H⁻¹(−Kp E_p − Kv E_v)`` (39):

* ``pd``: no networks and no leader acceleration: ``τ3 = T2``,
  ``τ_i = RNEA0(q_i, q̇_i, τ3_i)``.
* ``conventional`` (the paper's Case 3): the uncertainty estimate
  ``ĥ_i = κ_h h_i`` (paper κ_h = 0.6) and the leader acceleration estimate
  ``κ_a q̈_l`` (paper κ_a = 0.8) are fractions of the true quantities, which
  only a simulator knows. ``h_i`` is defined by ``q̈_i = τ1_i + h_i`` with
  ``τ_i = C0 q̇ + G0 + M0 τ1_i`` (eqs. (16)–(18)); since the true plant is
  affine in τ1, ``h_i = c_i + K_i τ1_i`` with ``K_i = M_t⁻¹ M0 − I`` and
  ``c_i = M_t⁻¹(n0 − n_t + τ_extra)``, and ``τ1 = τ3 − κ_h h`` is solved
  exactly: ``(I + κ_h K_i) τ1_i = τ3_i − κ_h c_i``, i.e. (times ``M_t``)
  ``((1 − κ_h) M_t + κ_h M0) τ1_i = M_t τ3_i − κ_h (n0 − n_t + τ_extra)``.
* ``oracle``: computed torque with the *true* plant and the leader's true
  acceleration: ``τ3 = H⁻¹(b ⊗ q̈_l − Kp E_p − Kv E_v)``,
  ``τ_i = RNEA_true(q_i, q̇_i, τ3_i) − τ_extra``. Then ``q̈_i = τ3_i`` and the
  error obeys ``𝔼̇ = 𝔸 𝔼`` exactly: the best case the others are measured
  against.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from mrms.control._feedback import ConsensusSolver, NominalDynamics, check_gain, gain_array
from mrms.control.base import Controller, TeamState
from mrms.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from mrms.team.team import Team

__all__ = ["ConventionalController", "OracleController", "PDController"]

FloatArray = NDArray[np.float64]


class _Consensus(Controller):
    """Common part: gains, the τ3 solver and the nominal model."""

    def __init__(self, kp: Any = 2.0, kv: Any = 10.0, mode: str = "centralized",
                 sweeps: int = 50) -> None:
        super().__init__()
        self.kp_value, self.kv_value, self.mode, self.sweeps = kp, kv, mode, sweeps
        for name, value in (("kp", kp), ("kv", kv)):
            check_gain(name, value)

    def bind(self, team: Team) -> None:
        super().bind(team)
        n, m = team.n_followers, team.nv
        self.kp = gain_array("kp", self.kp_value, n, m)
        self.kv = gain_array("kv", self.kv_value, n, m)
        self.b = team.topology.leader_gains.astype(float)
        self.solver = ConsensusSolver(team, self.mode, self.sweeps)
        self.nominal = NominalDynamics(team)
        self._rhs = np.zeros((n, m))
        self._tau3 = np.zeros((n, m))

    def _tau3_from(self, state: TeamState, leader_acc: FloatArray | None) -> FloatArray:
        rhs = self._rhs
        if leader_acc is None:
            rhs[:] = 0.0
        else:
            np.multiply(self.b[:, None], leader_acc[None, :], out=rhs)
        rhs -= self.kp * state.e_p
        rhs -= self.kv * state.e_v
        return self.solver.solve(rhs, self._tau3)

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "kp": np.asarray(self.kp_value).tolist(),
                "kv": np.asarray(self.kv_value).tolist(), "mode": self.mode,
                "sweeps": self.sweeps}


class PDController(_Consensus):
    """Consensus feedback only (39), no networks: τ3 = H⁻¹(−Kp E_p − Kv E_v)."""

    name: ClassVar[str] = "pd"

    def compute(self, state: TeamState, adaptive: dict[str, FloatArray], tau: FloatArray,
                d_adaptive: dict[str, FloatArray]) -> None:
        tau3 = self._tau3_from(state, None)
        self.nominal.rnea(state.q, state.v, tau3, tau)

    def kernel(self, state: TeamState, adaptive: dict[str, FloatArray], tau: FloatArray,
               d_adaptive: dict[str, FloatArray], *, threads: int = 1,
               acceleration: FloatArray | None = None) -> Any:
        """:meth:`compute` bound to these arrays (one batched nominal RNEA)."""
        from mrms.control._kernels import PDKernel

        return PDKernel(self, state, tau, threads, acceleration)


class ConventionalController(_Consensus):
    """The paper's Case 3 law: ĥ = κ_h h, leader acceleration κ_a q̈_l."""

    name: ClassVar[str] = "conventional"

    def __init__(self, kp: Any = 2.0, kv: Any = 10.0, h_factor: float = 0.6,
                 leader_acc_factor: float = 0.8, mode: str = "centralized",
                 sweeps: int = 50) -> None:
        super().__init__(kp, kv, mode, sweeps)
        for name, value in (("h_factor", h_factor), ("leader_acc_factor", leader_acc_factor)):
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not np.isfinite(value) or value < 0):
                raise ConfigError(f"controller.{name} must be a finite number >= 0, got {value!r}")
        self.h_factor = float(h_factor)
        self.leader_acc_factor = float(leader_acc_factor)

    def compute(self, state: TeamState, adaptive: dict[str, FloatArray], tau: FloatArray,
                d_adaptive: dict[str, FloatArray]) -> None:
        import pinocchio as pin

        assert self.team is not None
        tau3 = self._tau3_from(state, self.leader_acc_factor * state.a_leader)
        kh = self.h_factor
        for i, plant in enumerate(self.team.plants):
            q, v = state.q[i], state.v[i]
            model0, data0 = self.nominal.models[i], self.nominal.datas[i]
            M0 = pin.crba(model0, data0, q)
            M0 = np.triu(M0) + np.triu(M0, 1).T
            n0 = pin.nonLinearEffects(model0, data0, q, v)
            Mt = plant.mass_matrix(q)
            nt = pin.nonLinearEffects(plant.model, plant.data, q, v)
            extra = plant.extra_torque(state.t, q, v)
            # (I + κ_h K) τ1 = τ3 − κ_h c multiplied by M_t (one solve, no M_t⁻¹):
            # ((1 − κ_h) M_t + κ_h M0) τ1 = M_t τ3 − κ_h (n0 − n_t + τ_extra)
            tau1 = np.linalg.solve((1.0 - kh) * Mt + kh * M0,
                                   Mt @ tau3[i] - kh * (n0 - nt + extra))
            tau[i] = n0 + M0 @ tau1

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d.update(h_factor=self.h_factor, leader_acc_factor=self.leader_acc_factor)
        return d

    def leader_acceleration_estimate(
        self, state: TeamState, adaptive: dict[str, FloatArray]
    ) -> FloatArray:
        return self.leader_acc_factor * state.a_leader


class OracleController(_Consensus):
    """Computed torque with the true plant and the true leader acceleration."""

    name: ClassVar[str] = "oracle"

    def compute(self, state: TeamState, adaptive: dict[str, FloatArray], tau: FloatArray,
                d_adaptive: dict[str, FloatArray]) -> None:
        assert self.team is not None
        tau3 = self._tau3_from(state, state.a_leader)
        for i, plant in enumerate(self.team.plants):
            tau[i] = plant.inverse_dynamics(state.t, state.q[i], state.v[i], tau3[i])

    def leader_acceleration_estimate(
        self, state: TeamState, adaptive: dict[str, FloatArray]
    ) -> FloatArray:
        return state.a_leader.copy()


