"""Built-in paper scenarios build what the paper describes; experiment-level errors."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from mrms.control.baselines import ConventionalController
from mrms.control.neuro import NeuroSyncController
from mrms.control.rbf import RBFSpec
from mrms.errors import ConfigError, TopologyError
from mrms.plant import InertialScaling
from mrms.robots import load_arm
from mrms.scenarios import (
    SCENARIOS,
    Experiment,
    build_simulator,
    get_scenario,
    run_experiment,
    scenario_names,
)
from mrms.sim import SimConfig, simulate
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid


def _short(name: str, duration: float = 0.01) -> Experiment:
    return get_scenario(name).with_overrides([f"sim.duration={duration}"])


def _mass_ratio(plant, arm) -> float:
    q = arm.q_home + 0.3
    M0 = pin.crba(arm.model, arm.model.createData(), q)
    Mt = plant.mass_matrix(q)
    ratio = Mt[0, 0] / M0[0, 0]
    np.testing.assert_allclose(np.triu(Mt), ratio * np.triu(M0), rtol=1e-12)
    return float(ratio)


@pytest.mark.parametrize(("name", "preset", "law", "factor", "omega"), [
    ("paper-case1", "paper5", "neuro", 0.8, 0.5 * math.pi),
    ("paper-case2", "paper9", "neuro", 0.8, 0.5 * math.pi),
    ("paper-case3", "paper5", "conventional", 1.1, 0.5 * math.pi),
    ("paper-case4-low", "paper5", "neuro", 0.8, 2 * math.pi * 0.05),
    ("paper-case4-high", "paper5", "neuro", 0.8, 2 * math.pi * 1.5),
])
def test_builtin_scenarios_are_the_papers_cases(name, preset, law, factor, omega):
    sim = build_simulator(_short(name), progress=False)
    team = sim.team
    np.testing.assert_array_equal(team.topology.H, Topology.preset(preset).H)
    assert all(a.name == "paper-2link" for a in (team.leader, *team.followers))
    for plant in team.plants:
        assert _mass_ratio(plant, plant.arm) == pytest.approx(factor, rel=1e-12)
    assert _mass_ratio(team.leader_plant, team.leader) == pytest.approx(1.0)
    c = sim.controller
    assert c.name == law
    if law == "neuro":
        assert isinstance(c, NeuroSyncController)
        cfg = c.config
        assert (cfg.kp, cfg.kv, cfg.gamma_f, cfg.gamma_l) == (2.0, 10.0, 20.0, 20.0)
    else:
        assert isinstance(c, ConventionalController)
        assert (c.h_factor, c.leader_acc_factor) == (0.6, 0.8)
    # the leader's path: q1 = 1 + 0.2 sin ωt, q2 = 1 − 0.2 cos ωt
    t = np.linspace(0, 3, 7)
    s, _, _ = sim.trajectory.sample(t)
    np.testing.assert_allclose(s[:, 0], 1 + 0.2 * np.sin(omega * t), atol=1e-14)
    np.testing.assert_allclose(s[:, 1], 1 - 0.2 * np.cos(omega * t), atol=1e-14)
    assert sim.sim.dt == 1e-3 and sim.sim.integrator == "rk4"
    assert get_scenario(name).sim["duration"] == 20.0


def test_scenario_run_equals_a_hand_built_run():
    """build_simulator adds nothing hidden: the same pieces by hand give the same bits."""
    r1 = run_experiment(_short("paper-case1", 0.05), progress=False)
    team = Team.build(load_arm("paper-2link"), Topology.preset("paper5"),
                      uncertainty=[InertialScaling(0.8)], seed=0)
    # the paper's numbers and the first round's choices, as the scenario writes them out
    ctl = NeuroSyncController(
        kp=2.0, kv=10.0, gamma_f=20.0, gamma_l=20.0, rate="direct", q_p=5.0, q_v=5.0,
        m_theta_f=100.0, m_theta_l=100.0, nn_input="error",
        rbf_f=RBFSpec(layout="line", n_nodes=7, width=1.0, input_scale=(0.5, 0.5, 1.0, 1.0),
                      input_center=(0.0, 0.0, 0.0, 0.0)),
        rbf_l=RBFSpec(layout="line", n_nodes=7, width=1.0, input_scale=(0.5, 0.5, 1.0, 1.0),
                      input_center=(1.0, 1.0, 0.0, 0.0)))
    r2 = simulate(team, ctl, Sinusoid.paper(),
                  sim=SimConfig(duration=0.05, dt=1e-3, record_every=10, progress=False))
    for key in ("t", "q", "dq", "tau", "e_p", "e_v", "theta_f_norm"):
        assert np.array_equal(getattr(r1, key), getattr(r2, key)), key
    assert r1.metadata["scenario"] == "paper-case1"


def test_scenario_names_and_unknown_scenario():
    assert scenario_names() == tuple(SCENARIOS)
    assert "paper-case1" in scenario_names()
    with pytest.raises(ConfigError, match=r"unknown scenario 'nope'; built-in scenarios: "
                       r"paper-case1, paper-case2"):
        get_scenario("nope")


def test_unreachable_follower_through_experiment_edges():
    exp = get_scenario("paper-case1").with_overrides(
        ['topology={"n_followers": 4, "edges": [[0, 1], [1, 2], [3, 4]]}'])
    with pytest.raises(TopologyError, match=r"followers \[3, 4\] cannot be reached from the "
                       r"leader \(node 0\).*\(reachable: \[1, 2\]\)"):
        build_simulator(exp)
    with pytest.raises(ValueError, match=r"cannot be reached"):  # also a ValueError
        build_simulator(exp)


def test_controller_switch_keeps_gains_and_drops_the_rest():
    exp = get_scenario("paper-case3").with_overrides(["controller=neuro"])
    assert exp.controller == {"name": "neuro", "kp": 2.0, "kv": 10.0}
    exp = get_scenario("paper-case1").with_overrides(["controller=oracle",
                                                      "controller.kp=3"])
    assert exp.controller == {"name": "oracle", "kp": 3, "kv": 10.0}
    assert build_simulator(_short("paper-case1").with_overrides(
        ["controller=oracle"])).controller.name == "oracle"


@pytest.mark.parametrize(("override", "match"), [
    ("controller.name=mpc", r"controller\.name must be one of \['conventional', 'neuro', "
                            r"'oracle', 'pd'\], got 'mpc'"),
    ("seed=-3", r"seed must be an integer >= 0, got -3"),
    ("sim.duration=Infinity", r"sim\.duration must be finite, got inf"),
    ("uncertainty=5", r"uncertainty must be a list of tables, got 5"),
    ("topology=5", r"topology must be a table, got 5"),
])
def test_experiment_errors(override, match):
    with pytest.raises(ConfigError, match=match):
        get_scenario("paper-case1").with_overrides([override])


@pytest.mark.parametrize(("override", "match"), [
    ('topology={"generator": "mesh", "n": 3}', r"topology\.generator must be one of "
                                               r"\['balanced-tree', 'chain'"),
    ('topology={"preset": "paper5", "n": 3}', r"topology: unknown key 'n' next to 'preset'"),
    ('topology={"n": 3}', r"topology needs 'preset', 'generator' or 'edges'"),
    ('trajectory={"kind": "paper", "amp": 1}', r"trajectory: unknown key 'amp' for kind "
                                               r"'paper'; valid keys: \['kind', 'omega'\]"),
    ("initial.spread=1", r"initial: unknown key 'spread'"),
    ("leader.kp=0", r"leader\.kp must be a finite number > 0, got 0"),
])
def test_build_errors(override, match):
    exp = get_scenario("paper-case1").with_overrides([override])
    with pytest.raises(ConfigError, match=match):
        build_simulator(exp)
