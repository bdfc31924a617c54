"""Network studies (mrms.studies.network): the grids are what docs/network.md says, the
verdict and the bisection follow the rows, the tables round-trip and the CLI writes its
three files and refuses the options of the other studies."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from mrms.cli.main import main
from mrms.errors import ConfigError
from mrms.network import GilbertElliottLoss, NetworkConfig
from mrms.scenarios.build import build_simulator, build_topology
from mrms.scenarios.builtin import get_scenario
from mrms.studies.network import (
    DELAYS,
    DWELL_GRAPHS,
    DWELLS,
    LOSSES,
    NETWORK_COLUMNS,
    ORACLE_DELAYS,
    THRESHOLDS,
    TRIGGER_LAWS,
    NetworkStudySettings,
    bisect_delay,
    deviation,
    largest_synchronized_delay,
    network_cases,
    run_network_case,
    sync_tolerance,
    with_theory_total,
)
from mrms.studies.network_report import (
    network_markdown,
    read_network_csv,
    write_network_csv,
    write_network_outputs,
)
from mrms.team.topology import unreachable_followers

TINY = NetworkStudySettings(duration=0.2, scenarios=("paper-case1",), bisection=2)


def test_delay_grid_and_its_networks() -> None:
    cases = network_cases("delay", TINY)
    assert [(c.variant, c.x) for c in cases] == (
        [("constant", x) for x in DELAYS["paper-case1"]]
        + [("oracle", x) for x in ORACLE_DELAYS])
    for c in cases:
        assert c.experiment.controller["name"] == ("oracle" if c.variant == "oracle"
                                                   else "neuro")
        net = NetworkConfig.from_dict(c.experiment.network)
        assert net.delay.bounds == (c.x, c.x) and net.loss.is_none
        assert c.experiment.sim["duration"] == TINY.duration
        assert math.isfinite(c.theory) and (c.theory == 0.0) == (c.x == 0.0)


def test_bursty_losses_have_the_bernoulli_rate() -> None:
    cases = network_cases("loss", TINY)
    bursty = [c for c in cases if c.variant == "gilbert-elliott"]
    assert sorted({c.x for c in cases}) == sorted(LOSSES)
    assert [c.x for c in bursty] == [p for p in LOSSES if 0 < p < 1]
    for c in bursty:
        loss = NetworkConfig.from_dict(c.experiment.network).loss
        assert isinstance(loss, GilbertElliottLoss)
        assert loss.rate == pytest.approx(c.x, rel=1e-12)
        assert 0 < loss.p_good_bad <= 1
        assert 1.0 / loss.p_bad_good == pytest.approx(max(20.0, c.x / (1 - c.x)))  # bursts


def test_dwell_graphs_each_lack_a_spanning_tree_and_their_union_is_paper5() -> None:
    topo = build_topology(get_scenario("paper-case1").topology)
    edges = {(j, i) for j, i, _ in topo.edges}
    union: set[tuple[int, int]] = set()
    for g in DWELL_GRAPHS:
        assert unreachable_followers(topo.n_followers, [list(e) for e in g])
        union |= set(g)
    assert union == edges
    cases = network_cases("dwell", TINY)
    assert {c.variant for c in cases} == {"hold", "forget"}
    # 0.2 s runs hold one cycle of two graphs only for dwells <= 0.1 s
    assert sorted({c.x for c in cases}) == [dw for dw in DWELLS if dw <= 0.1]
    assert len(network_cases("dwell", replace(TINY, duration=20.0))) == 2 * len(DWELLS)
    sim = build_simulator(cases[0].experiment, progress=False)   # accepted: union connected
    assert sim is not None


def test_trigger_grid_runs_both_laws_with_euler() -> None:
    cases = network_cases("trigger", TINY)
    assert [(c.variant, c.x) for c in cases] == [(law, t) for law in TRIGGER_LAWS
                                                 for t in THRESHOLDS]
    own = get_scenario("paper-case1").controller
    for c in cases:
        assert c.experiment.sim["integrator"] == "euler"
        assert c.experiment.controller["name"] == c.variant
        if c.variant == own["name"]:
            # the scenario's own law with all its settings (not the law's defaults)
            assert c.experiment.controller == own
    bounds = {c.x: c.theory for c in cases if c.variant == "oracle"}
    assert bounds[0.0] == 0.0
    assert bounds[0.01] == pytest.approx(10 * bounds[0.001], rel=1e-12)   # linear in δ


def test_unknown_study_and_bad_settings_are_refused() -> None:
    with pytest.raises(ConfigError, match="network study.*delay.*loss.*dwell.*trigger"):
        network_cases("latency", TINY)
    with pytest.raises(ConfigError, match="study duration"):
        NetworkStudySettings(duration=0.0)
    with pytest.raises(ConfigError, match="study scenario"):
        NetworkStudySettings(scenarios=("ur5x5",))


def _row(x: float, ok: bool, scenario: str = "paper-case1", variant: str = "constant"
         ) -> dict:
    row = {k: math.nan for k in NETWORK_COLUMNS}
    row.update(study="delay", scenario=scenario, controller="neuro", variant=variant, x=x,
               synchronized=ok, jointly_connected=None, diverged=False, integrator="rk4",
               duration_s=1.0, dt_s=1e-3, sync_rms=0.01 if ok else 1.0, tolerance=0.0628)
    return row


def test_largest_synchronized_delay_reads_the_rows() -> None:
    rows = [_row(0.0, True), _row(0.01, True), _row(0.05, False), _row(0.1, False),
            _row(0.2, True, variant="oracle")]             # other laws do not count
    assert largest_synchronized_delay(rows, "paper-case1") == (0.01, 0.05)
    assert largest_synchronized_delay(rows[:2], "paper-case1") == (0.01, None)
    assert largest_synchronized_delay(rows[2:], "paper-case1") == (None, 0.05)
    md = network_markdown(rows, "delay", command="mrms scaling delay --out DIR")
    assert "the largest delay seen synchronized is 0.01 s; 0.05 s is not" in md
    assert "Regenerate: `mrms scaling delay --out DIR`" in md
    assert bisect_delay("paper-case1", rows[2:4], TINY) == []  # nothing synchronized: no bracket


def test_theory_total_adds_the_error_of_the_ideal_network() -> None:
    rows = [_row(0.0, True), _row(0.01, True)]
    rows[0]["sync_rms"], rows[1]["theory"] = 0.03, 0.04
    out = with_theory_total(rows)
    assert out[1]["theory_total"] == pytest.approx(0.05)
    assert math.isnan(out[0]["theory_total"])           # no theory: nothing to add
    assert math.isnan(rows[1]["theory_total"])          # the input rows are left alone


def test_tolerance_is_one_percent_of_the_smallest_joint_range() -> None:
    from mrms.robots import load_arm

    assert sync_tolerance(load_arm("paper-2link")) == pytest.approx(0.02 * math.pi)


def test_one_case_gives_a_full_row_and_deviation_is_a_distance() -> None:
    case = network_cases("trigger", replace(TINY, duration=0.1))[
        len(THRESHOLDS) + THRESHOLDS.index(0.01)]                 # neuro, δ = 0.01
    assert case.variant == "neuro"
    row = run_network_case(case)
    assert set(row) == set(NETWORK_COLUMNS)
    assert row["messages_per_s"] > 0 and row["lost_fraction"] == 0.0
    assert row["integrator"] == "euler" and not row["diverged"]
    res = build_simulator(case.experiment, progress=False).run()
    assert deviation(res, res) == 0.0
    other = build_simulator(network_cases("trigger", replace(TINY, duration=0.1))[
        len(THRESHOLDS)].experiment, progress=False).run()         # neuro, δ = 0
    d = deviation(res, other)
    e = np.sqrt(np.sum((res.e_p - other.e_p) ** 2 + (res.e_v - other.e_v) ** 2, axis=(1, 2)))
    assert d == pytest.approx(float(np.max(e))) and d > 0


def test_tables_round_trip_and_all_three_files_are_written(tmp_path) -> None:  # type: ignore[no-untyped-def]
    rows = [_row(0.0, True), _row(0.02, False)]
    path = write_network_csv(rows, tmp_path / "t.csv")
    back = read_network_csv(path)
    assert [r["x"] for r in back] == [0.0, 0.02]
    assert [r["synchronized"] for r in back] == [True, False]
    assert back[0]["jointly_connected"] is None and back[0]["integrator"] == "rk4"
    paths = write_network_outputs(rows, tmp_path / "out", "delay", command="c")
    assert sorted(paths) == ["csv", "md", "png"]
    assert all(p.stat().st_size > 0 for p in paths.values())


def test_cli_refuses_the_other_studies_options_and_existing_files(tmp_path, capsys  # type: ignore[no-untyped-def]
                                                                  ) -> None:
    with pytest.raises(SystemExit, match="--dofs is for the dof/team/mismatch studies"):
        main(["scaling", "loss", "--dofs", "2,4", "--out", str(tmp_path)])
    (tmp_path / "network-loss.md").write_text("mine")
    assert main(["scaling", "loss", "--quick", "--out", str(tmp_path)]) != 0
    assert "network-loss.md exists; pass --overwrite" in capsys.readouterr().err
    assert (tmp_path / "network-loss.md").read_text() == "mine"   # nothing the user had lost


@pytest.mark.slow
def test_cli_quick_dwell_study_writes_its_files(tmp_path) -> None:  # type: ignore[no-untyped-def]
    assert main(["scaling", "dwell", "--quick", "--duration", "0.3", "--out",
                 str(tmp_path)]) == 0
    rows = read_network_csv(tmp_path / "network-dwell.csv")
    assert len(rows) == 2 * 5          # two dwells of up to 0.1 s fit in 0.3 s (0.2 s not)
    assert all(r["jointly_connected"] is True for r in rows)
    assert "Regenerate: `mrms scaling dwell --out DIR --quick --duration 0.3`" in (
        tmp_path / "network-dwell.md").read_text()


def test_bisection_stops_at_the_evaluation_grid(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """paper-case1 runs RK4 at dt = 1 ms: delays are resolved to 0.5 ms, so a bracket of
    10 ms takes 5 halvings (10 → 0.3125 ms), however many the settings allow."""
    import mrms.studies.network as study

    seen: list[float] = []

    def fake(case):  # type: ignore[no-untyped-def]
        seen.append(case.x)
        return _row(case.x, case.x <= 0.0163, variant="bisection")

    monkeypatch.setattr(study, "run_network_case", fake)
    rows = [_row(0.01, True), _row(0.02, False)]
    out = bisect_delay("paper-case1", rows, replace(TINY, bisection=30))
    assert seen == [0.015, 0.0175, 0.01625, 0.016875, 0.0165625]
    assert [r["x"] for r in out] == seen
    assert largest_synchronized_delay(rows + out, "paper-case1") == (0.01625, 0.0165625)
