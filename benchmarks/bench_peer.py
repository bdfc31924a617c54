"""mrms against a MuJoCo peer doing the same job, timed in one process.

The peer is what a user who knows MuJoCo would write for mrms's ``panda9`` team
with the PD law: the 9 Pandas (leader + 8 followers) as 9 trees of one MuJoCo
model whose bodies carry each arm's *true* (perturbed) inertias, a second MuJoCo
model with the nominal inertias for the computed torque, and the rest in NumPy
over the whole team:

* leader: ``a = q̈_d + kp (q_d − q) + kv (q̇_d − q̇)``; followers (39):
  ``a = H⁻¹(−Kp E_p − Kv E_v)`` with ``[E_p, E_v] = H X − b ⊗ x_l``, folded into two
  small products over the team (``−(H⁻¹ [−b, H]) (X G)``, one gain set);
* torques ``τ = RNEA0(q, q̇, a)`` for every arm in one ``mj_rne`` on the nominal model
  (after ``mj_kinematics``, ``mj_comPos``, ``mj_comVel``);
* the same smooth joint friction ``−b q̇ − c tanh(q̇ / s)`` as mrms's plants, added to
  ``qfrc_applied``; accelerations from one ``mj_forward`` of the true model;
* mrms's integrators in NumPy (semi-implicit Euler, RK4 with the controller at every
  stage) and mrms's recording (q, q̇, τ every ``record_every`` steps).

Before timing, the peer's model is checked against Pinocchio (mass matrices and bias
forces of every arm at random states, nominal and true), and its trajectory against
mrms's own PD run (q after the whole run). Then, interleaved in one process and
repeated (``--reps``, ≥ 7), CPU time of: mrms ``panda9`` with its neuro law, mrms with
the PD law, the peer; medians of µs per arm-step (run time / (steps × 9 arms)) and
the ratios within each repetition. mrms's time is its whole ``Simulator.run()``
(set-up, recording and result included); the peer's is its loop (models built once).

MuJoCo is an optional benchmark dependency (``pip install -e '.[bench]'``).

    python benchmarks/bench_peer.py                 # 11 repetitions, 2 s runs
    python benchmarks/bench_peer.py --reps 7 --duration 1 --json peer.json
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mrms.scenarios.build import build_simulator  # noqa: E402
from mrms.scenarios.builtin import get_scenario  # noqa: E402


# ------------------------------------------------------------------ the model
def _quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _fmt(a: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(a))


def _tree_xml(model, prefix: str) -> str:  # type: ignore[no-untyped-def]
    """One Pinocchio serial chain as nested MuJoCo bodies (joint at each body's origin)."""
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(int(model.parents[j]), []).append(j)

    def body(j: int) -> str:
        if model.joints[j].shortname() != "JointModelRZ":
            raise SystemExit(f"the peer builder handles z-axis revolute joints only, "
                             f"joint {model.names[j]} is {model.joints[j].shortname()}")
        pl, inert = model.jointPlacements[j], model.inertias[j]
        rot = np.asarray(inert.inertia)
        full = [rot[0, 0], rot[1, 1], rot[2, 2], rot[0, 1], rot[0, 2], rot[1, 2]]
        inner = "".join(body(c) for c in children.get(j, []))
        return (f'<body name="{prefix}{model.names[j]}" pos="{_fmt(pl.translation)}" '
                f'quat="{_fmt(_quat(pl.rotation))}">'
                f'<joint name="{prefix}j{j}" type="hinge" axis="0 0 1" limited="false" '
                f'damping="0" armature="0" frictionloss="0"/>'
                f'<inertial pos="{_fmt(inert.lever)}" mass="{float(inert.mass)!r}" '
                f'fullinertia="{_fmt(full)}"/>{inner}</body>')

    return "".join(body(c) for c in children.get(0, []))


def mujoco_team(models: list, gravity: np.ndarray):  # type: ignore[no-untyped-def]
    """One MuJoCo model holding one tree per Pinocchio model (no geometry, no contacts)."""
    import mujoco

    trees = "".join(_tree_xml(m, f"a{i}_") for i, m in enumerate(models))
    xml = (f'<mujoco><option timestep="0.001" gravity="{_fmt(gravity)}" integrator="Euler">'
           '<flag contact="disable" constraint="disable"/></option>'
           f'<worldbody>{trees}</worldbody></mujoco>')
    mj = mujoco.MjModel.from_xml_string(xml)
    return mj, mujoco.MjData(mj)


def check_model(sim, true_mj, nom_mj, rng) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """Largest relative differences of M and bias forces to Pinocchio's, every arm."""
    import mujoco
    import pinocchio as pin

    team = sim.team
    plants = [team.leader_plant.model] + [p.model for p in team.plants]
    nominal = [team.leader.model] + [a.model for a in team.followers]
    m = team.nv
    worst = {"M": 0.0, "bias": 0.0}
    for (mj, md), pmodels in ((true_mj, plants), (nom_mj, nominal)):
        nv = mj.nv
        for _ in range(5):
            q = np.concatenate([pin.randomConfiguration(pm) for pm in pmodels])
            v = rng.normal(0, 1, nv)
            md.qpos[:], md.qvel[:] = q, v
            mujoco.mj_forward(mj, md)
            M = np.zeros((nv, nv))
            mujoco.mj_fullM(mj, md, M)
            for i, pm in enumerate(pmodels):
                s = slice(i * m, (i + 1) * m)
                d = pm.createData()
                Mp = pin.crba(pm, d, q[s])
                Mp = np.triu(Mp) + np.triu(Mp, 1).T
                bp = pin.nonLinearEffects(pm, d, q[s], v[s])
                worst["M"] = max(worst["M"], float(np.abs(M[s, s] - Mp).max() / np.abs(Mp).max()))
                worst["bias"] = max(worst["bias"], float(
                    np.abs(md.qfrc_bias[s] - bp).max() / max(np.abs(bp).max(), 1.0)))
    return worst


class Peer:
    """The MuJoCo peer of mrms's ``panda9`` PD run (see the module docstring)."""

    def __init__(self, sim) -> None:  # type: ignore[no-untyped-def]
        import mujoco

        self.mujoco = mujoco
        team = sim.team
        self.sim = sim
        self.n, self.m = team.n_followers, team.nv
        g = np.asarray(team.leader.model.gravity.linear)
        self.true = mujoco_team([team.leader_plant.model] + [p.model for p in team.plants], g)
        self.nom = mujoco_team([team.leader.model] + [a.model for a in team.followers], g)
        n, m = self.n, self.m
        ctl, lc = sim.controller, sim.leader_cfg
        H = np.asarray(team.topology.H, dtype=float)
        Hb = np.hstack([-team.topology.leader_gains.astype(float)[:, None], H])
        kp, kv = np.asarray(ctl.kp), np.asarray(ctl.kv)
        if not (np.all(kp == kp[0]) and np.all(kv == kv[0])):
            raise SystemExit("the peer assumes one set of PD gains for every follower")
        self.lkp, self.lkd = float(lc.kp), float(lc.kv)
        # (39) and (11) folded: a_F = H⁻¹(−Kp E_p − Kv E_v) = −(H⁻¹ [−b, H]) (X G), with
        # X = [[q_l, q̇_l]; [Q, Q̇]] and G = [diag(kp); diag(kv)]; the leader's
        # a_l = c − [q_l, q̇_l] G_l with c = q̈_d + kp q_d + kv q̇_d
        self.MHb = -np.linalg.solve(H, Hb)
        self.G = np.vstack([np.diag(kp[0]), np.diag(kv[0])])
        self.Gl = np.vstack([self.lkp * np.eye(m), self.lkd * np.eye(m)])
        # friction of every arm (the plants' joint-friction terms), leader first
        b, c, s = np.zeros((n + 1, m)), np.zeros((n + 1, m)), np.ones((n + 1, m))
        for i, plant in enumerate([team.leader_plant, *team.plants]):
            for u, st in plant.torque_models:
                b[i] += st["b"]
                c[i] += st["c"]
                s[i] = u.smoothing
        self.fb, self.fc, self.inv_s = b.ravel(), c.ravel(), 1.0 / s.ravel()
        # work arrays, allocated once (what a careful NumPy user does)
        self.X = np.zeros((n + 1, 2 * m))
        self.XG = np.zeros((n + 1, m))
        self.acc = np.zeros((n + 1, m))
        self.tau = np.zeros((n + 1) * m)
        self.f = np.zeros((n + 1) * m)
        self.bv = np.zeros((n + 1) * m)

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, c: np.ndarray) -> np.ndarray:
        """q̈ of every arm (flat ``((n+1) m,)``) at (t, q, v) under the PD law; ``c`` is the
        leader's ``q̈_d + kp q_d + kd q̇_d`` at t."""
        mujoco = self.mujoco
        n, m = self.n, self.m
        X, XG, acc, tau, f, bv = self.X, self.XG, self.acc, self.tau, self.f, self.bv
        X[:, :m] = q.reshape(n + 1, m)
        X[:, m:] = v.reshape(n + 1, m)
        np.dot(X, self.G, out=XG)
        np.dot(self.MHb, XG, out=acc[1:])                              # (11), (39)
        np.subtract(c, np.dot(X[0], self.Gl), out=acc[0])              # leader tracking
        mj, md = self.nom
        md.qpos[:], md.qvel[:], md.qacc[:] = q, v, acc.ravel()
        mujoco.mj_kinematics(mj, md)
        mujoco.mj_comPos(mj, md)
        mujoco.mj_comVel(mj, md)
        mujoco.mj_rne(mj, md, 1, tau)                                # τ = RNEA0(q, q̇, a)
        mj, md = self.true
        md.qpos[:], md.qvel[:] = q, v
        np.multiply(v, self.inv_s, out=f)                             # friction
        np.tanh(f, out=f)
        f *= self.fc
        np.multiply(self.fb, v, out=bv)
        f += bv
        np.subtract(tau, f, out=md.qfrc_applied)                      # τ − friction
        mujoco.mj_forward(mj, md)
        return md.qacc.copy()

    def run(self, n_steps: int, dt: float, integrator: str, every: int):  # type: ignore[no-untyped-def]
        sim = self.sim
        ql, vl, Q, V = sim.initial_state()
        q = np.concatenate([ql, Q.ravel()])
        v = np.concatenate([vl, V.ravel()])
        # the desired trajectory at every stage time, sampled vectorized up front (as mrms)
        ts = np.arange(n_steps + 1) * dt
        tab = []
        for shift in (0.0, 0.5 * dt, dt) if integrator == "rk4" else (0.0,):
            s, sv, sa = sim.trajectory.sample(ts + shift)
            tab.append(sa + self.lkp * s + self.lkd * sv)
        rec_q, rec_v, rec_tau = [], [], []
        for k in range(n_steps + 1):
            t = k * dt
            a1 = self.evaluate(t, q, v, tab[0][k])
            if k % every == 0 or k == n_steps:
                rec_q.append(q.copy()), rec_v.append(v.copy()), rec_tau.append(self.tau.copy())
            if k == n_steps:
                break
            if integrator == "euler":
                v = v + dt * a1
                q = q + dt * v
            else:
                h = 0.5 * dt
                a2 = self.evaluate(t + h, q + h * v, v + h * a1, tab[1][k])
                v2 = v + h * a1
                a3 = self.evaluate(t + h, q + h * v2, v + h * a2, tab[1][k])
                v3 = v + h * a2
                a4 = self.evaluate(t + dt, q + dt * v3, v + dt * a3, tab[2][k])
                v4 = v + dt * a3
                q = q + dt / 6.0 * (v + 2 * v2 + 2 * v3 + v4)
                v = v + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        return np.array(rec_q), np.array(rec_v), np.array(rec_tau)


