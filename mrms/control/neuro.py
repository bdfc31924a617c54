r"""The paper's neuro-agent synchronized controller (Sections 3–4).

For follower i (0-based row i of every array), with errors (11):

* compensator (25): ``ĥ_i = θ̂_i φ_i(x_i)``, ``x_i`` = ``[e_i^p, e_i^v]``
  (the paper), ``[s_i, q̇_i]`` (the arm's own state) or both;
* leader-acceleration estimator (32): ``â_l = θ̂_l φ_l(x_l)``, ``x_l = [s_l, q̇_l]``
  (continuous joints: ``s`` is the angle unwrapped around the home pose,
  ``s_home + (q ⊖ q_home)``, so the inputs do not jump by 2π at ±π);
* synchronizing term (37)–(39): ``T = H⁻¹ (b ⊗ â_l − Kp E_p − Kv E_v)``;
* torque (29): ``τ_i = C0 q̇_i + G0 + M0 (τ3_i − ĥ_i)``, computed as one RNEA
  at the commanded acceleration ``τ3_i − ĥ_i``;
* adaptive laws (42), (44) with the standard projection (see
  :mod:`mrms.control.adaptive`): with ``S = P21 E_p + P22 E_v``,
  ``θ̂̇_i = −r_f (B1ᵀP𝔼)_i φ_iᵀ = r_f (Hᵀ S)_i φ_iᵀ`` and
  ``θ̂̇_l = −r_l (Σ_i b_i S_i) φ_lᵀ``; ``r = 1/Γ`` (``rate="inverse"``, the
  paper's literal reading) or ``r = Γ`` (``rate="direct"``).

Weights are held as one batched tensor ``theta_f`` of shape
``(n, m, n_features)`` and ``theta_l`` of shape ``(1, m, n_features_l)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.control import adaptive as _ad
from mrms.control import lyapunov as _ly
from mrms.control._feedback import (
    ConsensusSolver,
    NominalDynamics,
    check_consensus,
    check_gain,
    check_positive,
    gain_array,
)
from mrms.control._memory import joined
from mrms.control.base import Controller, ReceivedLeader, TeamState
from mrms.control.rbf import RBFNetwork, RBFSpec
from mrms.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.kernel import Kernel
    from mrms.team.team import Team

__all__ = ["DERIVED_FIELDS", "NN_INPUTS", "NeuroSyncConfig", "NeuroSyncController"]

FloatArray = NDArray[np.float64]

#: Choices of the follower network's input.
NN_INPUTS: tuple[str, ...] = ("error", "state", "both")
RATES: tuple[str, ...] = ("direct", "inverse")


#: Fields of :class:`NeuroSyncConfig` that may be left unset (None) and derived from the arm.
DERIVED_FIELDS: tuple[str, ...] = ("kp", "kv", "gamma_f", "gamma_l", "q_p", "q_v", "m_theta_f",
                                   "m_theta_l", "rbf_f", "rbf_l", "error_scale")


@dataclass(frozen=True)
class NeuroSyncConfig:
    """Parameters of :class:`NeuroSyncController` (the paper leaves most open).

    Every field left at None is derived from the arm, the leader's trajectory and
    the run when the controller is bound to a team (:mod:`mrms.control.tuning`,
    ``docs/tuning.md``); the paper scenarios write the paper's numbers explicitly.

    Attributes:
        kp: Position gain Kp (number, per joint, or (n, m)); paper: 2. None: 2 ω²
            for the derived bandwidth ω per joint.
        kv: Velocity gain Kv; paper: 10. None: 3 ω (with ``kp`` given: ω = sqrt(kp / 2)).
        gamma_f: Γf of the follower compensators; paper: 20. None: scaled to the
            feature energy of the compensator's network.
        gamma_l: Γl of the leader estimator; paper: 20. None: likewise.
        rate: ``"inverse"`` (rate 1/Γ, the paper read literally) or
            ``"direct"`` (rate Γ).
        q_p: Q's position block (Q = diag(q_p I, q_v I)); a number or one value per
            joint; the paper's Example 1 has Q = 5 I. None: derived per joint.
        q_v: Q's velocity block. None: ``q_p / ω²``.
        m_theta_f: Projection radius M_θ of each follower's weights.
        m_theta_l: Projection radius of the leader estimator's weights.
        nn_input: ``"error"`` (paper: [e_p, e_v]), ``"state"`` ([s, q̇]) or ``"both"``.
        rbf_f: Follower network layout: an :class:`RBFSpec` or a table of its fields
            (converted and checked here). None: 7 nodes per joint on the diagonal of
            the initial error box. A spec without ``input_scale``/``input_center``
            gets the box derived for its input.
        rbf_l: Leader estimator layout, likewise. None: a 5 × 5 grid per joint over
            the leader trajectory's range of (s_j, q̇_j).
        error_scale: Half-width of the follower error box [rad] of a derived ``rbf_f``
            (None: the largest initial error (11)).
        mode: ``"centralized"`` (H factorized once) or ``"distributed"``.
        sweeps: Jacobi sweeps per evaluation in distributed mode.
        tuning: What the derivation aims at: a :class:`~mrms.control.tuning.TuningTargets`
            or a table of its fields (bandwidth, effort margin, ...). None: defaults.
    """

    kp: Any = None
    kv: Any = None
    gamma_f: float | None = None
    gamma_l: float | None = None
    rate: str = "direct"
    q_p: Any = None
    q_v: Any = None
    m_theta_f: float | None = None
    m_theta_l: float | None = None
    nn_input: str = "error"
    rbf_f: RBFSpec | None = None
    rbf_l: RBFSpec | None = None
    error_scale: float | None = None
    mode: str = "centralized"
    sweeps: int = 50
    tuning: Any = None

    def __post_init__(self) -> None:
        for name in ("gamma_f", "gamma_l", "m_theta_f", "m_theta_l", "error_scale"):
            if getattr(self, name) is not None:
                check_positive(name, getattr(self, name))
        for name, choices in (("rate", RATES), ("nn_input", NN_INPUTS)):
            _v.choice(getattr(self, name), _v.key("controller", name), choices)
        check_consensus(self)                       # kp, kv (None: derived), mode, sweeps
        for name in ("q_p", "q_v"):
            if getattr(self, name) is not None:
                check_gain(name, getattr(self, name))
        for name in ("kp", "kv", "q_p", "q_v"):
            if isinstance(getattr(self, name), list):  # frozen: hold sequences as tuples
                object.__setattr__(self, name, _as_tuple(getattr(self, name)))
        for name in ("rbf_f", "rbf_l"):  # a table (from TOML or a dict) becomes an RBFSpec
            value = getattr(self, name)
            if isinstance(value, Mapping):
                object.__setattr__(self, name, RBFSpec.from_dict(
                    value, key=_v.key("controller", name)))
            elif value is not None and not isinstance(value, RBFSpec):
                raise ConfigError(f"{_v.key('controller', name)} must be an RBFSpec, a table "
                                  f"of its fields or None, got {value!r}")
        if self.tuning is not None:
            from mrms.control.tuning import TuningTargets

            object.__setattr__(self, "tuning", TuningTargets.from_dict(self.tuning))

    @property
    def unset(self) -> tuple[str, ...]:
        """The fields left to the derivation (None), in :data:`DERIVED_FIELDS` order."""
        out = [k for k in DERIVED_FIELDS if getattr(self, k) is None]
        f = self.rbf_f
        if f is not None and f.input_scale is not None and f.input_center is not None:
            # error_scale only sizes a derived compensator box
            out = [k for k in out if k != "error_scale"]
        for k in ("rbf_f", "rbf_l"):
            spec = getattr(self, k)
            if spec is not None and (spec.input_scale is None or spec.input_center is None):
                out.append(f"{k}.box")
        return tuple(out)

    def with_(self, **changes: Any) -> NeuroSyncConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (TOML-friendly; unset fields left out)."""
        return _v.to_table(self, _plain_field)


