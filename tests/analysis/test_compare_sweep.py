"""``mrms compare`` / ``mrms plot A B`` and ``mrms plot SWEEP.csv`` (issue #19 items 1-2).

Numbers in the tables are checked against values recomputed here from the
files (the results' arrays, the CSV's rows); figures by their pixels.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from mrms.analysis.compare import compare_runs, comparison_table, run_labels
from mrms.analysis.sweep_plots import figure_sweep, plot_sweep, read_sweep, sweep_summary
from mrms.cli.main import EXIT_ERROR, main
from mrms.errors import ConfigError, ResultFileError
from mrms.results.result import Result


def _ink(png: Path) -> float:
    import matplotlib.image

    img = matplotlib.image.imread(png)[..., :3]
    return float(np.mean(np.any(img < 0.8, axis=2)))


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("runs")
    a, b = root / "neuro", root / "pd"
    assert main(["run", "paper-case1", "--duration", "0.6", "--quiet", "--out", str(a)]) in (0, 5)
    assert main(["run", "paper-case1", "--duration", "0.6", "--quiet", "--set", "controller=pd",
                 "--out", str(b)]) in (0, 5)
    return a, b


@pytest.fixture(scope="module")
def sweep_csv(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "kp.csv"
    assert main(["sweep", "paper-case1", "--grid", "controller.kp=1,3", "--grid",
                 "controller.kv=5,10", "--seeds", "3", "--set", "sim.duration=0.3",
                 "--workers", "1", "--quiet", "--out", str(out)]) == 0
    return out


# ---------------------------------------------------------------- compare
def test_compare_writes_figures_and_a_side_by_side_table(two_runs, tmp_path, capsys):
    a, b = two_runs
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| metric | neuro | pd | pd / neuro |" in printed
    names = sorted(p.name for p in out.iterdir())
    assert names == ["compare.csv", "compare.md", "compare_joint_errors.png",
                     "compare_sync_error.png"]
    for png in out.glob("*.png"):
        assert _ink(png) > 0.02, png
    rows = {r["metric"]: r for r in csv.DictReader((out / "compare.csv").open())}
    ra, rb = Result.load(a).metrics(), Result.load(b).metrics()
    for key in ("sync_error_rms_window", "control_effort_rms", "sync_error_final"):
        assert float(rows[key]["neuro"]) == ra[key] and float(rows[key]["pd"]) == rb[key]
        assert float(rows[key]["pd / neuro"]) == pytest.approx(rb[key] / ra[key], rel=1e-12)
    assert rows["controller"]["neuro"] == "neuro" and rows["controller"]["pd"] == "pd"
    assert rows["dt_s"]["pd / neuro"] == ""  # a setting, not an outcome


def test_plot_of_two_runs_is_the_comparison(two_runs, tmp_path, capsys):
    a, b = two_runs
    assert main(["plot", str(a), str(b), "--out", str(tmp_path / "c"), "--format", "svg"]) == 0
    assert {p.name for p in (tmp_path / "c").iterdir()} == {
        "compare_sync_error.svg", "compare_joint_errors.svg", "compare.md", "compare.csv"}


def test_compare_overlays_one_line_per_run_in_the_run_palette(two_runs):
    from mrms.analysis.compare import figure_compare_joint_errors, figure_compare_sync_error
    from mrms.palette import run_colors

    results = [Result.load(p) for p in two_runs]
    fig = figure_compare_sync_error(results, ["a", "b"])
    lines = fig.axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["a", "b"]
    np.testing.assert_allclose([ln.get_color() for ln in lines], run_colors(2))
    np.testing.assert_allclose(lines[1].get_ydata(), results[1].sync_error_norm())
    joints = figure_compare_joint_errors(results, ["a", "b"])
    assert len(joints.axes) == 2 and all(len(ax.get_lines()) == 2 for ax in joints.axes)
    e1 = np.sqrt(np.sum(results[0].e_p[:, :, 1] ** 2, axis=1))
    y = np.asarray(joints.axes[1].get_lines()[0].get_ydata())
    np.testing.assert_allclose(y[e1 > 0], e1[e1 > 0])


def test_compare_refusals_and_labels(two_runs, tmp_path):
    results = [Result.load(p) for p in two_runs]
    with pytest.raises(ConfigError, match=r"compare needs at least two runs, got 1"):
        compare_runs(results[:1], tmp_path)
    assert run_labels(["/x/a/run", "/y/b/run"]) == ["a/run", "b/run"]
    assert run_labels(["/x/run", "/x/run"]) == ["run", "run (2)"]
    header, rows = comparison_table(results, ["a", "b"])
    assert header == ["metric", "a", "b", "b / a"]
    assert all(len(r) == 4 for r in rows)


def test_compare_of_runs_with_different_joint_counts_says_which_were_left_out(two_runs,
                                                                               tmp_path):
    assert main(["run", "ur5x5", "--duration", "0.05", "--quiet", "--out",
                 str(tmp_path / "panda")]) in (0, 5)
    results = [Result.load(two_runs[0]), Result.load(tmp_path / "panda")]
    from mrms.analysis.compare import figure_compare_joint_errors

    fig = figure_compare_joint_errors(results, ["paper", "panda"])
    assert any("not shown (other joint count): panda" in t.get_text() for t in fig.axes[0].texts)


# ------------------------------------------------------------------ sweeps
def test_sweep_csv_is_read_as_data_with_its_axes(sweep_csv):
    data = read_sweep(sweep_csv)
    assert data.axes == ["controller.kp", "controller.kv"]
    assert len(data.rows) == 12 and data.values("controller.kp") == [1, 3]
    assert "sync_error_rms_window" in data.metrics


def test_one_axis_mean_and_95_interval_match_an_independent_computation(sweep_csv):
    from scipy import stats

    data = read_sweep(sweep_csv)
    summary = sweep_summary(data, "sync_error_rms_window", ["controller.kp"])
    with sweep_csv.open() as fh:
        raw = list(csv.DictReader(fh))
    for s in summary:
        vals = [float(r["sync_error_rms_window"]) for r in raw
                if float(r["controller.kp"]) == s["controller.kp"] and r["status"] == "ok"]
        assert s["ok"] == len(vals) == 6
        lo, hi = stats.t.interval(0.95, len(vals) - 1, loc=np.mean(vals), scale=stats.sem(vals))
        assert s["mean"] == pytest.approx(np.mean(vals), rel=1e-12)
        assert (s["ci95_low"], s["ci95_high"]) == pytest.approx((lo, hi), rel=1e-9)


def test_mrms_plot_sweep_csv_draws_a_heatmap_and_a_line(sweep_csv, tmp_path):
    assert main(["plot", str(sweep_csv), "--out", str(tmp_path / "h")]) == 0
    png = tmp_path / "h" / "sweep_sync_error_rms_window.png"
    assert _ink(png) > 0.3  # a heatmap fills its axes
    fig = figure_sweep(read_sweep(sweep_csv), "sync_error_rms_window")
    (image,) = fig.axes[0].get_images()
    assert image.get_array().shape == (2, 2)
    assert main(["plot", str(sweep_csv), "--axes", "controller.kv", "--metric",
                 "control_effort_rms", "--out", str(tmp_path / "l")]) == 0
    line = tmp_path / "l" / "sweep_control_effort_rms.png"
    assert 0.01 < _ink(line) < 0.5
    table = (tmp_path / "l" / "sweep_control_effort_rms.md").read_text()
    assert "| controller.kv | runs | ok | failed | mean |" in table


def test_sweep_refusals_name_the_choices(sweep_csv, tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"kp\.csv: metric must be one of \['sync_error_rms_"
                                          r"window', .*'wall_time_s'\], got 'rms'$"):
        plot_sweep(sweep_csv, tmp_path, metric="rms")
    with pytest.raises(ConfigError, match=r"got 'sync_eror_rms_window' \(did you mean "
                                          r"'sync_error_rms_window'\?\)"):
        plot_sweep(sweep_csv, tmp_path, metric="sync_eror_rms_window")
    with pytest.raises(ConfigError, match=r"axes must be one or two of the swept keys "
                                          r"\['controller.kp', 'controller.kv'\]"):
        plot_sweep(sweep_csv, tmp_path, axes=["seed"])
    bad = tmp_path / "other.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ResultFileError, match=r"not a sweep table written by `mrms sweep`"):
        read_sweep(bad)
    with pytest.raises(ResultFileError, match=r"is a table, not a result file .*mrms plot FILE"):
        Result.load(sweep_csv)
    assert main(["plot", str(sweep_csv), str(sweep_csv)]) == EXIT_ERROR
    assert "plot one sweep table at a time" in capsys.readouterr().err


def test_failed_runs_are_counted_not_averaged(sweep_csv, tmp_path):
    rows = list(csv.DictReader(sweep_csv.open()))
    rows[0]["status"] = "diverged"
    rows[0]["sync_error_rms_window"] = "nan"
    edited = tmp_path / "edited.csv"
    with edited.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    data = read_sweep(edited)
    first = sweep_summary(data, "sync_error_rms_window", ["controller.kp", "controller.kv"])[0]
    assert (first["runs"], first["ok"], first["failed"]) == (3, 2, 1)
    assert math.isfinite(first["mean"])
    fig = figure_sweep(data, "sync_error_rms_window")
    assert any("1 failed" in t.get_text() for t in fig.axes[0].texts)
