"""The quick reproduction writes its files (issue 4 acceptance), on a subset of runs."""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest
import scipy.linalg

from mrms.cli.main import EXIT_RUNS_FAILED, main
from mrms.reproduce import Reproduction, remark7_bound, reproduce_paper
from mrms.reproduce.example1 import EXAMPLE1_KP, EXAMPLE1_KV, example1_table
from mrms.reproduce.runs import RunSpec
from mrms.results import Result


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    reproduce_paper(out, quick=True, workers=1, progress=False,
                    only=["paper-case1-direct", "table1-kp2-direct", "table1-kp4-direct"])
    return out


def test_files_exist_and_are_nontrivial(quick_out):
    for name in ("example1.csv", "table1.csv", "table1.md", "cases.csv", "report.md",
                 "fig01_example1.png", "fig02_topology5.png", "fig07_kp.png",
                 "fig08_topology9.png", "fig03_paper-case1_position_j1.png",
                 "fig06_paper-case1_velocity_j2.png"):
        path = quick_out / name
        assert path.is_file(), name
        assert path.stat().st_size > 100, name
    report = (quick_out / "report.md").read_text()
    assert "Table 1" in report and "Remark 7" in report and "1/Γ" in report
    res = Result.load(quick_out / "runs" / "paper-case1-direct")
    assert res.n_followers == 4 and res.dof == 2
    assert np.isfinite(res.metrics()["sync_error_rms_window"])


def test_table1_rows_carry_the_papers_column(quick_out):
    rows = list(csv.DictReader((quick_out / "table1.csv").open()))
    assert [float(r["kp"]) for r in rows] == [0.5 * k for k in range(1, 13)]
    assert float(rows[3]["paper"]) == pytest.approx(0.0314)
    assert np.isfinite(float(rows[3]["direct_rms"]))        # Kp = 2 was run
    assert rows[0]["direct_status"] == "missing"            # Kp = 0.5 was not


def test_example1_csv_is_the_exact_lyapunov_solution(quick_out):
    rows = list(csv.DictReader((quick_out / "example1.csv").open()))
    assert list(rows[0]) == ["kp", "kv", "lambda_max_p"]
    assert len(rows) == len(EXAMPLE1_KP) * len(EXAMPLE1_KV) == 1000
    rng = np.random.default_rng(0)
    for r in rng.choice(rows, size=25, replace=False):
        kp, kv = float(r["kp"]), float(r["kv"])
        A = np.array([[0.0, 1.0], [-kp, -kv]])
        P = scipy.linalg.solve_continuous_lyapunov(A.T, -5.0 * np.eye(2))
        assert np.abs(P @ A + A.T @ P + 5 * np.eye(2)).max() < 1e-10
        assert float(r["lambda_max_p"]) == pytest.approx(np.linalg.eigvalsh(P).max(), rel=1e-9)


def test_matlab_lyap_reading_has_the_same_eigenvalues():
    _, diff = example1_table()
    assert diff < 1e-9


def test_remark7_radius_is_consistent(quick_out):
    res = Result.load(quick_out / "runs" / "paper-case1-direct")
    b = remark7_bound(res)
    assert b["radius"] == pytest.approx(2 * b["lambda_max_P"] * b["chi0"] / b["lambda_min_Q"])
    assert b["chi0"] > 0


def _short_runs(quick: bool) -> list[RunSpec]:
    """Two 0.2 s runs instead of the reproduction's 26 (for the CLI test)."""
    common = ("sim.duration=0.2", "sim.dt=0.005")
    return [RunSpec("paper-case1-direct", "paper-case1", common),
            RunSpec("paper-case3", "paper-case3", common)]


def test_a_failed_run_is_reported_with_its_reason_and_exit_3(tmp_path, monkeypatch, capsys):
    # paper-case3 cannot save its result (a file is in the way of its folder; --resume
    # keeps it): a real error inside that run. The command still writes everything,
    # shows the reason in the report and the CSV, and exits with the documented status.
    monkeypatch.setattr("mrms.reproduce.paper.paper_runs", _short_runs)
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "paper-case3").write_text("in the way\n")
    code = main(["paper", "--quick", "--workers", "1", "--out", str(tmp_path), "--resume"])
    err = capsys.readouterr().err
    assert code == EXIT_RUNS_FAILED
    assert re.search(r"^mrms: error: 1 of 2 runs failed; first, paper-case3: OutputError: run "
                     r"folder .*paper-case3 is a regular file, not a folder", err, re.M), err
    cases = {r["run"]: r for r in csv.DictReader((tmp_path / "cases.csv").open())}
    assert cases["paper-case3"]["status"] == "error"
    assert cases["paper-case3"]["error"].startswith("OutputError: run folder ")
    assert cases["paper-case1-direct"]["status"] == "ok"
    assert cases["paper-case1-direct"]["error"] == ""
    report = (tmp_path / "report.md").read_text()
    assert "## Failed runs" in report and "**1 of 2 runs failed**" in report
    assert re.search(r"^\| paper-case3 \| OutputError: run folder .* is a regular file", report,
                     re.M)


def test_the_library_call_returns_the_failed_runs(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "table1-kp2-direct").write_text("in the way\n")
    done = reproduce_paper(tmp_path, quick=True, workers=1, progress=False,
                           only=["table1-kp2-direct"], resume=True)
    assert isinstance(done, Reproduction) and done.report == tmp_path / "report.md"
    # the prefix also selects the grid estimator's run, which succeeds
    assert done.n_runs == 2 and list(done.failed) == ["table1-kp2-direct"]
    assert done.failed["table1-kp2-direct"].startswith("OutputError: run folder ")
    row = list(csv.DictReader((tmp_path / "table1.csv").open()))[3]
    assert row["direct_status"] == "error" and row["direct_error"].startswith("OutputError")


def test_an_existing_reproduction_needs_resume_or_overwrite(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("mrms.reproduce.paper.paper_runs", _short_runs)
    out, doc = tmp_path / "out", tmp_path / "docs" / "repro.md"
    args = ["paper", "--quick", "--workers", "1", "--out", str(out), "--doc", str(doc)]
    assert main(args) == 0
    (out / "runs" / "stale-run").mkdir()
    before = doc.read_text()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f"--out {out} already holds a paper reproduction; pass --overwrite" in err
    assert "or --resume to reuse its runs" in err
    assert main([*args, "--resume"]) == 2  # the doc is still there
    assert f"--doc {doc} exists; pass --overwrite" in capsys.readouterr().err
    assert doc.read_text() == before
    assert main([*args, "--overwrite"]) == 0  # the old outputs go
    assert not (out / "runs" / "stale-run").exists()
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["paper-case1-direct",
                                                                 "paper-case3"]
    assert (tmp_path / "docs" / "repro" / "table1.csv").is_file()
