"""The fixed-step simulator of a leader-follower team.

State integrated together: the leader's (q, q̇) (unless it plays its
trajectory kinematically), every follower's (q, q̇) as ``(n, nq)`` and
``(n, nv)`` arrays, and the controller's adaptive state (network weights).
Configurations are integrated on the manifold with :meth:`Arm.integrate`
(continuous joints stay on the unit circle).

One evaluation of the closed loop at (t, state):

1. the leader's torque (computed torque on its nominal model) and its true
   acceleration (ABA on its plant);
2. the synchronization errors E_p, E_v (11);
3. the controller's follower torques and weight derivatives;
4. every follower's true acceleration (ABA on its perturbed plant).

Two modes compute the same trajectories (to rounding, ``tests/perf``):
``"fast"`` (default, :mod:`mrms.sim._fast`) runs the loop on flat
preallocated buffers with batched Pinocchio calls and the controller's
kernel; ``"simple"`` is the direct transcription above, arm by arm and
stage by stage, kept as the reference.
"""

from __future__ import annotations

import logging
import os
import sys
import time as _time
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.control.base import Controller, TeamState
from mrms.errors import ConfigError, DimensionError, SimulationDiverged
from mrms.results.provenance import arm_sources, run_provenance
from mrms.results.result import Result
from mrms.sim.config import InitialConditions, LeaderConfig, SimConfig
from mrms.team.sync_error import SyncErrors
from mrms.team.team import Team
from mrms.trajectories.base import Trajectory

__all__ = ["MODES", "Simulator", "simulate"]

#: Execution modes of :class:`Simulator`.
MODES: tuple[str, ...] = ("fast", "simple")

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


