"""No noise around mrms's one line (issue 16, item 8): urdfdom's ``Error:`` lines are
captured into the message, long messages are cut in the middle, a text file given as
a result is called a text file (``test_result_bombs.py`` covers that one)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mrms.cli.main import MAX_MESSAGE_CHARS, _bounded

_I = ('<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" '
      'iyz="0"/></inertial>')
#: urdfdom rejects the damping value, printing three "Error:" lines on fd 2
BAD_DAMPING = (f'<robot name="r"><link name="a">{_I}</link><link name="b">{_I}</link>'
               '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
               '<axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="0" upper="1"/>'
               '<dynamics damping="abc"/></joint></robot>')


def test_urdfdom_errors_go_into_the_one_line(tmp_path: Path) -> None:
    path = tmp_path / "damp.urdf"
    path.write_text(BAD_DAMPING)
    proc = subprocess.run([sys.executable, "-m", "mrms.cli.main", "inspect", str(path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(f"mrms: error: {path}: Pinocchio could not build a model: ")
    assert proc.stderr.rstrip().endswith("(urdfdom: damping value (abc) is not a valid float)")
    assert "joint.cpp" not in proc.stderr


def test_the_noise_is_there_without_the_capture() -> None:
    """Positive control: Pinocchio's parser itself prints urdfdom's lines on fd 2."""
    pytest.importorskip("pinocchio")
    code = ("import pinocchio as pin, sys\ntry:\n    pin.buildModelFromXML(sys.argv[1])\n"
            "except Exception:\n    pass\n")
    proc = subprocess.run([sys.executable, "-c", code, BAD_DAMPING], capture_output=True,
                          text=True, timeout=300)
    assert "Error:" in proc.stderr and "damping value (abc)" in proc.stderr


def test_long_messages_keep_their_start_and_end() -> None:
    short = "x" * MAX_MESSAGE_CHARS
    assert _bounded(short) == short
    long = "start " + "y" * 300_000 + " end"
    cut = _bounded(long)
    assert len(cut) < MAX_MESSAGE_CHARS
    assert cut.startswith("start yyy") and cut.endswith("yyy end")
    assert "[... 298210 characters cut; MRMS_DEBUG=1 shows all ...]" in cut


EDGE_RUNS = {  # runs whose metrics and plots could divide by zero or meet NaN
    "one-step": ["--duration", "0.001", "--dt", "0.001"],
    "no-error": ["--set", "initial.offset=0", "--set", "controller=oracle"],
    "still-leader": ["--set", 'trajectory.kind="sinusoid"', "--set", "trajectory.center=[0.1,0.2]",
                     "--set", "trajectory.amplitude=[0,0]", "--set", "trajectory.omega=1"],
    "diverged": ["--duration", "1", "--dt", "0.001", "--set", "sim.divergence_bound=0.3"],
    "no-estimate": ["--set", "controller=pd"],
    "overflowing": ["--duration", "2", "--dt", "0.002", "--set", "controller.kp=1e12"],
}


@pytest.mark.parametrize("name", sorted(EDGE_RUNS))
def test_no_numpy_warnings_from_edge_runs(tmp_path: Path, monkeypatch, name: str) -> None:
    """RuntimeWarnings are errors here: a 1-step run, a run with no error at all, a leader
    at rest, a diverged one, a law without an estimate (NaN), gains that overflow; their
    run, summary, plot, replay and comparison print nothing of numpy's."""
    import warnings

    from mrms.cli.main import main
    from mrms.results import Result

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    args = ["--duration", "0.2", "--dt", "0.005", *EDGE_RUNS[name]]
    import numpy as np

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(RuntimeWarning, match="divide by zero"):  # positive control
            np.divide(1.0, np.zeros(1))
        assert main(["run", "paper-case1", "--out", "r", "--quiet", *args]) in (0, 4, 5)
        result = Result.load("r")
        result.summary()
        result.per_follower_metrics()
        assert main(["plot", "r"]) == 0
        assert main(["replay", "r", "--html", "r.html", "--fps", "5"]) == 0
        assert main(["compare", "r", "r", "--out", "c"]) == 0


def test_summary_of_non_finite_times_prints_no_numpy_warning(tmp_path: Path) -> None:
    """Found by the full suite: saving a result whose t holds inf (test_result_bombs makes
    such files) printed numpy's "invalid value encountered in reduce"; the summary's nulls
    and their reasons say it."""
    import warnings

    import numpy as np

    from mrms.results import Result

    T, n, m = 20, 2, 2
    t = np.where(np.arange(T) == 7, np.inf, np.linspace(0, 1, T))
    r = Result(t=t, q=np.zeros((T, n + 1, m)), dq=np.zeros((T, n + 1, m)),
               tau=np.ones((T, n + 1, m)), e_p=np.ones((T, n, m)), e_v=np.ones((T, n, m)),
               H=np.eye(n), b=np.ones(n), q_desired=np.zeros((T, m)),
               leader_acc=np.zeros((T, m)), leader_acc_est=np.zeros((T, m)),
               theta_f_norm=np.zeros((T, n)), theta_l_norm=np.zeros(T))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        summary = r.summary()
        r.save(tmp_path / "run")
    assert summary["performance"]["team"]["control_energy"] is None
    assert summary["null_reasons"]["performance.team.control_energy"] == "the value was NaN"
