"""The compiled hot path (``mrms.sim._native``): its dynamics, its coverage, its entry points.

* The extension's own RNEA and ABA against Pinocchio's on every registry arm the
  tests use and on a made-up tree with every joint kind the extension models
  (revolute about unaligned axes, prismatic, continuous, a branch) with armature;
  also RNEA(ABA(τ)) = τ on the extension alone.
* Which loop the default mode runs and why: laws without a compiled kernel, a
  per-joint leader estimator, ``MRMS_COMPILED=0``, ``compiled=False``/``True``.
* The received-state entry point (the network layer's): fed the live states it
  reproduces the default run bit for bit; fed stale leader states, its errors are
  exactly those of (11) computed from them.

The trajectories of the whole loop against the Python fast and simple modes are in
``test_fast_equals_simple.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from mrms.errors import ConfigError
from mrms.robots import load_arm
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario
from mrms.sim import _native
from mrms.sim._recorder import Recorder
from tests._tolerances import SEED

COMPILED, WHY = _native.available()
pytestmark = pytest.mark.skipif(not COMPILED, reason=f"compiled extension: {WHY}")

#: Extension vs Pinocchio RNEA/ABA, relative to the largest entry: the same recursions
#: summed in another order (measured 8e-16 local frame, 4e-14 world frame, on these arms).
DYNAMICS_RTOL = 1e-12

#: A tree with every joint kind the extension models; link3 branches off link1.
TREE_URDF = """<robot name="tree">
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="0.1 0 0.05" rpy="0.1 0 0"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0.002" izz="0.025"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 0.2 0"/><mass value="1.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="link3"><inertial><origin xyz="0 0 0.1"/><mass value="0.5"/>
    <inertia ixx="0.004" ixy="0" ixz="0.0005" iyy="0.005" iyz="0" izz="0.003"/></inertial></link>
  <link name="link4"><inertial><origin xyz="0.05 0 0"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.3" rpy="0 0.2 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="j2" type="prismatic"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0.3 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint>
  <joint name="j3" type="continuous"><parent link="link1"/><child link="link3"/>
    <origin xyz="0 0.1 0.2" rpy="0 0 0.5"/><axis xyz="0 0 1"/></joint>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
