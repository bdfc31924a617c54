"""Issue 18 acceptance in runs: the layer off is the old simulator bit for bit, the
engines (compiled, Python fast, simple) agree, event-triggered sending, switching
schedules, the loss process' seeds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mrms.errors import ConfigError
from mrms.network.theory import information_bound, oracle_sync_bound
from mrms.results.result import ARRAY_KEYS, Result
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario
from mrms.scenarios.experiment import Experiment
from mrms.sim import _native
from mrms.team.topology import unreachable_followers
from tests.perf.test_fast_equals_simple import TRAJ_ATOL, VALUE_RTOL

COMPILED, WHY_NOT = _native.available()
# the verdict's tolerance on the paper arm (0.01 of its smallest joint range, 2π)
SYNC_TOL = 0.0628


def _case1(*overrides: str, network: dict | None = None) -> Experiment:
    exp = get_scenario("paper-case1").with_overrides(list(overrides))
    if network is not None:
        exp = exp.with_overrides([f"network={json.dumps(network)}"])
    return exp


def _run(exp: Experiment, mode: str = "fast", compiled: bool | None = None
         ) -> tuple[Result, object]:
    sim = build_simulator(exp, progress=False)
    sim.mode, sim.compiled = mode, compiled
    return sim.run(), sim


def _same_arrays(a: Result, b: Result) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True) for k in ARRAY_KEYS)


@pytest.mark.parametrize("mode", ["fast", "simple"])
def test_ideal_network_is_bit_identical_to_none(mode: str) -> None:
    """Zero delay, zero loss and a single fixed graph: today's results, bit for bit."""
    base = ["sim.duration=0.2"]
    plain, s0 = _run(_case1(*base), mode)
    for table in ({"delay": 0.0, "loss": 0.0}, {"delay": {"kind": "constant", "value": 0},
                                                 "loss": {"kind": "none"}, "schedule": {}}):
        res, sim = _run(_case1(*base, network=table), mode)
        assert _same_arrays(plain, res), table
        assert res.network == {} and res.metadata["network"]["model"] == "ideal"
        assert sim.engine == s0.engine                                     # type: ignore[attr-defined]


NETWORKS = {
    "delay": {"delay": 0.0123},
    "loss": {"delay": 0.002, "loss": 0.3},
    "bursty+uniform": {"delay": {"kind": "uniform", "min": 0.0, "max": 0.01},
                       "loss": {"kind": "gilbert-elliott", "p_good_bad": 0.05, "p_bad_good": 0.3}},
    "trigger": {"delay": 0.001, "trigger": {"threshold": 0.003, "relative": 0.01,
                                            "leader": True}},
    "schedule": {"delay": 0.0015, "schedule": {
        "graphs": [[[2, 1], [3, 1], [0, 3], [0, 4]], [[4, 1], [3, 2], [2, 3], [0, 4]]],
        "dwell": 0.02, "on_down": "forget",
        "failures": [{"edge": [0, 4], "at": 0.05, "until": 0.09}]}},
}


@pytest.mark.skipif(not COMPILED, reason=f"compiled loop not built: {WHY_NOT}")
@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("consensus", ["centralized", "distributed"])
@pytest.mark.parametrize("name", sorted(NETWORKS))
def test_compiled_loop_equals_simple_loop(name: str, consensus: str, integrator: str) -> None:
    exp = _case1("sim.duration=0.15", f"sim.integrator={integrator}",
                 f"controller.mode={consensus}", network=NETWORKS[name])
    fast, sim = _run(exp, "fast")
    ref, _ = _run(exp, "simple")
    assert sim.engine == "compiled"                                        # type: ignore[attr-defined]
    assert np.max(np.abs(fast.q - ref.q)) < 1e-12
    assert np.max(np.abs(fast.dq - ref.dq)) < 1e-11
    for key in ("net_sent", "net_lost", "net_dropped", "net_delivered", "net_used",
                "net_broadcasts", "net_up"):
        assert np.array_equal(fast.network[key], ref.network[key]), key
    assert np.array_equal(fast.network["net_held_time"], ref.network["net_held_time"],
                          equal_nan=True)
    assert fast.metadata["network"]["messages"] == ref.metadata["network"]["messages"]


