"""The simulator's reference mode (``mode="simple"``): the closed loop transcribed directly.

Arm by arm and stage by stage, with one ``pinocchio.rnea``/``aba`` per arm and the
law's :meth:`~mrms.control.base.Controller.compute`; one evaluation at (t, state):

1. the leader's torque (computed torque on its nominal model) and its true
   acceleration (ABA on its plant);
2. the synchronization errors E_p, E_v (11);
3. the controller's follower torques and weight derivatives, saturated at
   ``setup.torque_max`` when ``sim.torque_limits`` saturates;
4. every follower's true acceleration (ABA on its perturbed plant).

It is slow and kept as the reference the fast loops are tested against
(``tests/perf/test_fast_equals_simple.py``).

With a network layer (``setup.network``, :mod:`mrms.network.runtime`) step 2 takes
what arrived instead of the live states: at the first evaluation of every step the
senders broadcast, at every evaluation the arrivals of that instant are delivered,
and the errors, the leader's broadcast as each follower holds it
(:class:`~mrms.control.base.ReceivedLeader`) and, in distributed consensus, the
neighbours' τ3 come from what the receivers hold. The recorded ``e_p``/``e_v`` are
the true errors of the states; the law's go to the network recorder.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.control.base import ReceivedLeader, TeamState
from mrms.errors import SimulationDiverged
from mrms.network.processes import PLAN_CHUNK
from mrms.sim._divergence import diverged_error, first_violation
from mrms.sim._recorder import Recorder
from mrms.sim.loop import LoopSetup
from mrms.team.sync_error import SyncErrors

__all__ = ["SimpleLoop"]

FloatArray = NDArray[np.float64]


class SimpleLoop:
    """The reference loop (see the module docstring); a :class:`mrms.sim.loop.Loop`.

    Args:
        setup: The run (or a :class:`~mrms.sim.simulator.Simulator`).
    """

    def __init__(self, setup: Any) -> None:
        self.setup = setup = LoopSetup.of(setup)
        team = setup.team
        n, m, nq = team.n_followers, team.nv, team.nq
        self._n, self._m = n, m
        self._errors = SyncErrors(team.leader, team.topology)
        self._lmodel = team.leader.model
        self._ldata = team.leader.model.createData()
        # desired trajectory workspace
        self._sd, self._vd, self._ad = np.zeros(m), np.zeros(m), np.zeros(m)
        self._qd = np.zeros(nq)
        self._tau_l = np.zeros(m)
        self._tau = np.zeros((n, m))
        self._ep, self._evv = np.zeros((n, m)), np.zeros((n, m))
        self._torque_max = setup.torque_max
        self._torque_min = None if setup.torque_max is None else -setup.torque_max
        #: time [s] of the step being evaluated
        self.t = 0.0
        #: :attr:`mrms.sim.loop.Loop.path`
        self.path: dict[str, str] = {"engine": "simple"}
        #: the network layer (None: the law sees the live states)
        self.net = setup.network
        self._g = 0                                   # index of the evaluation (network)
        self._netY = np.zeros((n + 1, nq + m))
        self._net_e = np.zeros((n, 2 * m))

    def _desired(self, t: float) -> None:
        self.setup.trajectory.evaluate_into(t, self._sd, self._vd, self._ad)
        self._qd[:] = self.setup.team.leader.from_coordinates(self._sd)

    def _leader_dynamics(self, t: float, ql: FloatArray, vl: FloatArray) -> FloatArray:
        """Leader torque (stored) and true acceleration at (t, ql, vl)."""
        import pinocchio as pin

        cfg = self.setup.leader_cfg
        self._desired(t)
        if cfg.mode == "kinematic":
            self._tau_l[:] = self.setup.team.leader_plant.inverse_dynamics(t, ql, vl, self._ad)
            return self._ad.copy()
        err = self.setup.team.leader.difference(ql, self._qd)
        a_cmd = self._ad + cfg.kp * err + cfg.kv * (self._vd - vl)
        self._tau_l[:] = pin.rnea(self._lmodel, self._ldata, ql, vl, a_cmd)
        return self.setup.team.leader_plant.forward_dynamics(t, ql, vl, self._tau_l)

    def _evaluate(
        self, t: float, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
        ad: dict[str, FloatArray], d_ad: dict[str, FloatArray],
    ) -> tuple[FloatArray, FloatArray, TeamState]:
        """Closed-loop derivatives: (leader acc (m,), follower acc (n, m), state).

        A kinematic leader ignores ``ql``/``vl`` and plays its trajectory at ``t``.
        """
        if self.setup.leader_cfg.mode == "kinematic":
            self._desired(t)
            ql, vl = self._qd.copy(), self._vd.copy()
        al = self._leader_dynamics(t, ql, vl)
        arm = self.setup.team.leader
        net, rx = self.net, None
        if net is None:
            self._errors.position(Q, ql, self._ep)
            self._errors.velocity(V, vl, self._evv)
        else:
            rx = self._receive(ql, vl, Q, V)
        state = TeamState(
            t=t, q=Q, v=V, s=arm.to_coordinates(Q), q_leader=ql, v_leader=vl,
            s_leader=arm.to_coordinates(ql), a_leader=al, e_p=self._ep, e_v=self._evv,
            leader_rx=rx,
        )
        self.setup.controller.compute(state, ad, self._tau, d_ad)
        if net is not None:
            if self._g % net.stages == 0:                # what the next broadcast carries
                solver = getattr(self.setup.controller, "solver", None)
                net.after_first(solver.last if solver is not None else None)
            self._g += 1
        upper, lower = self._torque_max, self._torque_min
        if upper is not None and lower is not None:       # sim.torque_limits
            np.minimum(self._tau, upper, out=self._tau)
            np.maximum(self._tau, lower, out=self._tau)
        A = np.empty((self._n, self._m))
        for i, plant in enumerate(self.setup.team.plants):
            A[i] = plant.forward_dynamics(t, Q[i], V[i], self._tau[i])
        return al, A, state

    def _receive(self, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray
                 ) -> ReceivedLeader:
        """The network's part of one evaluation: send (first evaluation of a step),
        deliver, and the errors (11) and the leader's broadcast from what arrived."""
        net, g = self.net, self._g
        Y, nq, m = self._netY, self.setup.team.nq, self._m
        Y[0, :nq], Y[0, nq:] = ql, vl
        Y[1:, :nq], Y[1:, nq:] = Q, V
        first = g % net.stages == 0
        if first:
            net.send(g // net.stages, Y)
        net.deliver(g)
        if first:
            net.ages(g // net.stages)
        e = net.errors(Y, self._net_e)
        self._ep[...], self._evv[...] = e[:, :m], e[:, m:]
        net.leader()
        net.exchange()
        return ReceivedLeader(net.leader_q, net.leader_v, net.leader_gain)

    def run(self, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
            ad: dict[str, FloatArray], rec: Recorder, bar: Any
            ) -> tuple[float, SimulationDiverged | None]:
        """Integrate from the initial state (see :meth:`mrms.sim.loop.Loop.run`)."""
        cfg = self.setup.sim
        dt, n_steps, every = cfg.dt, cfg.n_steps, cfg.record_every
        arm = self.setup.team.leader
        d_ads = [{k: np.zeros_like(v) for k, v in ad.items()} for _ in range(4)]
        diverged: SimulationDiverged | None = None
        net = self.net
        ep_true, ev_true = np.zeros((self._n, self._m)), np.zeros((self._n, self._m))
        t = 0.0
        for k in range(n_steps + 1):
            t = self.t = k * dt
            if net is not None and k % PLAN_CHUNK == 0:
                net.begin_chunk(k, min(PLAN_CHUNK, n_steps + 1 - k))
            al1, A1, st = self._evaluate(t, ql, vl, Q, V, ad, d_ads[0])
            if k % every == 0 or k == n_steps:
                al_est = self.setup.controller.leader_acceleration_estimate(st, ad)
                if net is not None:
                    # the true errors (11) of the states are recorded; the law's go to the
                    # network recorder, at the sample just recorded (a streamed recorder
                    # flushes a full chunk before it records)
                    st = dataclasses.replace(
                        st, e_p=self._errors.position(Q, st.q_leader, ep_true),
                        e_v=self._errors.velocity(V, st.v_leader, ev_true))
                rec.record(t, st.q_leader, st.v_leader, Q, V, self._tau_l, self._tau, st,
                           self._qd, al1, al_est, ad)
                if net is not None:
                    rec.network.record(rec.k - 1, net, self._net_e)
                if self.setup.observer is not None:
                    self.setup.observer(t, rec.q[rec.k - 1])
            bad = first_violation(ql, vl, Q, V, arm, cfg.divergence_bound)
            if bad is not None:
                diverged = diverged_error(t, bad)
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
            self.setup.controller.project(ad)
            if bar is not None and k % 200 == 0:
                bar.update(min(200, n_steps - k))
        return t, diverged

    def _rk4(self, t, dt, ql, vl, Q, V, ad, al1, A1, d_ads):  # type: ignore[no-untyped-def]
        """One classical RK4 step of the whole closed loop (configurations on the manifold)."""
        arm = self.setup.team.leader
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
