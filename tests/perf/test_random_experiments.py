"""Fast == simple on small random experiments (Hypothesis), not only on the chosen cases.

Every drawn experiment (a random spanning tree of 1-5 followers, possibly with an
extra edge; one of three arms, continuous joints included; any law with random
gains, per joint or not; a random subset of the uncertainty models; either
integrator; a tracking or kinematic leader; 20 steps) runs in the simple mode and
in the Python fast mode, and the two must agree to the tolerances of
``tests/perf/test_fast_equals_simple.py`` on *every* example, with the fast loop
on the kernel path it should take (a silently disabled kernel fails). Where the
compiled loop (issue 20) is built and covers the example, it must agree too.

The parameter ranges keep every example well inside stability at the drawn step
(kp <= 400 1/s², kv <= 40 1/s, dt <= 2 ms: dt * sqrt(kp) <= 0.04; adaptation rates
<= 1e3 with projection radii >= 10), so no example can depend on rounding being
amplified by an unstable loop. Joint friction counts too: in its tanh's linear
region it is a damping ``(viscous + coulomb / smoothing)``, which the arm's inverse
inertia turns into rates up to ``1.7e4 1/s`` on kinova's wrist for 0.5 N·m of
absolute Coulomb friction (``dt * rate = 8.4`` at 0.5 ms, beyond RK4's 2.79: the
loops' 1e-19 rounding differences then grow ~1e4x per step). Absolute friction is
therefore drawn in units of the arm's smallest effective joint inertia, which bounds
that rate by ``nv * 15 1/s`` as for ``relative_to="inertia"``, and :func:`_check`
asserts the bound on every example (:func:`_friction_rate`).

The examples are derandomized (a fixed sequence per test, no example database):
every run checks the same experiments, none depends on a lucky draw. The default
suite draws 25 examples; the slow variant 400 (its own fixed sequence).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mrms.control import controller_from_dict
from mrms.errors import ConfigError
from mrms.plant.uncertainty import uncertainty_from_dict
from mrms.robots import load_arm
from mrms.sim import InitialConditions, LeaderConfig, SimConfig, Simulator
from mrms.team import Team, Topology
from mrms.trajectories import trajectory_from_dict
from tests.perf.test_fast_equals_simple import _assert_same

ARMS = ("paper-2link", "chain-3", "kinova")
LAWS = ("neuro", "pd", "oracle", "conventional")
STEPS = 20


@functools.cache
def _arm(name: str) -> Any:
    return load_arm(name)


@functools.cache
def _inverse_inertia(name: str) -> Any:
    """The nominal ``M0⁻¹`` of arm ``name`` at its home pose (symmetric, full)."""
    arm = _arm(name)
    data = arm.model.createData()
    pin.computeMinverse(arm.model, data, arm.from_coordinates(arm.s_home))
    upper = np.triu(data.Minv)
    return upper + np.triu(upper, 1).T


def _min_joint_inertia(name: str) -> float:
    """The smallest effective joint inertia ``1 / (M0⁻¹)_kk`` of arm ``name`` [kg·m²]."""
    return float(np.min(1.0 / np.diag(_inverse_inertia(name))))


#: Largest ``dt * rate`` of the linearized friction drawn (RK4's real-axis bound is
#: 2.79, Euler's 2): the drawn friction stays well inside stability.
FRICTION_DT_RATE = 0.5


def _friction_rate(spec: dict[str, Any]) -> float:
    """Largest rate [1/s] of the spec's friction linearized at v = 0 (home inertia)."""
    minv = _inverse_inertia(spec["arm"])
    rate = 0.0
    for u in spec["uncertainty"]:
        if u["kind"] != "joint-friction":
            continue
        damping = (1 + u["spread"]) * (u["viscous"] + u["coulomb"] / u.get("smoothing", 0.05))
        if u["relative_to"] == "inertia":
            damping = damping / np.diag(minv)
        else:
            damping = np.full(len(minv), damping)
        s = np.sqrt(damping)
        rate = max(rate, float(np.linalg.eigvalsh(s[:, None] * minv * s[None, :]).max()))
    return rate


def _gain(draw: Any, lo: float, hi: float, m: int) -> Any:
    if draw(st.booleans()):
        return draw(st.floats(lo, hi))
    return draw(st.lists(st.floats(lo, hi), min_size=m, max_size=m))


