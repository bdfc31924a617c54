"""The simulator's compiled hot path: the whole closed loop in C++ (``mrms.sim._native_ext``).

:class:`NativeLoop` runs :class:`~mrms.sim.simulator.Simulator`'s default mode when
the extension is built and the run is one it covers; otherwise the simulator uses
the Python fast mode (:mod:`mrms.sim._fast`) and says why (:func:`plan`). Both
compute the equations of the simple mode, to rounding (``tests/perf``).

What the extension computes (``mrms/sim/_native_src``):

* its own RNEA and ABA (``dynamics.hpp``, Featherstone's recursions in local frames,
  checked against Pinocchio to 1e-12) on every arm's nominal and true model, built
  from the parameters Pinocchio's model holds (joint kinds, axes, placements,
  inertias, armature, gravity) — no link to the Pinocchio library, so no ABI to match;
* friction and disturbance torques, the leader's computed-torque tracking (or its
  kinematic playback), the synchronization errors (11), the ``pd`` and ``neuro``
  laws (features, consensus solve, adaptive laws with projection), semi-implicit
  Euler and RK4 with continuous joints on the manifold, the recording and the
  divergence test: one Python call per chunk of 512 steps.

Covered: laws ``pd`` and ``neuro`` (every input, every layout of the follower networks
and of the leader estimator, both consensus modes), revolute, prismatic and continuous
joints with any axis and armature, joint friction and disturbances, tracking or
kinematic leaders, both integrators, any thread count, with or without the network
layer (the same coverage either way). Anything else (``oracle``, ``conventional``,
mimic or other joint kinds, user torque models) reports its reason and runs in Python.

Received states (for a network layer, issue 18): with ``received=True`` the errors
(11) of every evaluation are computed from an ``(n_edges, nq + nv)`` buffer
:attr:`NativeLoop.received` (row ``e`` = what edge ``e``'s receiver holds of its
sender, ``[q, q̇]``, edges in ``topology.edges`` order) instead of the live states:
``e_i = Σ_{e: j→i} w_e (x_i ⊖ x̂_e)``. A callable ``on_stage(t, stage)``
(:meth:`NativeLoop.set_received_callback`) refills it before every evaluation; it
may read :attr:`NativeLoop.stage_states` ``[stage]`` (``(n + 1, nq + nv)`` rows of
the state being evaluated, leader first; stages 0-3 with RK4, stage 0 with Euler).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms.sim.loop import LoopSetup

if TYPE_CHECKING:  # pragma: no cover
    from mrms.sim.simulator import Simulator

__all__ = ["CHUNK", "NativeLoop", "Plan", "Unsupported", "available", "model_parameters", "plan"]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Steps of desired trajectory per table (and per call into the extension).
CHUNK = 512

#: Pinocchio joint classes the extension models: (kind, fixed axis or None = the joint's own).
JOINT_KINDS: dict[str, tuple[int, tuple[float, float, float] | None]] = {
    "JointModelRX": (0, (1.0, 0.0, 0.0)),
    "JointModelRY": (0, (0.0, 1.0, 0.0)),
    "JointModelRZ": (0, (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnaligned": (0, None),
    "JointModelPX": (1, (1.0, 0.0, 0.0)),
    "JointModelPY": (1, (0.0, 1.0, 0.0)),
    "JointModelPZ": (1, (0.0, 0.0, 1.0)),
    "JointModelPrismaticUnaligned": (1, None),
    "JointModelRUBX": (2, (1.0, 0.0, 0.0)),
    "JointModelRUBY": (2, (0.0, 1.0, 0.0)),
    "JointModelRUBZ": (2, (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnboundedUnaligned": (2, None),
}

#: The order of the arrays :meth:`mrms.sim._native_ext.Engine.bind` takes.
BUFFERS = ("Y", "K", "acc", "E", "tau_all", "a_cmd", "al_est", "tab_q", "tab_v", "tab_a",
           "received", "t", "q", "dq", "tau", "e_p", "e_v", "q_desired", "leader_acc",
           "leader_acc_est", "theta_f_norm", "theta_l_norm")


class Unsupported(Exception):
    """The run is not one the compiled path covers; the message says why."""


def available() -> tuple[bool, str]:
    """(True, "") when the extension imports, else (False, the reason)."""
    try:
        from mrms.sim import _native_ext  # type: ignore[attr-defined]  # noqa: F401
    except ImportError as exc:
        return False, f"the compiled extension mrms.sim._native_ext is not built ({exc})"
    return True, ""


def _ext() -> Any:
    from mrms.sim import _native_ext  # type: ignore[attr-defined]

    return _native_ext


# ---------------------------------------------------------------- the models
def _joint_kinds(model: Any) -> list[tuple[int, list[float]]]:
    """(kind, axis) of every joint, or :class:`Unsupported` naming the first other one."""
    out = []
    for j, joint in enumerate(model.joints):
        if j == 0:
            continue
        name = joint.shortname()
        if name not in JOINT_KINDS or joint.nv != 1:
            raise Unsupported(f"joint {model.names[j]!r} of model {model.name!r} is a {name}, "
                              f"which the compiled path does not model (it has "
                              f"{sorted(JOINT_KINDS)})")
        kind, fixed = JOINT_KINDS[name]
        out.append((kind, list(fixed) if fixed is not None else
                    [float(a) for a in np.asarray(joint.extract().axis)]))
    return out


def _same_layout(a: Any, b: Any) -> bool:
    """True when ``a`` and ``b`` have the same joint tree, index layout and placements."""
    return (a.njoints == b.njoints and a.nq == b.nq and a.nv == b.nv
            and list(a.parents) == list(b.parents) and list(a.idx_qs) == list(b.idx_qs)
            and list(a.nqs) == list(b.nqs) and list(a.nvs) == list(b.nvs)
            and all(x == y for x, y in zip(a.jointPlacements, b.jointPlacements, strict=True)))


def model_parameters(model: Any, like: Any = None,
                     kinds: list[tuple[int, list[float]]] | None = None
                     ) -> tuple[list[int], list[float]]:
    """A Pinocchio model as the extension's integer and float entries.

    Args:
        model: The model.
        like: Optional model whose joint kinds and axes ``kinds`` are (e.g. a plant's
            nominal arm): they are reused when ``model`` has the same joint tree, index
            layout and placements (reading joint kinds from Pinocchio is the slow part).
        kinds: ``_joint_kinds(like)``.

    Raises:
        Unsupported: A joint kind the extension does not model (its name is given).
    """
    if kinds is None or like is None or not _same_layout(model, like):
        kinds = _joint_kinds(model)
    ints: list[int] = [model.njoints - 1, model.nq, model.nv]
    floats: list[float] = [float(x) for x in np.asarray(model.gravity.linear)]
    armature = np.asarray(model.armature, dtype=float)
    parents, idx_q, idx_v = list(model.parents), list(model.idx_qs), list(model.idx_vs)
    placements, inertias = list(model.jointPlacements), list(model.inertias)
    for j in range(1, model.njoints):
        kind, axis = kinds[j - 1]
        placement, inertia = placements[j], inertias[j]
        ints += [kind, parents[j] - 1, idx_q[j], idx_v[j]]
        floats += axis
        floats += placement.rotation.ravel().tolist()
        floats += placement.translation.tolist()
        floats.append(float(inertia.mass))
        floats += inertia.lever.tolist()
        floats += inertia.inertia.ravel().tolist()
        floats.append(float(armature[idx_v[j]]))
    return ints, floats


@dataclass
class Plan:
    """What the compiled path will run, or why not.

    Attributes:
        engine: ``"compiled"`` or ``"python"``.
        reason: Why the Python fast mode runs instead ("" when compiled).
        spec: The packed specification (compiled only), for :class:`NativeLoop`
            (``received=False``).
    """

    engine: str
    reason: str = ""
    spec: tuple[NDArray[np.int64], FloatArray] | None = None


def _torque_terms(plant: Any, m: int) -> tuple[list[int], list[float]]:
    from mrms.plant.uncertainty import Disturbance, JointFriction

    ints: list[int] = []
    floats: list[float] = []
    for u, state in plant.torque_models:
        if type(u) is JointFriction:
            ints += [0, 0]
            floats += np.broadcast_to(np.asarray(state["b"], dtype=float), (m,)).tolist()
            floats += np.broadcast_to(np.asarray(state["c"], dtype=float), (m,)).tolist()
            floats.append(float(u.smoothing))
        elif type(u) is Disturbance:
            w = np.asarray(state["w"], dtype=float)
            ints += [1, int(w.shape[1])]
            for key in ("w", "phase", "amp"):
                floats += np.asarray(state[key], dtype=float).reshape(m, -1).ravel().tolist()
        else:
            raise Unsupported(f"torque model {type(u).__name__} ({getattr(u, 'kind', '?')}) of "
                              f"arm {plant.arm.name!r} has no compiled form (joint-friction and "
                              "disturbance do)")
    return ints, floats


def _sparse(a: FloatArray) -> tuple[list[int], list[float]]:
    rows, cols = np.nonzero(a)
    ints = [len(rows)]
    for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
        ints += [r, c]
    return ints, a[rows, cols].astype(float).tolist()


def _law(sim: Simulator | LoopSetup) -> tuple[int, Any]:
    from mrms.control.baselines import PDController
    from mrms.control.neuro import NeuroSyncController

    ctl = sim.controller
    if type(ctl) is PDController:
        return 1, ctl
    if type(ctl) is NeuroSyncController:
        return 2, ctl
    raise Unsupported(f"law {getattr(ctl, 'name', type(ctl).__name__)!r} has no compiled kernel "
                      "(pd and neuro do)")


def specification(sim: Simulator | LoopSetup, threads: int, received: bool = False
                  ) -> tuple[NDArray[np.int64], FloatArray]:
    """The packed specification of ``sim``'s run (see ``module.cpp``'s ``parse``).

    Raises:
        Unsupported: The run has something the compiled path does not cover.
    """
    team, cfg = sim.team, sim.sim
    n, m, nq = team.n_followers, team.nv, team.nq
    law, ctl = _law(sim)
    # distinct models, each once (same Pinocchio object -> one entry)
    model_ids: dict[int, int] = {}
    models: list[Any] = []

    def mid(model: Any) -> int:
        key = id(model)
        if key not in model_ids:
            model_ids[key] = len(models)
            models.append(model)
        return model_ids[key]

    rows = [(team.leader.model, team.leader_plant)] + [
        (arm.model, plant) for arm, plant in zip(team.followers, team.plants, strict=True)]
    arm_ids = [(mid(nom), mid(plant.model)) for nom, plant in rows]
    arm = team.leader
    cont = [(j.idx_q, j.idx_v) for j in arm.joints if j.kind == "continuous"]
    ints: list[int] = [1, n, m, nq, len(models), 1 if cfg.integrator == "rk4" else 0,
                       1 if sim.leader_cfg.mode == "kinematic" else 0, law, int(threads),
                       1 if received else 0, len(cont), CHUNK]
    for iq, iv in cont:
        ints += [iq, iv]
    lcfg = sim.leader_cfg
    floats: list[float] = [float(cfg.dt), float(lcfg.kp), float(lcfg.kv),
                           float(cfg.divergence_bound)]
    # joint kinds are read once per nominal model; a plant built from it (same joint
    # tree, layout and placements: the uncertainty models change inertias) reuses them
    like: dict[int, tuple[Any, list[tuple[int, list[float]]]]] = {}
    for nom, plant in rows:
        if id(nom) not in like:
            like[id(nom)] = (nom, _joint_kinds(nom))
        like.setdefault(id(plant.model), like[id(nom)])
    for model in models:
        ref, kinds = like[id(model)]
        mi, mf = model_parameters(model, ref, kinds)
        ints += mi
        floats += mf
    term_floats: list[float] = []
    for (nom_id, plant_id), (_, plant) in zip(arm_ids, rows, strict=True):
        ti, tf = _torque_terms(plant, m)
        ints += [nom_id, plant_id, len(ti) // 2, *ti]
        term_floats += tf
    floats += term_floats
    topo = team.topology
    H = np.asarray(topo.H, dtype=float)
    edges = list(topo.edges)
    ints.append(len(edges))
    for j, i, _ in edges:
        ints += [j - 1, i - 1]
    mode = ctl.config.mode if law == 2 else ctl.mode
    sweeps = ctl.config.sweeps if law == 2 else ctl.sweeps
    distributed = mode == "distributed"
    # the same inverse as ConsensusSolver's (centralized mode)
    h_inv = np.linalg.solve(H, np.eye(n)) if not distributed else np.zeros((n, n))
    hi_i, hi_f = _sparse(h_inv)
    h_i, h_f = _sparse(H)
    adj = np.asarray(topo.adjacency, dtype=float)
    a_i, a_f = _sparse(adj if distributed else np.zeros((n, n)))
    ints += hi_i + h_i + [1 if distributed else 0, int(sweeps)] + a_i
    floats += topo.leader_gains.astype(float).tolist()
    floats += [float(w) for _, _, w in edges]
    floats += hi_f + h_f + a_f
    floats += (1.0 / np.diag(H)).tolist()
    floats += np.asarray(ctl.kp, dtype=float).ravel().tolist()
    floats += np.asarray(ctl.kv, dtype=float).ravel().tolist()
    if law == 2:
        c = ctl.config
        net_f, net_l = ctl.net_f, ctl.net_l
        per_joint = net_f.mask is not None
        inputs = {"error": 0, "state": 1, "both": 2}[c.nn_input]
        wrap = 1 if arm.has_continuous_joints else 0
        if per_joint:
            nf = int(net_f.centers.shape[1])
        else:
            nf = int(net_f.n_features)
        l_per_joint = net_l.mask is not None
        df = int(net_f.input_dim)
        nl = int(net_l.centers.shape[1]) if l_per_joint else int(net_l.n_features)
        ints += [inputs, 1 if per_joint else 0, wrap, nf, df, nl, 1 if l_per_joint else 0]
        floats += np.asarray(ctl.blocks.p12, dtype=float).ravel().tolist()
        floats += np.asarray(ctl.blocks.p22, dtype=float).ravel().tolist()
        floats += [float(ctl.rate_f), float(ctl.rate_l), float(c.m_theta_f), float(c.m_theta_l)]
        center = np.asarray(net_f.input_center, dtype=float)
        inv_w = 1.0 / np.asarray(net_f.widths, dtype=float)
        floats += center.tolist() + inv_w.tolist()
        if per_joint:
            zca = (net_f.centers[:, :, 0] - center[:m, None]) * inv_w[:m, None]
            zcb = (net_f.centers[:, :, 1] - center[m:, None]) * inv_w[m:, None]
            floats += zca.ravel().tolist() + zcb.ravel().tolist()
        else:
            floats += ((net_f.centers - center) * inv_w).ravel().tolist()
        lc = np.asarray(net_l.input_center, dtype=float)
        lw = 1.0 / np.asarray(net_l.widths, dtype=float)
        floats += lc.tolist() + lw.tolist()
        if l_per_joint:  # (2, m, nl) like the followers' per-joint centres
            zla = (net_l.centers[:, :, 0] - lc[:m, None]) * lw[:m, None]
            zlb = (net_l.centers[:, :, 1] - lc[m:, None]) * lw[m:, None]
            floats += zla.ravel().tolist() + zlb.ravel().tolist()
        else:
            floats += ((net_l.centers - lc) * lw).ravel().tolist()
        floats += np.asarray(arm.s_home, dtype=float).tolist()
        floats += np.asarray(arm.q_home, dtype=float).tolist()
    # sim.torque_limits (issue 14): the followers' torques clipped to ±torque_max after the
    # law's RNEA and before the torque models, at every evaluation
    torque_max = getattr(sim, "torque_max", None)
    ints.append(0 if torque_max is None else 1)
    if torque_max is not None:
        floats += np.asarray(torque_max, dtype=float).ravel().tolist()
    return np.array(ints, dtype=np.int64), np.array(floats, dtype=float)


def plan(sim: Simulator | LoopSetup, threads: int = 1) -> Plan:
    """Whether ``sim``'s default mode runs compiled, and if not, why."""
    if os.environ.get("MRMS_COMPILED", "1") == "0":
        return Plan("python", "MRMS_COMPILED=0")
    ok, why = available()
    if not ok:
        return Plan("python", why)
    try:
        spec = specification(sim, threads)
    except Unsupported as exc:
        return Plan("python", str(exc))
    return Plan("compiled", spec=spec)