# --------------------------------------------------------------- the timing
def _panda9(integrator: str, duration: float):  # type: ignore[no-untyped-def]
    exp = get_scenario("panda9")
    return dataclasses.replace(exp, sim={**exp.sim, "duration": duration,
                                         "integrator": integrator})


@functools.cache
def neuro_settings(integrator: str, duration: float) -> tuple[dict[str, Any], list[float],
                                                               list[float]]:
    """The neuro law ``panda9`` runs (every setting it derives) and its gains kp, kv.

    ``panda9``'s controller leaves the gains to the derivation (issue 14), so the PD
    runs take the ones the neuro law derives for the same run: the same PD part.
    """
    sim = build_simulator(_panda9(integrator, duration), progress=False)
    ctl = sim.controller
    kp, kv = np.asarray(ctl.kp), np.asarray(ctl.kv)
    if not (np.all(kp == kp[0]) and np.all(kv == kv[0])):
        raise SystemExit("the peer assumes one set of PD gains for every follower")
    return ctl.describe(), kp[0].tolist(), kv[0].tolist()


def _experiment(law: str, integrator: str, duration: float):  # type: ignore[no-untyped-def]
    exp = _panda9(integrator, duration)
    if law == "neuro":
        return exp
    _, kp, kv = neuro_settings(integrator, duration)
    return dataclasses.replace(exp, controller={"name": "pd", "kp": kp, "kv": kv})