def test_network_counts_add_up_and_the_law_reads_what_arrived() -> None:
    res, _ = _run(_case1("sim.duration=0.5", network={"delay": 0.02, "loss": 0.25}))
    net = res.network
    sent, lost, dropped, deliv, used = (net[k][-1] for k in ("net_sent", "net_lost",
                                                             "net_dropped", "net_delivered",
                                                             "net_used"))
    in_flight = sent - lost - dropped - deliv
    assert np.all(in_flight >= 0) and np.all(in_flight <= 21)     # sent in the last 20 ms
    assert np.all(used == deliv)                                  # constant delay: no overtaking
    stats = res.metadata["network"]["messages"]
    assert stats["lost_fraction"] == pytest.approx(lost.sum() / sent.sum())
    assert abs(stats["lost_fraction"] - 0.25) < 0.03
    age = res.t[:, None] - net["net_held_time"]
    ok = np.isfinite(age)
    assert np.all(age[ok] >= 0.02 - 1e-12)                        # never fresher than the delay
    assert not ok[res.t < 0.02 - 1e-12].any()                     # nothing before the delay
    # the law's errors differ from the true ones once delayed
    assert np.max(np.abs(net["net_e_p"] - res.e_p)) > 1e-4
    summary = res.summary()["network"]
    assert summary["delay_mean_s"] == pytest.approx(0.02)
    assert summary["messages_per_s"] == pytest.approx(sent.sum() / res.t[-1])


def test_uniform_delays_overtake_and_the_newest_sample_wins() -> None:
    res, _ = _run(_case1("sim.duration=0.3", network={
        "delay": {"kind": "uniform", "min": 0.0, "max": 0.02}}))
    net = res.network
    assert np.all(net["net_used"][-1] < net["net_delivered"][-1])   # some arrived stale
    held = net["net_held_time"]
    fin = np.isfinite(held)
    # what a receiver holds never gets older (newest by send time)
    h = np.where(fin, held, -1.0)
    assert np.all(np.diff(h, axis=0) >= 0)


@pytest.mark.parametrize("engine", ["fast", "python", "simple"])
def test_trigger_threshold_zero_is_continuous_communication(engine: str) -> None:
    # "fast": the compiled loop where built; "python": the Python fast loop
    mode, compiled = {"fast": ("fast", None), "python": ("fast", False),
                      "simple": ("simple", None)}[engine]
    table = {"delay": 0.003, "loss": 0.1}
    cont, sim = _run(_case1("sim.duration=0.5", network=table), mode, compiled)
    zero, _ = _run(_case1("sim.duration=0.5", network={**table, "trigger": {"threshold": 0.0}}),
                   mode, compiled)
    if engine == "python":
        assert sim.engine == "python"                                      # type: ignore[attr-defined]
    assert _same_arrays(cont, zero)
    for key in ("net_sent", "net_lost", "net_delivered", "net_broadcasts"):
        assert np.array_equal(cont.network[key], zero.network[key])


def test_positive_threshold_lowers_the_rate_within_the_documented_bounds() -> None:
    """Documented in docs/network.md (mrms.network.theory): the law's errors stay within
    δ Σ_j a_ij of the true ones, and the oracle law's ‖𝔼‖ moves by at most B(δ)."""
    delta = 0.01
    rates, runs = {}, {}
    for law in ("oracle", "neuro"):
        for thr in (0.0, delta):
            res, sim = _run(_case1("sim.duration=4", "sim.integrator=euler", f"controller={law}",
                                   "controller.kp=2", "controller.kv=10",
                                   network={"trigger": {"threshold": thr}}))
            rates[law, thr] = res.summary()["network"]["messages_per_s"]
            runs[law, thr] = res
    topo = sim.team.topology                                               # type: ignore[attr-defined]
    bound = information_bound(topo, delta)
    for law in ("oracle", "neuro"):
        assert rates[law, delta] < 0.5 * rates[law, 0.0]
        res = runs[law, delta]
        gap = np.sqrt(np.sum((res.network["net_e_p"] - res.e_p) ** 2
                             + (res.network["net_e_v"] - res.e_v) ** 2, axis=2))
        assert np.all(gap <= bound[None, :] * (1 + 1e-12))
        heard = bound > 0                           # followers that hear other followers
        assert np.max(gap[:, heard] / bound[heard]) > 0.9              # and it is reached
    B = oracle_sync_bound(topo, 2.0, 10.0, delta, 2)["sync"]
    for law in ("oracle", "neuro"):
        diff = np.sqrt(np.sum((runs[law, delta].e_p - runs[law, 0.0].e_p) ** 2
                              + (runs[law, delta].e_v - runs[law, 0.0].e_v) ** 2, axis=(1, 2)))
        assert np.max(diff) <= B, law


