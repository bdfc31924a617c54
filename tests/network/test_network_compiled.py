"""The compiled loop runs the network layer for every run it covers without one.

Before, a per-joint leader estimator (the derived default since issue 14, so most
real runs) under a network fell back to the simple loop. Here every leader-estimator
layout, both consensus modes, both integrators and the built-in scenarios with their
derived settings run through the compiled loop (its :attr:`~mrms.sim.loop.Loop.path`
says so: ``"network": "layer"`` and the estimator's layout) and equal the simple loop
to :data:`NETWORK_COMPILED_ATOL`; delays stay physical seconds when dt changes. (The
loss process on this path, reproducible per seed and independent of the number of
workers: ``test_network_runs.py::test_loss_is_reproducible_per_seed_and_independent_of_workers``.)
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from mrms.results.result import Result
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario
from mrms.scenarios.experiment import Experiment
from mrms.sim import _native
from tests._tolerances import NETWORK_COMPILED_ATOL
from tests.network.test_network_runs import NETWORKS  # the networks of the dense case

COMPILED, WHY_NOT = _native.available()
pytestmark = pytest.mark.skipif(not COMPILED, reason=f"compiled loop not built: {WHY_NOT}")

#: the derived default's two per-joint leader-estimator layouts (the paper's dense line:
#: tests/network/test_network_runs.py::test_compiled_loop_equals_simple_loop)
LEADER_LAYOUTS = {
    "per-joint-grid": {"layout": "per-joint", "n_nodes": 9, "joint_layout": "grid"},
    "per-joint-line": {"layout": "per-joint", "n_nodes": 5, "joint_layout": "line"},
}

COUNTS = ("net_sent", "net_lost", "net_dropped", "net_delivered", "net_used", "net_broadcasts",
          "net_up")


def _exp(name: str, *overrides: str, network: dict | None = None,
         rbf_l: dict | None = None) -> Experiment:
    exp = get_scenario(name).with_overrides(list(overrides))
    extra = []
    if rbf_l is not None:
        extra.append(f"controller.rbf_l={json.dumps(rbf_l)}")
    if network is not None:
        extra.append(f"network={json.dumps(network)}")
    return exp.with_overrides(extra) if extra else exp


def _run(exp: Experiment, mode: str = "fast") -> tuple[Result, object]:
    sim = build_simulator(exp, progress=False)
    sim.mode = mode
    return sim.run(), sim


def _assert_equal_runs(fast: Result, ref: Result) -> None:
    for key in ("q", "dq", "tau", "e_p", "e_v", "leader_acc_est", "theta_f_norm",
                "theta_l_norm"):
        a, b = getattr(fast, key), getattr(ref, key)
        scale = max(1.0, float(np.max(np.abs(b))))
        assert np.max(np.abs(a - b)) <= NETWORK_COMPILED_ATOL * scale, key
    for key in COUNTS:
        assert np.array_equal(fast.network[key], ref.network[key]), key
    assert np.array_equal(fast.network["net_held_time"], ref.network["net_held_time"],
                          equal_nan=True)
    for key in ("net_e_p", "net_e_v"):
        assert np.max(np.abs(fast.network[key] - ref.network[key])) <= NETWORK_COMPILED_ATOL
    assert fast.metadata["network"]["messages"] == ref.metadata["network"]["messages"]


def _path(sim: object, result: Result, estimator: str) -> None:
    path = {"engine": "compiled", "network": "layer", "estimator": estimator}
    assert (sim.engine, sim.engine_reason) == ("compiled", "")           # type: ignore[attr-defined]
    assert sim.path == path                                              # type: ignore[attr-defined]
    assert result.metadata["engine"]["path"] == path


# each consensus mode and each integrator once per layout (the dense case runs all four)
@pytest.mark.parametrize(("consensus", "integrator"), [("centralized", "rk4"),
                                                       ("distributed", "euler")])
@pytest.mark.parametrize("layout", sorted(LEADER_LAYOUTS))
def test_every_leader_estimator_layout_runs_compiled_and_equals_the_simple_loop(
        layout: str, consensus: str, integrator: str) -> None:
    for name in sorted(NETWORKS):
        exp = _exp("paper-case1", "sim.duration=0.1", f"sim.integrator={integrator}",
                   f"controller.mode={consensus}", network=NETWORKS[name],
                   rbf_l=LEADER_LAYOUTS[layout])
        fast, sim = _run(exp)
        ref, ref_sim = _run(exp, "simple")
        _path(sim, fast, "per-joint")
        assert ref_sim.path == {"engine": "simple"}                      # type: ignore[attr-defined]
        _assert_equal_runs(fast, ref)


@pytest.mark.parametrize("name", ["panda9", "kinova5", "mixed6", "xarm7-ring"])
def test_builtin_scenarios_with_derived_settings_run_compiled_under_a_network(name: str) -> None:
    """The derived defaults (per-joint estimators), continuous joints (kinova5), mixed
    arms and a ring: compiled with a network, equal to the simple loop."""
    exp = _exp(name, "sim.duration=0.04", network={"delay": 0.003, "loss": 0.2})
    fast, sim = _run(exp)
    ref, _ = _run(exp, "simple")
    _path(sim, fast, "per-joint")
    _assert_equal_runs(fast, ref)
    # the layer did something the tolerance can see: without it the run differs by far more
    plain, plain_sim = _run(_exp(name, "sim.duration=0.04"))
    assert plain_sim.path == {"engine": "compiled"}                      # type: ignore[attr-defined]
    assert np.max(np.abs(plain.tau - fast.tau)) > 1e6 * NETWORK_COMPILED_ATOL


def test_a_received_leader_state_drives_the_per_joint_estimate() -> None:
    """Only the leader edges delayed (followers' messages instant): what changes is the
    leader state each follower holds, which its errors (11), its per-joint estimate and
    the estimator's update (44) read; compiled and simple agree on it."""
    plain_exp = _exp("paper-case1", "sim.duration=0.15", rbf_l=LEADER_LAYOUTS["per-joint-grid"])
    edges = build_simulator(plain_exp, progress=False).team.topology.edges
    lead = [[0, i] for j, i, _ in edges if j == 0]
    assert 0 < len(lead) < len(edges)
    net = {"delay": 0.0, "edges": [{"edge": e, "delay": 0.01} for e in lead]}
    exp = _exp("paper-case1", "sim.duration=0.15", network=net,
               rbf_l=LEADER_LAYOUTS["per-joint-grid"])
    fast, sim = _run(exp)
    ref, _ = _run(exp, "simple")
    _path(sim, fast, "per-joint")
    _assert_equal_runs(fast, ref)
    plain, _ = _run(plain_exp)
    assert np.max(np.abs(plain.theta_l_norm - fast.theta_l_norm)) > 1e-9


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_delays_are_seconds_whatever_dt_on_the_compiled_path(dt: float) -> None:
    delay = 0.004
    exp = _exp("paper-case1", "sim.duration=0.05", f"sim.dt={dt}", "sim.record_every=1",
               network={"delay": delay}, rbf_l=LEADER_LAYOUTS["per-joint-grid"])
    res, sim = _run(exp)
    _path(sim, res, "per-joint")
    age = res.t[:, None] - res.network["net_held_time"]
    held = np.isfinite(age)
    assert not held[res.t < delay - 1e-12].any()          # nothing arrives before 4 ms
    assert held[res.t >= delay + 1e-12].all()             # then every edge holds a sample
    np.testing.assert_allclose(age[held], delay, rtol=0, atol=1e-12)
    stats = res.summary()["network"]
    assert stats["delay_mean_s"] == pytest.approx(delay, abs=1e-12)
