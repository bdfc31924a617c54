r"""Arm-aware defaults of the neuro-agent law: every unset setting derived from the arm.

The paper tunes one 2-link arm by hand (kp = 2, kv = 10, Γ = 20). Its numbers do not
carry over to other arms (``docs/high-dof.md``), so a setting the user leaves unset
is derived from three things only: the arm's nominal model and limits, the leader's
trajectory and the run (step ``dt``, the followers' seeded start offsets, topology).
``docs/tuning.md`` documents every formula; in short, per joint ``j``:

Loop shape (:func:`loop_shape`)
    The linearized joint loop with its adaptive term,
    ``s³ + kv s² + (kp + kd) s + ki`` (``kd = x p22``, ``ki = x p12``, ``x = Γ ‖φ‖²``),
    gets the poles ``(s + ω/κ)(s² + 2ζω s + ω²)``, the share ``f`` of the stiffness
    acting at once: ``kv = (1/κ + 2ζ) ω``, ``kp = f (1 + 2ζ/κ) ω²``,
    ``kd = (1 − f)(1 + 2ζ/κ) ω²``, ``ki = ω³/κ``.

Bandwidth ``ω_j`` [rad/s]
    The largest the step (``ω_j <= c_dt / dt``) and every follower arm's velocity and
    effort limits allow, for the run's own start transient (the linearized team loop
    with the topology's modes and the leader estimate, from
    :func:`mrms.team.start.start_offsets`): ``max_t |q̇_l,j + δ̇_ij| <= ρ_v q̇_max,ij``
    and ``max_t |Σ_k M0_jk u_ik| + L_ij <= ρ τ_max,ij`` with ``L_ij`` the path's own
    load (gravity, Coriolis, ``Σ_k |M0_jk| max|q̈_l,k|``). A joint whose limit cannot
    carry ``L_ij`` even with zero gains is reported as infeasible; one that gets less
    than the trajectory and model error ask for (``max(k_T ω_traj, ω_M,j, ω_min)``) is
    a note. A user-given ``tuning.bandwidth`` replaces the derived one.

Q and rates
    ``x = 2 kp ki / q_p`` and ``q_v = q_p (kd kv / ki − 1) / kp``; one rate per network
    ``Γ = x_ref / ‖φ‖²`` (the reference joint, of median ω, at ``q_p = q_ref = 5``) and
    ``q_p,j = 2 kp_j ki_j / x_ref``; the leader estimator's rate is divided by the
    number of followers that hear the leader (``Σ b_i²``).

Networks
    Leader estimator: one 5 × 5 grid per joint over ``(s_j, q̇_j)`` on the trajectory's
    range padded by 10 %, width 0.7 of the half-width (it represents the paper's leader
    acceleration; the diagonal "line" cannot). Compensator with error inputs: the same
    grid over the error box ``±E0`` rad, ``±Ev0`` rad/s (``E0`` the largest initial error
    (11)). Projection radii: ``c_M = 10`` times the weight norm that carries the
    leader's acceleration and the model error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.neuro import NeuroSyncConfig
    from mrms.robots.arm import Arm
    from mrms.team.topology import Topology
    from mrms.trajectories.base import Trajectory

__all__ = ["Derivation", "TuningTargets", "derive_settings", "resolve_config",
           "suggest_settings"]

FloatArray = NDArray[np.float64]

#: Number of trajectory samples the ranges and feature energies are taken over.
N_SAMPLES = 2001
#: Shortest time span [s] over which the trajectory's range is taken.
MIN_HORIZON = 20.0
#: Poses along the trajectory at which M0, G0 and C0 q̇ are evaluated for the effort bound.
N_POSES = 24


@dataclass(frozen=True)
class TuningTargets:
    """What the derivation aims at (``docs/tuning.md``); every field has a documented default.

    Attributes:
        bandwidth: Closed-loop bandwidth ω [rad/s], one number or one per joint; None:
            the largest the step, the effort and the velocity limits allow, per joint.
        damping: ``ζ`` of the loop's complex pole pair.
        integral_ratio: ``κ``: the adaptive (integral) pole sits at ``−ω/κ``.
        stiffness_share: ``f``: share of the loop stiffness acting at once (``kp``); the
            rest (``x p22``) builds up through the adaptation, which keeps the start
            transient small.
        trajectory_factor: ``k_T``: bandwidth at least this many times the trajectory's
            frequency.
        model_error: ``ε``: relative model error the PD part alone should reject.
        pd_residual: ``e_pd`` [rad]: the PD residual allowed for that model error.
        min_bandwidth: ``ω_min`` [rad/s].
        step_factor: ``c_dt``: the bandwidth is at most ``c_dt / dt``.
        effort_margin: ``ρ``: fraction of each effort limit the initial transient may use.
        velocity_margin: Fraction of each velocity limit the leader's speed plus the
            transient may use.
        velocity_limits: False: the velocity limits do not cap the bandwidth (the
            verdict still reports a run that exceeds them).
        q_ref: Q's position weight at the reference joint (the paper's 5).
        leader_grid: Nodes per axis of the leader estimator's per-joint grid.
        leader_width: Gaussian width of those nodes, in units of the box half-width.
        follower_nodes: Nodes per joint of the compensator with ``follower_layout="line"``.
        follower_layout: The compensator's per-joint layout over the error box: ``"grid"``
            (the leader estimator's grid and width) or ``"line"`` (``follower_nodes`` on the
            diagonal, width 1).
        radius_factor: Projection radius as a multiple of the weight norm needed.
    """

    bandwidth: float | tuple[float, ...] | None = None
    damping: float = 0.7
    integral_ratio: float = 4.0
    stiffness_share: float = 0.2
    trajectory_factor: float = 10.0
    model_error: float = 0.2
    pd_residual: float = 0.05
    min_bandwidth: float = 2.0
    step_factor: float = 0.05
    effort_margin: float = 0.8
    velocity_margin: float = 0.9
    velocity_limits: bool = True
    q_ref: float = 5.0
    leader_grid: int = 5
    leader_width: float = 0.7
    follower_nodes: int = 7
    follower_layout: str = "grid"
    radius_factor: float = 10.0

    def __post_init__(self) -> None:
        for name in ("damping", "integral_ratio", "stiffness_share", "trajectory_factor",
                     "model_error", "pd_residual", "min_bandwidth", "step_factor",
                     "effort_margin", "velocity_margin", "q_ref", "leader_width",
                     "radius_factor"):
            _positive(f"tuning.{name}", getattr(self, name))

        if isinstance(self.bandwidth, (list, tuple)):
            object.__setattr__(self, "bandwidth", tuple(self.bandwidth))
            if not self.bandwidth:
                raise ConfigError("tuning.bandwidth must not be empty")
            for k, w in enumerate(self.bandwidth):
                _positive(f"tuning.bandwidth[{k}]", w)
        elif self.bandwidth is not None:
            _positive("tuning.bandwidth", self.bandwidth)
        for name in ("effort_margin", "stiffness_share", "velocity_margin"):
            _v.real(getattr(self, name), f"tuning.{name}", 0, 1, low_open=True)
        _v.choice(self.follower_layout, "tuning.follower_layout", ("grid", "line"))
        _v.boolean(self.velocity_limits, "tuning.velocity_limits")
        for name in ("leader_grid", "follower_nodes"):
            _v.integer(getattr(self, name), f"tuning.{name}", 1)


    @classmethod
    def from_dict(cls, data: Any) -> TuningTargets:
        """From a table of its fields (``controller.tuning``); unknown keys are refused."""
        if isinstance(data, TuningTargets):
            return data
        return _v.from_table(cls, data, "controller.tuning")

    def to_dict(self) -> dict[str, Any]:
        """Plain data (tuples as lists, unset bandwidth left out)."""
        d = asdict(self)
        if d["bandwidth"] is None:
            d.pop("bandwidth")
        elif isinstance(d["bandwidth"], tuple):
            d["bandwidth"] = list(d["bandwidth"])
        return d


def _positive(key: str, value: Any) -> None:
    _v.real(value, key, 0, low_open=True)


@dataclass(frozen=True)
class Derivation:
    """The derived settings and how each came about.

    Attributes:
        config: Keyword arguments of :class:`~mrms.control.neuro.NeuroSyncConfig`, all set.
        bandwidth: ω per joint [rad/s].
        binding: Per joint, what set ω: ``"trajectory"``, ``"model"``, ``"minimum"``,
            ``"target"`` (user bandwidth), ``"step"`` or ``"effort"``.
        torque_estimate: Worst-case |τ| per joint [N·m] of the initial transient.
        effort_limits: The arm's effort limits [N·m] (inf where none).
        infeasible: One sentence per joint whose effort limit cannot carry gravity and
            the trajectory even with zero gains.
        notes: Other findings in words (e.g. a bandwidth the step does not allow).
        inputs: The numbers the derivation used (ω_traj, ranges, a_g, A, E0, ...).
    """

    config: dict[str, Any]
    bandwidth: tuple[float, ...]
    binding: tuple[str, ...]
    torque_estimate: tuple[float, ...]
    effort_limits: tuple[float, ...]
    infeasible: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    inputs: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (for result metadata and ``mrms config show --defaults``)."""
        return asdict(self)