@st.composite
def experiments(draw: Any) -> dict[str, Any]:
    """A small random experiment as plain data (see the module docstring)."""
    arm = draw(st.sampled_from(ARMS))
    m = _arm(arm).nv
    n = draw(st.integers(1, 5))
    topology = {"n": n, "seed": draw(st.integers(0, 2**16)),
                "extra_edges": draw(st.integers(0, min(1, n * (n - 1))))}
    law = draw(st.sampled_from(LAWS))
    controller: dict[str, Any] = {"name": law, "kp": _gain(draw, 1.0, 400.0, m),
                                  "kv": _gain(draw, 1.0, 40.0, m)}
    mode = draw(st.sampled_from(["centralized", "distributed"]))
    controller.update(mode=mode, sweeps=draw(st.integers(1, 5)))
    if law == "neuro":
        controller.update(
            gamma_f=draw(st.floats(1.0, 1e3)), gamma_l=draw(st.floats(1.0, 1e3)),
            rate=draw(st.sampled_from(["direct", "inverse"])),
            nn_input=draw(st.sampled_from(["error", "state", "both"])),
            m_theta_f=draw(st.floats(10.0, 1e3)),
            m_theta_l=draw(st.sampled_from([None, 10.0, 100.0])),
            error_scale=draw(st.floats(0.1, 1.0)))
        if controller["m_theta_l"] is None:  # one radius for both: the joint-norm paths
            controller["m_theta_l"] = controller["m_theta_f"]
        if controller["nn_input"] != "both" and draw(st.booleans()):
            controller["rbf_f"] = {"layout": "per-joint", "n_nodes": draw(st.integers(1, 5))}
    elif law == "conventional":
        controller.update(h_factor=draw(st.floats(0.0, 1.0)),
                          leader_acc_factor=draw(st.floats(0.0, 1.0)))
    kinds = draw(st.lists(st.sampled_from(["inertial-scaling", "random-inertial", "tip-payload",
                                           "joint-friction", "disturbance"]),
                          unique=True, max_size=4))
    unc = []
    for kind in kinds:
        if kind == "inertial-scaling":
            unc.append({"kind": kind, "factor": draw(st.floats(0.7, 1.3))})
        elif kind == "random-inertial":
            unc.append({"kind": kind, "scale": draw(st.floats(0.0, 0.1)),
                        "link_relative": draw(st.booleans())})
        elif kind == "tip-payload":
            unc.append({"kind": kind, "mass": draw(st.floats(0.01, 0.5)), "radius": 0.03})
        elif kind == "joint-friction":
            relative_to = draw(st.sampled_from(["absolute", "inertia"]))
            # absolute: [N·m] per (rad/s² on the lightest joint), see the module docstring
            unit = _min_joint_inertia(arm) if relative_to == "absolute" else 1.0
            unc.append({"kind": kind, "viscous": unit * draw(st.floats(0.0, 0.5)),
                        "coulomb": unit * draw(st.floats(0.0, 0.5)),
                        "spread": draw(st.floats(0.0, 0.5)), "relative_to": relative_to})
        else:
            unc.append({"kind": kind, "signal": draw(st.sampled_from(["sinusoid", "noise"])),
                        "amplitude": draw(st.floats(0.0, 0.5)),
                        "frequency": draw(st.floats(0.1, 2.0))})
    trajectory = ({"kind": "paper", "omega": draw(st.floats(0.1, 10.0))}
                  if arm == "paper-2link" and draw(st.booleans())
                  else {"kind": "around-home", "amplitude": draw(st.floats(0.0, 0.3))})
    dt = draw(st.sampled_from([5e-4, 1e-3, 2e-3]))
    return {
        "arm": arm, "topology": topology, "controller": controller, "uncertainty": unc,
        "trajectory": trajectory, "seed": draw(st.integers(0, 1000)),
        "sim": {"duration": STEPS * dt, "dt": dt, "record_every": 1,
                "integrator": draw(st.sampled_from(["rk4", "euler"]))},
        "leader": {"mode": draw(st.sampled_from(["computed-torque", "kinematic"]))},
        "initial": {"offset": draw(st.floats(0.0, 0.2)), "velocity": draw(st.floats(0.0, 0.2)),
                    "seed": draw(st.integers(0, 1000))},
    }