SWITCH_EDGES = [[0, 1, 1.0], [1, 2, 1.0]]


def _switching(graphs: list, **schedule: object) -> Experiment:
    return Experiment(
        name="switching", arms=("paper-2link",), topology={"n_followers": 2,
                                                           "edges": SWITCH_EDGES},
        controller=dict(get_scenario("paper-case1").controller),   # the paper's settings
        trajectory={"kind": "paper"}, uncertainty=({"kind": "inertial-scaling", "factor": 0.8},),
        sim={"duration": 10.0, "dt": 1e-3, "integrator": "rk4", "record_every": 10},
        network={"schedule": {"graphs": graphs, "dwell": 0.05, **schedule}})


def test_switching_graphs_without_spanning_trees_whose_union_has_one_synchronize() -> None:
    graphs = [[[0, 1]], [[1, 2]]]
    for g in graphs:                                 # neither graph has a spanning tree
        assert unreachable_followers(2, g)
    res, _ = _run(_switching(graphs))
    assert res.metrics()["sync_error_rms_window"] < SYNC_TOL
    net = res.summary()["network"]
    assert net["jointly_connected"] is True and net["warnings"] == []
    assert net["connected_time_fraction"] == 0.0


def test_switching_whose_union_lacks_a_spanning_tree_is_refused_or_flagged() -> None:
    graphs = [[[0, 1]], [[0, 1]]]                    # follower 2 never hears anyone
    with pytest.raises(ConfigError, match=r"followers \[2\] never receive anything from the "
                                          r"leader.*allow_disconnected = true"):
        build_simulator(_switching(graphs))
    res, _ = _run(_switching(graphs, allow_disconnected=True))
    assert res.metrics()["sync_error_rms_window"] > 10 * SYNC_TOL
    net = res.summary()["network"]
    assert net["jointly_connected"] is False
    assert any("not jointly connected" in w for w in net["warnings"])
    assert any("never hear from the leader" in w for w in net["warnings"])


def test_a_link_that_fails_for_good_is_flagged() -> None:
    exp = _case1("sim.duration=2.0", network={"schedule": {
        "window": 0.5, "failures": [{"edge": [0, 4], "at": 0.7}]}})
    res, _ = _run(exp)
    conn = res.metadata["network"]["connectivity"]
    assert conn["union_connected"] and not conn["jointly_connected"]
    assert conn["first_disconnected_window_s"] == pytest.approx([1.0, 1.5])
    assert conn["windows"] == 4 and conn["windows_connected"] == 2   # up until 0.7 s
    assert conn["unreachable_in_that_window"] == [4]


def test_network_edges_must_exist() -> None:
    with pytest.raises(ConfigError, match=r"network\.edges\[0\]\.edge: the team's topology has "
                                          r"no edge \[0, 2\]"):
        build_simulator(_case1(network={"edges": [{"edge": [0, 2], "delay": 0.1}]}))


def test_result_files_keep_the_network(tmp_path) -> None:  # type: ignore[no-untyped-def]
    res, _ = _run(_case1("sim.duration=0.2", network={"delay": 0.01, "loss": 0.2}))
    res.save(tmp_path)
    back = Result.load(tmp_path)
    assert set(back.network) == set(res.network)
    for k, a in res.network.items():
        assert np.array_equal(a, back.network[k], equal_nan=True)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["network"]["lost_fraction"] == pytest.approx(
        res.metadata["network"]["messages"]["lost_fraction"])


# the paper's dense leader estimator, and the derived default's per-joint one (which the
# compiled loop runs under a network too: tests/network/test_network_compiled.py)
@pytest.mark.parametrize("rbf_l", [None, {"layout": "per-joint", "n_nodes": 5}],
                         ids=["dense", "per-joint"])
