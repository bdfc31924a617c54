r"""Arm-aware defaults of the neuro-agent law: every unset setting derived from the arm.

The paper tunes one 2-link arm by hand (kp = 2, kv = 10, Γ = 20). Its numbers do not
carry over to other arms (``docs/high-dof.md``), so a setting the user leaves unset
is derived from three things only: the arm's nominal model and limits, the leader's
trajectory and the run (step ``dt``, initial offsets, topology). The formulas are
documented in ``docs/tuning.md``; in short, per joint ``j``:

Bandwidth ``ω_j`` [rad/s]
    ``ω_j = min(max(ω_T, ω_M,j, ω_min), ω_dt, ω_τ,j)``:

    * ``ω_T = k_T ω_traj``: a decade (``k_T = 10``) above the trajectory's frequency
      ``ω_traj = max_j RMS(q̈_l,j) / RMS(q̇_l,j)``;
    * ``ω_M,j = sqrt(ε (a_g,j + A_j) / e_pd)``: a PD residual ``h/kp`` of at most
      ``e_pd`` for a relative model error ``ε`` of the gravity acceleration
      ``a_g,j = max |(M0⁻¹ G0)_j|`` and of the trajectory's acceleration ``A_j = max|q̈_l,j|``;
    * ``ω_dt = c_dt / dt``: the step resolves the fastest closed-loop pole;
    * ``ω_τ,j``: the largest bandwidth whose initial transient stays inside the effort
      limit (below).

    A user-given ``bandwidth`` replaces ``max(ω_T, ω_M,j, ω_min)``.

Gains and Q
    Pole placement of the linearized joint loop with the adaptive term
    (``s³ + kv s² + (kp + x p22) s + x p12``, ``x`` = adaptation rate times the
    feature energy): a triple pole at ``−ω_j`` gives, with ``Q_j = diag(q_p,j, q_v,j)``
    and ``q_v,j = q_p,j / ω_j²``:

    ``kp_j = 2 ω_j²``, ``kv_j = 3 ω_j``, ``x_j = 4 ω_j⁵ / q_p,j``.

    One learning rate per network, ``Γ = x_ref / ‖φ‖²`` (``x_ref`` at the reference
    joint, ``‖φ‖²`` the network's feature energy: at zero error for the compensator,
    averaged along the trajectory for the leader estimator, divided by the number of
    followers that hear the leader), and ``q_p,j = 5 x_ref ω_j⁵ / (x_ref ω_ref⁵)``
    places every joint's pole (5 is the paper's Q = 5 I at the reference joint).

Effort
    The initial transient commands ``−kp δ0`` on top of gravity and the trajectory:
    ``Σ_k |M_jk| (kp_k δ0 + kv_k v0 + A_k) + |G_j| + |C_j| ≤ ρ τ_max,j`` over poses
    along the trajectory, ``ρ = 0.8``. Bandwidths are lowered, in proportion to each
    joint's share of an overloaded row, until every row fits. A row that does not
    fit even with zero gains (gravity and the trajectory alone exceed the limit) is
    reported as infeasible.

Networks
    Leader estimator: one 5 × 5 grid per joint over ``(s_j, q̇_j)``, the box being the
    trajectory's range padded by 10 % (at least ``±0.05`` rad, ``±0.05`` rad/s), width
    0.7 of the half-width: it represents the paper's leader acceleration exactly
    (``docs/tuning.md``). Compensator with error inputs: 7 nodes per joint on the
    diagonal of ``±E0`` rad, ``±ω E0`` rad/s, width 1, ``E0`` the largest initial error
    (11) (``max_i Σ_j |H_ij| δ0``); with state inputs the same grid as the leader's.
    Projection radii: ten times the weight norm that represents the largest expected
    output (``A_j`` for the estimator, ``ε (a_g,j + A_j)`` for the compensator).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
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
#: Duration [s] of the start transient whose speed the velocity limits must leave room for.
TRANSIENT_S = 0.25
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


def _cap(omega: FloatArray, Mabs: FloatArray, base: FloatArray, budget: FloatArray,
         acc_per_w2: float, acc_per_w: float) -> FloatArray:
    """Lower ω until ``Σ_k |M_jk| (c2 ω_k² + c1 ω_k) + base_j <= budget_j`` for all j.

    Rows without a finite budget, or with no room left at all, are not constraints
    (the latter are reported as infeasible). Each overloaded row scales the bandwidths
    of the joints that load it by its own ratio, weighted by their share of the load.
    """
    om = omega.copy()
    room = budget - base
    active = np.isfinite(budget) & (room > 0)

    def load_of(w: FloatArray) -> FloatArray:
        return Mabs @ (acc_per_w2 * w**2 + acc_per_w * w)

    for _ in range(200):
        load = load_of(om)
        over = active & (load > room * (1.0 + 1e-12))
        if not over.any():
            break
        factor = np.ones_like(om)
        contrib = acc_per_w2 * om**2 + acc_per_w * om
        for j in np.flatnonzero(over):
            share = Mabs[j] * contrib / load[j]
            ratio = math.sqrt(room[j] / load[j])          # load ~ ω²: sqrt brings it in
            factor = np.minimum(factor, ratio ** np.clip(share * len(om), 0.0, 1.0))
        om *= np.where(factor < 1.0, np.minimum(factor, 0.999), 1.0)
    load = load_of(om)                 # a last uniform step guarantees every row
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(active & (load > 0), room / load, np.inf)
    worst = float(np.min(ratio)) if ratio.size else math.inf
    if worst < 1.0:
        om *= math.sqrt(worst)
    return om


def derive_settings(
    arm: Arm,
    trajectory: Trajectory,
    *,
    topology: Topology | None = None,
    dt: float = 1e-3,
    duration: float | None = None,
    initial_offset: float = 0.1,
    initial_velocity: float = 0.0,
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
    w_traj = tg.trajectory_factor * omega_traj
    w_step = tg.step_factor / dt
    notes: list[str] = []
    infeasible: list[str] = []
    # one set of gains for the team: every distinct follower arm caps it (min over arms)
    team_arms: list[Arm] = []
    for f in followers or (arm,):
        if not any(f is g for g in team_arms):
            team_arms.append(f)
    omega = np.full(m, w_step)
    binding = ["step"] * m
    dyn = []
    ag = np.zeros(m)
    for k, f in enumerate(team_arms):
        if f.nv != m:
            raise ConfigError(f"follower arm {f.name!r} has {f.nv} joints, the leader {m}")
        label = f"{f.name} " if len(team_arms) > 1 else ""
        Mabs, Gabs, Cabs, ag_f = _dynamics_along(f, s, v)
        ag = np.maximum(ag, ag_f)
        effort = np.asarray(f.effort_limits, dtype=float)
        effort = np.where(np.isfinite(effort) & (effort > 0), effort, np.inf)
        base = Gabs + Cabs + Mabs @ A
        budget = tg.effort_margin * effort
        dyn.append((f, Mabs, base, effort))
        for j in range(m):
            if np.isfinite(budget[j]) and base[j] >= budget[j]:
                infeasible.append(
                    f"{label}joint {f.joint_names[j]!r}: gravity, Coriolis and the trajectory "
                    f"need {base[j]:.3g} N·m, more than {tg.effort_margin:g} × its effort "
                    f"limit {effort[j]:.3g} N·m; no gains keep this joint within its limit "
                    "(slow or shrink the trajectory, or set sim.torque_limits to saturate)")
        # effort: |τ_j| <= Σ_k |M_jk| (peak_acc ω_k² δ0 + kv_k v0) + base_j
        capped = _cap(omega, Mabs, base, budget, shape.peak_acc * initial_offset,
                      shape.kv * initial_velocity)
        for j in range(m):
            if capped[j] < omega[j] * (1.0 - 1e-9):
                binding[j] = "effort"
        omega = capped
        # speed: |q̇_l,j| + peak_vel ω_j δ0 + v0 <= velocity_margin × v_max,j, with the
        # leader's speed during the start transient (the first TRANSIENT_S)
        vmax = np.asarray(f.velocity_limits, dtype=float)
        vmax = np.where(np.isfinite(vmax) & (vmax > 0), vmax, np.inf)
        early = np.linspace(0.0, horizon, N_SAMPLES) <= TRANSIENT_S
        v_room = tg.velocity_margin * vmax - np.max(np.abs(v[early]), axis=0) - initial_velocity
        v_peak = np.max(np.abs(v), axis=0)
        for j in range(m):
            if np.isfinite(vmax[j]) and v_peak[j] > vmax[j]:
                infeasible.append(f"{label}joint {f.joint_names[j]!r}: the trajectory itself "
                                  f"moves at {v_peak[j]:.3g} rad/s, above its velocity limit "
                                  f"{vmax[j]:.3g}")
            if not np.isfinite(v_room[j]) or initial_offset <= 0:
                continue
            if v_room[j] <= 0:
                infeasible.append(
                    f"{label}joint {f.joint_names[j]!r}: the leader's speed at the start "
                    f"leaves no room below {tg.velocity_margin:g} × its velocity limit "
                    f"{vmax[j]:.3g} rad/s for the {initial_offset:g} rad initial offset")
                continue
            w_v = v_room[j] / (shape.peak_vel * initial_offset)
            if w_v < omega[j]:
                omega[j] = w_v
                binding[j] = "velocity"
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
    # the worst follower arm's estimate of the start transient's torque, per joint
    torque = np.zeros(m)
    effort = np.full(m, np.inf)
    for f, Mabs, base, eff in dyn:
        est = Mabs @ (shape.peak_acc * omega**2 * initial_offset + kv * initial_velocity) + base
        worse = est / eff > torque / effort
        torque = np.where(worse, est, torque)
        effort = np.where(worse, eff, effort)

    # ------------------------------------------------------------- networks
    from mrms.control.rbf import RBFNetwork, RBFSpec

    pad = 1.1
    s_lo, s_hi = s.min(axis=0), s.max(axis=0)
    v_lo, v_hi = v.min(axis=0), v.max(axis=0)
    s_half = np.maximum(0.5 * (s_hi - s_lo) * pad, 0.05)
    v_half = np.maximum(0.5 * (v_hi - v_lo) * pad, 0.05)
    state_center = np.concatenate([0.5 * (s_lo + s_hi), 0.5 * (v_lo + v_hi)])
    state_scale = np.concatenate([s_half, v_half])
    k = tg.leader_grid
    grid = {"layout": "per-joint", "joint_layout": "grid", "n_nodes": k * k,
            "width": float(tg.leader_width), "input_scale": _tup(state_scale),
            "input_center": _tup(state_center)}
    if topology is not None:
        H = np.asarray(topology.H, dtype=float)
        b = np.asarray(topology.leader_gains, dtype=float)
    else:
        H, b = np.ones((1, 1)), np.ones(1)
    e0 = (float(error_scale) if error_scale is not None
          else float(np.max(np.sum(np.abs(H), axis=1))) * max(initial_offset, 0.01))
    # the transient's velocity error peaks near 0.4 ω δ0 (triple pole at −ω)
    ev0 = max(0.4 * e0 * float(np.median(omega)), float(np.max(np.sum(np.abs(H), axis=1)))
              * initial_velocity, 0.01)
    err_scale = np.concatenate([np.full(m, e0), np.full(m, ev0)])
    boxes = {"error": (err_scale, np.zeros(2 * m)), "state": (state_scale, state_center),
             "both": (np.concatenate([err_scale, state_scale]),
                      np.concatenate([np.zeros(2 * m), state_center]))}
    if nn_input == "error" and tg.follower_layout == "grid":
        # the leader estimator's grid over the error box: same node count, so the two
        # networks stack in the fast path (one product for the team and the leader)
        rbf_f = {"layout": "per-joint", "joint_layout": "grid", "n_nodes": k * k,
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
        "bandwidth_step": w_step, "shape": asdict(shape), "initial_error": e0, "initial_velocity_error": ev0,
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
        from mrms.scenarios.build import build_trajectory

        trajectory = build_trajectory(dict(trajectory or {"kind": "around-home"}), arm)
    return NeuroSyncConfig(**derive_settings(arm, trajectory, **kwargs).config)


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
        from mrms.scenarios.build import build_trajectory

        trajectory = build_trajectory({"kind": "around-home"}, team.leader)
    targets = settings.tuning or TuningTargets()
    if targets.bandwidth is None:
        if settings.kp is not None:
            kp = gain_array("kp", settings.kp, n, m).mean(axis=0)
            targets = replace(targets, bandwidth=_tup(np.sqrt(kp / 2.0)))
        elif settings.kv is not None:
            kv = gain_array("kv", settings.kv, n, m).mean(axis=0)
            targets = replace(targets, bandwidth=_tup(kv / 3.0))

    def get(name: str, default: Any) -> Any:
        value = getattr(context, name, None)
        return default if value is None else value

    der = derive_settings(
        team.leader, trajectory, topology=team.topology, dt=float(get("dt", 1e-3)),
        duration=get("duration", None), initial_offset=float(get("initial_offset", 0.1)),
        initial_velocity=float(get("initial_velocity", 0.0)), nn_input=settings.nn_input,
        targets=targets, error_scale=settings.error_scale, followers=list(team.followers))
    values: dict[str, Any] = {k: der.config[k] for k in DERIVED_FIELDS
                              if getattr(settings, k) is None}
    from mrms.control.rbf import RBFSpec

    for key, box in (("rbf_f", der.inputs["follower_box"]), ("rbf_l", der.inputs["leader_box"])):
        spec = getattr(settings, key)
        if spec is not None:
            values[key] = spec.with_box(box["scale"], box["center"])
        else:
            values[key] = RBFSpec.from_dict(values[key], key=f"controller.{key}")
    return replace(settings, **values), der
