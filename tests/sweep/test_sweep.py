"""Sweeps end to end: statuses, worker-count independence, dying workers, kill -9 + resume, Dask.

Every sweep here is ``paper-case1`` cut to 0.2 s at dt = 5 ms (40 RK4 steps),
so a run takes a fraction of a second.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mrms.cli.main import EXIT_ERROR, EXIT_RUNS_FAILED, main
from mrms.errors import ConfigError
from mrms.scenarios import get_scenario
from mrms.sweep import GridAxis, LocalExecutor, Sweep, parse_grid, read_table, run_sweep

SETS = ["--set", "sim.duration=0.2", "--set", "sim.dt=0.005"]
GRID = ["--grid", "controller.kp=1:2:1", "--grid", "controller.kv=5,10", "--seeds", "2"]
N_RUNS = 8
#: Upper bound for one test's subprocess; generous for a loaded 2-core machine.
PROCESS_TIMEOUT_S = 120


def _cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrms.cli.main", *args], capture_output=True,
                          text=True, timeout=PROCESS_TIMEOUT_S, env={**os.environ, **(env or {})})


def _rows(path: Path) -> list[dict[str, str]]:
    """The table without the wall-time column, in point order."""
    _cols, rows = read_table(path)
    out = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]
    return sorted(out, key=lambda r: int(r["point"]))


def _hold(first: int, n_runs: int) -> dict[str, str]:
    """Fault injection: the workers of points first..n_runs-1 block until signalled."""
    return {"MRMS_SWEEP_FAULT": "hold:" + ",".join(str(p) for p in range(first, n_runs))}


def _wait_for_rows(out: Path, n: int, proc: subprocess.Popen) -> None:
    """Until ``out`` holds ``n`` complete rows (an event; the deadline only guards a hang)."""
    deadline = time.monotonic() + PROCESS_TIMEOUT_S
    while time.monotonic() < deadline:
        if out.exists() and out.read_bytes().count(b"\n") >= 1 + n:
            return
        assert proc.poll() is None, f"the sweep ended early ({proc.returncode})"
        time.sleep(0.01)
    pytest.fail(f"no {n} rows in {out} after {PROCESS_TIMEOUT_S} s")


def _default_sigint() -> None:
    """In the child before exec: Ctrl-C's default action, even if the test runner was
    started with SIGINT ignored (a background job of a non-interactive shell is)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> list[dict[str, str]]:
    """The standard small sweep, uninterrupted, 2 local workers."""
    out = tmp_path_factory.mktemp("ref") / "ref.csv"
    assert main(["sweep", "paper-case1", *SETS, *GRID, "--workers", "2", "--quiet",
                 "--out", str(out)]) == 0
    rows = _rows(out)
    assert [r["point"] for r in rows] == [str(i) for i in range(N_RUNS)]
    assert {r["status"] for r in rows} == {"ok"}
    return rows


def test_reference_table_has_parameters_seeds_and_metrics(reference) -> None:
    r = reference[5]
    assert (r["replica"], r["controller.kp"], r["controller.kv"]) == ("1", "2", "5")
    assert r["seed"] == reference[1]["seed"] != reference[0]["seed"]  # common random numbers
    assert float(r["sync_error_rms_window"]) > 0 and r["error"] == ""


def test_result_does_not_depend_on_worker_count(tmp_path: Path, reference, capsys) -> None:
    out = tmp_path / "one.csv"
    assert main(["sweep", "paper-case1", *SETS, *GRID, "--workers", "1", "--quiet",
                 "--out", str(out)]) == 0
    assert f"{N_RUNS} runs: {N_RUNS} ok, 0 diverged, 0 error" in capsys.readouterr().out
    assert _rows(out) == reference


def test_failed_and_diverged_runs_are_recorded_and_do_not_stop_the_sweep(tmp_path: Path,
                                                                         capsys) -> None:
    base = get_scenario("paper-case1").with_overrides(["sim.duration=0.2", "sim.dt=0.005"])
    sweep = Sweep(base, (GridAxis("controller.kp", (2.0, [1.0, 2.0, 3.0])),
                         parse_grid("sim.divergence_bound=1e-3,1e3")))
    out = tmp_path / "mixed.csv"
    summary = run_sweep(sweep, out, executor=LocalExecutor(2), progress=True,
                        save_dir=tmp_path / "runs")
    bar = capsys.readouterr().err
    assert "sweep: 100%" in bar and "4/4" in bar and "diverged=1" in bar  # tqdm on stderr
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["diverged", "ok", "error", "error"]
    assert summary.counts == {"ok": 1, "diverged": 1, "error": 2}
    assert rows[0]["error"].startswith("SimulationDiverged: simulation diverged at t =")
    assert rows[0]["sync_error_rms_window"] == ""
    assert "controller.kp must be a number, 2 values" in rows[2]["error"]
    assert rows[2]["controller.kp"] == "[1.0, 2.0, 3.0]"
    assert (tmp_path / "runs" / "point-000001" / "result.npz").is_file()
    assert (tmp_path / "runs" / "point-000000" / "result.npz").is_file()  # partial, flagged