def describe_neuro(integrator: str, duration: float) -> str:
    """One line: the neuro law's networks and gains as ``panda9`` derives them."""
    d, kp, kv = neuro_settings(integrator, duration)

    def net(spec: dict[str, Any]) -> str:
        grid = spec.get("n_nodes")
        layout = spec.get("layout")
        if spec.get("joint_layout") is not None and layout == "per-joint":
            layout = f"per-joint {spec['joint_layout']}"
        return (f"{layout}, {spec.get('n_features')} features"
                + (f" (n_nodes {grid})" if grid is not None else ""))

    return (f"neuro law as panda9 derives it: compensator {net(d['rbf_f'])}; leader "
            f"estimator {net(d['rbf_l'])}; kp {min(kp):.0f}–{max(kp):.0f}, "
            f"kv {min(kv):.1f}–{max(kv):.1f} (the PD runs use these gains)")


def dynamics_floor(sim, reps: int = 2000) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """µs per arm of one RNEA (nominal) + one ABA (true plant), three ways, same states.

    * ``pinocchio``: Pinocchio's compiled algorithms without Python per arm: one
      ``rneaInParallel`` and one ``abaInParallel`` (one thread) over all 9 arms on the
      nominal model (which has the perturbed plants' cost) — what a C++ extension linked
      against the wheel's ``libpinocchio`` would pay at best for these calls;
    * ``pinocchio_python``: ``pinocchio.rnea`` + ``pinocchio.aba`` per arm from Python;
    * ``mrms_compiled``: mrms's own C++ RNEA/ABA (``mrms/sim/_native_src/dynamics.hpp``),
      timed inside the extension.
    """
    import pinocchio as pin

    from mrms.sim import _native
    from mrms.sim._recorder import Recorder

    team = sim.team
    model = team.leader.model
    n_arms = team.n_followers + 1
    rng = np.random.default_rng(1)
    q = np.stack([pin.randomConfiguration(model) for _ in range(n_arms)])
    v, x = rng.normal(0, 1, q.shape), rng.normal(0, 1, q.shape)
    out = np.zeros_like(q)
    pool = pin.ModelPool(model, 1)
    qt, vt, xt, ot = (np.asfortranarray(a.T) for a in (q, v, x, out))
    res: dict[str, float] = {}
    best = float("inf")
    for _ in range(5):
        t0 = time.process_time()
        for _ in range(reps):
            pin.rneaInParallel(1, pool, qt, vt, xt, ot)
            pin.abaInParallel(1, pool, qt, vt, xt, ot)
        best = min(best, (time.process_time() - t0) / reps / n_arms)
    res["pinocchio"] = best * 1e6
    datas = [model.createData() for _ in range(n_arms)]
    plants = [team.leader_plant.model] + [p.model for p in team.plants]
    pdatas = [p.createData() for p in plants]
    best = float("inf")
    for _ in range(5):
        t0 = time.process_time()
        for _ in range(reps // 10):
            for i in range(n_arms):
                pin.rnea(model, datas[i], q[i], v[i], x[i])
                pin.aba(plants[i], pdatas[i], q[i], v[i], x[i])
        best = min(best, (time.process_time() - t0) / (reps // 10) / n_arms)
    res["pinocchio_python"] = best * 1e6
    if _native.available()[0]:
        loop = _native.NativeLoop(sim)
        loop.bind(Recorder(2, team.n_followers, team.nv, team.nq))
        loop.stage_states[0][:, :team.nq] = q
        loop.stage_states[0][:, team.nq:] = v
        r = [min(loop.engine.time_dynamics(i, reps)[k] for _ in range(5))
             for i in range(n_arms) for k in (0, 1)]
        res["mrms_compiled"] = float(sum(r)) / n_arms * 1e6
    return res


def _mrms_run(law: str, integrator: str, duration: float,
              compiled: bool | None = None) -> tuple[float, str]:
    sim = build_simulator(_experiment(law, integrator, duration), progress=False)
    sim.compiled = compiled
    t0 = time.process_time()
    sim.run()
    return time.process_time() - t0, sim.engine


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=11, help="repetitions (>= 7), default 11")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds per run")
    ap.add_argument("--json", help="write the medians and ratios to this file")
    args = ap.parse_args(argv)
    if args.reps < 7:
        ap.error("--reps must be >= 7 (medians of at least 7 repetitions)")
    try:
        import mujoco
    except ImportError:
        print("bench_peer needs MuJoCo: pip install -e '.[bench]'", file=sys.stderr)
        return 2
    rng = np.random.default_rng(0)
    print("load average at the start: " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    for integrator in ("euler", "rk4"):
        print(f"{integrator}: {describe_neuro(integrator, args.duration)}")
    sim = build_simulator(_experiment("pd", "rk4", args.duration), progress=False)
    peer = Peer(sim)
    worst = check_model(sim, peer.true, peer.nom, rng)
    print(f"MuJoCo {mujoco.__version__} model vs Pinocchio (9 arms, true and nominal, random "
          f"states): M max rel diff {worst['M']:.1e}, bias forces {worst['bias']:.1e}")
    n_arms = sim.team.n_followers + 1
    every = sim.sim.record_every
    for integrator in ("euler", "rk4"):
        psim = build_simulator(_experiment("pd", integrator, 0.5), progress=False)
        ref = psim.run()
        pq, _, _ = Peer(psim).run(psim.sim.n_steps, psim.sim.dt, integrator, every)
        diff = float(np.abs(pq.reshape(ref.q.shape) - ref.q).max())
        print(f"peer vs mrms PD run ({integrator}, 0.5 s, {psim.engine} loop): "
              f"max |Δq| = {diff:.1e} rad")
    floor = dynamics_floor(sim)
    print("one nominal RNEA + one true ABA per arm (best of 5): "
          + ", ".join(f"{k} {v:.2f} µs" for k, v in floor.items()))
    rows: dict[str, dict[str, list[float]]] = {}
    engines: set[str] = set()
    for rep in range(args.reps):
        for integrator in ("euler", "rk4"):
            cfg = sim.sim
            n_steps = int(round(args.duration / cfg.dt))
            per = n_steps * n_arms / 1e6
            t_neuro, e1 = _mrms_run("neuro", integrator, args.duration)
            t_pd, e2 = _mrms_run("pd", integrator, args.duration)
            engines |= {e1, e2}
            t0 = time.process_time()
            peer.run(n_steps, cfg.dt, integrator, every)
            t_peer = time.process_time() - t0
            t_py, e3 = _mrms_run("pd", integrator, args.duration, compiled=False)
            r = rows.setdefault(integrator, {"neuro": [], "pd": [], "peer": [], "py_pd": [],
                                             "neuro/peer": [], "pd/peer": [], "py_pd/peer": []})
            r["neuro"].append(t_neuro / per)
            r["pd"].append(t_pd / per)
            r["peer"].append(t_peer / per)
            r["py_pd"].append(t_py / per)
            r["neuro/peer"].append(t_neuro / t_peer)
            r["pd/peer"].append(t_pd / t_peer)
            r["py_pd/peer"].append(t_py / t_peer)
        print(f"  repetition {rep + 1}/{args.reps} done", file=sys.stderr)
    med = {i: {k: statistics.median(v) for k, v in r.items()} for i, r in rows.items()}
    print(f"\npanda9 ({n_arms} arms), dt = {sim.sim.dt * 1e3:g} ms, {args.duration:g} s runs, "
          f"{args.reps} repetitions, CPU time, medians; mrms loop: {', '.join(sorted(engines))}")
    print("| integrator | mrms neuro µs/arm-step | mrms PD | MuJoCo peer PD | neuro / peer | "
          "PD / peer | target neuro ≤ 1 | target PD ≤ 0.5 | Python-fast PD | its / peer |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for i, x in med.items():
        print(f"| {i} | {x['neuro']:.2f} | {x['pd']:.2f} | {x['peer']:.2f} | "
              f"{x['neuro/peer']:.2f} | {x['pd/peer']:.2f} | "
              f"{'met' if x['neuro/peer'] <= 1 else 'NOT met'} | "
              f"{'met' if x['pd/peer'] <= 0.5 else 'NOT met'} | {x['py_pd']:.2f} | "
              f"{x['py_pd/peer']:.2f} |")
    spread = {i: {k: (min(v), max(v)) for k, v in r.items() if "/" in k} for i, r in rows.items()}
    for i, s in spread.items():
        print(f"{i}: neuro/peer {s['neuro/peer'][0]:.2f}–{s['neuro/peer'][1]:.2f}, "
              f"PD/peer {s['pd/peer'][0]:.2f}–{s['pd/peer'][1]:.2f} over the repetitions")
    print(f"Python {platform.python_version()}, NumPy {np.__version__}, MuJoCo "
          f"{mujoco.__version__}; load average at the end: "
          + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    if args.json:
        Path(args.json).write_text(json.dumps({"medians": med, "model_check": worst,
                                               "dynamics_floor_us": floor,
                                               "neuro": describe_neuro("rk4", args.duration),
                                               "reps": args.reps}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
