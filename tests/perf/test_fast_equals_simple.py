"""The simulator's fast mode computes the same closed loop as the simple mode.

Three independent transcriptions of one closed loop must give the same
trajectories: ``Simulator(mode="simple")`` (arm by arm, stage by stage,
``pinocchio.rnea``/``aba`` per arm, the laws' ``compute``), the Python fast mode
(``compiled=False``: flat buffers, batched ``rneaInParallel``/``abaInParallel``,
the laws' kernels, batched friction) and the compiled loop (the default where it
covers the run: its own C++ RNEA/ABA, laws and integrators). They differ only by
rounding (summation order, world- vs local-frame ABA), so every recorded array
agrees to :data:`TRAJ_ATOL` over the short runs below; each test also asserts
which loop ran.

Covered: both integrators; the paper arm (identical plants: one batched ABA),
Panda teams with per-follower perturbed plants (distinct models: per-arm
pools), a heterogeneous UR3/UR10/UR5 team, a continuous-joint arm (Kinova),
every law (neuro, pd, oracle, conventional: the last two through ``compute``),
the distributed consensus, a kinematic leader, disturbances, other network
inputs and layouts, two OpenMP threads, and divergence.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mrms.errors import ConfigError, SimulationDiverged
from mrms.scenarios import Experiment
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario
from mrms.scenarios.high_dof import (
    FIRST_ROUND_CONTROLLER,
    HIGH_DOF_CONTROLLER,
    HIGH_DOF_INITIAL,
    HIGH_DOF_SIM,
    HIGH_DOF_TRAJECTORY,
    high_dof_uncertainty,
)
from mrms.sim._native import available

#: Trajectories q, q̇ [rad, rad/s] and synchronization errors of the two modes, absolute
#: up to magnitudes of 1 and relative to the array's largest magnitude above (chain-16's
#: light tip joint reaches 3.3 rad/s). ``python benchmarks/loop_agreement.py`` prints what
#: the loops differ by: at most 5e-14 for every pair after 0.2 s (chain-16 with Euler,
#: whose stiff tip joint, M⁻¹ ~ 1e4, turns torque rounding into acceleration differences;
#: they decay again, they do not grow).
TRAJ_ATOL = 1e-12
#: Torques [N·m], leader accelerations [rad/s²] and weight norms, relative to the
#: largest value of the array: the kernels sum in another order, and the adaptive
#: gain (Γ = 5e5 in the high-DOF recipe) turns rounding of the features into
#: torque differences of order 1e-13 relative.
VALUE_RTOL = 1e-10
#: A diverging run (exponential growth) compared relatively, before the last sample:
#: measured 2e-10.
DIVERGED_RTOL = 1e-7

ARRAYS_ATOL = ("q", "dq", "e_p", "e_v", "q_desired")
ARRAYS_RTOL = ("tau", "leader_acc", "leader_acc_est", "theta_f_norm", "theta_l_norm")


def _experiment(name: str, *, duration: float = 0.2, integrator: str = "rk4",
                controller: dict | None = None, **changes) -> Experiment:
    exp = get_scenario(name)
    sim = {**exp.sim, "duration": duration, "integrator": integrator, "record_every": 1}
    fields = {"sim": sim, **changes}
    if controller is not None:
        fields["controller"] = controller
    return dataclasses.replace(exp, **fields)


#: The compiled extension is built (else its comparisons skip, with the reason).
COMPILED, NOT_COMPILED_WHY = available()


def _run(exp: Experiment, mode: str, threads: int = 1,  # type: ignore[no-untyped-def]
         compiled: bool | None = False, engine: str | None = None):
    """Run ``exp``; ``engine``: the loop that must have run ("compiled", "python", "simple")."""
    sim = build_simulator(exp, progress=False)
    sim.mode, sim.threads, sim.compiled = mode, threads, compiled
    result = sim.run()
    if engine is not None:
        assert sim.engine == engine, sim.engine_reason
    return result


def _assert_same(fast, simple, pair: float = 1.0) -> None:  # type: ignore[no-untyped-def]
    """``pair``: 2 for two loops that each agree with the reference to the tolerances."""
    np.testing.assert_array_equal(fast.t, simple.t)
    for key in ARRAYS_ATOL:
        b = getattr(simple, key)
        scale = max(float(np.abs(b).max(initial=0.0)), 1.0)
        np.testing.assert_allclose(getattr(fast, key), b, rtol=0,
                                   atol=pair * TRAJ_ATOL * scale, err_msg=key)
    for key in ARRAYS_RTOL:
        a, b = getattr(fast, key), getattr(simple, key)
        finite = np.isfinite(b)
        np.testing.assert_array_equal(np.isfinite(a), finite, err_msg=key)
        scale = max(float(np.abs(b[finite]).max(initial=0.0)), 1.0)
        np.testing.assert_allclose(a[finite], b[finite], rtol=0,
                                   atol=pair * VALUE_RTOL * scale, err_msg=key)
    md_f = {k: v for k, v in fast.metadata.items() if k not in ("wall_time_s", "engine")}
    md_s = {k: v for k, v in simple.metadata.items() if k not in ("wall_time_s", "engine")}
    assert md_f == md_s


def _check(exp: Experiment, threads: int = 1, compiled: bool = True) -> None:
    """Python fast == simple, and compiled == both when ``compiled`` (the run is covered)."""
    simple = _run(exp, "simple", engine="simple")
    python = _run(exp, "fast", threads, compiled=False, engine="python")
    _assert_same(python, simple)
    if not COMPILED:
        pytest.skip(f"Python fast == simple checked; compiled not built: {NOT_COMPILED_WHY}")
    native = _run(exp, "fast", threads, compiled=None,
                  engine="compiled" if compiled else "python")
    _assert_same(native, simple)
    # both within the tolerances of the reference, so of each other within twice them
    # (benchmarks/loop_agreement.py: at most 5e-14 on the trajectories)
    _assert_same(native, python, pair=2.0)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("name", ["paper-case1", "panda9", "mixed6", "kinova5"])
def test_builtin_scenarios(name: str, integrator: str) -> None:
    # paper arm: identical plants (one batched ABA); panda9: 8 distinct perturbed Panda
    # plants with friction; mixed6: UR3/UR10/UR5 followers of a UR5 leader;
    # kinova5: three continuous joints (configurations on the unit circle)
    _check(_experiment(name, integrator=integrator))


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_many_joints_chain(integrator: str) -> None:
    # 16 joints: per-joint follower features by direct differences (more than
    # FUSED_PER_JOINT_MAX_DOF joints), the leader estimator's nodes repeated per joint
    exp = Experiment(
        name="chain16x4", arms=("chain-16",), topology={"preset": "paper5"},
        controller=dict(HIGH_DOF_CONTROLLER), trajectory=dict(HIGH_DOF_TRAJECTORY),
        uncertainty=high_dof_uncertainty(0.2),
        sim={**HIGH_DOF_SIM, "duration": 0.2, "integrator": integrator, "record_every": 1},
        initial=dict(HIGH_DOF_INITIAL))
    _check(exp)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("law", [
    {"name": "pd", "kp": 400.0, "kv": 40.0},
    {"name": "oracle", "kp": 400.0, "kv": 40.0},
    {"name": "conventional", "kp": 400.0, "kv": 40.0},
])
def test_baseline_laws(law: dict, integrator: str) -> None:
    # oracle and conventional have no compiled kernel: the default mode runs them in Python
    _check(_experiment("mixed6", integrator=integrator, controller=law),
           compiled=law["name"] == "pd")


@pytest.mark.parametrize("change", [
    {"mode": "distributed", "sweeps": 3},
    {"nn_input": "state"},
    {"nn_input": "both", "rbf_f": {"layout": "line", "n_nodes": 7}},
    {"rbf_f": {"layout": "line", "n_nodes": 7}},
    {"kp": [400.0, 300.0, 200.0, 400.0, 300.0, 200.0, 100.0]},
    {"rbf_f": {"layout": "per-joint", "n_nodes": 4, "joint_layout": "grid"}},
    {"rbf_l": {"layout": "per-joint", "n_nodes": 3}},
    {"m_theta_f": 35.0, "m_theta_l": 35.0},
], ids=["distributed", "state-input", "both-inputs", "dense-line",
        "per-joint-gains", "per-joint-grid", "per-joint-leader", "projection-active"])
def test_neuro_variants(change: dict) -> None:
    exp = get_scenario("panda9")
    # (the derived default of panda9 already has a per-joint grid leader estimator; the
    # "per-joint-leader" variant is a 3-node line per joint)
    _check(_experiment("panda9", controller={**exp.controller, **change}))


def test_grid_layout_on_the_paper_arm() -> None:
    # a full grid over the paper arm's 4 error inputs (2**4 nodes) and a 3-node leader line
    exp = get_scenario("paper-case1")
    _check(_experiment("paper-case1", controller={
        **exp.controller, "rbf_f": {"layout": "grid", "n_nodes": 2},
        "rbf_l": {"layout": "line", "n_nodes": 3}}))


def test_projection_variant_really_projects() -> None:
    # radius 35: some followers' weights reach the ball within 0.2 s (unconstrained they
    # reach 28-49, the leader estimator's 75), others stay inside.
    # (A radius of 0.05 with this rate, 5e5, makes the discrete loop chaotic: the weights
    # whirl around the tiny sphere and rounding differences grow 1e4-fold in 16 steps,
    # in either mode; that is a property of the loop, not of either transcription.)
    for compiled in (False, True) if COMPILED else (False,):
        r = _run(_experiment("panda9", controller={**FIRST_ROUND_CONTROLLER, "m_theta_f": 35.0,
                                                   "m_theta_l": 35.0}), "fast",
                 compiled=compiled)
        peak = r.theta_f_norm.max(axis=0)
        assert peak.max() == pytest.approx(35.0, rel=1e-9)
        assert peak.min() < 34.0
        assert r.theta_l_norm.max() == pytest.approx(35.0, rel=1e-9)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_kinematic_leader_and_disturbances(integrator: str) -> None:
    exp = get_scenario("panda9")
    unc = exp.uncertainty + ({"kind": "disturbance", "signal": "noise", "amplitude": 0.3,
                              "frequency": 2.0},)
    _check(_experiment("panda9", integrator=integrator, leader={"mode": "kinematic"},
                       uncertainty=unc))


def test_kinematic_leader_on_continuous_joints() -> None:
    _check(_experiment("kinova5", leader={"mode": "kinematic"}))


def test_friction_spread_differs_per_follower_and_per_plant_fallback() -> None:
    # two friction models per plant with different smoothing stack per position
    exp = get_scenario("ur5x5")
    unc = exp.uncertainty + ({"kind": "joint-friction", "viscous": 0.1, "coulomb": 0.2,
                              "smoothing": 0.2, "spread": 0.5},)
    _check(_experiment("ur5x5", uncertainty=unc))


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_two_threads(integrator: str) -> None:
    # two threads: identical models split over both, distinct neighbours paired on a
    # two-slot pool (threads = batch size)
    _check(_experiment("panda9", integrator=integrator), threads=2)
    _check(_experiment("paper-case1", integrator=integrator), threads=2)
    _check(_experiment("mixed6", integrator=integrator), threads=2)


def test_divergence_at_the_same_step() -> None:
    # dt = 50 ms is far too large for kp = 400 (the first round's fixed gains; derived
    # gains follow dt): the loop blows up within 0.5 s. The growth amplifies rounding
    # differences (by 1e5 here), so the partial results are compared relatively, to
    # DIVERGED_RTOL.
    exp = get_scenario("panda9")
    diverging = dataclasses.replace(exp, controller=dict(FIRST_ROUND_CONTROLLER),
                                    sim={**exp.sim, "duration": 1.0, "dt": 0.05,
                                         "integrator": "euler", "record_every": 1})
    caught = {}
    for label, mode, compiled in (("python", "fast", False), ("compiled", "fast", True),
                                  ("simple", "simple", None)):
        if label == "compiled" and not COMPILED:
            continue
        with pytest.raises(SimulationDiverged) as info:
            _run(diverging, mode, compiled=compiled)
        caught[label] = info.value
    simple = caught.pop("simple")
    for fast in caught.values():
        assert (fast.time, fast.arm, fast.joint) == (simple.time, simple.arm, simple.joint)
        assert fast.result.t.shape == simple.result.t.shape
        for key in ("q", "dq", "tau"):
            # up to the sample before the bound was crossed (the last one holds 1e5 N·m)
            a, b = getattr(fast.result, key)[:-1], getattr(simple.result, key)[:-1]
            np.testing.assert_allclose(a, b, rtol=DIVERGED_RTOL, atol=TRAJ_ATOL, err_msg=key)


def test_unknown_mode_and_threads_are_refused() -> None:
    sim = build_simulator(_experiment("paper-case1"), progress=False)
    from mrms.sim import Simulator

    with pytest.raises(ConfigError, match=r"mode must be one of \['fast', 'simple'\]"):
        Simulator(sim.team, sim.controller, sim.trajectory, mode="quick")
    with pytest.raises(ConfigError, match="threads must be an integer >= 1"):
        Simulator(sim.team, sim.controller, sim.trajectory, threads=0)


def test_threads_from_the_environment(monkeypatch) -> None:
    sim = build_simulator(_experiment("paper-case1"), progress=False)
    from mrms.sim import Simulator

    monkeypatch.setenv("MRMS_THREADS", "2")
    assert Simulator(sim.team, sim.controller, sim.trajectory).threads == 2
    monkeypatch.setenv("MRMS_THREADS", "two")
    with pytest.raises(ConfigError, match="MRMS_THREADS must be an integer >= 1, got 'two'"):
        Simulator(sim.team, sim.controller, sim.trajectory)
    monkeypatch.setenv("MRMS_THREADS", "0")  # the variable named, not the argument
    with pytest.raises(ConfigError, match="^MRMS_THREADS must be an integer >= 1, got 0$"):
        Simulator(sim.team, sim.controller, sim.trajectory)
    monkeypatch.delenv("MRMS_THREADS")
    assert Simulator(sim.team, sim.controller, sim.trajectory).threads == 1


@pytest.mark.parametrize("compiled", [False, True], ids=["python", "compiled"])
@pytest.mark.parametrize("name", ["panda9", "mixed6"])
def test_two_threads_are_bitwise_one_thread(name: str, compiled: bool) -> None:
    # each element is computed by exactly one thread with the same code
    if compiled and not COMPILED:
        pytest.skip(NOT_COMPILED_WHY)
    exp = _experiment(name, integrator="euler")
    engine = "compiled" if compiled else "python"
    one = _run(exp, "fast", 1, compiled=compiled, engine=engine)
    two = _run(exp, "fast", 2, compiled=compiled, engine=engine)
    for key in ("q", "dq", "tau", "e_p", "e_v", "theta_f_norm"):
        np.testing.assert_array_equal(getattr(one, key), getattr(two, key))


# ------------------------------------------------------------- torque saturation
#: The first round's gains with 0.3 rad offsets: the Panda's wrist torques run into the
#: URDF effort limits (12 N·m) in the first steps (a positive control below).
_SATURATING = {"controller": dict(FIRST_ROUND_CONTROLLER), "initial": {"offset": 0.3, "seed": 1}}


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("limits", ["urdf", [30.0, 30.0, 30.0, 30.0, 5.0, 5.0, 5.0]],
                         ids=["urdf", "list"])
def test_saturation_fast_equals_simple(integrator: str, limits) -> None:  # type: ignore[no-untyped-def]
    exp = _experiment("panda9", integrator=integrator, **_SATURATING)
    exp = dataclasses.replace(exp, sim={**exp.sim, "torque_limits": limits})
    _check(exp)                                  # Python fast == simple (== compiled)
    fast = _run(exp, "fast")
    sim = build_simulator(exp, progress=False)
    tmax = sim.torque_max
    assert tmax is not None and tmax.shape == (8, 7)
    tau = np.abs(fast.tau[:, 1:])
    assert np.all(tau <= tmax[None] * (1 + 1e-15))          # the applied torque is saturated
    assert np.any(tau == tmax[None])                         # ... and saturation did happen
    rep = fast.limit_report()
    assert rep["saturated"] and not rep["effort"]["exceeded"]
    assert max(x for row in rep["effort"]["fraction"] for x in row if x is not None) > 0


def test_saturation_changes_the_run_and_report_only_does_not() -> None:
    base = _experiment("panda9", **_SATURATING)
    report = _run(base, "fast")                                         # default: "report"
    none = _run(dataclasses.replace(base, sim={**base.sim, "torque_limits": "none"}), "fast")
    sat = _run(dataclasses.replace(base, sim={**base.sim, "torque_limits": "urdf"}), "fast")
    np.testing.assert_array_equal(report.q, none.q)                     # no saturation either way
    assert not np.array_equal(report.q, sat.q)
    rep = report.limit_report()
    assert rep["effort"]["exceeded"] and not rep["saturated"]
    v_report, v_none = report.verdict(), none.verdict()
    assert not v_report.synchronized
    assert any("effort limit" in r for r in v_report.reasons)
    assert not any("effort limit" in r for r in v_none.reasons)        # "none": a warning only
    assert any("effort limit" in w for w in v_none.warnings)


# --- the network layer (issue 18) in the Python fast loop ----------------------------
#: Delays drawn per message within [1, 6] ms, 20 % Bernoulli loss and event-triggered
#: sending (threshold 0.01: followers broadcast at 60-80 % of the steps of these runs):
#: every receiver holds samples of other ages, some edges nothing for a while.
_NETWORK = {"delay": {"kind": "uniform", "min": 0.001, "max": 0.006}, "loss": 0.2,
            "trigger": {"threshold": 0.01}}
_NET_COUNTS = ("net_sent", "net_lost", "net_dropped", "net_delivered", "net_used",
               "net_up", "net_broadcasts")


def _networked(name: str, law: str, consensus: str, integrator: str = "rk4") -> Experiment:
    exp = get_scenario(name)
    controller = (dict(exp.controller) if law == "neuro"
                  else {"name": law, "kp": 400.0, "kv": 40.0})
    return _experiment(name, duration=0.1, integrator=integrator,
                       controller={**controller, "mode": consensus}, network=_NETWORK)


def _assert_same_network(fast, simple) -> None:  # type: ignore[no-untyped-def]
    """What the network did is the same integers and delivery times; the law's errors
    (from the states) agree like the states' errors."""
    assert set(fast.network) == set(simple.network)
    for key in _NET_COUNTS:
        np.testing.assert_array_equal(fast.network[key], simple.network[key], err_msg=key)
    np.testing.assert_array_equal(fast.network["net_held_time"], simple.network["net_held_time"])
    for key in ("net_e_p", "net_e_v"):
        b = simple.network[key]
        np.testing.assert_allclose(fast.network[key], b, rtol=0,
                                   atol=TRAJ_ATOL * max(float(np.abs(b).max()), 1.0), err_msg=key)


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("consensus", ["centralized", "distributed"])
@pytest.mark.parametrize("law", ["neuro", "pd", "oracle", "conventional"])
def test_every_law_runs_the_network_in_the_python_loop(law: str, consensus: str,
                                                       integrator: str) -> None:
    # mixed6: distinct UR3/UR10/UR5 plants, the neuro law with its per-joint networks
    exp = _networked("mixed6", law, consensus, integrator)
    simple = _run(exp, "simple", engine="simple")
    sim = build_simulator(exp, progress=False)
    sim.compiled = False
    python = sim.run()
    assert sim.engine == "python" and sim.path["network"] == "layer", sim.engine_reason
    # laws that read the received leader (neuro) run compute(); pd keeps its kernel
    assert sim.path["kernel"] == ("pd" if law == "pd" else "compute")
    assert simple.metadata["network"]["messages"]["lost"] > 0
    assert simple.metadata["network"]["broadcasts"]["total"] < 101 * 6   # the trigger held some
    _assert_same(python, simple)
    _assert_same_network(python, simple)
    # sharpness: the law saw other errors than the states (by over 1e4 times the tolerance)
    gap = np.abs(python.network["net_e_p"] - python.e_p).max()
    assert gap > 1e4 * TRAJ_ATOL * max(float(np.abs(python.e_p).max()), 1.0)


@pytest.mark.parametrize("law", ["neuro", "oracle"])
def test_network_on_continuous_joints_in_the_python_loop(law: str) -> None:
    # kinova5: configurations on the unit circle; the received samples go through ⊖
    exp = _networked("kinova5", law, "centralized")
    simple = _run(exp, "simple", engine="simple")
    python = _run(exp, "fast", compiled=False, engine="python")
    _assert_same(python, simple)
    _assert_same_network(python, simple)


def test_network_with_kinematic_leader_and_saturation_in_the_python_loop() -> None:
    exp = _networked("panda9", "neuro", "centralized")
    exp = dataclasses.replace(exp, leader={"mode": "kinematic"}, **_SATURATING)
    exp = dataclasses.replace(exp, sim={**exp.sim, "torque_limits": "urdf"})
    simple = _run(exp, "simple", engine="simple")
    python = _run(exp, "fast", compiled=False, engine="python")
    assert np.any(python.limit_report()["saturated"])                 # saturation did happen
    _assert_same(python, simple)
    _assert_same_network(python, simple)