def _trajectory_samples(trajectory: Trajectory, horizon: float) -> tuple[FloatArray, ...]:
    ts = np.linspace(0.0, horizon, N_SAMPLES)
    s, v, a = trajectory.sample(ts)
    return np.asarray(s, float), np.asarray(v, float), np.asarray(a, float)


def _dynamics_along(arm: Arm, s: FloatArray, v: FloatArray) -> tuple[FloatArray, ...]:
    """Max over poses along the path of |M0|, |G0|, |C0 q̇| and |M0⁻¹ G0|."""
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    idx = np.unique(np.linspace(0, len(s) - 1, N_POSES).astype(int))
    m = arm.nv
    Mabs, Gabs, Cabs, ag = np.zeros((m, m)), np.zeros(m), np.zeros(m), np.zeros(m)
    zero = np.zeros(m)
    for k in idx:
        q = arm.from_coordinates(s[k])
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        G = np.array(pin.computeGeneralizedGravity(model, data, q))
        C = np.array(pin.rnea(model, data, q, v[k], zero)) - G
        Mabs = np.maximum(Mabs, np.abs(M))
        Gabs = np.maximum(Gabs, np.abs(G))
        Cabs = np.maximum(Cabs, np.abs(C))
        ag = np.maximum(ag, np.abs(np.linalg.solve(M, G)))
    return Mabs, Gabs, Cabs, ag