def _simulator(spec: dict[str, Any], mode: str) -> Simulator:
    arm = _arm(spec["arm"])
    topo = spec["topology"]
    topology = Topology.random_spanning_tree(topo["n"], topo["seed"], topo["extra_edges"])
    unc = [uncertainty_from_dict(u) for u in spec["uncertainty"]]
    team = Team.build([arm], topology, uncertainty=unc, seed=spec["seed"])
    return Simulator(team, controller_from_dict(spec["controller"]),
                     trajectory_from_dict(spec["trajectory"], arm),
                     sim=SimConfig(**spec["sim"], progress=False),
                     leader=LeaderConfig(**spec["leader"]),
                     initial=InitialConditions(**spec["initial"]), mode=mode, compiled=False)


def _expected_kernel(spec: dict[str, Any]) -> str:
    """The kernel path the fast loop must take for ``spec``."""
    c = spec["controller"]
    if c["name"] == "pd":
        return "pd"
    if c["name"] != "neuro":
        return "compute"
    # per-joint gains are the same for every follower: still the shortest path
    closure = (c["nn_input"] == "error" and c["mode"] == "centralized"
               and spec["arm"] != "kinova")
    return "neuro/closure" if closure else "neuro/general"


def _check(spec: dict[str, Any]) -> None:
    # an unstable step amplifies rounding: the comparison would then test nothing
    assert spec["sim"]["dt"] * _friction_rate(spec) <= FRICTION_DT_RATE, spec
    _compare(spec)


def _compare(spec: dict[str, Any]) -> None:
    """Python fast == simple (and compiled == simple where it runs) on ``spec``."""
    simple = _simulator(spec, "simple").run()
    sim = _simulator(spec, "fast")
    fast = sim.run()
    assert sim.engine == "python"
    kernel = sim.path["kernel"]
    expected = _expected_kernel(spec)
    if expected == "neuro/closure" and kernel == "neuro/general":
        # the closure also needs the leader estimator stacked as row n (same node count)
        assert "rbf_f" in spec["controller"], sim.path
    else:
        assert kernel == expected, (sim.path, spec["controller"])
    _assert_same(fast, simple)
    from mrms.sim import _native

    if _native.available()[0]:
        compiled_sim = _simulator(spec, "fast")
        compiled_sim.compiled = None
        compiled = compiled_sim.run()
        if compiled_sim.engine == "compiled":
            _assert_same(compiled, simple)


_EDGES = [
    # one follower, the paper arm, neuro on the shortest path, RK4
    {"arm": "paper-2link", "topology": {"n": 1, "seed": 0, "extra_edges": 0},
     "controller": {"name": "neuro", "kp": 2.0, "kv": 10.0, "mode": "centralized", "sweeps": 1,
                    "gamma_f": 20.0, "gamma_l": 20.0, "rate": "direct", "nn_input": "error",
                    "m_theta_f": 100.0, "m_theta_l": 100.0, "error_scale": 0.5},
     "uncertainty": [{"kind": "inertial-scaling", "factor": 0.8}],
     "trajectory": {"kind": "paper", "omega": 1.5707963267948966}, "seed": 0,
     "sim": {"duration": 0.02, "dt": 1e-3, "record_every": 1, "integrator": "rk4"},
     "leader": {"mode": "computed-torque"}, "initial": {"offset": 0.1, "velocity": 0.0,
                                                        "seed": 1}},
    # five followers and an extra edge, continuous joints, distributed pd, Euler, kinematic
    {"arm": "kinova", "topology": {"n": 5, "seed": 3, "extra_edges": 1},
     "controller": {"name": "pd", "kp": [400.0, 1.0, 200.0, 3.0, 50.0, 400.0], "kv": 40.0,
                    "mode": "distributed", "sweeps": 1},
     "uncertainty": [{"kind": "joint-friction", "viscous": 0.5, "coulomb": 0.5, "spread": 0.5,
                      "relative_to": "inertia"},
                     {"kind": "disturbance", "signal": "noise", "amplitude": 0.5,
                      "frequency": 2.0}],
     "trajectory": {"kind": "around-home", "amplitude": 0.3}, "seed": 7,
     "sim": {"duration": 0.04, "dt": 2e-3, "record_every": 1, "integrator": "euler"},
     "leader": {"mode": "kinematic"}, "initial": {"offset": 0.2, "velocity": 0.2, "seed": 3}},
    # the conventional law with no uncertainty at all and zero factors
    {"arm": "chain-3", "topology": {"n": 2, "seed": 1, "extra_edges": 0},
     "controller": {"name": "conventional", "kp": 1.0, "kv": 1.0, "mode": "centralized",
                    "sweeps": 1, "h_factor": 0.0, "leader_acc_factor": 0.0},
     "uncertainty": [], "trajectory": {"kind": "around-home", "amplitude": 0.0}, "seed": 0,
     "sim": {"duration": 0.01, "dt": 5e-4, "record_every": 1, "integrator": "rk4"},
     "leader": {"mode": "computed-torque"}, "initial": {"offset": 0.0, "velocity": 0.0,
                                                        "seed": 0}},
    # issue-16's draw (BROKEN.md): 0.5 N·m absolute Coulomb friction on kinova. At its
    # dt = 0.5 ms the friction's rate (1.7e4 1/s) made RK4 unstable and the loops'
    # 1e-19 differences grew to 3.4e-5; at 20 µs it is inside stability and they agree.
    {"arm": "kinova", "topology": {"n": 1, "seed": 0, "extra_edges": 0},
     "controller": {"name": "pd", "kp": [1.0] * 6, "kv": [1.0] * 6, "mode": "centralized",
                    "sweeps": 1},
     "uncertainty": [{"kind": "disturbance", "signal": "sinusoid", "amplitude": 0.0,
                      "frequency": 1.0},
                     {"kind": "joint-friction", "viscous": 0.0, "coulomb": 0.5, "spread": 0.0,
                      "relative_to": "absolute"}],
     "trajectory": {"kind": "around-home", "amplitude": 0.0}, "seed": 0,
     "sim": {"duration": 0.0004, "dt": 2e-5, "record_every": 1, "integrator": "rk4"},
     "leader": {"mode": "computed-torque"}, "initial": {"offset": 0.0, "velocity": 0.0,
                                                        "seed": 0}},
]

