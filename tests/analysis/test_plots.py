"""Standard figures: files written, what each axis shows, headless, error messages."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrms.analysis.plots import (
    FIGURES,
    TABLES,
    figure_joints,
    figure_leader_acc,
    figure_sync_error,
    figure_topology,
    figure_torques,
    figure_weights,
    plot_result,
)
from mrms.cli.main import main
from mrms.errors import ConfigError
from mrms.palette import LEADER_COLOR, follower_colors, team_colors
from mrms.results.result import Result


def synthetic(T: int = 200, n: int = 3, nv: int = 2, nq: int | None = None, *,
              networks: bool = True, diverged: bool = False) -> Result:
    """A result with known curves (no simulation)."""
    nq = nq or nv
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 2.0, T)
    q = np.sin(t)[:, None, None] + 0.01 * rng.standard_normal((T, n + 1, nq))
    dq = np.cos(t)[:, None, None] + 0.01 * rng.standard_normal((T, n + 1, nv))
    e_p = np.exp(-t)[:, None, None] * np.ones((T, n, nv))
    if T:
        e_p[-1] = 0.0  # exact zero: must survive the log axis
    md = {"scenario": "synthetic", "controller": {"name": "neuro" if networks else "pd"},
          "joint_names": [f"j{k}" for k in range(nv)],
          # a binary tree: the leader talks to followers 1 and 2, follower k to k + 2
          "topology": {"n_followers": n, "edges": [[0, k, 1.0] for k in (1, 2) if k <= n]
                       + [[k, k + 2, 1.0] for k in range(1, n - 1)]}}
    if diverged:
        md.update(diverged=True, divergence={"time": 1.25})
    return Result(t=t, q=q, dq=dq, tau=rng.standard_normal((T, n + 1, nv)), e_p=e_p,
                  e_v=0.5 * e_p, H=np.eye(n), b=np.ones(n), q_desired=q[:, 0, :],
                  leader_acc=-np.sin(t)[:, None] * np.ones((T, nv)),
                  leader_acc_est=(np.zeros((T, nv)) if networks else np.full((T, nv), np.nan)),
                  theta_f_norm=(np.outer(t, np.arange(1, n + 1)) if networks
                                else np.zeros((T, n))),
                  theta_l_norm=t if networks else np.zeros(T), metadata=md)


def _texts(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def test_plot_result_writes_every_standard_figure(tmp_path: Path) -> None:
    import matplotlib.image

    paths = plot_result(synthetic(), tmp_path / "plots")
    assert [p.name for p in paths] == [f"{stem}.png" for stem in FIGURES] + list(TABLES)
    assert set(FIGURES) == {"joints", "sync_error", "weights", "leader_acc", "torques",
                            "topology"}
    for p in paths[:len(FIGURES)]:
        img = matplotlib.image.imread(p)
        assert img.shape[0] > 200 and img.shape[1] > 400
        assert img[..., :3].std() > 0.05  # not blank


def test_figures_and_tables_get_the_umasks_mode(tmp_path: Path) -> None:
    # written through results._atomic, which sets 0666 & ~umask (mkstemp alone gives 0600)
    old = os.umask(0o027)
    try:
        paths = plot_result(synthetic(), tmp_path / "plots")
    finally:
        os.umask(old)
    assert {p.stat().st_mode & 0o777 for p in paths} == {0o640}


def test_pdf_and_svg_on_request_and_pdf_is_reproducible(tmp_path: Path) -> None:
    res = synthetic()
    paths = plot_result(res, tmp_path / "a", formats=("pdf", "svg"))
    assert [p.suffix for p in paths[:2]] == [".pdf", ".svg"]
    assert paths[0].read_bytes().startswith(b"%PDF")
    assert b"<svg" in paths[1].read_bytes()[:2000]
    again = plot_result(res, tmp_path / "b", formats=("pdf",))
    assert again[0].read_bytes() == paths[0].read_bytes()


def test_joints_leader_dashed_followers_solid_per_joint() -> None:
    fig = figure_joints(synthetic(n=3, nv=2))
    axes = fig.axes
    assert len(axes) == 4  # 2 joints x (position, velocity)
    for ax in axes:
        styles = [ln.get_linestyle() for ln in ax.get_lines()]
        assert styles.count("--") == 1 and styles.count("-") == 3
        leader = next(ln for ln in ax.get_lines() if ln.get_linestyle() == "--")
        assert tuple(leader.get_color()[:3]) == LEADER_COLOR  # the palette's gold
    assert axes[0].get_title() == "position" and axes[1].get_title() == "velocity"
    assert axes[2].get_ylabel().startswith("j1")


def test_continuous_joints_show_configuration_coordinates() -> None:
    fig = figure_joints(synthetic(nv=2, nq=3))
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 3 + 2
    assert fig.axes[0].get_title() == "configuration coordinates"
    assert fig.axes[4].get_ylabel() == "q[2]\n[–]"


def test_sync_error_is_log_scale_and_survives_zeros() -> None:
    fig = figure_sync_error(synthetic(n=3))
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    lines = ax.get_lines()
    assert len(lines) == 3 + 1
    assert lines[-1].get_label() == "‖𝔼(t)‖ (all followers)"
    for ln in lines:
        y = np.asarray(ln.get_ydata())
        assert np.all(np.isfinite(y) & (y > 0))


def test_controllers_without_networks_say_so() -> None:
    res = synthetic(networks=False)
    assert "this controller has no adaptive networks" in _texts(figure_weights(res))
    acc = figure_leader_acc(res)
    assert any("does not estimate" in t for t in _texts(acc))
    assert all(len(ax.get_lines()) == 1 for ax in acc.axes)
    est = figure_leader_acc(synthetic())
    assert all(len(ax.get_lines()) == 2 for ax in est.axes)


def test_many_followers_share_one_legend_entry_and_long_runs_are_strided() -> None:
    fig = figure_joints(synthetic(T=20_000, n=20))
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert labels == ["followers 1–20", "leader"]
    assert max(len(ln.get_xdata()) for ln in fig.axes[0].get_lines()) <= 4000


def test_diverged_runs_are_flagged_in_titles() -> None:
    fig = figure_sync_error(synthetic(diverged=True))
    assert "DIVERGED at t = 1.25 s" in fig.get_suptitle()


def test_errors_name_the_problem(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"plot formats must be among \['png', 'pdf', 'svg'\], "
                                          r"got \['jpg'\]"):
        plot_result(synthetic(), tmp_path, formats=("jpg",))
    with pytest.raises(ConfigError, match=r"the result holds no samples; nothing to plot"):
        plot_result(synthetic(T=0), tmp_path)


def test_headless_no_pyplot_and_lazy_matplotlib(tmp_path: Path) -> None:
    """No display, no MPLBACKEND: figures are still written, and pyplot is never imported."""
    here, out = str(Path(__file__).parent), str(tmp_path)
    code = (
        "import sys\n"
        "import mrms.analysis\n"
        "assert 'matplotlib' not in sys.modules, 'imported at import time'\n"
        f"sys.path.insert(0, {here!r})\n"
        "from test_plots import synthetic\n"
        f"mrms.analysis.plot_result(synthetic(), {out!r})\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    assert len(list(tmp_path.glob("*.png"))) == len(FIGURES)


def test_mrms_plot_on_a_real_run(tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    assert main(["run", "paper-case1", "--duration", "0.1", "--dt", "0.005", "--quiet",
                 "--out", str(run)]) == 5  # saved; 0.1 s is too short to synchronize
    capsys.readouterr()
    assert main(["plot", str(run)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(run / "plots" / f"{stem}.png") for stem in FIGURES] + [
        str(run / "plots" / t) for t in TABLES]
    assert main(["plot", str(run), "--format", "svg", "--format", "pdf",
                 "--out", str(tmp_path / "figs")]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(
        [f"{s}.{f}" for s in FIGURES for f in ("svg", "pdf")] + list(TABLES))


def test_mrms_plot_missing_folder_is_one_line(tmp_path: Path, capsys) -> None:
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mrms: error: ") and "no such result file" in err


# --------------------------------------------------- publication-ready (#19 item 3)
def _render(fig) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(np.int16)


@pytest.mark.parametrize("make", list(FIGURES.values()), ids=list(FIGURES))
def test_every_figure_has_content_units_and_legends_outside_the_data(make) -> None:
    res = synthetic(n=3, nv=2)
    fig = make(res)
    img = _render(fig)
    ink = np.any(img < 200, axis=2)  # anything clearly darker than the white page
    assert ink.mean() > 0.01, f"{make.__name__}: nearly blank ({ink.mean():.3%} ink)"
    # ink spread over the page: several rows and columns of it, not a lone title
    assert ink.any(axis=0).mean() > 0.3 and ink.any(axis=1).mean() > 0.3
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        if ax.get_visible() and ax.get_ylabel():
            assert "[" in ax.get_ylabel(), f"{make.__name__}: no unit in {ax.get_ylabel()!r}"
        if ax.get_visible() and ax.get_xlabel():
            assert ax.get_xlabel() == "t [s]"
    for legend in fig.legends:  # outside every axes box: never over a curve
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            if ax.get_visible():
                assert not box.overlaps(ax.get_window_extent(renderer)), make.__name__


def test_units_follow_the_recorded_joint_kinds() -> None:
    res = synthetic(n=2, nv=2)
    res.metadata["joint_kinds"] = ["revolute", "prismatic"]
    joints = figure_joints(res)
    assert joints.axes[0].get_ylabel() == "j0\n[rad]" and joints.axes[2].get_ylabel() == "j1\n[m]"
    assert joints.axes[3].get_ylabel() == "j1\n[m/s]"
    torques = figure_torques(res)
    assert [a.get_ylabel().split("\n")[1] for a in torques.axes] == ["[N·m]", "[N]"]
    acc = figure_leader_acc(res)
    assert acc.axes[1].get_ylabel().endswith("[m/s²]")


def test_one_palette_for_plots_topology_and_replay() -> None:
    from mrms.viz.replay import team_colors as replay_colors

    res = synthetic(n=4, nv=2)
    ax = figure_sync_error(res).axes[0]
    followers = [ln for ln in ax.get_lines() if ln.get_label().startswith("follower")]
    np.testing.assert_allclose([ln.get_color()[:3] for ln in followers], follower_colors(4))
    (nodes,) = [c for c in figure_topology(res).axes[0].collections
                if c.get_gid() == "topology-nodes"]
    np.testing.assert_allclose(nodes.get_facecolors()[:, :3], team_colors(5), atol=1e-6)
    np.testing.assert_allclose(replay_colors(5), team_colors(5))
    assert tuple(team_colors(5)[0]) == LEADER_COLOR


def test_dpi_scales_raster_figures_and_bad_values_are_refused(tmp_path: Path) -> None:
    import matplotlib.image

    res = synthetic()
    (lo,) = [p for p in plot_result(res, tmp_path / "lo", dpi=50, tables=False)
             if p.stem == "sync_error"]
    (hi,) = [p for p in plot_result(res, tmp_path / "hi", dpi=200, tables=False)
             if p.stem == "sync_error"]
    assert matplotlib.image.imread(hi).shape[1] == pytest.approx(
        4 * matplotlib.image.imread(lo).shape[1], rel=0.02)
    with pytest.raises(ConfigError, match=r"dpi must be a number in \(0, 1200\], got 0"):
        plot_result(res, tmp_path, dpi=0)


def test_follower_table_holds_each_followers_metrics(tmp_path: Path) -> None:
    import csv

    res = synthetic(n=3, nv=2)
    md, csv_path = [p for p in plot_result(res, tmp_path) if p.name in TABLES]
    rows = list(csv.DictReader(csv_path.open()))
    assert [r["follower"] for r in rows] == ["1", "2", "3", "all"]
    per = res.per_follower_metrics()
    for i in range(3):  # recomputed here from the arrays, independently of the table code
        mask = res.t >= 0.5 * res.t[-1] - 1e-12
        e = np.sqrt(np.sum(res.e_p[mask, i] ** 2, axis=1) + np.sum(res.e_v[mask, i] ** 2, axis=1))
        assert float(rows[i]["sync_error_rms_window"]) == pytest.approx(np.sqrt(np.mean(e**2)))
        assert float(rows[i]["sync_error_max_window"]) == pytest.approx(e.max())
        assert float(rows[i]["control_effort_rms"]) == per["control_effort_rms"][i]
    assert float(rows[3]["sync_error_rms_window"]) == pytest.approx(
        res.metrics()["sync_error_rms_window"])
    text = md.read_text()
    assert "| follower | arm | RMS ‖[e_p, e_v]‖, 2nd half [rad, rad/s] |" in text
    assert text.count("\n| ") == 5  # header + 3 followers + team