def _plain_field(name: str, value: Any) -> Any:
    """A :class:`NeuroSyncConfig` field as plain data: networks and tuning targets as
    their tables, arrays and tuples as (nested) lists."""
    if isinstance(value, RBFSpec) or name == "tuning":
        return value.to_dict()
    if isinstance(value, (tuple, np.ndarray)):
        return np.asarray(value).tolist()
    return value


def _as_tuple(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return tuple(_as_tuple(v) for v in value)
    return value


class NeuroSyncController(Controller):
    """The neuro-agent law (29), (37)–(39), (42)–(45). See the module docstring."""

    name: ClassVar[str] = "neuro"
    config_class: ClassVar[type[Any] | None] = NeuroSyncConfig
    #: the leader estimator and feed-forward read the leader state each follower received
    #: (:meth:`compute`); :class:`~mrms.control._kernels.NeuroKernel` reads the live one
    reads_received_leader: ClassVar[bool] = True

    def __init__(self, config: NeuroSyncConfig | Mapping[str, Any] | None = None,
                 **kwargs: Any) -> None:
        super().__init__()
        if isinstance(config, Mapping):
            config = NeuroSyncConfig(**dict(config))
        elif config is not None and not isinstance(config, NeuroSyncConfig):
            raise ConfigError(f"NeuroSyncController needs a NeuroSyncConfig (or a table of its "
                              f"fields), got {type(config).__name__}")
        cfg = config if config is not None else NeuroSyncConfig(**kwargs)
        if config is not None and kwargs:
            cfg = replace(config, **kwargs)
        #: The settings as given (None fields are derived at :meth:`bind`).
        self.settings = cfg
        #: The settings in use: after :meth:`bind`, every field set.
        self.config = cfg
        #: How the unset fields were derived (:class:`mrms.control.tuning.Derivation`), or None.
        self.derivation: Any = None

    # ----------------------------------------------------------------- setup
    def bind(self, team: Team) -> None:
        """Derive unset settings, allocate networks, P blocks and workspaces for ``team``."""
        super().bind(team)
        self.config, self.derivation = self._derived_settings(self.settings, team)
        c = self.config
        n, m = team.n_followers, team.nv
        self.kp = gain_array("kp", c.kp, n, m)
        self.kv = gain_array("kv", c.kv, n, m)
        q_p = gain_array("q_p", c.q_p, n, m)
        q_v = gain_array("q_v", c.q_v, n, m)
        self.blocks = _ly.solve_lyapunov_blocks(self.kp, self.kv, q_p, q_v)
        self._q_min = float(min(q_p.min(), q_v.min()))
        assert c.m_theta_f is not None and c.m_theta_l is not None  # set by resolve_config
        #: projection radii ``(M_θf, M_θl)`` of the weight balls (43), (45)
        self.radius: tuple[float, float] = (float(c.m_theta_f), float(c.m_theta_l))
        self.rate_f = _ad.learning_rate(c.gamma_f, c.rate)  # type: ignore[arg-type]
        self.rate_l = _ad.learning_rate(c.gamma_l, c.rate)  # type: ignore[arg-type]
        s_home = team.leader.s_home
        in_dim = 4 * m if c.nn_input == "both" else 2 * m
        spec_f, spec_l = c.rbf_f, c.rbf_l
        assert spec_f is not None and spec_l is not None  # resolve_config sets both
        self.net_f = RBFNetwork.from_spec(spec_f, in_dim, m)
        self.net_l = RBFNetwork.from_spec(spec_l, 2 * m, m)
        self.solver = ConsensusSolver(team, c.mode, c.sweeps)
        self.nominal = NominalDynamics(team)
        self.b = team.topology.leader_gains.astype(float)
        # Continuous joints: TeamState.s wraps to (-pi, pi], which makes the "state"
        # inputs jump by 2 pi when a joint crosses pi (kinova's home is at pi). The
        # networks see the angle unwrapped around the home pose instead,
        # s_home + (q ⊖ q_home), continuous everywhere except opposite the home.
        self._arm = team.leader
        self._wrap = team.leader.has_continuous_joints
        self._q_home = np.array(team.leader.q_home, dtype=float)
        self._s_home = np.array(s_home, dtype=float)
        # workspaces
        self._x = np.zeros((n, in_dim))
        self._xl = np.zeros((1, 2 * m))
        self._phi = np.zeros((n, self.net_f.n_features))
        self._phil = np.zeros((1, self.net_l.n_features))
        self._h = np.zeros((n, m))
        self._al = np.zeros((1, m))
        self._rhs = np.zeros((n, m))
        self._tau3 = np.zeros((n, m))
        self._acc = np.zeros((n, m))
        self._S = np.zeros((n, m))
        self._g = np.zeros((n, m))

    def derives_settings(self) -> bool:
        """True when some settings are left to the derivation (the settings as given,
        so also before :meth:`bind`)."""
        return bool(self.settings.unset)

    def initial_state(self) -> dict[str, FloatArray]:
        """Zero weights: ``theta_f`` (n, m, N_f) and ``theta_l`` (1, m, N_l)."""
        assert self.team is not None
        n, m = self.team.n_followers, self.team.nv
        return {
            "theta_f": np.zeros((n, m, self.net_f.n_features)),
            "theta_l": np.zeros((1, m, self.net_l.n_features)),
        }

    # ------------------------------------------------------------- the law
    @property
    def unwraps_angles(self) -> bool:
        """True when the networks see continuous joints unwrapped around the home pose
        (:meth:`network_coordinates`) instead of :attr:`TeamState.s` (after :meth:`bind`)."""
        return bool(self._wrap)

    def network_coordinates(self, q: FloatArray) -> FloatArray:
        """The joint coordinates the networks see for configurations ``q`` (``(nq,)`` or
        ``(n, nq)``): ``s_home + (q ⊖ q_home)``, continuous at ±π (see :meth:`bind`)."""
        return self._s_home + self._arm.difference(self._q_home, q)

    def _inputs(self, st: TeamState) -> None:
        m = st.v.shape[1]
        mode = self.config.nn_input
        s, s_leader = st.s, st.s_leader
        if self._wrap:
            s_leader = self.network_coordinates(st.q_leader)
            if mode != "error":
                s = self.network_coordinates(st.q)
        x = self._x
        if mode in ("error", "both"):
            x[:, :m], x[:, m:2 * m] = st.e_p, st.e_v
        if mode == "state":
            x[:, :m], x[:, m:] = s, st.v
        elif mode == "both":
            x[:, 2 * m:3 * m], x[:, 3 * m:] = s, st.v
        self._xl[0, :m], self._xl[0, m:] = s_leader, st.v_leader

    def _leader_features(self, rx: ReceivedLeader) -> FloatArray:
        """``(n, N_l)`` leader-estimator features of the leader states the followers hold."""
        m = self._xl.shape[1] // 2
        n = rx.q.shape[0]
        x = np.empty((n, 2 * m))
        if self._wrap:
            x[:, :m] = self._s_home + self._arm.difference(self._q_home, rx.q)
        else:
            x[:, :m] = self._arm.to_coordinates(rx.q)
        x[:, m:] = rx.v
        return self.net_l.features(x)

    def compute(
        self,
        state: TeamState,
        adaptive: dict[str, FloatArray],
        tau: FloatArray,
        d_adaptive: dict[str, FloatArray],
    ) -> None:
        """Torques (29) and weight derivatives (42)/(44) with projection."""
        theta_f, theta_l = adaptive["theta_f"], adaptive["theta_l"]
        self._inputs(state)
        phi = self.net_f.features(self._x, out=self._phi)
        phil = self.net_l.features(self._xl, out=self._phil)
        h = self.net_f.output(theta_f, phi, out=self._h)          # (25): ĥ_i = θ̂_i φ_i
        rx = state.leader_rx
        rhs = self._rhs
        if rx is None:
            al = self.net_l.output(theta_l, phil, out=self._al)   # (32): â_l = θ̂_l φ_l
            # (37)-(39): H τ3 = b ⊗ â_l − Kp E_p − Kv E_v
            np.multiply(self.b[:, None], al, out=rhs)
        else:
            # network layer: follower i's estimator reads the leader state it received,
            # â_l^i = θ̂_l φ_l(x̂_l^i), and its feed-forward is b_i â_l^i where it holds one
            phil_rx = self._leader_features(rx)
            np.matmul(phil_rx, theta_l[0].T, out=rhs)
            rhs *= rx.gain[:, None]
        rhs -= self.kp * state.e_p
        rhs -= self.kv * state.e_v
        tau3 = self.solver.solve(rhs, self._tau3)
        # (29): τ_i = RNEA0(q_i, q̇_i, τ3_i − ĥ_i)
        np.subtract(tau3, h, out=self._acc)
        self.nominal.rnea(state.q, state.v, self._acc, tau)
        # adaptive laws: S = P21 E_p + P22 E_v, B1ᵀP𝔼 = −Hᵀ S, B2ᵀP𝔼 = bᵀ S
        S = self._S
        np.multiply(self.blocks.p12, state.e_p, out=S)
        S += self.blocks.p22 * state.e_v
        g = self.solver.transpose_apply(S, self._g)
        np.negative(g, out=g)                                     # g = B1ᵀP𝔼
        df = _ad.weight_derivative(g, phi, self.rate_f, self.net_f.mask, out=d_adaptive["theta_f"])
        _ad.projected_update(theta_f, df, self.radius[0], out=df)      # (42)-(43)
        if rx is None:
            gl = (self.b @ S)[None, :]                            # B2ᵀP𝔼, (1, m)
            dl = _ad.weight_derivative(gl, phil, self.rate_l, self.net_l.mask,
                                       out=d_adaptive["theta_l"])
        else:
            # (44) with every follower's own regressor: −r_l Σ_i b_i S_i φ_l(x̂_l^i)ᵀ
            dl = d_adaptive["theta_l"]
            np.matmul((rx.gain[:, None] * S).T, phil_rx, out=dl[0])
            dl *= -self.rate_l
            if self.net_l.mask is not None:
                dl *= self.net_l.mask
        _ad.projected_update(theta_l, dl, self.radius[1], out=dl)      # (44)-(45)

    def kernel(
        self,
        state: TeamState,
        adaptive: dict[str, FloatArray],
        tau: FloatArray,
        d_adaptive: dict[str, FloatArray],
        *,
        threads: int = 1,
        acceleration: FloatArray | None = None,
    ) -> Kernel | None:
        """:meth:`compute` bound to these arrays (:mod:`mrms.control._kernels`).

        With per-joint networks (follower or leader) the weights are the compact blocks
        of :meth:`kernel_state`. Every layout of both networks has a fast kernel.
        """
        from mrms.control._kernels import NeuroKernel, kernel_supported

        if not kernel_supported(self):
            return super().kernel(state, adaptive, tau, d_adaptive, threads=threads,
                                  acceleration=acceleration)
        return NeuroKernel(self, state, adaptive, tau, d_adaptive, threads, acceleration)

    def kernel_state(self, adaptive: dict[str, FloatArray]) -> dict[str, FloatArray]:
        """Per-joint networks: only the ``(·, m, N)`` diagonal weight blocks."""
        from mrms.control._kernels import compact_weights, kernel_supported

        if not kernel_supported(self):
            return adaptive
        return compact_weights(self, adaptive) or adaptive

    def project(self, adaptive: dict[str, FloatArray]) -> None:
        """Clip the weights back onto their balls after a discrete step."""
        # The total squared norm bounds every follower's: skip the exact test when far
        # inside (one norm for both weight sets when they are adjacent in memory and
        # share the radius, as in the simulator's state vector).
        theta_f, theta_l = adaptive["theta_f"], adaptive["theta_l"]
        rf, rl = self.radius
        cache = getattr(self, "_project_cache", None)
        if cache is None or cache[0] is not theta_f or cache[1] is not theta_l:
            both = joined(theta_f, theta_l) if rf == rl else None
            self._project_cache = cache = (theta_f, theta_l, both)
        both = cache[2]
        # (squared_norm: vdot runs more than 10,000 entries on every BLAS thread)
        if both is not None and _ad.squared_norm(both) <= rf * rf * _ad.CLIP_GATE:
            return
        for theta, radius in ((theta_f, rf), (theta_l, rl)):
            if _ad.squared_norm(theta) > radius * radius * _ad.CLIP_GATE:
                _ad.clip_to_ball(theta, radius)

    def leader_acceleration_estimate(
        self, state: TeamState, adaptive: dict[str, FloatArray]
    ) -> FloatArray:
        """``θ̂_l φ_l(x_l)``, shape ``(m,)``."""
        self._inputs(state)
        phil = self.net_l.features(self._xl)
        return self.net_l.output(adaptive["theta_l"], phil)[0].copy()

    def compensation(self, state: TeamState, adaptive: dict[str, FloatArray]) -> FloatArray:
        """``ĥ_i = θ̂_i φ_i``, shape ``(n, m)``."""
        self._inputs(state)
        phi = self.net_f.features(self._x)
        return self.net_f.output(adaptive["theta_f"], phi).copy()

    def to_config(self) -> dict[str, Any]:
        """``{"name": "neuro", **NeuroSyncConfig fields}`` (RBF specs as tables; None left out)."""

        def plain(v: Any) -> Any:
            if isinstance(v, dict):
                return {k: plain(x) for k, x in v.items() if x is not None}
            if isinstance(v, (list, tuple, np.ndarray)):
                return [plain(x) for x in v]
            return v.item() if isinstance(v, np.generic) else v

        return {"name": self.name, **plain(self.config.to_dict())}

    def describe(self) -> dict[str, Any]:
        """Parameters for the result metadata (learning-rate reading included)."""
        c = self.config
        d = c.to_dict()
        d["name"] = self.name
        d["derived"] = list(self.settings.unset)
        if self.derivation is not None:
            der = self.derivation
            d["derivation"] = {"bandwidth": list(der.bandwidth), "binding": list(der.binding),
                               "torque_estimate": list(der.torque_estimate),
                               "infeasible": list(der.infeasible), "notes": list(der.notes)}
        d["rate_f"] = self.rate_f
        d["rate_l"] = self.rate_l
        d["rate_reading"] = (
            "inverse: rate = 1/Γ (the paper's V read literally)" if c.rate == "inverse"
            else "direct: rate = Γ"
        )
        d["rbf_f"] = {**d.get("rbf_f", {}), "n_features": self.net_f.n_features}
        d["rbf_l"] = {**d.get("rbf_l", {}), "n_features": self.net_l.n_features}
        d["lambda_max_P"] = float(self.blocks.lambda_max())
        d["lambda_min_Q"] = self._q_min
        return d
