"""Every example in examples/ runs headless in its short mode, and its outputs are checked.

The short mode is the environment variable ``MRMS_EXAMPLE_QUICK=1``; outputs go
to ``MRMS_EXAMPLE_OUT`` (examples/README.md states the contract). Each example
has its own test below: the files it writes, the figures (not blank, several
colours), the numbers it prints against an independent computation where there
is one. ``test_every_example_has_its_own_test`` keeps new examples from going
unchecked.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
EXAMPLES = sorted(EXAMPLES_DIR.glob("*.py"))
# Seconds one example may take in its short mode on a loaded 2-core machine (a hang
# guard, not a speed assertion).
EXAMPLE_TIMEOUT_S = 600


def run_example(name: str, out: Path, *args: str, quick: bool = True, status: int = 0
                ) -> subprocess.CompletedProcess[str]:
    """Run ``examples/name`` headless with its outputs in ``out``; check its exit status."""
    env = {**os.environ, "MRMS_EXAMPLE_OUT": str(out), "MPLBACKEND": "Agg"}
    env.pop("MRMS_EXAMPLE_QUICK", None)
    if quick:
        env["MRMS_EXAMPLE_QUICK"] = "1"
    proc = subprocess.run([sys.executable, str(EXAMPLES_DIR / name), *args], cwd=out, env=env,
                          capture_output=True, text=True, timeout=EXAMPLE_TIMEOUT_S, check=False)
    assert proc.returncode == status, (f"{name} exited {proc.returncode}:\n{proc.stdout}\n"
                                       f"{proc.stderr}")
    return proc


def assert_figure(path: Path, *, min_colours: int = 3) -> None:
    """A real plot: a PNG of some size, with ink on it but not only ink, in several colours."""
    import matplotlib.image

    assert path.is_file() and path.stat().st_size > 0, f"{path.name} was not written"
    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and img.shape[0] >= 200 and img.shape[1] >= 300, img.shape
    rgb = np.round(img[..., :3] * 255).astype(np.uint8)
    ink = (rgb < 230).any(axis=-1)
    assert 0.01 < ink.mean() < 0.9, f"{path.name}: {ink.mean():.1%} of the pixels are drawn"
    # colours used by at least 20 pixels (curves, not antialiasing fringes)
    colours, counts = np.unique(rgb.reshape(-1, 3), axis=0, return_counts=True)
    strong = colours[counts >= 20]
    chroma = strong.max(axis=1).astype(int) - strong.min(axis=1)
    assert (chroma > 60).sum() >= min_colours - 1, f"{path.name}: too few colours drawn"


def test_assert_figure_rejects_blank_and_one_colour_images(tmp_path: Path) -> None:
    """Positive control: the figure check catches an empty plot and a plain rectangle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.set_axis_off()
    fig.savefig(tmp_path / "blank.png")
    ax.fill_between([0, 1], [0, 0], [1, 1], color="black")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_position((0, 0, 1, 1))
    fig.savefig(tmp_path / "black.png")
    plt.close(fig)
    for name in ("blank.png", "black.png"):
        with pytest.raises(AssertionError):
            assert_figure(tmp_path / name)


def test_examples_exist_and_are_indexed() -> None:
    assert EXAMPLES, "examples/ has no scripts"
    index = (EXAMPLES_DIR / "README.md").read_text(encoding="utf-8")
    for path in EXAMPLES:
        assert path.name in index, f"{path.name} is not listed in examples/README.md"
        assert f"python examples/{path.name}" in index, f"{path.name}: no command in the index"
        figure = f"figures/{path.stem}.png"
        assert f"]({figure})" in index, f"{path.name}: examples/README.md shows no {figure}"
        assert (EXAMPLES_DIR / figure).is_file(), f"examples/{figure} is missing"


def test_every_figure_has_a_regenerating_command() -> None:
    """examples/figures/regenerate.py knows every example's figure, and nothing else."""
    from tests._scripts import load_script

    module = load_script(EXAMPLES_DIR / "figures" / "regenerate.py")
    assert set(module.FIGURES) == {p.stem for p in EXAMPLES}
    shown = {p.stem for p in (EXAMPLES_DIR / "figures").glob("*.png")}
    assert shown == set(module.FIGURES), "examples/figures/ holds a PNG no example makes"


