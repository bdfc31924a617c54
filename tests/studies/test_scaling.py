"""Scaling studies: the cases follow the high-DOF recipe, the tables round-trip, the
tracking error agrees with a direct computation, and the CLI writes all three files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrms.cli.main import main
from mrms.errors import ConfigError
from mrms.scenarios.high_dof import HIGH_DOF_CONTROLLER
from mrms.studies import (
    COLUMNS,
    DOFS,
    QUICK,
    TEAM_SIZES,
    StudySettings,
    controller_spec,
    dof_cases,
    markdown_table,
    read_csv,
    run_case,
    team_cases,
    write_csv,
)

TINY = StudySettings(duration=0.1, dt=2e-3, controllers=("neuro",))


def test_issue_grids() -> None:
    assert DOFS == (2, 4, 8, 16, 32)
    assert TEAM_SIZES == (4, 8, 16, 32, 64)


def test_dof_cases_follow_the_recipe() -> None:
    cases = dof_cases(QUICK)
    assert [c.dof for c in cases] == [n for n in DOFS for _ in QUICK.controllers]
    for c in cases:
        exp = c.experiment
        assert exp.arms == (f"chain-{c.dof}",) and exp.topology == {"preset": "paper5"}
        assert exp.controller == controller_spec(c.controller)
        assert exp.sim["duration"] == QUICK.duration and exp.sim["dt"] == QUICK.dt
        assert [u["kind"] for u in exp.uncertainty] == [
            "random-inertial", "tip-payload", "joint-friction"]


def test_team_cases_topologies() -> None:
    cases = team_cases(TINY, sizes=(4, 16))
    assert [(c.n_followers, c.topology) for c in cases] == [
        (4, "random-tree"), (4, "chain"), (16, "random-tree"), (16, "chain")]
    from mrms.scenarios.build import build_topology

    for c in cases:
        topo = build_topology(c.experiment.topology)
        assert topo.n_followers == c.n_followers
        if c.topology == "chain":   # only follower 1 hears the leader: n hops to the last
            assert np.count_nonzero(topo.leader_gains) == 1


def test_controller_specs_share_gains() -> None:
    assert controller_spec("neuro") == HIGH_DOF_CONTROLLER
    for name in ("pd", "oracle"):
        spec = controller_spec(name)
        # the gains are derived alike for every law (docs/tuning.md): none is written out
        assert spec == {"name": name, **{k: HIGH_DOF_CONTROLLER[k] for k in ("kp", "kv")
                                         if k in HIGH_DOF_CONTROLLER}}


def test_errors_name_the_bad_value() -> None:
    with pytest.raises(ConfigError, match=r"DOF \(chain-N\) must be an integer in \[1, 64\], got "
                                          r"65"):
        dof_cases(QUICK, dofs=(65,))
    with pytest.raises(ConfigError, match=r"team topology must be one of .*got 'ring'"):
        team_cases(QUICK, topologies=("ring",))
    with pytest.raises(ConfigError, match=r"study controllers must be among"):
        StudySettings(duration=1.0, dt=1e-3, controllers=("lqr",))
    with pytest.raises(ConfigError, match=r"study dt must be a finite number > 0, got 0"):
        StudySettings(duration=1.0, dt=0)
    with pytest.raises(ConfigError, match=r"study controller must be one of \['neuro', 'pd', "
                                          r"'oracle'\], got 'pdd' \(did you mean 'pd'\?\)"):
        controller_spec("pdd")


def test_run_case_row_and_tracking() -> None:
    case = dof_cases(TINY, dofs=(2,))[0]
    row = run_case(case)
    assert set(COLUMNS) <= set(row)
    assert not row["diverged"] and row["wall_s"] > 0
    n, m = case.n_followers, case.dof
    assert math.isclose(row["sync_rms_per_entry"], row["sync_rms"] / math.sqrt(2 * n * m))
    # tracking error against q_i - q_l straight from the recorded configurations
    from mrms.scenarios.build import run_experiment

    res = run_experiment(case.experiment, progress=False)
    w = res.window_mask()
    delta = res.q[w, 1:, :] - res.q[w, :1, :]         # chain-N: revolute joints, nq = nv
    assert math.isclose(row["tracking_rms_rad"], float(np.sqrt(np.mean(delta**2))),
                        rel_tol=1e-8)
    assert math.isclose(row["tracking_max_rad"], float(np.max(np.abs(delta))), rel_tol=1e-8)


def test_csv_round_trip_and_markdown(tmp_path) -> None:  # type: ignore[no-untyped-def]
    rows = [{"study": "dof", "arm": "chain-2", "dof": 2, "n_followers": 4, "topology": "paper5",
             "controller": "neuro", "duration_s": 1.0, "dt_s": 0.002, "sync_rms": 0.01,
             "sync_rms_per_entry": 0.0025, "sync_max": 0.02, "tracking_rms_rad": 1e-3,
             "tracking_max_rad": 2e-3, "wall_s": 1.5, "diverged": False}]
    path = write_csv(rows, tmp_path / "t.csv")
    assert read_csv(path) == rows
    md = markdown_table(rows, title="T", command="mrms scaling dof --out DIR")
    table = [line for line in md.splitlines() if line.startswith("|")]
    assert len({line.count("|") for line in table}) == 1      # no stray pipes in cells
    assert "`mrms scaling dof --out DIR`" in md and "| chain-2 | 2 | 4 |" in md


def test_cli_writes_tables_and_plot(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "s"
    code = main(["scaling", "team", "--out", str(out), "--duration", "0.05", "--sizes", "4",
                 "--topologies", "chain", "--controllers", "pd"])
    assert code == 0
    for ext in ("csv", "md", "png"):
        assert (out / f"scaling-team.{ext}").stat().st_size > 0
    rows = read_csv(out / "scaling-team.csv")
    assert [(r["n_followers"], r["topology"], r["controller"]) for r in rows] == [
        (4, "chain", "pd")]
    assert "--sizes 4" in (out / "scaling-team.md").read_text(encoding="utf-8")


def test_mismatch_is_zero_without_uncertainty_and_matches_inertial_scaling() -> None:
    """h = 0 for the nominal plant; InertialScaling(c) at rest: c (M0 h + G0) = G0, so
    h = (1/c − 1) M0⁻¹ G0."""
    import pinocchio as pin

    from mrms.robots import load_arm
    from mrms.studies import acceleration_mismatch, recipe

    arm = load_arm("ur5")
    assert np.abs(acceleration_mismatch(arm, [], seeds=(0,))).max() < 1e-9
    h = acceleration_mismatch(arm, recipe("paper", arm), seeds=(0,), speed=0.0)[0]
    q = arm.from_coordinates(arm.s_home)
    data = arm.model.createData()
    g0 = pin.computeGeneralizedGravity(arm.model, data, q)
    M0 = pin.crba(arm.model, data, q)
    M0 = np.triu(M0) + np.triu(M0, 1).T
    np.testing.assert_allclose(h, (1 / 0.8 - 1) * np.linalg.solve(M0, g0), atol=1e-9)


def test_mismatch_table_and_cli(capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["scaling", "mismatch", "--arms", "paper-2link"])
    assert code == 0
    out = capsys.readouterr().out
    assert out.count("| paper-2link |") == 3 and "| high-dof |" in out
    from mrms.studies import recipe

    with pytest.raises(ConfigError, match=r"recipe must be one of \['paper', 'first-probe', "):
        recipe("none", None)
    with pytest.raises(ConfigError, match=r"got 'high_dof' \(did you mean 'high-dof'\?\)"):
        recipe("high_dof", None)
