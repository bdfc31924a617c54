"""The straightforward closed loop: one Pinocchio call per arm per stage, NumPy per arm.

This is the baseline of ``bench_sim.py``: the neuro-agent law written the way
one would first write it. Team-level linear algebra (the errors ``H Q − b q_l``,
the consensus solve with a precomputed ``H⁻¹``, ``Hᵀ S``) is one NumPy
expression each; everything per arm is a Python loop over followers: the
network features, outputs and weight updates in NumPy on that follower's
vectors, ``pinocchio.rnea`` on its nominal model and
:meth:`Plant.forward_dynamics` (``pinocchio.aba`` plus friction) on its plant.
No allocation is avoided and nothing is batched.

It runs the same experiment as :class:`mrms.Simulator` (same team, plants,
gains, networks, initial state, integrator), so its final state must agree
with the simulator's to rounding; ``bench_sim.py`` checks that.

Supported: the neuro law with error inputs (dense or per-joint follower
networks, dense or per-joint leader estimator), centralized consensus, computed-torque
leader, arms without continuous joints, ``rk4`` and ``euler``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


class PerArmLoop:
    """Straightforward per-arm transcription of ``sim`` (a :class:`Simulator`)."""

    def __init__(self, sim) -> None:  # type: ignore[no-untyped-def]
        team, ctl = sim.team, sim.controller
        ctl.bind(team)
        c = ctl.config
        if c.nn_input != "error" or c.mode != "centralized" or team.nq != team.nv:
            raise ValueError("the per-arm baseline covers error inputs, centralized mode and "
                             "arms without continuous joints")
        self.sim, self.team, self.ctl = sim, team, ctl
        self.n, self.m = team.n_followers, team.nv
        topo = team.topology
        self.H = np.asarray(topo.H, dtype=float)
        self.H_inv = np.linalg.inv(self.H)
        self.b = topo.leader_gains.astype(float)
        self.models = [a.model for a in team.followers]
        self.datas = [mdl.createData() for mdl in self.models]
        self.lmodel, self.ldata = team.leader.model, team.leader.model.createData()
        self.kp, self.kv = ctl.kp, ctl.kv
        self.p12, self.p22 = ctl.blocks.p12, ctl.blocks.p22
        self.rate_f, self.rate_l = ctl.rate_f, ctl.rate_l
        self.r_f, self.r_l = c.m_theta_f, c.m_theta_l
        nf, nl = ctl.net_f, ctl.net_l
        self.mask = nf.mask
        self.c_f = nf.input_center
        self.w_f = nf.widths
        self.per_joint = nf.mask is not None
        m = self.m
        if self.per_joint:
            self.ca = (nf.centers[:, :, 0] - nf.input_center[:m, None]) / nf.widths[:m, None]
            self.cb = (nf.centers[:, :, 1] - nf.input_center[m:, None]) / nf.widths[m:, None]
        else:
            self.zc_f = (nf.centers - nf.input_center) / nf.widths
        self.c_l, self.w_l = nl.input_center, nl.widths
        self.mask_l = nl.mask
        if self.mask_l is not None:  # one 2-D network per joint over (q_j, q̇_j)
            self.ca_l = (nl.centers[:, :, 0] - nl.input_center[:m, None]) / nl.widths[:m, None]
            self.cb_l = (nl.centers[:, :, 1] - nl.input_center[m:, None]) / nl.widths[m:, None]
        else:
            self.zc_l = (nl.centers - nl.input_center) / nl.widths

    # ----------------------------------------------------------- networks
    def _features(self, x):  # type: ignore[no-untyped-def]
        z = (x - self.c_f) / self.w_f
        if self.per_joint:
            m = self.m
            d2 = (z[:m, None] - self.ca) ** 2 + (z[m:, None] - self.cb) ** 2
            return np.exp(-d2).ravel()
        return np.exp(-np.sum((z - self.zc_f) ** 2, axis=1))

    def _leader_features(self, x):  # type: ignore[no-untyped-def]
        z = (x - self.c_l) / self.w_l
        if self.mask_l is not None:
            m = self.m
            d2 = (z[:m, None] - self.ca_l) ** 2 + (z[m:, None] - self.cb_l) ** 2
            return np.exp(-d2).ravel()
        return np.exp(-np.sum((z - self.zc_l) ** 2, axis=1))

    @staticmethod
    def _project(theta, grad, radius):  # type: ignore[no-untyped-def]
        # standard projection (42)-(45), as mrms.control.adaptive.projected_update
        sq = float(np.sum(theta * theta))
        if sq >= radius * radius * (1.0 - 1e-9) ** 2:
            ip = float(np.sum(theta * grad))
            if ip > 0.0:
                grad = grad - (ip / sq) * theta
        return grad

    # ---------------------------------------------------------- one stage
    def derivatives(self, t, ql, vl, Q, V, thf, thl):  # type: ignore[no-untyped-def]
        """(leader acc, follower accs (n, m), dθ_f (n, ...), dθ_l) at one state."""
        sim, team, n = self.sim, self.team, self.n
        cfg = sim.leader_cfg
        sd, vd, acc_d = sim.trajectory.evaluate(t)
        a_cmd = acc_d + cfg.kp * (sd - ql) + cfg.kv * (vd - vl)
        tau_l = pin.rnea(self.lmodel, self.ldata, ql, vl, a_cmd)
        al = team.leader_plant.forward_dynamics(t, ql, vl, tau_l)
        Ep = self.H @ Q - self.b[:, None] * ql
        Ev = self.H @ V - self.b[:, None] * vl
        phil = self._leader_features(np.concatenate([ql, vl]))
        al_hat = thl @ phil
        T3 = self.H_inv @ (self.b[:, None] * al_hat - self.kp * Ep - self.kv * Ev)
        S = self.p12 * Ep + self.p22 * Ev
        G = self.H.T @ S
        A = np.empty_like(V)
        dthf = np.empty_like(thf)
        for i in range(n):
            phi = self._features(np.concatenate([Ep[i], Ev[i]]))
            h = thf[i] @ phi
            tau = pin.rnea(self.models[i], self.datas[i], Q[i], V[i], T3[i] - h)
            A[i] = team.plants[i].forward_dynamics(t, Q[i], V[i], tau)
            d = self.rate_f * np.outer(G[i], phi)
            if self.mask is not None:
                d = d * self.mask
            dthf[i] = self._project(thf[i], d, self.r_f)
        dl = -self.rate_l * np.outer(self.b @ S, phil)
        if self.mask_l is not None:
            dl = dl * self.mask_l
        return al, A, dthf, self._project(thl, dl, self.r_l)

    # ---------------------------------------------------------------- run
    def run(self):  # type: ignore[no-untyped-def]
        """Integrate; returns the final (q_leader, v_leader, Q (n, m), V (n, m))."""
        sim = self.sim
        cfg = sim.sim
        dt = cfg.dt
        ql, vl, Q, V = sim.initial_state()
        ad = self.ctl.initial_state()
        thf, thl = ad["theta_f"], ad["theta_l"][0]
        f = self.derivatives
        for k in range(cfg.n_steps):
            t = k * dt
            al, A, dthf, dl = f(t, ql, vl, Q, V, thf, thl)
            if cfg.integrator == "euler":
                vl = vl + dt * al
                ql = ql + dt * vl
                V = V + dt * A
                Q = Q + dt * V
                thf = thf + dt * dthf
                thl = thl + dt * dl
            else:
                h = 0.5 * dt
                al2, A2, df2, dl2 = f(t + h, ql + h * vl, vl + h * al, Q + h * V, V + h * A,
                                      thf + h * dthf, thl + h * dl)
                vl2, V2 = vl + h * al, V + h * A
                al3, A3, df3, dl3 = f(t + h, ql + h * vl2, vl + h * al2, Q + h * V2,
                                      V + h * A2, thf + h * df2, thl + h * dl2)
                vl3, V3 = vl + h * al2, V + h * A2
                al4, A4, df4, dl4 = f(t + dt, ql + dt * vl3, vl + dt * al3, Q + dt * V3,
                                      V + dt * A3, thf + dt * df3, thl + dt * dl3)
                vl4, V4 = vl + dt * al3, V + dt * A3
                w = dt / 6.0
                ql = ql + w * (vl + 2 * vl2 + 2 * vl3 + vl4)
                vl = vl + w * (al + 2 * al2 + 2 * al3 + al4)
                Q = Q + w * (V + 2 * V2 + 2 * V3 + V4)
                V = V + w * (A + 2 * A2 + 2 * A3 + A4)
                thf = thf + w * (dthf + 2 * df2 + 2 * df3 + df4)
                thl = thl + w * (dl + 2 * dl2 + 2 * dl3 + dl4)
            for i in range(self.n):
                sq = float(np.sum(thf[i] * thf[i]))
                if sq > self.r_f * self.r_f:
                    thf[i] *= self.r_f / np.sqrt(sq)
            sq = float(np.sum(thl * thl))
            if sq > self.r_l * self.r_l:
                thl = thl * (self.r_l / np.sqrt(sq))
        return ql, vl, Q, V
