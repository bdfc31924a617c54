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
    figure_joints,
    figure_leader_acc,
    figure_sync_error,
    figure_weights,
    plot_result,
)
from mrms.cli.main import main
from mrms.errors import ConfigError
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
          "joint_names": [f"j{k}" for k in range(nv)]}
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
    assert [p.name for p in paths] == [f"{stem}.png" for stem in FIGURES]
    assert set(FIGURES) == {"joints", "sync_error", "weights", "leader_acc", "torques"}
    for p in paths:
        img = matplotlib.image.imread(p)
        assert img.shape[0] > 200 and img.shape[1] > 600
        assert img[..., :3].std() > 0.05  # not blank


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
        assert leader.get_color() in ("k", (0.0, 0.0, 0.0, 1.0))
    assert axes[0].get_title() == "position" and axes[1].get_title() == "velocity"
    assert axes[2].get_ylabel().startswith("j1")


def test_continuous_joints_show_configuration_coordinates() -> None:
    fig = figure_joints(synthetic(nv=2, nq=3))
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 3 + 2
    assert fig.axes[0].get_title() == "configuration coordinates"
    assert fig.axes[4].get_ylabel() == "q[2]"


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
                 "--out", str(run)]) == 0
    capsys.readouterr()
    assert main(["plot", str(run)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(run / "plots" / f"{stem}.png") for stem in FIGURES]
    assert main(["plot", str(run), "--format", "svg", "--format", "pdf",
                 "--out", str(tmp_path / "figs")]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(
        f"{s}.{f}" for s in FIGURES for f in ("svg", "pdf"))


def test_mrms_plot_missing_folder_is_one_line(tmp_path: Path, capsys) -> None:
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mrms: error: ") and "no such result file" in err