_SETTINGS = {"deadline": None, "database": None, "derandomize": True,
             "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large]}


@settings(max_examples=25, **_SETTINGS)  # type: ignore[arg-type]
@given(experiments())
@example(_EDGES[0])
@example(_EDGES[1])
@example(_EDGES[2])
@example(_EDGES[3])
def test_fast_equals_simple_on_random_experiments(spec: dict[str, Any]) -> None:
    _check(spec)


@pytest.mark.slow
@settings(max_examples=400, **_SETTINGS)  # type: ignore[arg-type]
@given(experiments())
def test_fast_equals_simple_on_many_random_experiments(spec: dict[str, Any]) -> None:
    _check(spec)


def test_friction_rate_explains_the_unstable_draw() -> None:
    """issue-16's draw at its own step is outside stability; the strategy cannot draw it."""
    spec = {**_EDGES[3], "sim": {**_EDGES[3]["sim"], "dt": 5e-4, "duration": 0.01}}
    rate = _friction_rate(spec)
    assert 1.5e4 < rate < 2e4                      # the wrist: c / (smoothing · I_eff)
    assert 5e-4 * rate > 2.79                      # beyond RK4's real-axis bound
    assert 2e-5 * rate <= FRICTION_DT_RATE         # the pinned example's step is inside
    # mrms refuses it up front (mrms.sim._stiffness, found by this test); run anyway,
    # the loops' rounding differences are amplified (not a bug of a loop)
    with pytest.raises(ConfigError, match="is unstable with the joint friction of follower"):
        _simulator(spec, "simple")
    with pytest.raises(AssertionError, match="q"):
        _compare({**spec, "sim": {**spec["sim"], "check_dt": False}})
    # the strategy's worst friction on the stiffest arm at its largest step stays inside
    worst = {"arm": "kinova", "sim": {"dt": 2e-3}, "uncertainty": [
        {"kind": "joint-friction", "viscous": 0.5 * _min_joint_inertia("kinova"),
         "coulomb": 0.5 * _min_joint_inertia("kinova"), "spread": 0.5,
         "relative_to": "absolute"},
        {"kind": "joint-friction", "viscous": 0.5, "coulomb": 0.5, "spread": 0.5,
         "relative_to": "inertia"}]}
    for arm in ARMS:
        assert 2e-3 * _friction_rate({**worst, "arm": arm}) <= FRICTION_DT_RATE, arm
