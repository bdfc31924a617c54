"""Arm-aware defaults (mrms.control.tuning): the derived numbers against what they claim.

Each derived quantity is checked against an independent computation: the closed-loop
poles of the linearized joint loop from the derived gains, P blocks (Lyapunov) and
learning rates; the start transient's torque and speed bounds against the effort and
velocity limits; the boxes against the trajectory's samples.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import mrms
from mrms.control import lyapunov as _ly
from mrms.control.neuro import NeuroSyncConfig, NeuroSyncController
from mrms.control.rbf import RBFNetwork
from mrms.control.tuning import TuningTargets, derive_settings, loop_shape
from mrms.errors import ConfigError
from mrms.robots import load_arm
from mrms.scenarios.build import build_simulator, build_trajectory
from mrms.scenarios.builtin import get_scenario
from mrms.team import Topology

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def panda():
    return load_arm("panda")


def _traj(arm):
    return build_trajectory({"kind": "around-home"}, arm)


@pytest.mark.parametrize(("zeta", "kappa", "f"), [(0.7, 4.0, 0.2), (1.0, 2.0, 0.5),
                                                  (0.5, 8.0, 0.1)])
def test_loop_shape_places_the_poles(zeta, kappa, f):
    shape = loop_shape(zeta, kappa, f)
    roots = np.sort_complex(np.roots([1.0, shape.kv, shape.kp + shape.kd, shape.ki]))
    want = np.sort_complex(np.array([-1.0 / kappa, -zeta + 1j * math.sqrt(1 - zeta**2),
                                     -zeta - 1j * math.sqrt(1 - zeta**2)]))
    np.testing.assert_allclose(roots, want, atol=1e-9)
    assert shape.kp == pytest.approx(f * (shape.kp + shape.kd))
    # peak commanded acceleration of the unit start offset: at t = 0 it is kp
    assert shape.peak_acc >= shape.kp * (1 - 1e-12)


def test_derived_gains_q_and_rates_give_the_designed_poles(panda):
    """From the config alone: kp, kv, the Lyapunov P blocks of Q, and the rate times the
    feature energy at zero error give s³ + kv s² + (kp + x p22) s + x p12 with the poles
    (s + ω/κ)(s² + 2ζω s + ω²) of every joint."""
    topo = Topology.preset("paper5")
    tg = TuningTargets()
    der = derive_settings(panda, _traj(panda), topology=topo)
    c = NeuroSyncConfig(**der.config)
    kp, kv = np.asarray(c.kp), np.asarray(c.kv)
    blocks = _ly.solve_lyapunov_blocks(kp, kv, np.asarray(c.q_p), np.asarray(c.q_v))
    net = RBFNetwork.from_spec(c.rbf_f, 2 * panda.nv, panda.nv)
    phi0 = net.features(np.zeros((1, 2 * panda.nv)))[0]
    energy = float(np.sum(phi0[net.mask[0]] ** 2))           # joint 0's network at zero error
    x = c.gamma_f * energy
    for j, w in enumerate(der.bandwidth):
        p12, p22 = float(blocks.p12[0, j]), float(blocks.p22[0, j])
        roots = np.sort_complex(np.roots([1.0, kv[j], kp[j] + x * p22, x * p12]))
        z = tg.damping
        want = np.sort_complex(np.array([-w / tg.integral_ratio,
                                         w * (-z + 1j * math.sqrt(1 - z * z)),
                                         w * (-z - 1j * math.sqrt(1 - z * z))]))
        np.testing.assert_allclose(roots, want, rtol=1e-6)
    # the leader estimator: the same integral gain on the common mode (rate x energy x b·b)
    net_l = RBFNetwork.from_spec(c.rbf_l, 2 * panda.nv, panda.nv)
    s, v, _ = _traj(panda).sample(np.linspace(0, 20, 2001))
    phil = net_l.features(np.hstack([s, v]))
    energy_l = float(np.mean(np.sum(phil**2, axis=1)) / panda.nv)
    n_b = float(np.sum(topo.leader_gains.astype(float) ** 2))
    assert c.gamma_l * energy_l * n_b == pytest.approx(x, rel=1e-9)


@pytest.mark.parametrize("arm_name", ["panda", "kinova"])
def test_start_transient_against_a_simulation(arm_name):
    """The derived bound of the start transient (linearized loop, the run's own offsets)
    against a simulation of that run (nominal plants, the nonlinear law): the torques
    stay under the estimate and inside effort_margin × the limits, the speeds inside
    velocity_margin × the limits."""
    from mrms.scenarios.build import run_experiment
    from mrms.studies.sync import sync_experiment

    exp = sync_experiment(arm_name, arm_name, duration=1.0)
    sim = build_simulator(exp, progress=False)
    der = sim.controller.derivation
    tg = TuningTargets()
    assert not der.infeasible
    ratio = np.array(der.torque_estimate) / np.array(der.effort_limits)
    assert np.all(ratio <= tg.effort_margin * (1 + 1e-9))
    r = run_experiment(exp, progress=False)
    arm = sim.team.leader
    peak_tau = np.max(np.abs(r.tau[:, 1:]), axis=(0, 1))
    # measured within the estimate (+5 % for the features' nonlinearity and the leader
    # estimator's varying features, which the linear model averages)
    assert np.all(peak_tau <= 1.05 * np.array(der.torque_estimate)), (peak_tau, der)
    peak_v = np.max(np.abs(r.dq[:, 1:]), axis=(0, 1))
    assert np.all(peak_v <= 1.05 * tg.velocity_margin * arm.velocity_limits), peak_v


def test_the_step_bounds_the_bandwidth():
    arm = load_arm("so100")  # light arm, generous limits: the step binds
    for dt in (1e-3, 4e-3):
        der = derive_settings(arm, _traj(arm), dt=dt)
        assert max(der.bandwidth) <= TuningTargets().step_factor / dt * (1 + 1e-12)
    assert derive_settings(arm, _traj(arm), dt=4e-3).binding.count("step") >= 1


def test_boxes_cover_the_trajectory(panda):
    der = derive_settings(panda, _traj(panda))
    s, v, _ = _traj(panda).sample(np.linspace(0, 20, 4001))
    x = np.hstack([s, v])
    box = der.inputs["leader_box"]
    lo = np.array(box["center"]) - np.array(box["scale"])
    hi = np.array(box["center"]) + np.array(box["scale"])
    assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
    # ... padded by 10 %, not much more
    span = x.max(axis=0) - x.min(axis=0)
    moving = span > 0.1
    np.testing.assert_allclose((hi - lo)[moving], 1.1 * span[moving], rtol=1e-9)


def _worst_ratio(arm, traj, bandwidth, topology, followers) -> float:
    """Worst start-transient torque / effort limit over the followers at these bandwidths."""
    der = derive_settings(arm, traj, topology=topology, followers=followers,
                          targets=TuningTargets(bandwidth=tuple(bandwidth)))
    return float(np.max(np.array(der.torque_estimate) / np.array(der.effort_limits)))


def test_heterogeneous_followers_cap_by_every_arm():
    exp = get_scenario("mixed6")            # UR5 leader; UR3, UR10, UR5 followers
    sim = build_simulator(exp.with_overrides(["sim.duration=0.01"]), progress=False)
    der = sim.controller.derivation
    assert der is not None
    team = sim.team
    assert _worst_ratio(team.leader, sim.trajectory, der.bandwidth, team.topology,
                        team.followers) <= 0.8 * (1 + 1e-9)
    # ... which the leader's arm alone would not give: its bandwidths overload a follower
    alone = derive_settings(team.leader, sim.trajectory, topology=team.topology)
    assert _worst_ratio(team.leader, sim.trajectory, alone.bandwidth, team.topology,
                        team.followers) > 0.8


def test_infeasible_effort_is_said(tmp_path: Path):
    text = (ROOT / "tests" / "data" / "urdf" / "valid_2link.urdf").read_text()
    weak = tmp_path / "weak.urdf"
    import re

    weak.write_text(re.sub(r'effort="[^"]+"', 'effort="0.001"', text))
    arm = load_arm(str(weak))
    der = derive_settings(arm, _traj(arm))
    assert der.infeasible, der
    assert re.search(r"joint '.*': gravity, Coriolis and the trajectory need .* N·m, more than "
                     r"0.8 × its effort limit 0.001 N·m", der.infeasible[0])


def test_set_values_are_kept_and_fix_the_bandwidth(panda):
    team = mrms.Team.build(panda, Topology.preset("paper5"))
    ctl = NeuroSyncController(kp=300.0, q_v=0.5)
    ctl.bind(team)
    c = ctl.config
    assert c.kp == 300.0 and c.q_v == 0.5
    assert ctl.derivation is not None
    np.testing.assert_allclose(ctl.derivation.bandwidth,
                               math.sqrt(300.0 / loop_shape(0.7, 4.0, 0.2).kp), rtol=1e-12)
    assert ctl.derivation.binding == ("target",) * 7
    assert "kp" not in ctl.settings.unset and "kv" in ctl.settings.unset
    assert ctl.describe()["derived"] == list(ctl.settings.unset)


def test_suggest_settings_returns_a_complete_validated_config(panda):
    cfg = mrms.suggest_settings(panda)                     # default around-home path
    assert isinstance(cfg, NeuroSyncConfig) and cfg.unset == ()
    again = mrms.suggest_settings(panda, _traj(panda))
    assert again == cfg
    assert mrms.suggest_settings(panda, {"kind": "around-home", "omega": 1.0}) != cfg
    # a complete config derives nothing when bound
    ctl = NeuroSyncController(cfg)
    ctl.bind(mrms.Team.build(panda, Topology.preset("paper5")))
    assert ctl.derivation is None and ctl.config == cfg


def test_tuning_targets_are_checked():
    with pytest.raises(ConfigError, match=r"tuning\.effort_margin must be a finite number in "
                                          r"\(0, 1\]"):
        TuningTargets(effort_margin=1.5)
    with pytest.raises(ConfigError, match=r"tuning\.follower_layout must be one of"):
        TuningTargets(follower_layout="ring")
    with pytest.raises(ConfigError, match=r"tuning\.bandwidth has 3 values for an arm with 7"):
        derive_settings(load_arm("panda"), _traj(load_arm("panda")),
                        targets=TuningTargets(bandwidth=(1.0, 2.0, 3.0)))


@pytest.mark.parametrize("law", ["neuro", "pd"])
def test_a_rebind_for_the_same_run_reuses_the_derivation(monkeypatch, law):
    """Simulator.run re-binds its law; the derivation (settings, team, run context all
    the same objects) is not repeated, a new run context derives afresh, and the runs
    are identical either way."""
    import dataclasses

    import mrms.control.tuning as tuning

    calls = []
    real = tuning.resolve_config

    def counting(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(tuning, "resolve_config", counting)
    exp = get_scenario("paper-case1")
    exp = dataclasses.replace(exp, controller={"name": law},
                              sim={**exp.sim, "duration": 0.05})
    sim = build_simulator(exp, progress=False)
    assert len(calls) == 1  # the build binds
    first = sim.run()
    second = sim.run()
    assert len(calls) == 1
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.tau, second.tau)
    gains = np.array(sim.controller.kp)
    # a new run context (equal or not) is a new run: derived again, the same gains
    sim.controller.run_context = dataclasses.replace(sim.controller.run_context)
    third = sim.run()
    assert len(calls) == 2
    np.testing.assert_array_equal(np.array(sim.controller.kp), gains)
    np.testing.assert_array_equal(third.q, first.q)
    # a run of another duration derives for it (the context says so)
    sim.controller.run_context = dataclasses.replace(sim.controller.run_context,
                                                     duration=10.0)
    sim.controller.bind(sim.team)
    assert len(calls) == 3