@dataclass(frozen=True)
class LoopShape:
    """The closed-loop poles of one joint, for ω = 1 rad/s (:func:`loop_shape`).

    Characteristic polynomial ``(s + ω/κ)(s² + 2ζω s + ω²) = s³ + kv s² + (kp + kd) s + ki``
    of the linearized joint loop with the adaptive term (``kd = x p22``, ``ki = x p12``),
    the instantaneous stiffness being the share ``f`` of ``kp + kd``. ``peak_acc`` and
    ``peak_vel`` are the largest commanded acceleration and speed of the response to a
    unit initial offset (times ω² δ0 and ω δ0 for bandwidth ω and offset δ0).
    """

    kp: float
    kv: float
    kd: float
    ki: float
    peak_acc: float
    peak_vel: float


def loop_shape(damping: float, integral_ratio: float, stiffness_share: float) -> LoopShape:
    """:class:`LoopShape` for ω = 1 (poles ``−1/κ`` and ``−ζ ± i sqrt(1 − ζ²)``)."""
    a = 1.0 / integral_ratio
    kv = a + 2.0 * damping
    stiff = 1.0 + 2.0 * damping * a
    ki = a
    kp = stiffness_share * stiff
    kd = stiff - kp
    # response to δ(0) = 1 of x = [δ, δ̇, ĥ]: δ̈ = −kp δ − kv δ̇ − ĥ, ĥ̇ = ki δ + kd δ̇
    A = np.array([[0.0, 1.0, 0.0], [-kp, -kv, -1.0], [ki, kd, 0.0]])
    lam, V = np.linalg.eig(A)
    c = np.linalg.solve(V, np.array([1.0, 0.0, 0.0]))
    ts = np.linspace(0.0, 30.0 * integral_ratio, 20001)
    X = ((V * c) @ np.exp(np.outer(lam, ts))).real           # (3, T)
    u = -kp * X[0] - kv * X[1] - X[2]
    return LoopShape(kp=kp, kv=kv, kd=kd, ki=ki, peak_acc=float(np.max(np.abs(u))),
                     peak_vel=float(np.max(np.abs(X[1]))))


def _limit(values: Any) -> FloatArray:
    """Limits with ``inf`` where none (or not positive)."""
    arr = np.asarray(values, dtype=float)
    return np.where(np.isfinite(arr) & (arr > 0), arr, np.inf)


def _mass_matrix(arm: Arm, s: FloatArray) -> FloatArray:
    import pinocchio as pin

    data = arm.model.createData()
    M = pin.crba(arm.model, data, arm.from_coordinates(s))
    return np.triu(M) + np.triu(M, 1).T