class Simulator:
    """Closed-loop simulation of one team under one controller.

    Args:
        team: Leader, followers, plants and topology.
        controller: A follower law (it is bound to ``team`` here).
        trajectory: The leader's desired trajectory in joint coordinates.
        sim: Integrator settings.
        leader: Leader tracking settings.
        initial: Follower initial conditions.
        metadata: Extra entries for the result's metadata (scenario name...).
        observer: Optional callable ``observer(t, q)`` called at every
            recorded sample with the time [s] and all configurations
            ``(n+1, nq)`` (leader first), e.g. a live viewer; it must not
            modify ``q``.
        mode: ``"fast"`` (default) or ``"simple"`` (the reference
            transcription; same trajectories to rounding).
        compiled: Fast mode only: run the closed loop in the compiled extension
            (:mod:`mrms.sim._native`) when it covers the run (None, default), never
            (False; also with the environment variable ``MRMS_COMPILED=0``) or
            always (True: :class:`ConfigError` with the reason when it cannot).
            After :meth:`run`, :attr:`engine` says which ran (``"compiled"``,
            ``"python"`` or ``"simple"``) and :attr:`engine_reason` why not compiled.
        threads: OpenMP threads of the batched Pinocchio calls in fast mode
            (default: the environment variable ``MRMS_THREADS``, else 1). Two
            threads gave 1.1-1.4x on an idle 2-core machine and were 3-8x
            *slower* while other jobs kept the second core busy
            (``benchmarks/RESULTS.md``); results are identical either way.
    """

    def __init__(
        self,
        team: Team,
        controller: Controller,
        trajectory: Trajectory,
        *,
        sim: SimConfig | None = None,
        leader: LeaderConfig | None = None,
        initial: InitialConditions | None = None,
        metadata: Mapping[str, Any] | None = None,
        observer: Any = None,
        mode: str = "fast",
        threads: int | None = None,
        compiled: bool | None = None,
    ) -> None:
        _v.choice(mode, "Simulator mode", MODES)
        if threads is None:
            raw = os.environ.get("MRMS_THREADS", "1")
            try:
                threads = int(raw)
            except ValueError:
                raise ConfigError(f"MRMS_THREADS must be an integer >= 1, got {raw!r}") from None
        threads = _v.integer(threads, "Simulator threads", 1)
        if compiled not in (None, True, False):
            raise ConfigError(f"Simulator compiled must be None, True or False, got {compiled!r}")
        self.mode = mode
        self.threads = threads
        self.compiled = compiled
        #: which loop the last :meth:`run` used: "compiled", "python" or "simple"
        self.engine = ""
        #: why the last fast-mode run did not use the compiled loop ("" if it did)
        self.engine_reason = ""
        self.team = team
        self.observer = observer
        self.controller = controller
        self.trajectory = trajectory
        self.sim = sim or SimConfig()
        self.leader_cfg = leader or LeaderConfig()
        self.initial = initial or InitialConditions()
        self.extra_metadata = dict(metadata or {})
        if trajectory.dof != team.nv:
            raise DimensionError(
                f"the trajectory has {trajectory.dof} joints but the arms have {team.nv} "
                f"({team.leader.name}: {list(team.leader.joint_names)})"
            )
        controller.bind(team)
        self.errors = SyncErrors(team.leader, team.topology)
        n, m, nq = team.n_followers, team.nv, team.nq
        self._n, self._m, self._nq = n, m, nq
        self._lmodel = team.leader.model
        self._ldata = team.leader.model.createData()
        # desired trajectory workspace
        self._sd, self._vd, self._ad = np.zeros(m), np.zeros(m), np.zeros(m)
        self._qd = np.zeros(nq)
        self._tau_l = np.zeros(m)
        self._tau = np.zeros((n, m))
        self._ep, self._evv = np.zeros((n, m)), np.zeros((n, m))
        self._acc = np.zeros((n, m))

    # ------------------------------------------------------------ helpers
    def _desired(self, t: float) -> None:
        self.trajectory.evaluate_into(t, self._sd, self._vd, self._ad)
        self._qd[:] = self.team.leader.from_coordinates(self._sd)

    def _leader_dynamics(self, t: float, ql: FloatArray, vl: FloatArray) -> FloatArray:
        """Leader torque (stored) and true acceleration at (t, ql, vl)."""
        import pinocchio as pin

        cfg = self.leader_cfg
        self._desired(t)
        if cfg.mode == "kinematic":
            self._tau_l[:] = self.team.leader_plant.inverse_dynamics(t, ql, vl, self._ad)
            return self._ad.copy()
        err = self.team.leader.difference(ql, self._qd)
        a_cmd = self._ad + cfg.kp * err + cfg.kd * (self._vd - vl)
        self._tau_l[:] = pin.rnea(self._lmodel, self._ldata, ql, vl, a_cmd)
        return self.team.leader_plant.forward_dynamics(t, ql, vl, self._tau_l)

    def _evaluate(
        self, t: float, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
        ad: dict[str, FloatArray], d_ad: dict[str, FloatArray],
    ) -> tuple[FloatArray, FloatArray, TeamState]:
        """Closed-loop derivatives: (leader acc (m,), follower acc (n, m), state).

        A kinematic leader ignores ``ql``/``vl`` and plays its trajectory at ``t``.
        """
        if self.leader_cfg.mode == "kinematic":
            self._desired(t)
            ql, vl = self._qd.copy(), self._vd.copy()
        al = self._leader_dynamics(t, ql, vl)
        self.errors.position(Q, ql, self._ep)
        self.errors.velocity(V, vl, self._evv)
        arm = self.team.leader
        state = TeamState(
            t=t, q=Q, v=V, s=arm.to_coordinates(Q), q_leader=ql, v_leader=vl,
            s_leader=arm.to_coordinates(ql), a_leader=al, e_p=self._ep, e_v=self._evv,
        )
        self.controller.compute(state, ad, self._tau, d_ad)
        A = np.empty((self._n, self._m))
        for i, plant in enumerate(self.team.plants):
            A[i] = plant.forward_dynamics(t, Q[i], V[i], self._tau[i])
        return al, A, state

    def initial_state(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(q_leader, v_leader, Q, V) at t = 0 (see :class:`InitialConditions`)."""
        arm = self.team.leader
        self._desired(0.0)
        ql, vl = self._qd.copy(), self._vd.copy()
        n, m = self._n, self._m
        rng = np.random.default_rng(self.initial.seed)
        signs = rng.choice([-1.0, 1.0], size=(n, m))
        mags = rng.uniform(0.5, 1.0, size=(n, m))
        s0 = arm.to_coordinates(ql)[None, :] + self.initial.offset * signs * mags
        lo, hi = arm.lower_limits, arm.upper_limits
        pad = 0.02 * np.where(np.isfinite(hi - lo), hi - lo, 0.0)
        s0 = np.clip(s0, lo + pad, hi - pad)
        Q = arm.from_coordinates(s0)
        V = vl[None, :] + self.initial.velocity * signs * mags
        return ql, vl, Q, V

    # --------------------------------------------------------------- run
    def run(self) -> Result:
        """Integrate and return the :class:`Result`.

        Raises:
            SimulationDiverged: Non-finite or out-of-bound state; the partial
                result (flagged ``diverged``) is attached as ``exc.result``.
        """
        cfg = self.sim
        n_steps, every = cfg.n_steps, cfg.record_every
        # re-bind: a run starts from fresh controller workspaces (the distributed mode's
        # warm-started Jacobi values would otherwise leak from a previous run)
        self.controller.bind(self.team)
        ql, vl, Q, V = self.initial_state()
        ad = self.controller.initial_state()
        # one sample every `every` steps, plus the final state when `every` does not
        # divide the number of steps (so the record always ends at t = n_steps * dt)
        n_rec = n_steps // every + 1 + (1 if n_steps % every else 0)
        rec = _Recorder(n_rec, self._n, self._m, self._nq)
        wall0 = _time.perf_counter()
        bar = _progress(cfg, n_steps)
        diverged: SimulationDiverged | None = None
        self._t = 0.0
        try:
            if self.mode == "fast":
                loop = self._fast_loop()
                self._t, diverged = loop.run(ql, vl, Q, V, ad, rec, bar)
            else:
                self.engine, self.engine_reason = "simple", ""
                self._t, diverged = self._run_simple(ql, vl, Q, V, ad, rec, bar)
        except FloatingPointError as exc:  # pragma: no cover - numpy errstate not raised by default
            diverged = self._diverged(self._t, (0, "?", str(exc)))
        finally:
            if bar is not None:
                bar.close()
        wall = _time.perf_counter() - wall0
        metadata = self._metadata(wall, diverged)
        result = rec.result(self.team, metadata)
        if diverged is not None:
            if not getattr(self, "_probing", False):
                from mrms.sim._divergence import dt_hint

                diverged = SimulationDiverged(
                    f"{diverged} {dt_hint(self, diverged.time)}", time=diverged.time,
                    arm=diverged.arm, joint=diverged.joint)
            diverged.result = result
            raise diverged
        return result

    def _fast_loop(self) -> Any:
        """The compiled loop when it covers this run (and is wanted), else the Python one."""
        from mrms.sim import _native

        reason = "compiled=False" if self.compiled is False else ""
        if not reason:
            chosen = _native.plan(self, self.threads)
            reason = chosen.reason
            if not reason:
                try:
                    loop: Any = _native.NativeLoop(self, self.threads, spec=chosen.spec)
                except _native.Unsupported as exc:  # pragma: no cover - plan() checked it
                    reason = str(exc)
                else:
                    self.engine, self.engine_reason = "compiled", ""
                    log.info("fast mode: compiled closed loop")
                    return loop
        if self.compiled is True:
            raise ConfigError(f"Simulator(compiled=True) cannot run this compiled: {reason}")
        from mrms.sim._fast import FastLoop

        self.engine, self.engine_reason = "python", reason
        log.info("fast mode: Python closed loop (%s)", reason)
        return FastLoop(self, self.threads)

    def _run_simple(self, ql, vl, Q, V, ad, rec, bar):  # type: ignore[no-untyped-def]
        """The reference loop: every stage and arm transcribed directly."""
        cfg = self.sim
        dt, n_steps, every = cfg.dt, cfg.n_steps, cfg.record_every
        arm = self.team.leader
        d_ads = [{k: np.zeros_like(v) for k, v in ad.items()} for _ in range(4)]
        diverged: SimulationDiverged | None = None
        t = 0.0
        for k in range(n_steps + 1):
            t = self._t = k * dt
            al1, A1, st = self._evaluate(t, ql, vl, Q, V, ad, d_ads[0])
            if k % every == 0 or k == n_steps:
                al_est = self.controller.leader_acceleration_estimate(st, ad)
                rec.record(t, st.q_leader, st.v_leader, Q, V, self._tau_l, self._tau, st,
                           self._qd, al1, al_est, ad)
                if self.observer is not None:
                    self.observer(t, rec.q[rec.k - 1])
            bad = _check(ql, vl, Q, V, arm, cfg.divergence_bound)
            if bad is not None:
                diverged = self._diverged(t, bad)
                break
            if k == n_steps:
                break
            if cfg.integrator == "euler":
                # semi-implicit Euler: v+ = v + dt a(q, v); q+ = q ⊕ dt v+
                vl = st.v_leader + dt * al1
                ql = arm.integrate(st.q_leader, dt * vl)
                V = V + dt * A1
                Q = arm.integrate(Q, dt * V)
                for key in ad:
                    ad[key] = ad[key] + dt * d_ads[0][key]
            else:
                ql, vl, Q, V, ad = self._rk4(t, dt, st.q_leader, st.v_leader, Q, V, ad,
                                             al1, A1, d_ads)
            self.controller.project(ad)
            if bar is not None and k % 200 == 0:
                bar.update(min(200, n_steps - k))
        return t, diverged

    def _rk4(self, t, dt, ql, vl, Q, V, ad, al1, A1, d_ads):  # type: ignore[no-untyped-def]
        """One classical RK4 step of the whole closed loop (configurations on the manifold)."""
        arm = self.team.leader
        h = 0.5 * dt
        ql2, vl2 = arm.integrate(ql, h * vl), vl + h * al1
        Q2, V2 = arm.integrate(Q, h * V), V + h * A1
        ad2 = {k: ad[k] + h * d_ads[0][k] for k in ad}
        al2, A2, st2 = self._evaluate(t + h, ql2, vl2, Q2, V2, ad2, d_ads[1])
        vl2 = st2.v_leader
        ql3, vl3 = arm.integrate(ql, h * vl2), vl + h * al2
        Q3, V3 = arm.integrate(Q, h * V2), V + h * A2
        ad3 = {k: ad[k] + h * d_ads[1][k] for k in ad}
        al3, A3, st3 = self._evaluate(t + h, ql3, vl3, Q3, V3, ad3, d_ads[2])
        vl3 = st3.v_leader
        ql4, vl4 = arm.integrate(ql, dt * vl3), vl + dt * al3
        Q4, V4 = arm.integrate(Q, dt * V3), V + dt * A3
        ad4 = {k: ad[k] + dt * d_ads[2][k] for k in ad}
        al4, A4, st4 = self._evaluate(t + dt, ql4, vl4, Q4, V4, ad4, d_ads[3])
        vl4 = st4.v_leader
        w = dt / 6.0
        ql = arm.integrate(ql, w * (vl + 2 * vl2 + 2 * vl3 + vl4))
        vl = vl + w * (al1 + 2 * al2 + 2 * al3 + al4)
        Q = arm.integrate(Q, w * (V + 2 * V2 + 2 * V3 + V4))
        V = V + w * (A1 + 2 * A2 + 2 * A3 + A4)
        ad = {k: ad[k] + w * (d_ads[0][k] + 2 * d_ads[1][k] + 2 * d_ads[2][k] + d_ads[3][k])
              for k in ad}
        return ql, vl, Q, V, ad

    def _diverged(self, t: float, bad: tuple[int, str, str]) -> SimulationDiverged:
        """The exception for a divergence; ``run`` adds the measured dt advice
        (:func:`mrms.sim._divergence.dt_hint`) before raising it."""
        arm_index, joint, what = bad
        who = "the leader" if arm_index == 0 else f"follower {arm_index}"
        return SimulationDiverged(
            f"simulation diverged at t = {t:.4f} s: {who}, joint {joint!r}: {what}.",
            time=t, arm=arm_index, joint=joint,
        )

    def _metadata(self, wall: float, diverged: SimulationDiverged | None) -> dict[str, Any]:
        team = self.team
        md: dict[str, Any] = {
            "scenario": "",
            "controller": self.controller.describe(),
            "controller_config": self.controller.to_config(),
            "n_followers": team.n_followers,
            "dof": team.nv,
            "nq": team.nq,
            "arms": [team.leader.name] + [a.name for a in team.followers],
            "joint_names": list(team.leader.joint_names),
            "topology": team.topology.to_dict(),
            "uncertainty": [p.describe() for p in team.plants],
            "trajectory": self.trajectory.to_dict(),
            "leader": self.leader_cfg.to_dict(),
            "initial": self.initial.to_dict(),
            "integrator": self.sim.integrator,
            "dt_s": self.sim.dt,
            "record_every": self.sim.record_every,
            "duration_s": self.sim.duration,
            "wall_time_s": wall,
            # which loop ran ("compiled", "python", "simple") and why not compiled
            "engine": {"name": self.engine, "reason": self.engine_reason},
            "diverged": diverged is not None,
            # Where the arms came from and what ran them (mrms.results.provenance):
            "arm_sources": arm_sources([team.leader, *team.followers]),
            "sim": {k: v for k, v in self.sim.to_dict().items() if k != "progress"},
            "leader_uncertainty": team.leader_plant.describe(),
            **run_provenance(),
        }
        if team.seed is not None:
            md["team_seed"] = team.seed
        if diverged is not None:
            md["divergence"] = {"time_s": diverged.time, "arm": diverged.arm,
                                "joint": diverged.joint, "message": str(diverged)}
        md.update(self.extra_metadata)
        return md


def simulate(
    team: Team,
    controller: Controller,
    trajectory: Trajectory,
    **kwargs: Any,
) -> Result:
    """Build a :class:`Simulator` and run it (keyword arguments as the class)."""
    return Simulator(team, controller, trajectory, **kwargs).run()


def _check(ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray, arm: Any,
           bound: float) -> tuple[int, str, str] | None:
    """First (arm index, joint name, what) that is non-finite or beyond ``bound``."""
    # fast path (every step): NaN compares False, so a non-finite value takes the slow path
    # (not Python's max(), which drops a NaN that is not first)
    if all(np.abs(x).max() <= bound for x in (ql, vl, Q, V)):
        return None
    names = arm.joint_names
    for idx, (q, v) in enumerate([(ql, vl)] + list(zip(Q, V, strict=True))):
        if np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.all(np.abs(v) <= bound) \
                and np.all(np.abs(q) <= bound):
            continue
        s_bad = ~np.isfinite(v) | (np.abs(v) > bound)
        if s_bad.any():
            j = int(np.argmax(s_bad))
            return idx, names[j], f"velocity {float(v[j]):.6g} rad/s (bound {bound:g})"
        jq = int(np.argmax(~np.isfinite(q) | (np.abs(q) > bound)))
        joint = next((jt.name for jt in arm.joints if jt.idx_q <= jq < jt.idx_q +
                      (2 if jt.kind == "continuous" else 1)), str(jq))
        return idx, joint, f"position coordinate {float(q[jq]):.6g} (bound {bound:g})"
    return None


def _progress(cfg: SimConfig, total: int) -> Any:
    show = cfg.progress if cfg.progress is not None else sys.stderr.isatty()
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulating", leave=False)


class _Recorder:
    """Preallocated recording buffers (the file layout of :class:`Result`)."""

    def __init__(self, n_rec: int, n: int, m: int, nq: int) -> None:
        self.k = 0
        self.t = np.zeros(n_rec)
        self.q = np.zeros((n_rec, n + 1, nq))
        self.dq = np.zeros((n_rec, n + 1, m))
        self.tau = np.zeros((n_rec, n + 1, m))
        self.e_p = np.zeros((n_rec, n, m))
        self.e_v = np.zeros((n_rec, n, m))
        self.q_desired = np.zeros((n_rec, nq))
        self.leader_acc = np.zeros((n_rec, m))
        self.leader_acc_est = np.zeros((n_rec, m))
        self.theta_f_norm = np.zeros((n_rec, n))
        self.theta_l_norm = np.zeros(n_rec)

    def record(self, t, ql, vl, Q, V, tau_l, tau, st, qd, al, al_est, ad):  # type: ignore[no-untyped-def]
        k = self.k
        self.t[k] = t
        self.q[k, 0], self.q[k, 1:] = ql, Q
        self.dq[k, 0], self.dq[k, 1:] = vl, V
        self.tau[k, 0], self.tau[k, 1:] = tau_l, tau
        self.e_p[k], self.e_v[k] = st.e_p, st.e_v
        self._record_rest(k, qd, al, al_est, ad)

    def record_team(self, t, Q, V, tau, e, qd, al, al_est, ad):  # type: ignore[no-untyped-def]
        """:meth:`record` from team arrays with the leader in row 0 and ``e = [E_p, E_v]``."""
        k = self.k
        self.t[k] = t
        self.q[k] = Q
        self.dq[k] = V
        self.tau[k] = tau
        m = self.e_p.shape[2]
        self.e_p[k] = e[:, :m]
        self.e_v[k] = e[:, m:]
        self._record_rest(k, qd, al, al_est, ad)

    def _record_rest(self, k, qd, al, al_est, ad):  # type: ignore[no-untyped-def]
        """The leader's desired pose and acceleration, the weight norms; next sample."""
        self.q_desired[k] = qd
        self.leader_acc[k] = al
        self.leader_acc_est[k] = al_est
        if "theta_f" in ad:
            row = self.theta_f_norm[k]
            np.einsum("bpq,bpq->b", ad["theta_f"], ad["theta_f"], out=row)
            np.sqrt(row, out=row)
        if "theta_l" in ad:
            self.theta_l_norm[k] = float(np.sqrt(np.vdot(ad["theta_l"], ad["theta_l"])))
        self.k += 1

    def result(self, team: Team, metadata: dict[str, Any]) -> Result:
        k = self.k
        # a diverged last sample may hold non-finite values: keep only finite samples
        # (leader_acc_est is NaN by design for laws without an estimate)
        checked = (self.q, self.dq, self.tau, self.e_p, self.e_v, self.leader_acc,
                   self.theta_f_norm, self.theta_l_norm)
        while k > 0 and not all(np.all(np.isfinite(a[k - 1])) for a in checked):
            k -= 1
        return Result(
            t=self.t[:k].copy(), q=self.q[:k].copy(), dq=self.dq[:k].copy(),
            tau=self.tau[:k].copy(), e_p=self.e_p[:k].copy(), e_v=self.e_v[:k].copy(),
            H=np.array(team.topology.H, dtype=float), b=team.topology.leader_gains.astype(float),
            q_desired=self.q_desired[:k].copy(), leader_acc=self.leader_acc[:k].copy(),
            leader_acc_est=self.leader_acc_est[:k].copy(),
            theta_f_norm=self.theta_f_norm[:k].copy(), theta_l_norm=self.theta_l_norm[:k].copy(),
            metadata=metadata,
        )