</robot>
"""


def _close(actual: np.ndarray, expected: np.ndarray) -> None:
    scale = max(float(np.abs(expected).max()), 1.0)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=DYNAMICS_RTOL * scale)


def _tree_model() -> pin.Model:
    model = pin.buildModelFromXML(TREE_URDF)
    model.armature = np.array([0.05, 0.0, 0.2, 0.01])
    return model


def _models() -> dict[str, pin.Model]:
    out = {name: load_arm(name).model for name in ("paper-2link", "panda", "ur5", "kinova")}
    out["tree"] = _tree_model()
    return out


@pytest.mark.parametrize("frame", ["local", "world"])
@pytest.mark.parametrize("name", ["paper-2link", "panda", "ur5", "kinova", "tree"])
def test_rnea_and_aba_equal_pinocchios(name: str, frame: str) -> None:
    # local: the textbook recursions; world: the engine's (shared kinematics, no 6x6
    # transforms), measured 4e-14 relative on the Panda (its light wrist: M⁻¹ ~ 1e3)
    rnea, aba = (0, 1) if frame == "local" else (2, 3)
    model = _models()[name]
    ints, floats = _native.model_parameters(model)
    spec = np.array(ints, dtype=np.int64), np.array(floats)
    data = model.createData()
    rng = np.random.default_rng(SEED)
    ext = _native._ext()
    for _ in range(20):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v, x = rng.normal(0, 2, model.nv), rng.normal(0, 5, model.nv)
        out = np.zeros(model.nv)
        ext.model_dynamics(*spec, rnea, q, v, x, out)
        _close(out, pin.rnea(model, data, q, v, x))
        ext.model_dynamics(*spec, aba, q, v, x, out)
        _close(out, pin.aba(model, data, q, v, x))
        back = np.zeros(model.nv)
        ext.model_dynamics(*spec, rnea, q, v, out.copy(), back)   # RNEA(ABA(τ)) = τ
        _close(back, x)


def test_unsupported_joint_kind_is_named() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(_native.Unsupported, match="joint 'ball' .* JointModelSpherical"):
        _native.model_parameters(model)


def test_malformed_specification_is_refused() -> None:
    ints, floats = _native.model_parameters(load_arm("paper-2link").model)
    ext = _native._ext()
    q = np.zeros(2)
    with pytest.raises(ValueError, match="too short"):
        ext.model_dynamics(np.array(ints[:-1], dtype=np.int64), np.array(floats), 0, q, q, q,
                           np.zeros(2))
    with pytest.raises(ValueError, match="nq and v, x, out nv"):
        ext.model_dynamics(np.array(ints, dtype=np.int64), np.array(floats), 0, np.zeros(3),
                           q, q, np.zeros(2))


def _short(name: str, **changes):  # type: ignore[no-untyped-def]
    exp = get_scenario(name)
    sim = {**exp.sim, "duration": 0.05, "integrator": "rk4", "record_every": 1}
    return dataclasses.replace(exp, sim=sim, **changes)


@pytest.mark.parametrize(("controller", "reason"), [
    ({"name": "oracle", "kp": 400.0, "kv": 40.0}, "law 'oracle' has no compiled kernel"),
    ({"name": "conventional"}, "law 'conventional' has no compiled kernel"),
])
def test_uncovered_laws_run_in_python_with_the_reason(controller: dict, reason: str) -> None:
    sim = build_simulator(_short("mixed6", controller=controller), progress=False)
    sim.run()
    assert sim.engine == "python"
    assert reason in sim.engine_reason
    sim.compiled = True
    with pytest.raises(ConfigError, match=r"compiled=True\) cannot run this compiled: law"):
        sim.run()


def test_per_joint_leader_estimator_and_saturation_run_compiled() -> None:
    # issue 14's defaults (a per-joint grid leader estimator) and sim.torque_limits are
    # covered by the compiled loop (equality: tests/perf/test_fast_equals_simple.py)
    exp = get_scenario("panda9")
    ctl = {**exp.controller, "rbf_l": {"layout": "per-joint", "n_nodes": 3}}
    sim = build_simulator(_short("panda9", controller=ctl), progress=False)
    sim.run()
    assert (sim.engine, sim.engine_reason) == ("compiled", "")
    short = _short("panda9")
    sim = build_simulator(dataclasses.replace(short, sim={**short.sim, "torque_limits": "urdf"}),
                          progress=False)
    sim.run()
    assert (sim.engine, sim.engine_reason) == ("compiled", "")


def test_switches(monkeypatch) -> None:
    sim = build_simulator(_short("paper-case1"), progress=False)
    result = sim.run()
    assert (sim.engine, sim.engine_reason) == ("compiled", "")
    assert result.metadata["engine"] == {"name": "compiled", "reason": "",
                                         "path": {"engine": "compiled"}}
    sim.compiled = False
    result = sim.run()
    assert (sim.engine, sim.engine_reason) == ("python", "compiled=False")
    assert result.metadata["engine"] == {
        "name": "python", "reason": "compiled=False",
        "path": {"engine": "python", "kernel": "neuro/closure", "leader": "merged",
                 "integrator": "rk4-stacked", "projection": "clip-on-entry"}}
    sim.compiled = None
    monkeypatch.setenv("MRMS_COMPILED", "0")
    sim.run()
    assert (sim.engine, sim.engine_reason) == ("python", "MRMS_COMPILED=0")
    sim.mode = "simple"
    sim.run()
    assert sim.engine == "simple"
    with pytest.raises(ConfigError, match="compiled must be None, True or False"):
        type(sim)(sim.team, sim.controller, sim.trajectory, compiled="yes")  # type: ignore


def _received_run(name: str, feed):  # type: ignore[no-untyped-def]
    """Run ``name`` through NativeLoop(received=True) with ``feed(loop, t, stage)``."""
    sim = build_simulator(_short(name), progress=False)
    loop = _native.NativeLoop(sim, received=True)
    loop.set_received_callback(lambda t, stage: feed(loop, t, stage))
    sim.controller.bind(sim.team)
    ql, vl, Q, V = sim.initial_state()
    cfg = sim.sim
    n_rec = cfg.n_steps // cfg.record_every + 1
    rec = Recorder(n_rec, sim.team.n_followers, sim.team.nv, sim.team.nq)
    loop.run(ql, vl, Q, V, sim.controller.initial_state(), rec, None)
    return sim, rec


def _edge_rows(sim):  # type: ignore[no-untyped-def]
    edges = sim.team.topology.edges
    return np.array([j for j, _, _ in edges])   # sender's row (0 = leader)


@pytest.mark.parametrize("name", ["panda9", "kinova5"])
def test_received_live_states_reproduce_the_run(name: str) -> None:
    senders = None

    def live(loop, t, stage):  # type: ignore[no-untyped-def]
        nonlocal senders
        if senders is None:
            senders = _edge_rows(loop.sim)
        np.take(loop.stage_states[stage], senders, axis=0, out=loop.received)

    _, rec = _received_run(name, live)
    sim = build_simulator(_short(name), progress=False)
    ref = sim.run()
    assert sim.engine == "compiled"
    for key in ("q", "dq", "e_p", "e_v", "tau"):
        np.testing.assert_array_equal(getattr(rec, key)[:rec.k], getattr(ref, key), err_msg=key)


def test_received_stale_leader_states_give_their_errors() -> None:
    # every edge from the leader delivers the leader's *initial* state: (11) from those
    held: dict[str, np.ndarray] = {}

    def stale(loop, t, stage):  # type: ignore[no-untyped-def]
        rows = loop.stage_states[stage]
        senders = _edge_rows(loop.sim)
        if "leader" not in held:
            held["leader"] = rows[0].copy()
        np.take(rows, senders, axis=0, out=loop.received)
        loop.received[senders == 0] = held["leader"]

    sim, rec = _received_run("paper-case1", stale)
    topo = sim.team.topology
    H, b = np.asarray(topo.H, dtype=float), topo.leader_gains.astype(float)
    m = sim.team.nv
    k = rec.k - 1
    q, dq = rec.q[k], rec.dq[k]
    q0, v0 = held["leader"][:m], held["leader"][m:]
    np.testing.assert_allclose(rec.e_p[k], H @ q[1:] - np.outer(b, q0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.e_v[k], H @ dq[1:] - np.outer(b, v0), rtol=0, atol=1e-12)
    assert not np.allclose(rec.e_p[k], H @ q[1:] - np.outer(b, q[0]))  # the live ones differ


def test_projection_margin_is_pythons_boundary_rtol() -> None:
    """The compiled projection starts at radius * (1 - BOUNDARY_RTOL), the same margin as
    mrms.control.adaptive; the C++ names it once and the module exports it."""
    from pathlib import Path

    from mrms.control.adaptive import BOUNDARY_RTOL

    assert getattr(_native._ext(), "BOUNDARY_RTOL", None) == BOUNDARY_RTOL, (
        "the built extension predates engine.hpp's BOUNDARY_RTOL: rebuild it "
        "(pip install -e . or python setup.py build_ext --inplace)")
    src = (Path(_native.__file__).parent / "_native_src" / "engine.hpp").read_text()
    assert src.count("1e-9") == 1 and "constexpr double BOUNDARY_RTOL = 1e-9;" in src


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("name", ["panda9", "paper-case1"])
def test_stage_weights_are_not_materialized(name: str, integrator: str) -> None:
    """RK4's stages 1-3 read their weights as θ0 + c K_{s-1} and fold their derivatives
    into the running combination (engine.hpp, StageWeights), so only the base stage holds
    weights: the engine's buffers are the base stage and the RK4 stages' arm rows
    (Y: ly + 3 arm_y; K: K0 and K1 whole, K2 and K3 arm rows; acc: arm rows), not four
    whole states each, which keeps a 64-follower team's working set inside the L2
    (benchmarks/RESULTS.md, "Team-size scaling"); Euler binds one stage. The run equals
    the simple loop's (test_fast_equals_simple.py) and the default run."""
    exp = _short(name)
    exp = dataclasses.replace(exp, sim={**exp.sim, "integrator": integrator})
    sim = build_simulator(exp, progress=False)
    loop = _native.NativeLoop(sim)
    z = loop.sizes
    ly, lk, arm_y, arm_k = z["ly"], z["lk"], z["arm_y"], z["arm_k"]
    assert z["theta_f"] > 0 and ly > arm_y and lk > arm_k         # a law with weights
    rk4 = integrator == "rk4"
    want = (ly + 3 * arm_y, 2 * lk + 2 * arm_k, arm_k) if rk4 else (ly, lk, 0)
    assert (loop.Y.size, loop.K.size, loop._acc.size) == want
    assert len(loop.stage_states) == (4 if rk4 else 1)
    sim.controller.bind(sim.team)
    ql, vl, Q, V = sim.initial_state()
    cfg = sim.sim
    rec = Recorder(cfg.n_steps // cfg.record_every + 1, sim.team.n_followers, sim.team.nv,
                   sim.team.nq)
    loop.run(ql, vl, Q, V, sim.controller.initial_state(), rec, None)
    assert np.any(loop.base[arm_y:] != 0)                        # the weights live there
    if rk4:
        assert np.any(loop.K[lk + arm_k:2 * lk] != 0)            # K1's weight block is used
        assert all(np.any(s) for s in loop.stage_states[1:])     # stage arm rows are used
    ref = build_simulator(exp, progress=False).run()
    for key in ("q", "dq", "theta_f_norm", "theta_l_norm"):
        np.testing.assert_array_equal(getattr(rec, key)[:rec.k], getattr(ref, key), err_msg=key)