def test_failed_runs_exit_3_with_the_count_and_the_first_reason(tmp_path: Path,
                                                               capsys) -> None:
    # Points 1 and 3 have per-joint gains of the wrong length (3 for a 2-joint arm):
    # valid grid values that fail inside the run, recorded in their rows; the sweep
    # finishes and says so.
    out = tmp_path / "t.csv"
    code = main(["sweep", "paper-case1", *SETS, "--grid", "controller.kp=1,[1,2,3],3,[4,5,6]",
                 "--workers", "2", "--quiet", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == EXIT_RUNS_FAILED
    assert "4 runs: 2 ok, 0 diverged, 2 error" in captured.out
    assert re.search(r"^mrms: error: 2 of 4 runs failed; first, point 1 \(controller\.kp=\[1, 2, "
                     r"3\], seed 0\): DimensionError: controller\.kp must be a number, 2 values "
                     r".*got shape \(3,\) "
                     rf"\(every reason is in the 'error' column of {re.escape(str(out))}\)$",
                     captured.err, re.M), captured.err
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["ok", "error", "ok", "error"]
    assert all(rows[p]["error"].startswith("DimensionError: controller.kp must be a number")
               for p in (1, 3))
    assert rows[0]["error"] == rows[2]["error"] == ""


def test_saved_runs_of_an_earlier_sweep_need_resume_or_overwrite(tmp_path: Path,
                                                                capsys) -> None:
    runs, out = tmp_path / "runs", tmp_path / "s.csv"
    args = ["sweep", "paper-case1", *SETS, "--grid", "controller.kp=1,2", "--workers", "1",
            "--quiet", "--save-results", str(runs)]
    assert main([*args, "--out", str(out)]) == 0
    assert sorted(p.name for p in runs.iterdir()) == ["point-000000", "point-000001"]
    stale = runs / "point-000007"
    stale.mkdir()
    (stale / "result.npz").write_bytes(b"an earlier, bigger sweep")
    assert main([*args, "--out", str(tmp_path / "other.csv")]) == EXIT_ERROR
    assert ("--save-results " + str(runs) + " already holds a sweep's saved runs; pass "
            "--overwrite") in capsys.readouterr().err
    assert main([*args, "--out", str(out), "--resume"]) == 0  # reuses the folder as it is
    assert stale.exists()
    assert main([*args, "--out", str(out), "--overwrite"]) == 0  # the old outputs go
    assert sorted(p.name for p in runs.iterdir()) == ["point-000000", "point-000001"]
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    assert main([*args, "--out", str(out), "--overwrite", "--save-results", str(home)]) == 2
    assert "holds no sweep's saved runs" in capsys.readouterr().err
    assert (home / "thesis.tex").read_text() == "precious"


def test_diverged_runs_are_results_not_failures(tmp_path: Path, capsys) -> None:
    out = tmp_path / "d.csv"
    assert main(["sweep", "paper-case1", *SETS, "--grid", "sim.divergence_bound=1e-3,1e3",
                 "--workers", "1", "--quiet", "--out", str(out)]) == 0
    assert "2 runs: 1 ok, 1 diverged, 0 error" in capsys.readouterr().out
    assert _rows(out)[0]["error"].startswith("SimulationDiverged: simulation diverged at t =")


def test_bad_grid_fails_before_any_run(tmp_path: Path, capsys) -> None:
    out = tmp_path / "never.csv"
    assert main(["sweep", "paper-case1", *SETS, "--grid", "controller.kpp=1,2",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--grid controller.kpp=1: controller: unknown key 'kpp' (did you mean 'kp'?)" in err
    assert not out.exists()
    assert main(["sweep", "paper-case1", *SETS, "--grid", "controller.kp=-1,2",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--grid controller.kp=-1: controller.kp must be a finite number > 0" in err
    assert not out.exists()


@pytest.mark.parametrize(("args", "pattern"), [
    (["--executor", "dask"], r"--executor dask needs --scheduler ADDRESS"),
    (["--scheduler", "tcp://127.0.0.1:1"], r"--scheduler needs --executor dask"),
    (["--workers", "0"], r"--workers must be an integer >= 1, got 0"),
    (["--retries", "-1"], r"--retries must be an integer >= 0, got -1"),
    (["--executor", "dask", "--scheduler", "tcp://127.0.0.1:9", "--workers", "2"],
     r"--workers is for the local executor"),
])
def test_executor_option_errors(tmp_path: Path, capsys, args: list[str], pattern: str) -> None:
    assert main(["sweep", "paper-case1", *SETS, "--out", str(tmp_path / "x.csv"), *args]) == 2
    assert pytest.importorskip("re").search(pattern, capsys.readouterr().err)


def test_existing_table_is_not_clobbered(tmp_path: Path, capsys) -> None:
    out = tmp_path / "t.csv"
    out.write_text("precious\n")
    assert main(["sweep", "paper-case1", *SETS, "--out", str(out)]) == 2
    assert "pass --resume to continue that sweep or --overwrite" in capsys.readouterr().err
    assert out.read_text() == "precious\n"


def test_killed_worker_is_retried_then_recorded(tmp_path: Path, reference) -> None:
    out = tmp_path / "crash.csv"
    proc = _cli("sweep", "paper-case1", *SETS, *GRID, "--workers", "2", "--quiet",
                "--out", str(out), env={"MRMS_SWEEP_FAULT": "kill:3"})
    assert proc.returncode == EXIT_RUNS_FAILED, proc.stderr
    assert f"{N_RUNS} runs: {N_RUNS - 1} ok, 0 diverged, 1 error" in proc.stdout
    assert (f"mrms: error: 1 of {N_RUNS} runs failed; first, point 3 (controller.kp=1, "
            "controller.kv=10, seed ") in proc.stderr
    assert "WorkerDied: the worker process died" in proc.stderr
    rows = _rows(out)
    assert rows[3]["status"] == "error"
    assert rows[3]["error"] == ("WorkerDied: the worker process died (killed or crashed) in "
                                "each of 3 attempts")
    assert [r for i, r in enumerate(rows) if i != 3] == [
        r for i, r in enumerate(reference) if i != 3]


def test_worker_killed_once_is_retried_to_the_same_table(tmp_path: Path, reference) -> None:
    out = tmp_path / "once.csv"
    proc = _cli("sweep", "paper-case1", *SETS, *GRID, "--workers", "2", "--quiet",
                "--out", str(out), env={"MRMS_SWEEP_FAULT": "kill-once:2,5",
                                        "MRMS_SWEEP_FAULT_DIR": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "killed-2").exists() and (tmp_path / "killed-5").exists()
    assert _rows(out) == reference


def test_sigkill_mid_sweep_then_resume_equals_uninterrupted(tmp_path: Path) -> None:
    """kill -9 the sweep with rows on disk, tear its last line, resume: same table."""
    grid = ["--grid", "controller.kp=1:4:1", "--grid", "controller.kv=5,10", "--seeds", "2"]
    n_runs = 16
    args = ["sweep", "paper-case1", *SETS, *grid, "--workers", "2", "--quiet"]
    out = tmp_path / "killed.csv"
    # Points 3.. hold their workers until killed: the sweep cannot finish before the
    # kill, however the machine schedules it (no race with the test).
    proc = subprocess.Popen([sys.executable, "-m", "mrms.cli.main", *args, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, env={**os.environ, **_hold(3, n_runs)})
    try:
        _wait_for_rows(out, 3, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=PROCESS_TIMEOUT_S)
    finally:
        if proc.poll() is None:  # pragma: no cover
            proc.kill()
            proc.wait()
        with contextlib.suppress(ProcessLookupError):  # the fork server and held workers
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()
    done_before = out.read_bytes().count(b"\n") - 1
    assert done_before == 3
    with open(out, "ab") as fh:  # a row torn mid-write, as a kill during write() leaves it
        fh.write(b"15,1,4,10,123")
    resumed = _cli(*args, "--out", str(out), "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{n_runs} runs ({done_before} from before)" in resumed.stdout
    fresh = tmp_path / "fresh.csv"
    assert main([*args, "--out", str(fresh)]) == 0
    assert _rows(out) == _rows(fresh)
    assert len(_rows(out)) == n_runs


def test_ctrl_c_stops_cleanly_and_says_how_to_resume(tmp_path: Path) -> None:
    grid = ["--grid", "controller.kp=1:4:1", "--grid", "controller.kv=5,10", "--seeds", "2"]
    args = ["sweep", "paper-case1", *SETS, *grid, "--workers", "2", "--quiet"]
    out = tmp_path / "int.csv"
    proc = subprocess.Popen([sys.executable, "-m", "mrms.cli.main", *args, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={**os.environ, **_hold(2, 16)},
                            preexec_fn=_default_sigint)
    try:
        _wait_for_rows(out, 2, proc)
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        _out, err = proc.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        if proc.poll() is None:  # pragma: no cover
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert "rerun the same command with --resume to finish" in err
    assert "mrms: interrupted" in err
    rows = read_table(out)[1]
    assert len(rows) == 2 and {r["status"] for r in rows} == {"ok"}


def test_resume_after_completion_runs_nothing(tmp_path: Path, reference, capsys) -> None:
    out = tmp_path / "r.csv"
    argv = ["sweep", "paper-case1", *SETS, *GRID, "--workers", "2", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    before = out.read_text()
    assert main([*argv, "--resume"]) == 0
    assert f"({N_RUNS} from before)" in capsys.readouterr().out
    assert out.read_text() == before
    assert main([*argv[:-2], "--grid", "controller.gamma_f=5,10", "--out", str(out),
                 "--resume"]) == 2
    assert "was written by a different sweep" in capsys.readouterr().err


def test_dask_executor_matches_the_local_pool(tmp_path: Path, reference) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        out = tmp_path / "dask.csv"
        assert main(["sweep", "paper-case1", *SETS, *GRID, "--quiet", "--out", str(out),
                     "--executor", "dask", "--scheduler", cluster.scheduler_address]) == 0
    assert _rows(out) == reference


def test_dask_scheduler_unreachable_is_a_config_error(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    from mrms.sweep import DaskExecutor

    executor = DaskExecutor("tcp://127.0.0.1:9", timeout=1.0)
    with pytest.raises(ConfigError, match=r"--scheduler tcp://127\.0\.0\.1:9: cannot connect "
                                          r"to the Dask scheduler"):
        list(executor.run([{"point": 0}]))


def test_dask_worker_lost_mid_sweep_loses_no_completed_point(tmp_path: Path, reference,
                                                             monkeypatch) -> None:
    """A Dask worker process killed while running a point (issue 9): the nanny
    restarts it, the point is recomputed, and the table equals the reference."""
    distributed = pytest.importorskip("dask.distributed")
    monkeypatch.setenv("MRMS_SWEEP_FAULT", "kill-once:2")
    monkeypatch.setenv("MRMS_SWEEP_FAULT_DIR", str(tmp_path))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        out = tmp_path / "dask-lost.csv"
        assert main(["sweep", "paper-case1", *SETS, *GRID, "--quiet", "--out", str(out),
                     "--executor", "dask", "--scheduler", cluster.scheduler_address]) == 0
    assert (tmp_path / "killed-2").exists()  # the fault really fired
    assert _rows(out) == reference


def test_network_columns_hold_what_each_run_s_network_did(tmp_path: Path, reference) -> None:
    from mrms.results.network import network_columns, network_summary
    from mrms.scenarios.build import run_experiment
    from mrms.sweep.table import parse_cell

    base = get_scenario("paper-case1").with_overrides(
        ["sim.duration=0.2", "sim.dt=0.005", "network.seed=7"])
    sweep = Sweep(base, (parse_grid("network.delay=0,0.01"), parse_grid("network.loss=0,0.3")))
    out = tmp_path / "net.csv"
    run_sweep(sweep, out, executor=LocalExecutor(1), progress=False)
    cols, rows = read_table(out)
    names = list(network_columns())
    assert names[:3] == ["net_messages_per_s", "net_broadcasts_per_s", "net_sent"]
    assert "net_lost_fraction" in names and "net_delay_max_s" in names
    assert cols[cols.index("control_effort_rms") + 1:cols.index("error")] == names
    by_point = {int(r["point"]): r for r in rows}
    for run in sweep.points():
        row = by_point[run.point]
        # an independent run of the same point gives the same summary, cell for cell
        summary = network_summary(run_experiment(sweep.experiment(run),
                                                 progress=False).metadata["network"])
        for key, want in network_columns(summary).items():
            got = row[key]
            if want is None:
                assert got == "", key
            elif isinstance(want, bool):
                assert got == ("true" if want else "false"), key
            else:
                assert parse_cell(got) == want, key
    ideal = by_point[0]                        # delay 0, loss 0: the layer does not run
    assert (ideal["network.delay"], ideal["network.loss"]) == ("0", "0")
    assert all(ideal[k] == "" for k in names)
    lossy = by_point[3]
    assert float(lossy["net_lost_fraction"]) > 0.2 and float(lossy["net_delay_max_s"]) == 0.01
    # a sweep without a network has no network columns (its table is as before)
    assert not any(k.startswith("net_") for k in reference[0])
