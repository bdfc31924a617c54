"""The simulator's default mode: the closed loop on preallocated, flat state buffers.

The whole state of the closed loop is one flat float64 vector ``y``:

* ``(n+1, nq+nv)`` arm rows ``[q_i, q̇_i]`` (leader first, then the followers),
* then every adaptive array of the controller (``theta_f``, ``theta_l``...),

and its time derivative ``k`` has the same layout with arm rows
``[q̇_i, q̈_i]`` (``(n+1, 2nv)``). With plain joint coordinates (``nq = nv``)
an RK4 stage ``y + c k`` and the final combination are a handful of whole-vector
operations, in the same order as the simple path (so the integration adds no
rounding difference); with continuous joints the configuration part goes
through :meth:`Arm.integrate`.

One evaluation of the closed loop writes ``k`` for one stage buffer ``y``:

1. the leader's commanded acceleration from a table of the desired trajectory
   precomputed in chunks (one vectorized ``Trajectory.sample``), its nominal
   RNEA and its plant's ABA;
2. ``[E_p, E_v] = H [Q, Q̇] − b ⊗ [q_l, q̇_l]`` in one matmul (11);
3. the controller's kernel (:meth:`Controller.kernel`) or, without one,
   :meth:`Controller.compute`;
4. the followers' true accelerations through :class:`mrms.plant.plant.PlantBatch`.

Every buffer, view and bound Pinocchio call is built once per run; the loop
itself allocates nothing but Pinocchio's own argument conversions.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms.control.base import TeamState
from mrms.plant.plant import PlantBatch, RowDynamics

__all__ = ["CHUNK", "FastLoop"]

if TYPE_CHECKING:  # pragma: no cover
    from mrms.sim.simulator import Simulator

FloatArray = NDArray[np.float64]

#: Steps of desired trajectory evaluated per vectorized ``Trajectory.sample`` call.
CHUNK = 512


class _Stage:
    """One state buffer ``y`` with its derivative ``k`` and everything bound to them."""

    def __init__(self, loop: FastLoop, y: FloatArray, k: FloatArray) -> None:
        n, m, nq = loop.n, loop.m, loop.nq
        self.y, self.k = y, k
        self.Y = y[:loop.arm_size].reshape(n + 1, nq + m)
        self.K = k[:loop.karm_size].reshape(n + 1, 2 * m)
        self.Q, self.V = self.Y[:, :nq], self.Y[:, nq:]
        self.Kv, self.Ka = self.K[:, :m], self.K[:, m:]
        self.adaptive = loop.views(y, loop.arm_size)
        self.d_adaptive = loop.views(k, loop.karm_size)
        e = loop.e
        s = self.Q[1:] if not loop.manifold else np.zeros((n, m))
        s_l = self.Q[0] if not loop.manifold else np.zeros(m)
        self.state = TeamState(t=0.0, q=self.Q[1:], v=self.V[1:], s=s, q_leader=self.Q[0],
                               v_leader=self.V[0], s_leader=s_l, a_leader=self.Ka[0],
                               e_p=e[:, :m], e_v=e[:, m:], e=e)
        ctl = loop.controller
        kern = ctl.kernel(self.state, self.adaptive, loop.tau, self.d_adaptive,
                          threads=loop.threads)
        if kern is None:
            st, ad, dad, tau = self.state, self.adaptive, self.d_adaptive, loop.tau

            def compute(t: float) -> None:
                st.t = t
                ctl.compute(st, ad, tau, dad)

            kern = compute
        self.control: Callable[[float], None] = kern
        self.plants = loop.plants.bind(self.Q[1:], self.V[1:], loop.tau, self.Ka[1:])
        self.leader_rnea = loop.leader_rnea.bind(self.Q[:1], self.V[:1], loop.a_cmd[None, :],
                                                 loop.tau_l[None, :])
        self.leader_plant = loop.leader_plant.bind(self.Q[:1], self.V[:1], loop.tau_l[None, :],
                                                   self.Ka[:1])


class FastLoop:
    """Runs :class:`Simulator` in its default (fast) mode; see the module docstring.

    Args:
        sim: The simulator (its team, controller, trajectory and settings).
        threads: OpenMP threads for batched Pinocchio calls.
    """

    def __init__(self, sim: Simulator, threads: int = 1) -> None:
        team = sim.team
        self.sim = sim
        self.team = team
        self.arm = team.leader
        self.controller = sim.controller
        self.threads = threads
        n, m, nq = team.n_followers, team.nv, team.nq
        self.n, self.m, self.nq = n, m, nq
        self.manifold = nq != m
        self.rk4 = sim.sim.integrator == "rk4"
        self.kinematic = sim.leader_cfg.mode == "kinematic"
        self.arm_size = (n + 1) * (nq + m)
        self.karm_size = (n + 1) * 2 * m
        # shared (stage-independent) work arrays
        self.e = np.zeros((n, 2 * m))
        self.tau = np.zeros((n, m))
        self.tau_l = np.zeros(m)
        self.a_cmd = np.zeros(m)
        self._eb = np.zeros((n, 2 * m))
        self.H = np.ascontiguousarray(team.topology.H, dtype=float)
        self.b = team.topology.leader_gains.astype(float)[:, None]
        self.plants = PlantBatch(team.plants, threads)
        self.leader_plant = PlantBatch([team.leader_plant], 1)
        self.leader_rnea = RowDynamics([team.leader.model], "rnea", 1)
        cfg = sim.leader_cfg
        # a_cmd = q̈_d + kp (q_d − q) + kd (q̇_d − q̇) = c(t) − [q, q̇] @ [kp I; kd I]
        self._leader_gain = np.vstack([cfg.kp * np.eye(m), cfg.kd * np.eye(m)])
        self._layout: list[tuple[str, tuple[int, ...], int]] = []

    # ------------------------------------------------------------- layout
    def views(self, buf: FloatArray, start: int) -> dict[str, FloatArray]:
        """The adaptive arrays as views of ``buf`` from ``start`` (layout of :meth:`pack`)."""
        out: dict[str, FloatArray] = {}
        off = start
        for key, shape, size in self._layout:
            out[key] = buf[off:off + size].reshape(shape)
            off += size
        return out

    def _allocate(self, ad: dict[str, FloatArray]) -> None:
        self._layout = [(key, a.shape, a.size) for key, a in ad.items()]
        size = sum(s for _, _, s in self._layout)
        n_stages = 4 if self.rk4 else 1
        self.stages = [_Stage(self, np.zeros(self.arm_size + size), np.zeros(self.karm_size + size))
                       for _ in range(n_stages)]
        self._tmp = np.zeros(self.karm_size + size)
        self._acc = np.zeros(self.karm_size + size)
        self._abs = np.zeros(self.arm_size)
        self._kv_tmp = np.zeros((self.n + 1, self.m))

    # ---------------------------------------------------- desired trajectory
    def _table(self, k0: int, count: int) -> None:
        """Desired leader values at the stage times of steps ``k0 .. k0 + count - 1``."""
        dt = self.sim.sim.dt
        t1 = np.arange(k0, k0 + count, dtype=float) * dt
        times = [t1, t1 + 0.5 * dt, t1 + dt] if self.rk4 else [t1]
        arm, cfg = self.arm, self.sim.leader_cfg
        tables = []
        for ts in times:
            s, v, a = self.sim.trajectory.sample(ts)
            q = arm.from_coordinates(s) if self.manifold else s
            if self.kinematic or self.manifold:
                c = a
            else:
                c = a + cfg.kp * s + cfg.kd * v
            tables.append((q, v, a, c))
        self._tables = tables
        self._k0 = k0

    # ---------------------------------------------------------- evaluation
    def _evaluate(self, stage: _Stage, t: float, row: int, which: int) -> None:
        """Write ``stage.k`` for the state in ``stage.y`` at time ``t``."""
        qd_t, vd_t, ad_t, c_t = self._tables[which]
        Y, Ka = stage.Y, stage.Ka
        if self.kinematic:
            stage.Q[0] = qd_t[row]
            stage.V[0] = vd_t[row]
            Ka[0] = ad_t[row]
            self.tau_l[:] = self.team.leader_plant.inverse_dynamics(t, stage.Q[0], stage.V[0],
                                                                    ad_t[row])
        else:
            a_cmd = self.a_cmd
            if self.manifold:
                cfg = self.sim.leader_cfg
                err = self.arm.difference(stage.Q[0], qd_t[row])
                np.add(ad_t[row], cfg.kp * err, out=a_cmd)
                a_cmd += cfg.kd * (vd_t[row] - stage.V[0])
            else:
                np.matmul(Y[0], self._leader_gain, out=a_cmd)
                np.subtract(c_t[row], a_cmd, out=a_cmd)
            stage.leader_rnea()
            stage.leader_plant(t)
        e = self.e
        if self.manifold:
            errors = self.sim.errors
            m = self.m
            errors.position(stage.Q[1:], stage.Q[0], e[:, :m])
            errors.velocity(stage.V[1:], stage.V[0], e[:, m:])
            stage.state.s[...] = self.arm.to_coordinates(stage.Q[1:])
            stage.state.s_leader[...] = self.arm.to_coordinates(stage.Q[0])
        else:
            np.matmul(self.H, Y[1:], out=e)                        # (11): H [Q, Q̇]
            np.multiply(self.b, Y[0], out=self._eb)
            np.subtract(e, self._eb, out=e)                        # − b ⊗ [q_l, q̇_l]
        stage.control(t)
        stage.plants(t)
        np.copyto(stage.Kv, stage.V)

    # ----------------------------------------------------------- stepping
    def _axpy(self, base: _Stage, c: float, k: FloatArray, out: _Stage) -> None:
        """``out.y = base.y ⊕ c k`` (configurations on the manifold)."""
        tmp = self._tmp
        if not self.manifold:
            np.multiply(k, c, out=tmp)
            np.add(base.y, tmp, out=out.y)
            return
        A, K = self.arm_size, self.karm_size
        K2 = tmp[:K].reshape(self.n + 1, 2 * self.m)
        kk = k[:K].reshape(self.n + 1, 2 * self.m)
        np.multiply(kk, c, out=K2)
        m = self.m
        self.arm.integrate(base.Q, K2[:, :m], out=out.Q)
        np.add(base.V, K2[:, m:], out=out.V)
        np.multiply(k[K:], c, out=tmp[K:])
        np.add(base.y[A:], tmp[K:], out=out.y[A:])

    def _euler(self, s: _Stage, dt: float) -> None:
        """Semi-implicit Euler: q̇ += dt q̈, then q ⊕= dt q̇, θ += dt θ̇."""
        A, K = self.arm_size, self.karm_size
        tmp = self._kv_tmp
        np.multiply(s.Ka, dt, out=tmp)
        np.add(s.V, tmp, out=s.V)
        if A < s.y.size:
            t2 = self._tmp[K:]
            np.multiply(s.k[K:], dt, out=t2)
            np.add(s.y[A:], t2, out=s.y[A:])
        np.multiply(s.V, dt, out=tmp)
        if self.manifold:
            self.arm.integrate(s.Q, tmp, out=s.Q)
        else:
            np.add(s.Q, tmp, out=s.Q)

    def _rk4(self, t: float, dt: float, row: int) -> None:
        s1, s2, s3, s4 = self.stages
        h = 0.5 * dt
        self._axpy(s1, h, s1.k, s2)
        self._evaluate(s2, t + h, row, 1)
        self._axpy(s1, h, s2.k, s3)
        self._evaluate(s3, t + h, row, 1)
        self._axpy(s1, dt, s3.k, s4)
        self._evaluate(s4, t + dt, row, 2)
        acc, tmp = self._acc, self._tmp
        np.multiply(s2.k, 2, out=tmp)
        np.add(s1.k, tmp, out=acc)
        np.multiply(s3.k, 2, out=tmp)
        np.add(acc, tmp, out=acc)
        np.add(acc, s4.k, out=acc)
        w = dt / 6.0
        if not self.manifold:
            np.multiply(acc, w, out=acc)
            np.add(s1.y, acc, out=s1.y)
            return
        self._axpy(s1, w, acc, s1)

    # ---------------------------------------------------------------- run
    def run(self, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
            ad: dict[str, FloatArray], rec: Any, bar: Any) -> tuple[float, Any]:
        """Integrate from the initial state; returns (last time, divergence or None)."""
        from mrms.sim.simulator import _check

        sim, cfg = self.sim, self.sim.sim
        dt, n_steps, every = cfg.dt, cfg.n_steps, cfg.record_every
        bound = cfg.divergence_bound
        ad = self.controller.kernel_state(ad)
        self._allocate(ad)
        s1 = self.stages[0]
        s1.Q[0], s1.V[0], s1.Q[1:], s1.V[1:] = ql, vl, Q, V
        for key, arr in ad.items():
            s1.adaptive[key][...] = arr
        ctl, arm, observer = self.controller, self.arm, sim.observer
        project = ctl.project
        abs_buf, Y1 = self._abs, s1.y[:self.arm_size]
        amax = np.maximum.reduce
        diverged = None
        t = 0.0
        k0_next = 0
        for k in range(n_steps + 1):
            if k == k0_next:
                self._table(k, min(CHUNK, n_steps + 1 - k))
                k0_next = k + CHUNK
            row = k - self._k0
            t = k * dt
            self._evaluate(s1, t, row, 0)
            if k % every == 0 or k == n_steps:
                st = s1.state
                st.t = t
                al_est = ctl.leader_acceleration_estimate(st, s1.adaptive)
                rec.record(t, s1.Q[0], s1.V[0], s1.Q[1:], s1.V[1:], self.tau_l, self.tau, st,
                           self._tables[0][0][row], s1.Ka[0], al_est, s1.adaptive)
                if observer is not None:
                    observer(t, rec.q[rec.k - 1])
            np.absolute(Y1, out=abs_buf)
            if not amax(abs_buf) <= bound:
                bad = _check(s1.Q[0], s1.V[0], s1.Q[1:], s1.V[1:], arm, bound)
                if bad is not None:
                    diverged = sim._diverged(t, bad)
                    break
            if k == n_steps:
                break
            if self.rk4:
                self._rk4(t, dt, row)
            else:
                self._euler(s1, dt)
            project(s1.adaptive)
            if bar is not None and k % 200 == 0:
                bar.update(min(200, n_steps - k))
        return t, diverged