def test_every_example_has_its_own_test() -> None:
    source = Path(__file__).read_text(encoding="utf-8")
    for path in EXAMPLES:
        stem = path.stem
        assert f"def test_{stem}(" in source, f"{path.name} has no test_{stem} here"


def _number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in the output:\n{text}"
    return float(match.group(1))


# ---------------------------------------------------------------------------- the examples

def test_high_dof_team(tmp_path: Path) -> None:
    proc = run_example("high_dof_team.py", tmp_path)
    for law in ("neuro", "pd"):
        rms = _number(rf"{law}: RMS ‖𝔼‖ over the second half ([0-9.e+-]+)", proc.stdout)
        assert math.isfinite(rms) and rms > 0
    assert "diverged True" not in proc.stdout
    assert_figure(tmp_path / "high_dof_team.png")


def _case1_reference(duration: float):
    import mrms

    exp = mrms.get_scenario("paper-case1").with_overrides([f"sim.duration={duration}"])
    return mrms.run_experiment(exp)


def _assert_same_run(path: Path, duration: float, stdout: str | None = None) -> None:
    """The run saved at ``path`` is ``paper-case1`` of that duration, array for array."""
    from mrms import Result
    from mrms.results.result import ARRAY_KEYS

    got, ref = Result.load(path), _case1_reference(duration)
    for key in ARRAY_KEYS:        # the same computation: bit for bit
        np.testing.assert_array_equal(getattr(got, key), getattr(ref, key), err_msg=key)
    if stdout is not None:  # and the example printed the scenario's numbers
        m = ref.metrics()
        assert (f"RMS {m['sync_error_rms_window']:.4g}, max {m['sync_error_max_window']:.4g}"
                in stdout)


def test_paper_case1(tmp_path: Path) -> None:
    """Built from objects, it is exactly the scenario ``mrms run paper-case1`` runs."""
    proc = run_example("paper_case1.py", tmp_path)
    _assert_same_run(tmp_path / "case1", 2.0, proc.stdout)
    assert "diverged: False" in proc.stdout
    assert_figure(tmp_path / "paper_case1.png")


@pytest.mark.slow
def test_paper_case1_full_length(tmp_path: Path) -> None:
    proc = run_example("paper_case1.py", tmp_path, quick=False)
    _assert_same_run(tmp_path / "case1", 20.0, proc.stdout)


def test_custom_law(tmp_path: Path) -> None:
    from mrms import Result

    proc = run_example("custom_law.py", tmp_path)
    neuro, custom = Result.load(tmp_path / "neuro"), Result.load(tmp_path / "saturated_pd")
    assert custom.metadata["controller"]["name"] == "saturated_pd"
    assert custom.metadata["controller"]["delta"] == 0.5
    assert not neuro.diverged and not custom.diverged
    assert np.all(np.isfinite(custom.tau))
    # the printed table is `mrms compare`'s: both runs' metrics and their ratio
    for key in ("sync_error_rms_window", "control_effort_rms"):
        row = re.search(rf"^\| {key} \| (\S+) \| (\S+) \| (\S+) \|$", proc.stdout, re.M)
        assert row, proc.stdout
        a, b = neuro.metrics()[key], custom.metrics()[key]
        assert float(row.group(1)) == pytest.approx(a, rel=1e-3)
        assert float(row.group(2)) == pytest.approx(b, rel=1e-3)
        assert float(row.group(3)) == pytest.approx(b / a, rel=2e-3)
    assert (tmp_path / "compare" / "compare.csv").is_file()
    # no networks: it cannot learn the 20 % model error the neuro law learns
    assert custom.metrics()["sync_error_rms_window"] > 2 * neuro.metrics()["sync_error_rms_window"]
    assert_figure(tmp_path / "compare" / "compare_sync_error.png")
    assert_figure(tmp_path / "compare" / "compare_joint_errors.png")


