"""The simulator's default mode: the closed loop on preallocated, flat state buffers.

The whole state of the closed loop is one flat float64 vector ``y``:

* ``(n+1, nq+nv)`` arm rows ``[q_i, q̇_i]`` (leader first, then the followers),
* then every adaptive array of the controller in the layout of its kernel
  (:meth:`Controller.kernel_state`; e.g. only the diagonal blocks of per-joint
  network weights),

and its time derivative ``k`` has the same layout with arm rows
``[q̇_i, q̈_i]`` (``(n+1, 2nv)``). With plain joint coordinates (``nq = nv``)
the integrator is a few small products over stacked rows: RK4 stages and the
final combination are ``coefficients @ [y, k1, k2, k3, k4]``, semi-implicit
Euler is ``[1, dt, dt²] @ [y, k, s]`` (``s``: q̈ in the configuration slots, so
that ``q ⊕ dt (q̇ + dt q̈)``). With continuous joints the configurations go
through :meth:`Arm.integrate`.

One evaluation of the closed loop writes ``k`` for one stage buffer ``y``:

1. the leader's commanded acceleration ``c(t) − [q_l, q̇_l] @ [kp I; kv I]`` with
   ``c = q̈_d + kp q_d + kv q̇_d`` from a table of the desired trajectory
   precomputed in chunks (one vectorized ``Trajectory.sample`` per 512 steps);
2. ``[E_p, E_v] = [−b, H] @ [[q_l, q̇_l]; [Q, Q̇]]``, one product (11);
3. the law's :class:`~mrms.control.kernel.Kernel` (:meth:`Controller.kernel`) writes
   the commanded accelerations (a kernel that cannot, e.g. ``compute`` of a law without
   a fast path, writes the torques and the leader keeps its own Pinocchio calls);
4. one batched nominal RNEA for the leader and every follower, then every arm's
   true acceleration (friction and disturbances as whole-team array operations, ABA
   batched where plants share a model) through :class:`mrms.plant.batch.PlantBatch`.

With a network layer (``setup.network``, :mod:`mrms.network.runtime`) the evaluations
run through the general :meth:`FastLoop._evaluate`, which takes what arrived in the
order of the simple loop (:mod:`mrms.sim._simple`): at the first evaluation of every
step the senders broadcast the stage's arm rows, at every evaluation the arrivals of
that instant are delivered, and the errors (11), the leader's broadcast as each
follower holds it (:attr:`TeamState.leader_rx`) and, in distributed consensus, the
neighbours' τ3 (through the law's solver) come from what the receivers hold. A law
whose :meth:`~mrms.control.base.Controller.compute` reads the received leader
(:attr:`~mrms.control.base.Controller.reads_received_leader`) then runs through its
``compute`` on the :meth:`~mrms.control.base.Controller.initial_state` layout (its fast
kernel reads the live leader). The recorded ``e_p``/``e_v`` are the true errors of the
states, the law's go to the network recorder; :attr:`FastLoop.path` says
``"network": "layer"``.

Every buffer, view and bound Pinocchio call is built once per run, and every NumPy
operand in the loop is contiguous (NumPy 2 runs ufuncs on strided or broadcast
2-D operands through temporary buffers): the loop allocates no arrays
(``tests/perf/test_no_allocation.py``). The results equal the simple mode's to
rounding (``tests/perf/test_fast_equals_simple.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms.control.base import ReceivedLeader, TeamState
from mrms.control.kernel import ComputeKernel, Kernel
from mrms.network.processes import PLAN_CHUNK
from mrms.plant.batch import PlantBatch, RowDynamics
from mrms.sim._divergence import bound_gate, diverged_error, first_violation
from mrms.sim.loop import LoopSetup
from mrms.team.sync_error import SyncErrors

__all__ = ["CHUNK", "FastLoop"]

if TYPE_CHECKING:  # pragma: no cover
    from mrms.errors import SimulationDiverged
    from mrms.sim._recorder import Recorder

FloatArray = NDArray[np.float64]

#: Steps of desired trajectory evaluated per vectorized ``Trajectory.sample`` call.
CHUNK = 512


class _NotMerged(Exception):
    """The law has no acceleration kernel: the leader keeps its own Pinocchio calls."""


class _Stage:
    """One state buffer ``y`` with its derivative ``k`` and everything bound to them."""

    def __init__(self, loop: FastLoop, y: FloatArray, k: FloatArray, base: bool = False) -> None:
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
                               e_p=e[:, :m], e_v=e[:, m:], e=e, leader_rx=loop.received)
        ctl = loop.controller
        kern: Kernel | None
        if loop.compute_only and loop.merged:
            raise _NotMerged  # compute() writes torques, with the leader's own calls
        if loop.merged:
            # the law writes commanded accelerations; one RNEA for leader and followers
            kern = ctl.kernel(self.state, self.adaptive, loop.tau, self.d_adaptive,
                              threads=loop.threads, acceleration=loop.acc_all[1:])
            if kern is None:
                raise _NotMerged
            # velocities read from a contiguous copy (loop.v), refreshed by the evaluation
            self.rnea_all = loop.rnea_all.bind(self.Q, loop.v, loop.acc_all, loop.tau_all)
            self.plants_all = loop.plants_all.bind(self.Q, loop.v, loop.tau_all, self.Ka)
        else:
            # a network layer and a law whose compute() reads the received leader: compute()
            kern = None if loop.compute_only else ctl.kernel(
                self.state, self.adaptive, loop.tau, self.d_adaptive, threads=loop.threads)
            if kern is None:  # or a law written against the old interface (no fast path)
                kern = ComputeKernel(ctl, self.state, self.adaptive, loop.tau, self.d_adaptive)
            self.plants = loop.plants.bind(self.Q[1:], self.V[1:], loop.tau, self.Ka[1:])
            self.leader_rnea = loop.leader_rnea.bind(self.Q[:1], self.V[:1],
                                                     loop.a_cmd[None, :], loop.tau_l[None, :])
            self.leader_plant = loop.leader_plant.bind(self.Q[:1], self.V[:1],
                                                       loop.tau_l[None, :], self.Ka[:1])
        #: True when the kernel itself projects the weights at the start of each call
        #: (the base stage only: that is the state the integrator just stepped)
        self.clips = bool(base and kern.clip_on_entry())
        self.kernel = kern
        self.control: Callable[[float], None] = kern.evaluate
        #: the law's estimate of the leader acceleration at the last call, if the kernel keeps it
        self.leader_estimate: FloatArray | None = kern.leader_estimate
        self.evaluate = loop.evaluator(self)


def _no_saturation() -> None:
    """Stands in for the saturation when ``sim.torque_limits`` does not saturate."""


class FastLoop:
    """The simulator's default (fast) loop in Python; a :class:`mrms.sim.loop.Loop`.

    See the module docstring. The law runs through its
    :class:`~mrms.control.kernel.Kernel`; :attr:`path` reports which kernel,
    leader batching, integrator and projection the run took.

    Args:
        setup: The run (:class:`~mrms.sim.loop.LoopSetup`; a
            :class:`~mrms.sim.simulator.Simulator` is accepted too).
        threads: OpenMP threads for batched Pinocchio calls (default: the setup's).
    """

    def __init__(self, setup: Any, threads: int | None = None) -> None:
        self.setup = setup = LoopSetup.of(setup, threads)
        team = setup.team
        self.team = team
        self.arm = team.leader
        self.controller = setup.controller
        self.cfg, self.leader_cfg = setup.sim, setup.leader_cfg
        self.threads = threads = setup.threads
        n, m, nq = team.n_followers, team.nv, team.nq
        self.n, self.m, self.nq = n, m, nq
        self.manifold = nq != m
        self.rk4 = setup.sim.integrator == "rk4"
        self.kinematic = setup.leader_cfg.mode == "kinematic"
        #: the errors (11) on the manifold (continuous joints) through ``q ⊖ q_j``
        self.errors = SyncErrors(team.leader, team.topology) if self.manifold else None
        #: :attr:`mrms.sim.loop.Loop.path`, filled by :meth:`run`
        self.path: dict[str, str] = {"engine": "python"}
        self.arm_size = (n + 1) * (nq + m)
        self.karm_size = (n + 1) * 2 * m
        # shared (stage-independent) work arrays; row 0 of the team arrays is the leader
        self.e = np.zeros((n, 2 * m))
        self.tau_all = np.zeros((n + 1, m))
        self.acc_all = np.zeros((n + 1, m))
        self.tau, self.tau_l = self.tau_all[1:], self.tau_all[0]
        self.a_cmd = self.acc_all[0]
        # a contiguous copy of the stage's velocities: NumPy 2 runs
        # ufuncs on strided 2-D views through temporary buffers, copyto does not
        self.v = np.zeros((n + 1, m))
        self.H = np.ascontiguousarray(team.topology.H, dtype=float)
        self.b = team.topology.leader_gains.astype(float)[:, None]
        # (11) with the leader folded in: [E_p, E_v] = [−b, H] @ [[q_l, q̇_l]; [Q, Q̇]]
        self._Hb = np.hstack([-self.b, self.H])
        self._tables: list[tuple[FloatArray, ...]] = []
        # With a law that returns commanded accelerations (its torque is one nominal
        # RNEA) the leader's RNEA and ABA join the followers' batched calls.
        self.merged = not self.kinematic
        if not self.merged:
            self._separate()
        else:
            self.rnea_all = RowDynamics([team.leader.model, *(a.model for a in team.followers)],
                                        "rnea", threads)
            self.plants_all = PlantBatch([team.leader_plant, *team.plants], threads)
        # sim.torque_limits: the followers' applied torques saturated in place
        # (min then max against contiguous (n, m) limits: no temporaries)
        self.saturate: Callable[[], None] | None = None
        if setup.torque_max is not None:
            upper, lower, tau = setup.torque_max, -setup.torque_max, self.tau
            minimum, maximum = np.minimum, np.maximum

            def saturate() -> None:
                minimum(tau, upper, out=tau)
                maximum(tau, lower, out=tau)

            self.saturate = saturate
        cfg = setup.leader_cfg
        # a_cmd = q̈_d + kp (q_d − q) + kv (q̇_d − q̇) = c(t) − [q, q̇] @ [kp I; kv I]
        self._leader_gain = np.vstack([cfg.kp * np.eye(m), cfg.kv * np.eye(m)])
        self._layout: list[tuple[str, tuple[int, ...], int]] = []
        #: the network layer (:class:`~mrms.network.runtime.NetworkRuntime`) or None
        self.net = setup.network
        #: what each follower holds of the leader (the network's arrays, refilled in place)
        self.received: ReceivedLeader | None = None
        #: the law runs through compute() (network layer and a law reading leader_rx)
        self.compute_only = False
        self._g = 0                                  # index of the evaluation (network)
        if self.net is not None:
            net = self.net
            self.received = ReceivedLeader(net.leader_q, net.leader_v, net.leader_gain)
            self.compute_only = bool(self.controller.reads_received_leader)
            #: the true errors (11) of the recorded states (the law's are in ``e``)
            self._e_true = np.zeros((n, 2 * m))
            self._solver = getattr(self.controller, "solver", None)

    # ------------------------------------------------------------- layout
    def views(self, buf: FloatArray, start: int) -> dict[str, FloatArray]:
        """The adaptive arrays as views of ``buf`` from ``start`` (in :attr:`_layout` order)."""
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
        self._tmp = np.zeros(self.karm_size + size)
        self._acc = np.zeros(self.karm_size + size)
        self._kv_tmp = np.zeros((self.n + 1, self.m))
        try:
            self.stages = self._make_stages(n_stages, size)
        except _NotMerged:
            self.merged = False
            self._separate()
            self.stages = self._make_stages(n_stages, size)

    def _separate(self) -> None:
        """Batched calls for the followers and the leader's own calls (laws without an
        acceleration kernel, kinematic leader)."""
        team, threads = self.team, self.threads
        self.plants = PlantBatch(team.plants, threads)
        self.leader_plant = PlantBatch([team.leader_plant], 1)
        self.leader_rnea = RowDynamics([team.leader.model], "rnea", 1)

    def _make_stages(self, count: int, size: int) -> list[_Stage]:
        ly, lk = self.arm_size + size, self.karm_size + size
        self._stack: FloatArray | None = None
        self._shift_q: FloatArray | None = None
        if count == 4 and ly == lk:
            # RK4 without continuous joints: the base state and the four derivatives
            # are the rows of one array, so that every stage state and the final
            # combination is one small product (coefficients @ rows)
            stack = np.zeros((5, ly))
            self._stack = stack
            ys = [stack[0]] + [np.zeros(ly) for _ in range(3)]
            return [_Stage(self, ys[i], stack[i + 1], base=i == 0) for i in range(4)]
        if count == 1 and ly == lk:
            # semi-implicit Euler without continuous joints: q ⊕ dt (q̇ + dt q̈) =
            # q + dt q̇ + dt² q̈, so the step is [1, dt, dt²] @ [y, k, s] with s holding
            # q̈ in the configuration slots (zero elsewhere)
            stack = np.zeros((3, ly))
            self._stack = stack
            self._shift_q = stack[2][:self.karm_size].reshape(self.n + 1, 2 * self.m)[:, :self.m]
            return [_Stage(self, stack[0], stack[1], base=True)]
        return [_Stage(self, np.zeros(ly), np.zeros(lk), base=i == 0) for i in range(count)]

    # ---------------------------------------------------- desired trajectory
    def _table(self, k0: int, count: int) -> None:
        """Desired leader values at the stage times of steps ``k0 .. k0 + count - 1``."""
        dt = self.cfg.dt
        t1 = np.arange(k0, k0 + count, dtype=float) * dt
        times = [t1, t1 + 0.5 * dt, t1 + dt] if self.rk4 else [t1]
        arm, cfg = self.arm, self.leader_cfg
        tables = []
        for ts in times:
            s, v, a = self.setup.trajectory.sample(ts)
            q = arm.from_coordinates(s) if self.manifold else s
            if self.kinematic or self.manifold:
                c = a
            else:
                c = a + cfg.kp * s + cfg.kv * v
            tables.append((q, v, a, c))
        self._tables[:] = tables  # in place: the stage evaluators hold this list
        self._k0 = k0

    # ---------------------------------------------------------- evaluation
    def evaluator(self, stage: _Stage) -> Callable[[float, int, int], None]:
        """``f(t, row, which)``: :meth:`_evaluate` for ``stage``, specialized when possible."""
        if self.kinematic or self.manifold or self.net is not None:
            return lambda t, row, which: self._evaluate(stage, t, row, which)
        tables, Y, e, Hb = self._tables, stage.Y, self.e, self._Hb
        y0, gain, a_cmd = stage.Y[0], self._leader_gain, self.a_cmd
        control, Kv, Ka, V = stage.control, stage.Kv, stage.Ka, stage.V
        # np.dot: the same BLAS products as np.matmul with less per-call overhead
        dot, subtract, copyto = np.dot, np.subtract, np.copyto
        vc = self.v
        shift = None if self.rk4 else self._shift_q
        sat = self.saturate

        def rates() -> None:
            copyto(Kv, vc)
            if shift is not None:                                  # Euler: q̈ for the dt² term
                copyto(shift, Ka)

        if self.merged:
            rnea, plants = stage.rnea_all, stage.plants_all

            def evaluate(t: float, row: int, which: int) -> None:
                copyto(vc, V)
                dot(y0, gain, out=a_cmd)                           # leader: computed torque
                subtract(tables[which][3][row], a_cmd, out=a_cmd)
                dot(Hb, Y, out=e)                                  # (11)
                control(t)                                         # commanded accelerations
                rnea()                                             # τ = RNEA0, every arm
                plants(t)                                          # q̈ = true ABA, every arm
                rates()

            clip: Callable[[], None] = sat if sat is not None else _no_saturation

            def evaluate_saturated(t: float, row: int, which: int) -> None:
                copyto(vc, V)
                dot(y0, gain, out=a_cmd)
                subtract(tables[which][3][row], a_cmd, out=a_cmd)
                dot(Hb, Y, out=e)
                control(t)
                rnea()
                clip()                                             # sim.torque_limits
                plants(t)
                rates()

            return evaluate if sat is None else evaluate_saturated
        leader_rnea, leader_plant, followers = (stage.leader_rnea, stage.leader_plant,
                                                stage.plants)

        def evaluate_separately(t: float, row: int, which: int) -> None:
            copyto(vc, V)
            dot(y0, gain, out=a_cmd)
            subtract(tables[which][3][row], a_cmd, out=a_cmd)
            leader_rnea()
            leader_plant(t)                                        # the law may read q̈_l
            dot(Hb, Y, out=e)
            control(t)
            if sat is not None:
                sat()                                              # sim.torque_limits
            followers(t)
            rates()

        return evaluate_separately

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
        else:  # a tracking leader comes here only with continuous joints (see evaluator)
            a_cmd, cfg = self.a_cmd, self.leader_cfg
            err = self.arm.difference(stage.Q[0], qd_t[row])
            np.add(ad_t[row], cfg.kp * err, out=a_cmd)
            a_cmd += cfg.kv * (vd_t[row] - stage.V[0])
            if not self.merged:
                stage.leader_rnea()
                stage.leader_plant(t)
        np.copyto(self.v, stage.V)
        e = self.e
        net = self.net
        first = False
        if net is not None:
            first = self._receive(Y)                               # (11) from what arrived
        elif self.errors is not None:
            errors = self.errors
            m = self.m
            errors.position(stage.Q[1:], stage.Q[0], e[:, :m])
            errors.velocity(stage.V[1:], stage.V[0], e[:, m:])
        else:
            np.matmul(self._Hb, Y, out=e)                          # (11)
        if self.manifold:
            stage.state.s[...] = self.arm.to_coordinates(stage.Q[1:])
            stage.state.s_leader[...] = self.arm.to_coordinates(stage.Q[0])
        stage.control(t)
        if net is not None:
            if first:                                  # what the next broadcast carries
                solver = self._solver
                net.after_first(solver.last if solver is not None else None)
            self._g += 1
        if self.merged:
            stage.rnea_all()
            if self.saturate is not None:
                self.saturate()
            stage.plants_all(t)
        else:
            if self.saturate is not None:
                self.saturate()
            stage.plants(t)
        np.copyto(stage.Kv, stage.V)
        if not self.rk4 and self._shift_q is not None:  # see _make_stages
            np.copyto(self._shift_q, stage.Ka)

    def _receive(self, Y: FloatArray) -> bool:
        """The network's part of one evaluation of the state ``Y`` ``(n + 1, nq + nv)``:
        send (first evaluation of a step), deliver, and the errors (11) into :attr:`e`,
        the received leader and τ3 from what arrived (as :meth:`SimpleLoop._receive`).
        Returns whether this was the first evaluation of its step."""
        net, g = self.net, self._g
        stages = net.stages
        first = g % stages == 0
        if first:
            net.send(g // stages, Y)
        net.deliver(g)
        if first:
            net.ages(g // stages)
        net.errors(Y, self.e)
        net.leader()
        net.exchange()
        return bool(first)

    def _true_errors(self, s: _Stage) -> FloatArray:
        """The errors (11) of the live states of ``s`` (recorded under a network layer)."""
        out = self._e_true
        if self.errors is not None:
            m = self.m
            self.errors.position(s.Q[1:], s.Q[0], out[:, :m])
            self.errors.velocity(s.V[1:], s.V[0], out[:, m:])
        else:
            np.matmul(self._Hb, s.Y, out=out)
        return out

    # ----------------------------------------------------------- stepping
    def _axpy(self, base: _Stage, c: float, k: FloatArray, out: _Stage) -> None:
        """``out.y = base.y ⊕ c k`` with configurations on the manifold (continuous
        joints; without them RK4 runs on stacked rows, :meth:`_rk4_stacked`)."""
        tmp = self._tmp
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
        """Semi-implicit Euler on the manifold: q̇ += dt q̈, θ += dt θ̇, then q ⊕= dt q̇.

        (Without continuous joints the step is one product, see :meth:`_make_stages`.)
        """
        A, K = self.arm_size, self.karm_size
        tmp, t1 = self._tmp, self._kv_tmp
        np.multiply(s.Ka, dt, out=t1)
        np.add(s.V, t1, out=s.V)
        if A < s.y.size:
            t2 = tmp[K:]
            np.multiply(s.k[K:], dt, out=t2)
            np.add(s.y[A:], t2, out=s.y[A:])
        np.multiply(s.V, dt, out=t1)
        self.arm.integrate(s.Q, t1, out=s.Q)

    def _rk4_stacked(self, dt: float) -> Callable[[float, int], None]:
        """RK4 on the stacked rows ``[y, k1, k2, k3, k4]`` (see :meth:`_make_stages`)."""
        s1, s2, s3, s4 = self.stages
        stack, out = self._stack, self._acc
        assert stack is not None
        h, w = 0.5 * dt, dt / 6.0
        c2 = np.array([1.0, h])
        c3 = np.array([1.0, 0.0, h])
        c4 = np.array([1.0, 0.0, 0.0, dt])
        c5 = np.array([1.0, w, 2.0 * w, 2.0 * w, w])     # y + dt/6 (k1 + 2 k2 + 2 k3 + k4)
        r2, r3, r4 = stack[:2], stack[:3], stack[:4]
        y2, y3, y4, y = s2.y, s3.y, s4.y, s1.y
        e2, e3, e4 = s2.evaluate, s3.evaluate, s4.evaluate
        dot, copyto = np.dot, np.copyto

        def step(t: float, row: int) -> None:
            dot(c2, r2, out=y2)
            e2(t + h, row, 1)
            dot(c3, r3, out=y3)
            e3(t + h, row, 1)
            dot(c4, r4, out=y4)
            e4(t + dt, row, 2)
            dot(c5, stack, out=out)
            copyto(y, out)

        return step

    def _rk4(self, t: float, dt: float, row: int) -> None:
        s1, s2, s3, s4 = self.stages
        h = 0.5 * dt
        self._axpy(s1, h, s1.k, s2)
        s2.evaluate(t + h, row, 1)
        self._axpy(s1, h, s2.k, s3)
        s3.evaluate(t + h, row, 1)
        self._axpy(s1, dt, s3.k, s4)
        s4.evaluate(t + dt, row, 2)
        acc, tmp = self._acc, self._tmp
        np.multiply(s2.k, 2, out=tmp)
        np.add(s1.k, tmp, out=acc)
        np.multiply(s3.k, 2, out=tmp)
        np.add(acc, tmp, out=acc)
        np.add(acc, s4.k, out=acc)
        self._axpy(s1, dt / 6.0, acc, s1)

    # ---------------------------------------------------------------- run
    def run(self, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
            ad: dict[str, FloatArray], rec: Recorder, bar: Any
            ) -> tuple[float, SimulationDiverged | None]:
        """Integrate from the initial state (see :meth:`mrms.sim.loop.Loop.run`)."""
        cfg = self.cfg
        dt, n_steps, every = cfg.dt, cfg.n_steps, cfg.record_every
        bound = cfg.divergence_bound
        if not self.compute_only:
            ad = self.controller.kernel_state(ad)
        self._allocate(ad)
        s1 = self.stages[0]
        s1.Q[0], s1.V[0], s1.Q[1:], s1.V[1:] = ql, vl, Q, V
        for key, arr in ad.items():
            s1.adaptive[key][...] = arr
        ctl, arm, observer = self.controller, self.arm, self.setup.observer
        # the base stage's kernel projects at the start of its next call (clip on entry),
        # else its project() follows every step
        project: Callable[[], None]
        if s1.clips:
            def project() -> None:
                pass
        else:
            project = s1.kernel.project
        Y1 = s1.y[:self.arm_size]
        within = bound_gate(Y1, bound)
        evaluate = s1.evaluate
        estimate = s1.leader_estimate
        if self.rk4 and self._stack is not None:
            step = self._rk4_stacked(dt)
        elif self.rk4:
            rk4 = self._rk4

            def step(t: float, row: int) -> None:
                rk4(t, dt, row)
        elif self._stack is not None:
            tmp, y, stack = self._tmp, s1.y, self._stack
            coef = np.array([1.0, dt, dt * dt])
            dot, copyto = np.dot, np.copyto

            def step(t: float, row: int) -> None:
                dot(coef, stack, out=tmp)                          # see _make_stages
                copyto(y, tmp)
        else:
            euler = self._euler

            def step(t: float, row: int) -> None:
                euler(s1, dt)
        self.path = {
            "engine": "python",
            "kernel": s1.kernel.path,
            "leader": "merged" if self.merged else "separate",
            "integrator": ("rk4" if self.rk4 else "euler")
                          + ("-stacked" if self._stack is not None else "-manifold"),
            "projection": "clip-on-entry" if s1.clips else "kernel",
        }
        net = self.net
        if net is not None:
            self.path["network"] = "layer"
        self._g = 0
        diverged = None
        t = 0.0
        k0_next = k0 = 0
        for k in range(n_steps + 1):
            if net is not None and k % PLAN_CHUNK == 0:
                net.begin_chunk(k, min(PLAN_CHUNK, n_steps + 1 - k))
            if k == k0_next:
                self._table(k, min(CHUNK, n_steps + 1 - k))
                k0, k0_next = k, k + CHUNK
            row = k - k0
            t = k * dt
            evaluate(t, row, 0)
            if k % every == 0 or k == n_steps:
                st = s1.state
                st.t = t
                al_est = (estimate if estimate is not None
                          else ctl.leader_acceleration_estimate(st, s1.adaptive))
                # under a network the true errors (11) of the states are recorded; the
                # law's go to the network recorder, at the sample just recorded (a
                # streamed recorder flushes a full chunk before it records)
                e_rec = self.e if net is None else self._true_errors(s1)
                rec.record_team(t, s1.Q, s1.V, self.tau_all, e_rec, self._tables[0][0][row],
                                s1.Ka[0], al_est, s1.adaptive)
                if net is not None:
                    rec.network.record(rec.k - 1, net, self.e)
                if observer is not None:
                    observer(t, rec.q[rec.k - 1])
            if not within():
                bad = first_violation(s1.Q[0], s1.V[0], s1.Q[1:], s1.V[1:], arm, bound)
                if bad is not None:
                    diverged = diverged_error(t, bad)
                    break
            if k == n_steps:
                break
            step(t, row)
            project()
            if bar is not None and k % 200 == 0:
                bar.update(min(200, n_steps - k))
        return t, diverged