class NativeLoop:
    """Runs :class:`Simulator` in its default mode with the compiled closed loop.

    Args:
        sim: The simulator.
        threads: Threads of the per-arm dynamics (OpenMP; every arm is computed by
            exactly one thread with the same code, so results do not depend on it).
        received: Errors from :attr:`received` (see the module docstring).
        spec: :attr:`Plan.spec` of the same run (saves packing it again).

    Raises:
        Unsupported: The run is not covered (the message says what is not).
    """

    def __init__(self, sim: Simulator | LoopSetup, threads: int = 1, received: bool = False,
                 spec: tuple[NDArray[np.int64], FloatArray] | None = None) -> None:
        sim = LoopSetup.of(sim, threads)
        ints, floats = spec if spec is not None else specification(sim, threads, received)
        self.sim = sim
        #: :attr:`mrms.sim.loop.Loop.path`; under a network layer also ``"network": "layer"``
        #: and, for the neuro law, the leader estimator's ``"estimator"`` (``"dense"`` or
        #: ``"per-joint"``: every follower evaluates it at the leader state it holds)
        self.path: dict[str, str] = {"engine": "compiled"}
        if sim.network is not None:
            self.path["network"] = "layer"
            law, ctl = _law(sim)
            if law == 2:
                self.path["estimator"] = "dense" if ctl.net_l.mask is None else "per-joint"
        team = sim.team
        n, m, nq = team.n_followers, team.nv, team.nq
        self.n, self.m, self.nq = n, m, nq
        self.manifold = nq != m
        self.rk4 = sim.sim.integrator == "rk4"
        self.engine = _ext().Engine(ints, floats)
        sizes = self.engine.sizes()
        self.sizes = sizes
        ly, arm_y = sizes["ly"], sizes["arm_y"]
        # the engine's stage layout (Engine::stage_layout): only the base stage holds the
        # adaptive weights; RK4 stages 1-3 are their arm rows alone, their weights are
        # read as θ0 + c·K without being materialized
        self.Y = np.zeros(sizes["y_len"])
        self.K = np.zeros(sizes["k_len"])
        self._acc = np.zeros(sizes["acc_len"])
        #: the base stage: arm rows, then the adaptive weights
        self.base = self.Y[:ly]
        self.E = np.zeros((n, 2 * m))
        self.tau_all = np.zeros((n + 1, m))
        self._a_cmd = np.zeros((n, m))
        self.leader_estimate = np.zeros(m)
        self.tab_q = np.zeros((3, CHUNK, nq))
        self.tab_v = np.zeros((3, CHUNK, m))
        self.tab_a = np.zeros((3, CHUNK, m))
        n_edges = len(team.topology.edges)
        #: ``(n_edges, nq + nv)`` received states (``received=True``), edges in topology order
        self.received = np.zeros((max(n_edges, 1), nq + m))
        #: views ``(n + 1, nq + nv)`` of the stage states (leader first): four with RK4,
        #: one with Euler
        starts = [0] + ([ly + s * arm_y for s in range(3)] if self.rk4 else [])
        self.stage_states = [self.Y[a:a + arm_y].reshape(n + 1, nq + m) for a in starts]
        #: the network layer's runtime (:class:`mrms.network.runtime.NetworkRuntime`) from
        #: the setup, whose arrays the engine reads and writes (None: no network)
        self.network = sim.network

    def set_received_callback(self, on_stage: Any) -> None:
        """``on_stage(t, stage)`` refills :attr:`received` before every evaluation (None: off)."""
        self.engine.set_received(on_stage)

    def _table(self, k0: int, count: int) -> None:
        dt = self.sim.sim.dt
        t1 = np.arange(k0, k0 + count, dtype=float) * dt
        times = [t1, t1 + 0.5 * dt, t1 + dt] if self.rk4 else [t1]
        arm = self.sim.team.leader
        for which, ts in enumerate(times):
            s, v, a = self.sim.trajectory.sample(ts)
            q = arm.from_coordinates(s) if self.manifold else s
            self.tab_q[which, :count] = q
            self.tab_v[which, :count] = v
            self.tab_a[which, :count] = a

    def bind(self, rec: Any) -> None:
        """Bind every array of the run, the recorder's included."""
        arrays = {"Y": self.Y, "K": self.K, "acc": self._acc, "E": self.E,
                  "tau_all": self.tau_all, "a_cmd": self._a_cmd, "al_est": self.leader_estimate,
                  "tab_q": self.tab_q, "tab_v": self.tab_v, "tab_a": self.tab_a,
                  "received": self.received, "t": rec.t, "q": rec.q, "dq": rec.dq,
                  "tau": rec.tau, "e_p": rec.e_p, "e_v": rec.e_v, "q_desired": rec.q_desired,
                  "leader_acc": rec.leader_acc, "leader_acc_est": rec.leader_acc_est,
                  "theta_f_norm": rec.theta_f_norm, "theta_l_norm": rec.theta_l_norm}
        self.engine.bind(tuple(arrays[name] for name in BUFFERS))
        net = self.network
        if net is not None:
            nr = rec.network
            self.engine.bind_network(
                (net.ring, net.ring_t3, net.ring_sent, net.held, net.held_x, net.held_t3,
                 net.last_x, net.has_sent, net.tau3_last, net.counters, net.broadcasts,
                 net.delay_sum, net.delay_min, net.delay_max, net.age_sum, net.age_max,
                 net.age_count, nr.held_time, nr.counters, nr.broadcasts, nr.e),
                (net.E, net.R, net.stages, int(net.distributed), int(net.trigger is not None)),
                (float(net.trigger.threshold) if net.trigger is not None else 0.0,
                 float(net.trigger.relative) if net.trigger is not None else 0.0),
                [bool(x) for x in net.triggered], int(rec.t.shape[0]))

    def _network_chunk(self, k0: int, count: int) -> None:
        """Plan the network's chunk and hand it to the engine."""
        c = self.network.begin_chunk(k0, count)
        self.engine.bind_chunk(k0, count, c.status, c.ev_ptr, c.ev_edge, c.ev_send, c.ev_delay)

    def initial(self, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
                ad: dict[str, FloatArray]) -> None:
        """Write the initial state into the base stage."""
        n, m, nq = self.n, self.m, self.nq
        rows = self.stage_states[0]
        rows[0, :nq], rows[0, nq:] = ql, vl
        rows[1:, :nq], rows[1:, nq:] = Q, V
        arm_y, tf = self.sizes["arm_y"], self.sizes["theta_f"]
        if tf:
            theta = ad["theta_f"]
            ctl: Any = self.sim.controller
            if ctl.net_f.mask is not None:  # per joint: the diagonal blocks
                nj = ctl.net_f.centers.shape[1]
                theta = theta.reshape(n, m, m, nj)[:, np.arange(m), np.arange(m), :]
            self.base[arm_y:arm_y + tf] = np.ascontiguousarray(theta).ravel()
            theta_l = ad["theta_l"]
            if ctl.net_l.mask is not None:  # per joint: the diagonal blocks
                nl = ctl.net_l.centers.shape[1]
                theta_l = theta_l.reshape(1, m, m, nl)[:, np.arange(m), np.arange(m), :]
            self.base[arm_y + tf:] = np.ascontiguousarray(theta_l).ravel()

    def run(self, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
            ad: dict[str, FloatArray], rec: Any, bar: Any) -> tuple[float, Any]:
        """Integrate from the initial state; returns (last time, divergence or None)."""
        from mrms.sim._divergence import Violation, diverged_error, first_violation

        sim, cfg = self.sim, self.sim.sim
        dt, n_steps, every = cfg.dt, cfg.n_steps, cfg.record_every
        self.bind(rec)
        self.initial(ql, vl, Q, V, ad)
        observer = sim.observer
        engine = self.engine
        k, rec_k = 0, rec.k
        diverged = None
        while True:
            k0 = k
            count = min(CHUNK, n_steps + 1 - k0)
            self._table(k0, count)
            if self.network is not None:
                self._network_chunk(k0, count)
            end = k0 + count
            status = 0
            while k < end:
                stop = end
                if observer is not None:  # back to Python after every recorded sample
                    nxt = k if k % every == 0 else k + every - k % every
                    stop = min(end, min(nxt, n_steps) + 1)
                stop = rec.fit(k, stop, every, n_steps)  # a streamed recorder flushes here
                rec_k = rec.k
                k, status, rec_k = engine.run(k, stop, n_steps, every, rec_k, k0)
                rec.k = rec_k
                if status == 0:
                    last = k - 1
                    k = stop
                else:
                    last = k
                if observer is not None and (last % every == 0 or last == n_steps):
                    observer(last * dt, rec.q[rec.k - 1])
                if status != 0:
                    break
            if bar is not None:
                bar.update(min(k, n_steps) - k0)
            if status == 2:
                rows = self.stage_states[0]
                nq = self.nq
                bad = first_violation(rows[0, :nq], rows[0, nq:], rows[1:, :nq], rows[1:, nq:],
                                      sim.team.leader, cfg.divergence_bound)
                if bad is None:  # pragma: no cover - the tests are the same
                    bad = Violation(0, "?", "non-finite state")
                diverged = diverged_error(k * dt, bad)
                return k * dt, diverged
            if status == 1:
                return k * dt, None