def test_sweep_from_python(tmp_path: Path) -> None:
    from mrms.sweep import read_table

    proc = run_example("sweep_from_python.py", tmp_path)
    _, local = read_table(tmp_path / "local.csv")
    assert len(local) == 4 and {r["status"] for r in local} == {"ok"}
    assert sorted({float(r["controller.kp"]) for r in local}) == [1.0, 4.0]
    assert "4 rows; columns: point, replica, controller.kp" in proc.stdout
    for kp in (1, 4):  # the printed summary: runs, ok, failed, mean over the seeds
        vals = [float(r["sync_error_rms_window"]) for r in local if float(r["controller.kp"]) == kp]
        row = re.search(rf"^\| {kp} \| 2 \| 2 \| 0 \| (\S+) \|", proc.stdout, re.M)
        assert row, proc.stdout
        assert float(row.group(1)) == pytest.approx(np.mean(vals), rel=1e-3)
    assert_figure(tmp_path / "plots" / "sweep_sync_error_rms_window.png", min_colours=2)
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        pytest.skip("dask[distributed] is not installed (pip install 'mrms[cluster]'): "
                    "the Dask half of the example was not run")
    _, dask = read_table(tmp_path / "dask.csv")
    drop = ("wall_time_s",)
    assert ([{k: v for k, v in r.items() if k not in drop} for r in dask]
            == [{k: v for k, v in r.items() if k not in drop} for r in local])


def _corpus(entry_id: str) -> Path:
    """The vendor file of a corpus entry; skips with the reason when the corpus is not fetched."""
    from tests.corpus import entries, require

    (entry,) = [e for e in entries() if e.id == entry_id]
    require(entry)
    return entry.file


def _check_own_arm_run(name: str, out: Path, stdout: str, joints: int) -> None:
    from mrms import Result

    result = Result.load(out / "run")
    assert result.dof == joints and result.n_followers == 4
    assert np.all(np.isfinite(result.e_p)) and not result.diverged
    rms = _number(r"RMS ‖𝔼‖ over the second half ([0-9.e+-]+)", stdout)
    assert rms == pytest.approx(result.metrics()["sync_error_rms_window"], rel=1e-3)
    # the arm-aware defaults synchronize this vendor arm even in the 2 s run, and the
    # printed verdict is the saved run's
    verdict = result.verdict()
    assert verdict.synchronized, verdict.describe()
    assert verdict.describe() in stdout
    html = (out / "replay.html").read_text(encoding="utf-8")
    assert len(html) > 100_000 and "<html" in html.lower()
    assert_figure(out / f"{name}.png")


@pytest.mark.parametrize("name", ["own_urdf_team.py", "own_mjcf_team.py"])
def test_own_arm_examples_refuse_a_missing_file(name: str, tmp_path: Path) -> None:
    proc = run_example(name, tmp_path, str(tmp_path / "nothing.xml"), status=2)
    assert "does not exist" in proc.stderr and "tests/corpus/fetch.py" in proc.stderr


def test_own_urdf_team(tmp_path: Path) -> None:
    """The default arm is the corpus's pybullet KUKA iiwa (run without an argument)."""
    path = _corpus("pybullet/kuka_iiwa")
    proc = run_example("own_urdf_team.py", tmp_path)
    assert proc.stdout.startswith(f"{path.stem}: 7 joints")
    assert "lbr_iiwa_joint_7" in proc.stdout and "static-base" in proc.stdout
    _check_own_arm_run("own_urdf_team", tmp_path, proc.stdout, 7)


def test_own_mjcf_team(tmp_path: Path) -> None:
    """The default arm is the corpus's robosuite xArm 7 (MJCF, effort limits from actuators)."""
    import mrms
    from mrms.results.result import ARRAY_KEYS

    _corpus("robosuite/xarm7")
    proc = run_example("own_mjcf_team.py", tmp_path)
    assert proc.stdout.startswith("xarm7: 7 joints")
    assert "[N·m]: [80.0, 80.0, 80.0, 80.0, 80.0, 80.0, 80.0]" in proc.stdout
    _check_own_arm_run("own_mjcf_team", tmp_path, proc.stdout, 7)
    # the TOML it wrote is the same run: `mrms run experiment.toml` gives the same arrays
    again = mrms.run_experiment(mrms.load_experiment_file(tmp_path / "experiment.toml"))
    saved = mrms.Result.load(tmp_path / "run")
    for key in ARRAY_KEYS:
        np.testing.assert_array_equal(getattr(again, key), getattr(saved, key), err_msg=key)


