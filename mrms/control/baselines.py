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

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.control._feedback import (
    ConsensusSolver,
    NominalDynamics,
    check_consensus,
    gain_array,
)
from mrms.control.base import Controller, TeamState

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.kernel import Kernel
    from mrms.team.team import Team

__all__ = ["ConsensusConfig", "ConventionalConfig", "ConventionalController", "OracleController",
           "PDController"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ConsensusConfig:
    """Parameters of the ``pd`` and ``oracle`` laws.

    Attributes:
        kp: Position gain Kp (number, per joint, or (n, m)) [1/s²]; None: the neuro law's
            derived gain for the run (``docs/tuning.md``), so that laws compare alike.
        kv: Velocity gain Kv [1/s]; None: likewise.
        mode: ``"centralized"`` (H factorized once) or ``"distributed"`` (Jacobi).
        sweeps: Jacobi sweeps per evaluation in distributed mode.
    """

    kp: Any = None
    kv: Any = None
    mode: str = "centralized"
    sweeps: int = 50

    def __post_init__(self) -> None:
        check_consensus(self)


@dataclass(frozen=True)
class ConventionalConfig:
    """Parameters of the ``conventional`` law (the paper's Case 3).

    Attributes:
        kp: Position gain Kp [1/s²] (None: derived, as for ``pd``); paper 2.
        kv: Velocity gain Kv [1/s] (None: derived); paper 10.
        h_factor: κ_h, the fraction of the true uncertainty h the law "knows" (paper 0.6).
        leader_acc_factor: κ_a, the fraction of the leader acceleration (paper 0.8).
        mode: ``"centralized"`` or ``"distributed"``.
        sweeps: Jacobi sweeps per evaluation in distributed mode.
    """

    kp: Any = None
    kv: Any = None
    h_factor: float = 0.6
    leader_acc_factor: float = 0.8
    mode: str = "centralized"
    sweeps: int = 50

    def __post_init__(self) -> None:
        check_consensus(self)
        for name in ("h_factor", "leader_acc_factor"):
            _v.real(getattr(self, name), _v.key("controller", name), 0)


class _Consensus(Controller):
    """Common part: gains, the τ3 solver and the nominal model.

    Args:
        config: The parameters (default: the config class's defaults).
        **changes: Parameters given directly (``PDController(kp=3.0)``), or changes
            to ``config``.
    """

    config_class: ClassVar[type[Any] | None] = ConsensusConfig

    def __init__(self, config: Any = None, **changes: Any) -> None:
        super().__init__()
        cls = self.config_class
        assert cls is not None
        if config is None:
            config = cls(**changes)
        elif not isinstance(config, cls):
            raise TypeError(f"{type(self).__name__} takes a {cls.__name__}, got "
                            f"{type(config).__name__} (give the gains as keywords)")
        elif changes:
            config = replace(config, **changes)
        self.config = config
        self.kp_value, self.kv_value = config.kp, config.kv
        self._pd_settings: tuple[Any, Any, Any] | None = None
        self.mode, self.sweeps = config.mode, config.sweeps

    def derives_settings(self) -> bool:
        """True when kp or kv is left to the neuro law's derivation."""
        return self.kp_value is None or self.kv_value is None

    def bind(self, team: Team) -> None:
        super().bind(team)
        n, m = team.n_followers, team.nv
        kp, kv = self.kp_value, self.kv_value
        if kp is None or kv is None:
            # the neuro law's derived gains for this run (docs/tuning.md), so that
            # `--set controller=pd` compares like with like
            from mrms.control.neuro import NeuroSyncConfig

            # one settings object per (kp, kv) given, so that a re-bind reuses the derivation
            if (self._pd_settings is None or self._pd_settings[0] is not kp
                    or self._pd_settings[1] is not kv):
                self._pd_settings = (kp, kv, NeuroSyncConfig(kp=kp, kv=kv))
            derived, _ = self._derived_settings(self._pd_settings[2], team)
            kp, kv = derived.kp, derived.kv
        self._kp_used, self._kv_used = kp, kv
        self.kp = gain_array("kp", kp, n, m)
        self.kv = gain_array("kv", kv, n, m)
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
        kp = getattr(self, "_kp_used", self.kp_value)
        kv = getattr(self, "_kv_used", self.kv_value)
        return {"name": self.name, "kp": None if kp is None else np.asarray(kp).tolist(),
                "kv": None if kv is None else np.asarray(kv).tolist(), "mode": self.mode,
                "sweeps": self.sweeps,
                "derived": [k for k, v in (("kp", self.kp_value), ("kv", self.kv_value))
                            if v is None]}

    def to_config(self) -> dict[str, Any]:
        """The ``controller`` table that builds this law again (the gains in use)."""
        d = self.describe()
        d.pop("derived")
        return d


class PDController(_Consensus):
    """Consensus feedback only (39), no networks: τ3 = H⁻¹(−Kp E_p − Kv E_v)."""

    name: ClassVar[str] = "pd"

    def compute(self, state: TeamState, adaptive: dict[str, FloatArray], tau: FloatArray,
                d_adaptive: dict[str, FloatArray]) -> None:
        tau3 = self._tau3_from(state, None)
        self.nominal.rnea(state.q, state.v, tau3, tau)

    def kernel(self, state: TeamState, adaptive: dict[str, FloatArray], tau: FloatArray,
               d_adaptive: dict[str, FloatArray], *, threads: int = 1,
               acceleration: FloatArray | None = None) -> Kernel | None:
        """:meth:`compute` bound to these arrays (one batched nominal RNEA)."""
        from mrms.control._kernels import PDKernel

        return PDKernel(self, state, tau, threads, acceleration)


class ConventionalController(_Consensus):
    """The paper's Case 3 law: ĥ = κ_h h, leader acceleration κ_a q̈_l."""

    name: ClassVar[str] = "conventional"

    config_class: ClassVar[type[Any] | None] = ConventionalConfig

    def __init__(self, config: ConventionalConfig | None = None, **changes: Any) -> None:
        super().__init__(config, **changes)
        self.h_factor = float(self.config.h_factor)
        self.leader_acc_factor = float(self.config.leader_acc_factor)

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

    def friction_cancelled(self) -> float:
        """κ_h: the law cancels that fraction of the true h, friction included (q̈ = τ3 +
        (1 − κ_h) h up to the M0 / M_t mixing of the solve)."""
        return self.h_factor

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

    def friction_cancelled(self) -> float:
        """1: the true plant's inverse dynamics cancel its friction exactly (q̈ = τ3)."""
        return 1.0

    def leader_acceleration_estimate(
        self, state: TeamState, adaptive: dict[str, FloatArray]
    ) -> FloatArray:
        return state.a_leader.copy()


