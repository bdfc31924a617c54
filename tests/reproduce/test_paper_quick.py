"""The quick reproduction writes its files (issue 4 acceptance), on a subset of runs."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import scipy.linalg

from mrms.reproduce import remark7_bound, reproduce_paper
from mrms.reproduce.example1 import EXAMPLE1_KP, EXAMPLE1_KV, example1_table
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