def test_delays_and_failures(tmp_path: Path) -> None:
    from mrms import Result

    proc = run_example("delays_and_failures.py", tmp_path)
    runs = {name: Result.load(tmp_path / name)
            for name in ("ideal", "delay", "loss", "switching", "failure")}
    # the ideal network changes nothing: exactly the scenario without a network
    _assert_same_run(tmp_path / "ideal", 2.0)
    ideal = runs["ideal"]
    for name, run in runs.items():
        m = run.metrics()
        row = re.search(rf"^{name}\s+(\S+)\s+(\S+)\s", proc.stdout, re.M)
        assert row, proc.stdout
        assert float(row.group(1)) == pytest.approx(m["sync_error_rms_window"], rel=1e-3)
        assert np.all(np.isfinite(run.e_p)) and not run.diverged
        if name != "ideal":
            assert not np.array_equal(run.e_p, ideal.e_p), f"{name} changed nothing"
    nets = {name: run.summary()["network"] for name, run in runs.items()}
    assert nets["delay"]["delay_mean_s"] == pytest.approx(0.05)
    assert nets["delay"]["age_mean_s"] >= 0.05
    assert 0.28 < nets["loss"]["lost_fraction"] < 0.32
    switching = nets["switching"]
    assert switching["jointly_connected"] and switching["connected_time_fraction"] < 1
    # the failure (leader -> follower 3 from 0.5 s to 1 s): until the link goes down the run
    # departs from the ideal one only by the network's once-per-step sampling (measured
    # 3.2e-4 rad, against 0.065 rad while it is down: 200x); follower 3 errs more meanwhile
    t, fail = ideal.t, runs["failure"]
    gap = np.abs(fail.e_p - ideal.e_p).max(axis=(1, 2))
    assert gap[t < 0.5].max() < 0.05 * gap[(t >= 0.5) & (t < 1.0)].max()
    down = (t >= 0.5) & (t < 1.0)
    err3 = [np.linalg.norm(r.e_p[down, 2], axis=1).mean() for r in (fail, ideal)]
    assert err3[0] > 1.2 * err3[1], err3
    assert_figure(tmp_path / "delays_and_failures.png", min_colours=5)


@pytest.mark.slow  # 69 s in headless Chromium (tests/viz renders an MP4 by default)
def test_replay_and_video(tmp_path: Path) -> None:
    import shutil

    from PIL import Image, ImageSequence

    from mrms import Result
    from mrms.viz import export_html

    if shutil.which("chromium") is None:
        pytest.skip("Chromium is not installed (apt-get install chromium; .ci/run does): "
                    "the example renders its video in headless Chromium")
    proc = run_example("replay_and_video.py", tmp_path)
    result = Result.load(tmp_path / "run")
    assert result.metadata["scenario"] == "paper-case1" and result.t[-1] == pytest.approx(1.0)
    # the page is the run's replay with the leader's ghosts: 4 more copies of the leader
    # than the same page without them
    page = tmp_path / "replay.html"
    plain = export_html(result, tmp_path / "plain.html")
    assert "<html" in page.read_text(encoding="utf-8")[:2000].lower()
    assert page.stat().st_size > plain.stat().st_size + 10_000
    # the video: 1 s at 5 fps, 480 x 300, and the arms move between frames
    with Image.open(tmp_path / "replay.gif") as gif:
        frames = [np.asarray(f.convert("RGB"), dtype=float) for f in ImageSequence.Iterator(gif)]
    assert len(frames) >= 5 and frames[0].shape == (300, 480, 3)
    assert np.abs(frames[-1] - frames[0]).mean() > 0.5
    assert f"{len(frames)} frames of 480 x 300 px" in proc.stdout
    # the still is the middle frame
    still = np.asarray(Image.open(tmp_path / "replay_and_video.png").convert("RGB"), dtype=float)
    np.testing.assert_allclose(still, frames[len(frames) // 2], atol=1.0)
    assert_figure(tmp_path / "replay_and_video.png")
