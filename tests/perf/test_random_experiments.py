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
amplified by an unstable loop. The default suite draws 25 examples; the slow
variant 400.
"""

from __future__ import annotations

import functools
from typing import Any

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mrms.control import controller_from_dict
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
            unc.append({"kind": kind, "viscous": draw(st.floats(0.0, 0.5)),
                        "coulomb": draw(st.floats(0.0, 0.5)),
                        "spread": draw(st.floats(0.0, 0.5)),
                        "relative_to": draw(st.sampled_from(["absolute", "inertia"]))})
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
]

_SETTINGS = {"deadline": None, "database": None,
             "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large]}


@settings(max_examples=25, **_SETTINGS)  # type: ignore[arg-type]
@given(experiments())
@example(_EDGES[0])
@example(_EDGES[1])
@example(_EDGES[2])
def test_fast_equals_simple_on_random_experiments(spec: dict[str, Any]) -> None:
    _check(spec)


@pytest.mark.slow
@settings(max_examples=400, **_SETTINGS)  # type: ignore[arg-type]
@given(experiments())
def test_fast_equals_simple_on_many_random_experiments(spec: dict[str, Any]) -> None:
    _check(spec)