def test_loss_is_reproducible_per_seed_and_independent_of_workers(tmp_path, rbf_l) -> None:  # type: ignore[no-untyped-def]
    from mrms.sweep import LocalExecutor, Sweep, parse_grid, run_sweep

    extra = [] if rbf_l is None else [f"controller.rbf_l={json.dumps(rbf_l)}"]
    base = _case1("sim.duration=0.3", *extra, network={"loss": 0.2, "delay": 0.004})
    _, probe = _run(base)
    path = probe.path                                                    # type: ignore[attr-defined]
    if COMPILED:  # the loop every replica below takes, in either worker count
        assert path == {"engine": "compiled", "network": "layer",
                        "estimator": "dense" if rbf_l is None else "per-joint"}
    sweep = Sweep(base, (parse_grid("network.loss=0.1,0.4"),), seeds=2)
    outs = {}
    for workers in (1, 2):
        save = tmp_path / f"runs-{workers}"
        run_sweep(sweep, tmp_path / f"t{workers}.csv", executor=LocalExecutor(workers),
                  progress=False, save_dir=save)
        outs[workers] = {p.name: Result.load(p) for p in sorted(save.iterdir())}
    assert list(outs[1]) == list(outs[2]) and len(outs[1]) == 4
    for name, r1 in outs[1].items():
        r2 = outs[2][name]
        assert r1.metadata["engine"]["path"] == r2.metadata["engine"]["path"] == path, name
        assert _same_arrays(r1, r2)
        for k in r1.network:
            assert np.array_equal(r1.network[k], r2.network[k], equal_nan=True)
    runs = list(outs[1].values())
    # replicas draw other losses (the network's seed follows the run's), points other rates
    assert not np.array_equal(runs[0].network["net_lost"], runs[1].network["net_lost"])
    again, _ = _run(base)
    same, _ = _run(base)
    assert np.array_equal(again.network["net_lost"], same.network["net_lost"])


@pytest.mark.parametrize("mode", ["simple", "fast"])
def test_a_delay_longer_than_the_run_keeps_memory_bounded(mode: str) -> None:
    """A delay of a day on a 50-step run: the senders' history holds at most the run's
    steps (not 86.4 million), and nothing arrives (the counts say so)."""
    from mrms.network import NetworkConfig
    from mrms.network.processes import NetworkPlan

    n_steps = 50
    plan = NetworkPlan(NetworkConfig(delay=86400.0), [(0, 1), (1, 2)], 1e-3, n_steps, True)
    assert plan.ring == n_steps + 3
    assert NetworkPlan(NetworkConfig(delay=0.01), [(0, 1)], 1e-3, n_steps, True).ring == 13
    res, sim = _run(_case1("sim.duration=0.05", network={"delay": 86400.0}), mode)
    msg = res.metadata["network"]["messages"]
    assert msg["sent"] > 0 and msg["delivered"] == 0
    assert np.all(np.isnan(res.network["net_held_time"]))


# --- the Python fast loop runs the layer too -------------------------------------------
# Every network model, every law, both consensus modes, against the simple loop. Counts
# and delivery times are integers and send times: the same exactly. The states agree to
# rounding (the loops sum in other orders): TRAJ_ATOL, the bound
# tests/perf/test_fast_equals_simple.py measures and uses for the loops without a network.

LAWS = ("neuro", "pd", "oracle", "conventional")
#: the law runs through compute() under a network when it reads the received leader
KERNEL = {"neuro": "compute", "pd": "pd", "oracle": "compute", "conventional": "compute"}
COUNTS = ("net_sent", "net_lost", "net_dropped", "net_delivered", "net_used", "net_up",
          "net_broadcasts")


def _pair(name: str, law: str, consensus: str, integrator: str = "rk4"
          ) -> tuple[Result, Result, dict[str, str]]:
    overrides = ["sim.duration=0.15", f"sim.integrator={integrator}"]
    if law != "neuro":
        overrides += [f"controller={law}"]
    exp = _case1(*overrides, f"controller.mode={consensus}", network=NETWORKS[name])
    ref = build_simulator(exp, progress=False)
    ref.mode = "simple"
    simple = ref.run()
    sim = build_simulator(exp, progress=False)
    sim.compiled = False
    python = sim.run()
    assert sim.engine == "python", sim.engine_reason
    return python, simple, sim.path


