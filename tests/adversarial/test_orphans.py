"""A sweep killed by SIGTERM or SIGKILL leaves no process behind (issue 16, item 6).

Each case starts ``mrms sweep`` in its own session with every point held
(``MRMS_SWEEP_FAULT=hold``: the worker writes ``holding-P`` and blocks), waits
for that file -- an event, not a delay -- so that the workers, the fork
server and the resource tracker exist, records every descendant of the sweep
with psutil, signals the sweep and then waits for each descendant to end.
The deadline only turns a hang into a failure; nothing is timed.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

psutil = pytest.importorskip("psutil")

SETS = ["--set", "sim.duration=0.2", "--set", "sim.dt=0.005"]
GRID = ["--grid", "controller.kp=1:4:1", "--seeds", "2"]  # 8 points
N_RUNS = 8
#: Failure guard for a loaded 2-core machine (never reached when all is well).
DEADLINE_S = 120


def _wait_for(predicate, what: str, proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"the sweep ended ({proc.returncode}) before {what}")
        time.sleep(0.02)
    pytest.fail(f"no {what} after {DEADLINE_S} s")


def _alive(procs: list) -> list:
    out = []
    for p in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
    return out


def _hold_all(tmp_path: Path) -> dict[str, str]:
    return {"MRMS_SWEEP_FAULT": "hold:" + ",".join(map(str, range(N_RUNS))),
            "MRMS_SWEEP_FAULT_DIR": str(tmp_path)}


def _start(tmp_path: Path, extra: list[str], n_holding: int) -> tuple[subprocess.Popen, Path]:
    env = {**os.environ, **_hold_all(tmp_path)}
    err = tmp_path / "stderr.txt"
    with open(err, "wb") as fh:  # a file, not a pipe: a surviving child could hold a pipe open
        proc = subprocess.Popen(
            [sys.executable, "-m", "mrms.cli.main", "sweep", "paper-case1", *SETS, *GRID,
             "--quiet", "--out", str(tmp_path / "sweep.csv"), *extra],
            stdout=subprocess.DEVNULL, stderr=fh, env=env, start_new_session=True)
    _wait_for(lambda: len(list(tmp_path.glob("holding-*"))) >= n_holding,
              f"{n_holding} held worker(s)", proc)
    return proc, err


def _kill_and_check(proc: subprocess.Popen, sig: int, err: Path) -> list:
    """Signal the sweep; returns its descendants still alive after it ended."""
    parent = psutil.Process(proc.pid)
    descendants = parent.children(recursive=True)
    try:
        os.kill(proc.pid, sig)
        proc.wait(timeout=DEADLINE_S)
        gone_or_not = psutil.wait_procs(descendants, timeout=DEADLINE_S)[1]
        return _alive(gone_or_not)
    finally:
        for p in _alive(descendants):  # clean up after a failure, by PID only
            with contextlib.suppress(psutil.NoSuchProcess):
                p.kill()
        if proc.poll() is None:  # pragma: no cover
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_local_pool_leaves_no_worker_fork_server_or_tracker(tmp_path: Path, sig: int) -> None:
    proc, err = _start(tmp_path, ["--workers", "2"], n_holding=2)
    kinds = " ".join(" ".join(p.cmdline()) for p in psutil.Process(proc.pid).children(True))
    # what used to survive: the fork server (and the workers forked from it), the tracker
    assert "forkserver" in kinds and "resource_tracker" in kinds
    left = _kill_and_check(proc, sig, err)
    assert not left, [p.cmdline() for p in left]
    if sig == signal.SIGTERM:  # cleaned up as for Ctrl-C, and says how to go on
        text = err.read_text()
        assert proc.returncode == 143, text
        assert "mrms: terminated (SIGTERM)" in text
        assert "rerun the same command with --resume to finish" in text
        assert not list(tmp_path.glob(".*.tmp"))
    else:
        assert proc.returncode == -signal.SIGKILL


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_dask_sweep_leaves_nothing_and_the_scheduler_forgets_its_runs(tmp_path: Path,
                                                                       sig: int,
                                                                       monkeypatch) -> None:
    distributed = pytest.importorskip("dask.distributed")
    for key, value in _hold_all(tmp_path).items():  # the cluster's workers hold the points
        monkeypatch.setenv(key, value)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        proc, err = _start(tmp_path, ["--executor", "dask", "--scheduler",
                                      cluster.scheduler_address], n_holding=1)

        def queued() -> int:
            return client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))

        assert queued() == N_RUNS  # the sweep's window holds every point
        left = _kill_and_check(proc, sig, err)
        assert not left, [p.cmdline() for p in left]
        # the client is gone, so the scheduler drops its runs (the held one included)
        _wait_for(lambda: queued() == 0, "empty scheduler")
        if sig == signal.SIGTERM:
            assert proc.returncode == 143, err.read_text()