class _StartTransient:
    """The team's start transient in the linearized loop, for any bandwidths.

    Per joint k the followers' offsets ``δ`` (n), their rates, the compensators' outputs
    ``ĥ`` (n) and the leader estimate ``â`` obey (``G = HᵀH``)::

        δ̈ = −kp δ − kv δ̇ − ĥ + â 1,   ĥ̇ = G (ki δ + kd δ̇),   â̇ = −bᵀH (ki δ + kd δ̇) / bᵀb

    from the run's start offsets (:func:`mrms.team.start.start_offsets`), with the gains
    of :class:`LoopShape` at bandwidth ω. With the time scaled by ω the system does not
    depend on ω, so one unit response per joint serves every ω:
    ``u(t) = ω² U_δ(ωt) + ω U_v(ωt)`` and ``δ̇(t) = ω D_δ(ωt) + D_v(ωt)``.
    """

    #: Dimensionless time span and steps of the unit responses.
    TAU_END, N_TAU = 25.0, 600

    def __init__(self, shape: LoopShape, H: FloatArray, b: FloatArray, d0: FloatArray,
                 dv0: FloatArray, trajectory: Any) -> None:
        from scipy.linalg import expm

        n, m = d0.shape
        G = H.T @ H
        bb = float(b @ b)
        c = (b @ H) / bb
        N = 3 * n + 1
        A = np.zeros((N, N))
        i_d, i_v, i_h, i_a = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n), 3 * n
        A[i_d, i_v] = np.eye(n)
        A[i_v, i_d] = -shape.kp * np.eye(n)
        A[i_v, i_v] = -shape.kv * np.eye(n)
        A[i_v, i_h] = -np.eye(n)
        A[i_v, i_a] = 1.0
        A[i_h, i_d] = shape.ki * G
        A[i_h, i_v] = shape.kd * G
        A[i_a, i_d] = -shape.ki * c
        A[i_a, i_v] = -shape.kd * c
        self.tau = np.linspace(0.0, self.TAU_END, self.N_TAU)
        step = expm(A * (self.tau[1] - self.tau[0]))
        out_u = -shape.kp * np.eye(N)[i_d] - shape.kv * np.eye(N)[i_v] - np.eye(N)[i_h] \
            + np.outer(np.ones(n), np.eye(N)[i_a])
        # unit responses per joint: U (m, n, T) for δ0 and for v0, D likewise
        self.U_d = np.zeros((m, n, self.N_TAU))
        self.U_v = np.zeros((m, n, self.N_TAU))
        self.D_d = np.zeros((m, n, self.N_TAU))
        self.D_v = np.zeros((m, n, self.N_TAU))
        Z = np.zeros((N, 2 * m))
        Z[i_d, :m] = d0
        Z[i_v, m:] = dv0
        for t in range(self.N_TAU):
            u = out_u @ Z
            self.U_d[:, :, t], self.U_v[:, :, t] = u[:, :m].T, u[:, m:].T
            self.D_d[:, :, t], self.D_v[:, :, t] = Z[i_v, :m].T, Z[i_v, m:].T
            Z = step @ Z
        self.trajectory = trajectory
        self.n, self.m = n, m

    def _grid(self, omega: FloatArray) -> FloatArray:
        t = np.unique(np.concatenate([self.tau / max(float(w), 1e-6) for w in omega]))
        return t[t <= self.TAU_END / max(float(np.min(omega)), 1e-6)]

    def accelerations(self, omega: FloatArray, t: FloatArray) -> FloatArray:
        """Commanded accelerations ``u`` (n, m, T) on the physical times ``t``."""
        out = np.zeros((self.n, self.m, t.size))
        for k, w in enumerate(omega):
            tau = w * t
            for i in range(self.n):
                out[i, k] = (w * w * np.interp(tau, self.tau, self.U_d[k, i], right=0.0)
                             + w * np.interp(tau, self.tau, self.U_v[k, i], right=0.0))
        return out

    def speed(self, k: int, w: float) -> float:
        """Largest ``|q̇_l,k(t) + δ̇_ik(t)|`` over followers and the transient [rad/s]."""
        t = self.tau / max(w, 1e-6)
        _, v, _ = self.trajectory.sample(t)
        rate = (w * np.array([np.interp(w * t, self.tau, self.D_d[k, i]) for i in range(self.n)])
                + np.array([np.interp(w * t, self.tau, self.D_v[k, i]) for i in range(self.n)]))
        return float(np.max(np.abs(np.asarray(v)[:, k][None, :] + rate)))

    def loads(self, omega: FloatArray, M: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Peak ``|Σ_k M_i,jk u_ik(t)|`` (n, m) and each joint's part ``max_t |M_i,jk u_ik|``
        (n, m, m) for follower i's mass matrix at its start pose."""
        t = self._grid(omega)
        u = self.accelerations(omega, t)                         # (n, m, T)
        tau = np.einsum("ijk,ikt->ijt", M, u)
        # follower by follower: the products are (m, m, T) at a time, not (n, m, m, T)
        # (8 Pandas: 12.5 MiB at once; 4096 would have needed 6.4 GB)
        parts = np.stack([np.max(np.abs(M[i, :, :, None] * u[i, None, :, :]), axis=2)
                          for i in range(M.shape[0])])
        return np.max(np.abs(tau), axis=2), parts


def derive_settings(
    arm: Arm,
    trajectory: Trajectory,
    *,
    topology: Topology | None = None,
    dt: float = 1e-3,
    duration: float | None = None,
    initial_offset: float = 0.1,
    initial_velocity: float = 0.0,
    initial_seed: int = 1,
    nn_input: str = "error",
    targets: TuningTargets | None = None,
    error_scale: float | None = None,
    followers: Sequence[Arm] | None = None,
) -> Derivation:
    """Derive every setting of the neuro-agent law for ``arm`` following ``trajectory``.

    Args:
        arm: The (leader's) arm; its nominal model and limits.
        trajectory: The leader's desired trajectory (joint coordinates).
        topology: The team's topology (for the error box); None: one follower that
            hears the leader.
        dt: Integration step [s].
        duration: Run length [s] over which the trajectory's range is taken
            (None: 20 s).
        initial_offset: Followers' initial position offset δ0 [rad].
        initial_velocity: Followers' initial velocity offset v0 [rad/s].
        initial_seed: Seed of the followers' start offsets (the start transient is that of
            the very offsets a run with this seed has, :mod:`mrms.team.start`).
        nn_input: The compensator's input (``"error"``, ``"state"``, ``"both"``).
        targets: :class:`TuningTargets` (default: the documented defaults).
        error_scale: Half-width [rad] of the compensator's error box (None: the largest
            initial error (11)).
        followers: The followers' arms, if they differ from ``arm``: every distinct one
            caps the bandwidth by its own effort and velocity limits (one set of gains).

    Returns:
        The :class:`Derivation`.

    Raises:
        ConfigError: Bad arguments (message names them).
    """
    tg = targets or TuningTargets()
    _positive("dt", dt)
    if duration is not None:
        _positive("duration", duration)
    if initial_offset < 0 or initial_velocity < 0:
        raise ConfigError("initial_offset and initial_velocity must be >= 0")
    m = arm.nv
    if trajectory.dof != m:
        raise ConfigError(f"the trajectory has {trajectory.dof} joints, the arm {arm.name!r} "
                          f"has {m}")
    # at least 20 s, so that a short run still sees the trajectory's whole range
    horizon = max(float(duration), MIN_HORIZON) if duration is not None else MIN_HORIZON
    s, v, a = _trajectory_samples(trajectory, horizon)
    rms_v = np.sqrt(np.mean(v**2, axis=0))
    rms_a = np.sqrt(np.mean(a**2, axis=0))
    moving = rms_v > 1e-9
    omega_traj = float(np.max(rms_a[moving] / rms_v[moving])) if moving.any() else 0.0
    A = np.max(np.abs(a), axis=0)
    shape = loop_shape(tg.damping, tg.integral_ratio, tg.stiffness_share)
    if topology is not None:
        H = np.asarray(topology.H, dtype=float)
        b = np.asarray(topology.leader_gains, dtype=float)
    else:
        H, b = np.ones((1, 1)), np.ones(1)
    n = H.shape[0]
    w_traj = tg.trajectory_factor * omega_traj
    w_step = tg.step_factor / dt
    notes: list[str] = []
    infeasible: list[str] = []
    arms_of = list(followers) if followers else [arm]
    arms_of = [arms_of[i % len(arms_of)] for i in range(n)]        # follower i's arm
    for f in arms_of:
        if f.nv != m:
            raise ConfigError(f"follower arm {f.name!r} has {f.nv} joints, the leader {m}")
    distinct: list[Arm] = []
    for f in arms_of:
        if not any(f is g for g in distinct):
            distinct.append(f)
    # the run's start (mrms.team.start): the very offsets the followers will have
    from mrms.team.start import start_offsets

    s0, dv0 = start_offsets(n, s[0], arm.lower_limits, arm.upper_limits,
                            offset=initial_offset, seed=initial_seed, velocity=initial_velocity)
    d0 = s0 - s[0][None, :]
    # per follower: effort and velocity limits, M0 at its start pose, the load of the path
    ag = np.zeros(m)
    along: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
    for f in distinct:
        Mabs, Gabs, Cabs, ag_f = _dynamics_along(f, s, v)
        ag = np.maximum(ag, ag_f)
        along[id(f)] = (Mabs, Gabs + Cabs + Mabs @ A, ag_f)
    eff = np.array([_limit(f.effort_limits) for f in arms_of])           # (n, m)
    vmax = np.array([_limit(f.velocity_limits) for f in arms_of])
    base = np.array([along[id(f)][1] for f in arms_of])                  # (n, m)
    M_start = np.array([_mass_matrix(f, s0[i]) for i, f in enumerate(arms_of)])  # (n, m, m)
    budget = tg.effort_margin * eff
    label = {id(f): (f"{f.name} " if len(distinct) > 1 else "") for f in distinct}
    seen: set[tuple[int, int]] = set()
    for i, f in enumerate(arms_of):
        for j in range(m):
            key = (id(f), j)
            if key in seen:
                continue
            seen.add(key)
            if np.isfinite(budget[i, j]) and base[i, j] >= budget[i, j]:
                infeasible.append(
                    f"{label[id(f)]}joint {f.joint_names[j]!r}: gravity, Coriolis and the "
                    f"trajectory need {base[i, j]:.3g} N·m, more than {tg.effort_margin:g} × "
                    f"its effort limit {eff[i, j]:.3g} N·m; no gains keep this joint within "
                    "its limit (slow or shrink the trajectory, or set sim.torque_limits to "
                    "saturate)")
            v_peak = float(np.max(np.abs(v[:, j])))
            if np.isfinite(vmax[i, j]) and v_peak > tg.velocity_margin * vmax[i, j]:
                infeasible.append(
                    f"{label[id(f)]}joint {f.joint_names[j]!r}: the trajectory itself moves at "
                    f"{v_peak:.3g} rad/s, above {tg.velocity_margin:g} × its velocity limit "
                    f"{vmax[i, j]:.3g} rad/s")
    start = _StartTransient(shape, H, b, d0, dv0, trajectory)
    omega = np.full(m, w_step)
    binding = ["step"] * m
    # speed: max_t |q̇_l,j(t) + δ̇_ij(t)| <= velocity_margin × v_max (each joint on its own)
    if tg.velocity_limits and initial_offset + initial_velocity > 0:
        vroom = tg.velocity_margin * vmax
        for j in range(m):
            if not np.all(np.isfinite(vroom[:, j])):
                continue
            if start.speed(j, omega[j]) <= np.min(vroom[:, j]):
                continue
            lo, hi = 0.0, omega[j]
            for _ in range(40):                                    # bisection on ω_j
                mid = 0.5 * (lo + hi)
                if start.speed(j, mid) <= np.min(vroom[:, j]):
                    lo = mid
                else:
                    hi = mid
            omega[j], binding[j] = max(lo, 1e-3), "velocity"
    # effort: max_t |Σ_k M0_jk(q_i(0)) u_ik(t)| + path load <= effort_margin × τ_max
    room = budget - base
    active = np.isfinite(budget) & (room > 0)
    for _ in range(60):
        load, parts = start.loads(omega, M_start)                  # (n, m), (n, m, m)
        ratio = np.where(active, room / np.maximum(load, 1e-300), np.inf)
        if not np.any(ratio < 1.0 - 1e-9):
            break
        factor = np.ones(m)
        for i, j in zip(*np.nonzero(ratio < 1.0 - 1e-9), strict=True):
            share = parts[i, j] / max(float(np.max(parts[i, j])), 1e-300)
            factor = np.minimum(factor, ratio[i, j] ** (0.5 * np.clip(share, 0.0, 1.0)))
        lowered = factor < 1.0
        for k in np.flatnonzero(lowered):
            binding[k] = "effort"
        omega = omega * np.where(lowered, np.minimum(factor, 0.999), 1.0)
    load, _ = start.loads(omega, M_start)
    ratio = np.where(active, room / np.maximum(load, 1e-300), np.inf)
    worst = float(np.min(ratio)) if ratio.size else math.inf
    if worst < 1.0:                     # exact: every ω times λ scales every load by λ²
        omega = omega * math.sqrt(worst)
        binding = [("effort" if bd == "step" else bd) for bd in binding]
    w_model = np.sqrt(tg.model_error * (ag + A) / tg.pd_residual)
    demand = np.maximum(np.maximum(w_model, w_traj), tg.min_bandwidth)
    omega = np.maximum(omega, 1e-3)
    if tg.bandwidth is not None:          # the user's target wins; the limits become notes
        bw = np.asarray(tg.bandwidth, dtype=float)
        if bw.ndim == 1 and bw.size != m:
            raise ConfigError(f"tuning.bandwidth has {bw.size} values for an arm with {m} joints")
        target = np.broadcast_to(bw, (m,)).astype(float)
        over = [j for j in range(m) if target[j] > omega[j] * (1.0 + 1e-9)]
        if over:
            j = max(over, key=lambda k: target[k] / omega[k])
            notes.append(f"the bandwidth asked for exceeds what the limits allow on {len(over)} "
                         f"joint(s); worst {arm.joint_names[j]!r}: {target[j]:.3g} rad/s, the "
                         f"{binding[j]} limit allows {omega[j]:.3g}")
        omega, binding = target, ["target"] * m
    short = [j for j in range(m) if omega[j] < demand[j] * (1.0 - 1e-9)]
    if short:
        worst = min(short, key=lambda j: omega[j] / demand[j])
        notes.append(
            f"{len(short)} joint(s) get less bandwidth than the trajectory and the model "
            f"error ask for; worst {arm.joint_names[worst]!r}: {omega[worst]:.3g} rad/s "
            f"({binding[worst]} limit) instead of {demand[worst]:.3g}")
    kp = shape.kp * omega**2
    kv = shape.kv * omega
    kd = shape.kd * omega**2          # x p22
    ki = shape.ki * omega**3          # x p12
    # the start transient's torque [N·m] per joint, worst follower (by its limit)
    load, _ = start.loads(omega, M_start)
    total = load + base
    worst_i = np.argmax(total / eff, axis=0)
    torque = total[worst_i, np.arange(m)]
    effort = eff[worst_i, np.arange(m)]

    # ------------------------------------------------------------- networks
    from mrms.control.rbf import RBFNetwork, RBFSpec

    pad = 1.1
    s_lo, s_hi = s.min(axis=0), s.max(axis=0)
    v_lo, v_hi = v.min(axis=0), v.max(axis=0)
    s_half = np.maximum(0.5 * (s_hi - s_lo) * pad, 0.05)
    v_half = np.maximum(0.5 * (v_hi - v_lo) * pad, 0.05)
    state_center = np.concatenate([0.5 * (s_lo + s_hi), 0.5 * (v_lo + v_hi)])
    state_scale = np.concatenate([s_half, v_half])
    k_grid = int(tg.leader_grid)
    grid: dict[str, Any] = {"layout": "per-joint", "joint_layout": "grid",
                            "n_nodes": k_grid * k_grid,
            "width": float(tg.leader_width), "input_scale": _tup(state_scale),
            "input_center": _tup(state_center)}
    e0 = (float(error_scale) if error_scale is not None
          else float(np.max(np.sum(np.abs(H), axis=1))) * max(initial_offset, 0.01))
    # the transient's velocity error peaks near 0.4 ω δ0 (triple pole at −ω)
    ev0 = max(0.4 * e0 * float(np.median(omega)), float(np.max(np.sum(np.abs(H), axis=1)))
              * initial_velocity, 0.01)
    err_scale = np.concatenate([np.full(m, e0), np.full(m, ev0)])
    boxes = {"error": (err_scale, np.zeros(2 * m)), "state": (state_scale, state_center),
             "both": (np.concatenate([err_scale, state_scale]),
                      np.concatenate([np.zeros(2 * m), state_center]))}
    rbf_f: dict[str, Any]
    if nn_input == "error" and tg.follower_layout == "grid":
        # the leader estimator's grid over the error box: same node count, so the two
        # networks stack in the fast path (one product for the team and the leader)
        rbf_f = {"layout": "per-joint", "joint_layout": "grid", "n_nodes": k_grid * k_grid,
                 "width": float(tg.leader_width),
                 "input_scale": _tup(np.concatenate([np.full(m, e0), np.full(m, ev0)])),
                 "input_center": 0.0}
    elif nn_input == "error":
        rbf_f = {"layout": "per-joint", "joint_layout": "line", "n_nodes": tg.follower_nodes,
                 "width": 1.0, "input_scale": _tup(np.concatenate([np.full(m, e0),
                                                                  np.full(m, ev0)])),
                 "input_center": 0.0}
    elif nn_input == "state":
        rbf_f = dict(grid)
    else:  # "both": 4m inputs, one line over the error box and the trajectory's range
        rbf_f = {"layout": "line", "n_nodes": tg.follower_nodes, "width": 1.0,
                 "input_scale": _tup(np.concatenate([np.full(m, e0), np.full(m, ev0),
                                                     state_scale])),
                 "input_center": _tup(np.concatenate([np.zeros(2 * m), state_center]))}
    net_l = RBFNetwork.from_spec(RBFSpec(**grid), 2 * m, m)
    net_f = RBFNetwork.from_spec(RBFSpec(**rbf_f), (4 if nn_input == "both" else 2) * m, m)
    x_l = np.hstack([s, v])
    phi_l = net_l.features(x_l)
    if net_l.mask is not None:
        energy_l = float(np.mean(np.sum(phi_l**2, axis=1)) / m)   # per joint network
    else:  # pragma: no cover - the grid is per joint
        energy_l = float(np.mean(np.sum(phi_l**2, axis=1)))
    x_f0 = np.zeros((1, net_f.input_dim))
    if nn_input != "error":
        x_f0[0, -2 * m:] = state_center
    phi_f0 = net_f.features(x_f0)[0]
    energy_f = float(np.sum(phi_f0**2) / (m if net_f.mask is not None else 1))

    # ------------------------------------------------------ rates and Q
    # x p12 = ki, x p22 = kd with p12 = q_p/(2 kp), p22 = (q_p/kp + q_v)/(2 kv):
    # q_v/q_p = (kd kv / ki − 1) / kp and x = 2 kp ki / q_p; one rate per network, so
    # q_p,j = 2 kp_j ki_j / x_ref with x_ref that of the reference joint at q_p = q_ref.
    ref = int(np.argmin(np.abs(omega - np.median(omega))))
    x_ref = 2.0 * kp[ref] * ki[ref] / tg.q_ref
    q_p = 2.0 * kp * ki / x_ref
    q_v = q_p * (kd * kv / ki - 1.0) / kp
    n_b = float(np.sum(b**2))
    gamma_f = x_ref / energy_f
    gamma_l = x_ref / (energy_l * n_b)

    # ---------------------------------------------------- projection radii
    # both networks may have to carry the leader's acceleration and the model error
    # (the estimator also takes the part of the error common to all followers)
    need = float(np.sqrt(np.sum((A + tg.model_error * (ag + A)) ** 2)))
    mask_l = net_l.mask[0] if net_l.mask is not None else slice(None)
    phi_l_min = float(np.sqrt(np.min(np.sum(phi_l[:, mask_l] ** 2, axis=1))))
    # one radius for both (the larger need): the fast path then tests one norm for both
    radius = max(tg.radius_factor * need / max(phi_l_min, 1e-3),
                 tg.radius_factor * need / math.sqrt(energy_f), 1.0)
    m_theta_f = m_theta_l = radius

    config = {
        "kp": _tup(kp), "kv": _tup(kv), "gamma_f": float(gamma_f), "gamma_l": float(gamma_l),
        "rate": "direct", "q_p": _tup(q_p), "q_v": _tup(q_v),
        "m_theta_f": float(m_theta_f), "m_theta_l": float(m_theta_l), "nn_input": nn_input,
        "rbf_f": rbf_f, "rbf_l": grid, "error_scale": float(e0),
    }
    inputs = {
        "horizon_s": horizon, "omega_trajectory": omega_traj, "max_leader_acc": _tup(A),
        "gravity_acc": _tup(ag), "model_error": tg.model_error,
        "bandwidth_trajectory": w_traj, "bandwidth_model": _tup(w_model),
        "bandwidth_step": w_step, "shape": asdict(shape), "initial_error": e0,
        "initial_velocity_error": ev0,
        "feature_energy_f": energy_f, "feature_energy_l": energy_l, "leader_listeners": n_b,
        "reference_joint": arm.joint_names[ref], "dt": dt, "initial_offset": initial_offset,
        "follower_box": {"scale": _tup(boxes[nn_input][0]), "center": _tup(boxes[nn_input][1])},
        "leader_box": {"scale": _tup(state_scale), "center": _tup(state_center)},
    }
    return Derivation(config=config, bandwidth=_tup(omega), binding=tuple(binding),
                      torque_estimate=_tup(torque), effort_limits=_tup(effort),
                      infeasible=tuple(infeasible), notes=tuple(notes), inputs=inputs)


def _tup(a: Any) -> tuple[float, ...]:
    return tuple(float(x) for x in np.asarray(a, dtype=float).ravel())


def suggest_settings(
    arm: Arm,
    trajectory: Trajectory | Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> NeuroSyncConfig:
    """A validated :class:`~mrms.control.neuro.NeuroSyncConfig` derived for ``arm``.

    Args:
        arm: The arm (e.g. ``mrms.load_arm("panda")``).
        trajectory: The leader's trajectory, a trajectory table (``{"kind":
            "around-home"}``) or None (the default ``around-home`` path).
        **kwargs: Keyword arguments of :func:`derive_settings` (``topology``, ``dt``,
            ``duration``, ``initial_offset``, ``targets``, ...).

    Returns:
        The config, every field set (``docs/tuning.md`` explains each number).
    """
    from mrms.control.neuro import NeuroSyncConfig

    if trajectory is None or isinstance(trajectory, Mapping):
        from mrms.trajectories import trajectory_from_dict

        traj = trajectory_from_dict(dict(trajectory or {"kind": "around-home"}), arm)
    else:
        traj = trajectory
    return NeuroSyncConfig(**derive_settings(arm, traj, **kwargs).config)


def resolve_config(settings: NeuroSyncConfig, team: Any, context: Any = None
                   ) -> tuple[NeuroSyncConfig, Derivation | None]:
    """``settings`` with every unset field derived for ``team`` (and the derivation).

    Set fields are kept as given; a given ``kp`` (or ``kv``) fixes the bandwidth
    (ω = sqrt(kp / 2), resp. kv / 3, averaged over followers) the rest is derived for.

    Args:
        settings: The config as the user gave it.
        team: The team the controller is bound to (leader arm, topology).
        context: A :class:`~mrms.control.base.RunContext` (trajectory, dt, duration,
            initial offsets); None: the default ``around-home`` path, dt = 1 ms, 20 s,
            0.1 rad offsets.
    """
    from mrms.control._feedback import gain_array
    from mrms.control.neuro import DERIVED_FIELDS

    if not settings.unset:
        return settings, None
    n, m = team.n_followers, team.nv
    trajectory = getattr(context, "trajectory", None)
    if trajectory is None:
        from mrms.trajectories import trajectory_from_dict

        trajectory = trajectory_from_dict({"kind": "around-home"}, team.leader)
    targets = settings.tuning or TuningTargets()
    if targets.bandwidth is None:
        shape = loop_shape(targets.damping, targets.integral_ratio, targets.stiffness_share)
        if settings.kp is not None:   # kp = shape.kp ω², kv = shape.kv ω
            kp = gain_array("kp", settings.kp, n, m).mean(axis=0)
            targets = replace(targets, bandwidth=_tup(np.sqrt(kp / shape.kp)))
        elif settings.kv is not None:
            kv = gain_array("kv", settings.kv, n, m).mean(axis=0)
            targets = replace(targets, bandwidth=_tup(kv / shape.kv))

    def get(name: str, default: Any) -> Any:
        value = getattr(context, name, None)
        return default if value is None else value

    der = derive_settings(
        team.leader, trajectory, topology=team.topology, dt=float(get("dt", 1e-3)),
        duration=get("duration", None), initial_offset=float(get("initial_offset", 0.1)),
        initial_velocity=float(get("initial_velocity", 0.0)),
        initial_seed=int(get("initial_seed", 1)), nn_input=settings.nn_input,
        targets=targets, error_scale=settings.error_scale, followers=list(team.followers))
    unset = settings.unset
    values: dict[str, Any] = {k: der.config[k] for k in DERIVED_FIELDS
                              if getattr(settings, k) is None and k in unset}
    from mrms.control.rbf import RBFSpec

    for key, box in (("rbf_f", der.inputs["follower_box"]), ("rbf_l", der.inputs["leader_box"])):
        spec = getattr(settings, key)
        if spec is not None:
            values[key] = spec.with_box(box["scale"], box["center"])
        else:
            values[key] = RBFSpec.from_dict(values[key], key=f"controller.{key}")
    return replace(settings, **values), der