@pytest.mark.parametrize("name", sorted(NETWORKS))
@pytest.mark.parametrize("law", LAWS)
def test_python_loop_equals_simple_loop_under_every_network(law: str, name: str) -> None:
    # both consensus modes over the laws: distributed runs its τ3 exchange through the layer
    consensus = "distributed" if LAWS.index(law) % 2 else "centralized"
    python, simple, path = _pair(name, law, consensus)
    assert path["network"] == "layer" and path["kernel"] == KERNEL[law]
    for key in COUNTS:
        assert np.array_equal(python.network[key], simple.network[key]), key
    assert np.array_equal(python.network["net_held_time"], simple.network["net_held_time"],
                          equal_nan=True)
    assert python.metadata["network"] == simple.metadata["network"]
    for key in ("q", "dq", "e_p", "e_v"):
        np.testing.assert_allclose(getattr(python, key), getattr(simple, key), rtol=0,
                                   atol=TRAJ_ATOL, err_msg=key)
    for key in ("net_e_p", "net_e_v"):
        np.testing.assert_allclose(python.network[key], simple.network[key], rtol=0,
                                   atol=TRAJ_ATOL, err_msg=key)
    scale = max(float(np.abs(simple.tau).max()), 1.0)
    np.testing.assert_allclose(python.tau, simple.tau, rtol=0, atol=VALUE_RTOL * scale)


@pytest.mark.parametrize("law", LAWS)
def test_python_loop_with_euler_under_a_schedule(law: str) -> None:
    python, simple, _ = _pair("schedule", law, "distributed", "euler")
    for key in COUNTS:
        assert np.array_equal(python.network[key], simple.network[key]), key
    np.testing.assert_allclose(python.q, simple.q, rtol=0, atol=TRAJ_ATOL)
    np.testing.assert_allclose(python.dq, simple.dq, rtol=0, atol=TRAJ_ATOL)


# --- mrms.simulate(network=...) ----------------------------------------------------------
def _paper_team():  # type: ignore[no-untyped-def]
    import mrms

    return mrms.Team.build(mrms.load_arm("paper-2link"), mrms.Topology.preset("paper5"),
                           uncertainty=[mrms.InertialScaling(0.8)])


def test_simulate_takes_a_network_as_the_simulator_does() -> None:
    import mrms
    from mrms.network import NetworkConfig
    from mrms.trajectories import Sinusoid

    table = {"delay": 0.01, "loss": {"kind": "bernoulli", "p": 0.3}, "seed": 3}
    kw = {"sim": mrms.SimConfig(duration=0.1, progress=False)}
    a = mrms.simulate(_paper_team(), mrms.PDController(kp=4.0, kv=6.0), Sinusoid.paper(),
                      network=table, **kw)
    sim = mrms.Simulator(_paper_team(), mrms.PDController(kp=4.0, kv=6.0), Sinusoid.paper(),
                         network=NetworkConfig.from_dict(table), **kw)
    b = sim.run()
    assert _same_arrays(a, b)
    assert set(a.network) == set(b.network) and a.network
    for key in a.network:
        assert np.array_equal(a.network[key], b.network[key], equal_nan=True), key
    assert a.metadata["network"] == b.metadata["network"]
    assert a.metadata["network"]["messages"]["lost"] > 0
    # and it acted: the same run without it is another run
    c = mrms.simulate(_paper_team(), mrms.PDController(kp=4.0, kv=6.0), Sinusoid.paper(), **kw)
    assert not np.array_equal(a.q, c.q) and c.network == {}


@pytest.mark.parametrize(("network", "match"), [
    (0.05, r"network must be a mrms\.network\.NetworkConfig, its \[network\] table"),
    ({"dealy": 0.05}, r"network: unknown key 'dealy' \(did you mean 'delay'\?\)"),
    ({"delay": -1.0}, r"network\.delay"),
    ({"edges": [{"edge": [0, 2], "delay": 0.1}]}, r"network\.edges\[0\]\.edge: the team's "),
])
def test_simulate_refuses_a_bad_network(network: object, match: str) -> None:
    import mrms
    from mrms.trajectories import Sinusoid

    with pytest.raises(ConfigError, match=match):
        mrms.simulate(_paper_team(), mrms.PDController(), Sinusoid.paper(),
                      sim=mrms.SimConfig(duration=0.01, progress=False),
                      network=network)  # type: ignore[arg-type]
