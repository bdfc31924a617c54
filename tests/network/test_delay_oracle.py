"""Issue 18 acceptance: a one-step delay on every edge equals an independent, hand-written
delayed simulation of a small team, to 1e-12.

The reference below shares no code with the network layer: its own RK4 loop over the
whole closed loop, Pinocchio's ``rnea``/``aba`` called directly, the law written out
from the paper's equations, and the delayed values read from a plain list of the
step states. Its model of the channel is the one ``docs/network.md`` states: with a
delay of one step ``dt``, an evaluation at time ``t`` uses the sender's state at the
last step instant ``<= t − dt`` (sample-and-hold), i.e. at the RK4 stages of step k
(times ``t_k, t_k + dt/2, t_k + dt/2, t_k + dt``) the states of steps ``k−1, k−1, k−1,
k``; before anything has arrived (the first step) the edge's terms are left out. In
distributed consensus a message also carries the τ3 its sender computed at the first
evaluation of the previous step.

Only the law's building blocks that the network does not touch come from the library:
the RBF features, the Lyapunov blocks and the gains (checked elsewhere against their
own references).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mrms.control.baselines import PDController
from mrms.control.neuro import NeuroSyncController
from mrms.network import NetworkConfig
from mrms.plant import InertialScaling
from mrms.robots import load_arm
from mrms.scenarios.builtin import get_scenario
from mrms.sim import InitialConditions, SimConfig
from mrms.sim.simulator import Simulator
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid
from tests._tolerances import NETWORK_ORACLE_ATOL

DT = 1e-3
STEPS = 300
# follower 1 hears the leader and follower 3, 2 hears 1, 3 hears the leader and 2
EDGES = [(0, 1), (3, 1), (1, 2), (0, 3), (2, 3)]


def _simulator(law: str, mode: str, network: NetworkConfig | None) -> Simulator:
    arm = load_arm("paper-2link")
    team = Team.build(arm, Topology.from_edges(EDGES), uncertainty=[InertialScaling(0.8)])
    if law == "neuro":
        # every setting of paper-case1 written out (issue 14 derives what is left unset):
        # the reference below is written for its dense line networks
        paper = {k: v for k, v in get_scenario("paper-case1").controller.items() if k != "name"}
        ctl: object = NeuroSyncController(**paper)
    else:
        ctl = PDController(kp=4.0, kv=6.0, mode="distributed")
    # "python": the Python fast loop (compiled=False), which runs the layer itself
    compiled = False if mode == "python" else None
    mode = "fast" if mode == "python" else mode
    return Simulator(team, ctl, Sinusoid.paper(), mode=mode, network=network,  # type: ignore[arg-type]
                     compiled=compiled,
                     sim=SimConfig(duration=STEPS * DT, dt=DT, integrator="rk4", record_every=1),
                     initial=InitialConditions(offset=0.3, velocity=0.2, seed=4))


def reference(sim: Simulator) -> dict[str, np.ndarray]:
    """The hand-written delayed simulation (module docstring); the same initial state."""
    team, ctl, traj = sim.team, sim.controller, sim.trajectory
    n, m = team.n_followers, team.nv
    lead_cfg = sim.leader_cfg
    H = np.array(team.topology.H, dtype=float)
    Hinv = np.linalg.inv(H)
    b = np.array(team.topology.leader_gains, dtype=float)
    neuro = isinstance(ctl, NeuroSyncController)
    kp, kv = ctl.kp, ctl.kv                                   # (n, m), set by bind
    models = [team.leader.model] + [a.model for a in team.followers]
    plants = [team.leader_plant.model] + [p.model for p in team.plants]
    datas = [mdl.createData() for mdl in models]
    pdatas = [mdl.createData() for mdl in plants]
    ql, vl, Q, V = sim.initial_state()
    X0 = np.vstack([np.concatenate([ql, vl])] + [np.concatenate([Q[i], V[i]])
                                                    for i in range(n)])  # (n+1, 2m)
    if neuro:
        Nf, Nl = ctl.net_f.n_features, ctl.net_l.n_features
        th0 = np.zeros(n * m * Nf + m * Nl)
    else:
        th0 = np.zeros(0)
    states: list[np.ndarray] = []       # the state at every step instant, (n+1, 2m)
    tau3s: list[np.ndarray] = []        # τ3 of every step's first evaluation (distributed)

    def held(sender: int, k: int, c: float) -> tuple[np.ndarray | None, np.ndarray]:
        """What a receiver holds of ``sender`` at stage offset c (0, 1/2, 1) of step k."""
        idx = k - 1 + (1 if c == 1.0 else 0)               # last instant <= t - dt
        if idx < 0:
            return None, np.zeros(m)
        t3 = tau3s[idx - 1][sender - 1] if (idx >= 1 and sender > 0) else np.zeros(m)
        return states[idx][sender], t3

    def f(k: int, c: float, X: np.ndarray, th: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
        t = (k + c) * DT
        s_d, v_d, a_d = (x[0] for x in traj.sample(np.array([t])))
        xl = X[0]
        a_cmd = a_d + lead_cfg.kp * (s_d - xl[:m]) + lead_cfg.kv * (v_d - xl[m:])
        tau_l = pin.rnea(models[0], datas[0], xl[:m], xl[m:], a_cmd)
        dX = np.zeros_like(X)
        dX[:, :m] = X[:, m:]
        dX[0, m:] = pin.aba(plants[0], pdatas[0], xl[:m], xl[m:], tau_l)
        ep, ev = np.zeros((n, m)), np.zeros((n, m))
        t3_in = np.zeros((n, m))
        lead = [None] * n
        for j, i in EDGES:
            xj, t3j = held(j, k, c)
            if xj is None:
                continue                                      # nothing arrived yet
            ep[i - 1] += X[i, :m] - xj[:m]
            ev[i - 1] += X[i, m:] - xj[m:]
            if j == 0:
                lead[i - 1] = xj
            else:
                t3_in[i - 1] += t3j
        d_th = np.zeros_like(th)
        h = np.zeros((n, m))
        if neuro:
            th_f = th[:n * m * Nf].reshape(n, m, Nf)
            th_l = th[n * m * Nf:].reshape(m, Nl)
            phi = ctl.net_f.features(np.hstack([ep, ev]))
            h = np.einsum("ijk,ik->ij", th_f, phi)
            rhs = -kp * ep - kv * ev
            gains = np.zeros(n)
            phil = np.zeros((n, Nl))
            for i in range(n):
                if lead[i] is not None:                       # follower i's own estimate
                    gains[i] = b[i]
                    phil[i] = ctl.net_l.features(lead[i][None, :])[0]
                    rhs[i] += b[i] * (th_l @ phil[i])
            tau3 = Hinv @ rhs
            S = ctl.blocks.p12 * ep + ctl.blocks.p22 * ev
            g = H.T @ S
            d_f = ctl.rate_f * g[:, :, None] * phi[:, None, :]
            d_l = -ctl.rate_l * (gains[:, None] * S).T @ phil
            d_th = np.concatenate([d_f.ravel(), d_l.ravel()])
        else:                                                 # one Jacobi update (46)
            rhs = -kp * ep - kv * ev
            tau3 = (rhs + t3_in) / np.diag(H)[:, None]
        acc = tau3 - h
        tau = np.zeros((n, m))
        for i in range(n):
            tau[i] = pin.rnea(models[i + 1], datas[i + 1], X[i + 1, :m], X[i + 1, m:], acc[i])
            dX[i + 1, m:] = pin.aba(plants[i + 1], pdatas[i + 1], X[i + 1, :m], X[i + 1, m:],
                                    tau[i])
        return dX, d_th, tau3

    X, th = X0.copy(), th0.copy()
    qs = []
    for k in range(STEPS + 1):
        states.append(X.copy())
        k1, l1, t3 = f(k, 0.0, X, th)
        tau3s.append(t3)
        qs.append(X[:, :m].copy())
        if k == STEPS:
            break
        h2 = 0.5 * DT
        k2, l2, _ = f(k, 0.5, X + h2 * k1, th + h2 * l1)
        k3, l3, _ = f(k, 0.5, X + h2 * k2, th + h2 * l2)
        k4, l4, _ = f(k, 1.0, X + DT * k3, th + DT * l3)
        X = X + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        th = th + DT / 6 * (l1 + 2 * l2 + 2 * l3 + l4)
    return {"q": np.array(qs), "theta": th}


@pytest.mark.parametrize("law", ["neuro", "pd"])
@pytest.mark.parametrize("mode", ["simple", "fast", "python"])
def test_one_step_delay_equals_hand_written_delayed_simulation(law: str, mode: str) -> None:
    sim = _simulator(law, mode, NetworkConfig(delay=DT))
    ref = reference(sim)
    res = sim.run()
    if mode == "python":
        assert sim.engine == "python" and sim.path["network"] == "layer"
    assert res.q.shape == ref["q"].shape
    err = np.max(np.abs(res.q - ref["q"]))
    assert err <= NETWORK_ORACLE_ATOL, f"{law}/{mode} ({sim.engine}): max |Δq| = {err:.2e}"
    if law == "neuro":
        # the weights are far inside their balls: the projection never acted
        assert np.max(res.theta_f_norm) < 0.5 * sim.controller.config.m_theta_f
    # sharpness: the same run without the delay differs from the reference by far more
    live = _simulator(law, mode, None).run()
    assert np.max(np.abs(live.q - ref["q"])) > 1e4 * NETWORK_ORACLE_ATOL
