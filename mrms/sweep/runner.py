"""The function every sweep worker runs: one experiment in, one outcome out.

:func:`run_point` takes and returns plain data (dicts of str, numbers,
lists), so it travels to local worker processes and Dask workers alike;
workers only need mrms importable.

Fault injection for tests: ``MRMS_SWEEP_FAULT=kill:3,7`` makes the worker
process running point 3 or 7 kill itself with SIGKILL (every attempt);
``kill-once:3`` only on the first attempt, remembered by a marker file in
``MRMS_SWEEP_FAULT_DIR``; ``hold:3,7`` makes the worker block until it is
signalled (so a test can interrupt or kill a sweep that cannot have finished),
after writing its PID to ``MRMS_SWEEP_FAULT_DIR/holding-P`` when that is set.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

__all__ = ["one_line", "run_point"]


def one_line(exc: BaseException) -> str:
    """``Type: message`` on one line."""
    text = " | ".join(s.strip() for s in str(exc).splitlines() if s.strip())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _maybe_fault(point: int) -> None:
    spec = os.environ.get("MRMS_SWEEP_FAULT", "")
    if not spec:
        return
    mode, _, rest = spec.partition(":")
    if point not in {int(x) for x in rest.split(",") if x.strip()}:
        return
    if mode == "hold":
        folder = os.environ.get("MRMS_SWEEP_FAULT_DIR")
        if folder:  # tells a test that this worker exists and holds the point
            (Path(folder) / f"holding-{point}").write_text(str(os.getpid()))
        while True:  # until SIGTERM/SIGKILL (workers ignore SIGINT)
            signal.pause()
    if mode == "kill-once":
        marker = Path(os.environ.get("MRMS_SWEEP_FAULT_DIR", ".")) / f"killed-{point}"
        if marker.exists():
            return
        marker.touch()
    elif mode != "kill":
        return
    os.kill(os.getpid(), signal.SIGKILL)


def run_point(payload: dict[str, Any]) -> dict[str, Any]:
    """Run one sweep point.

    Args:
        payload: ``{"point": int, "experiment": Experiment.to_dict(),
            "save_dir": str | None}``; with ``save_dir`` the run's result
            (or partial result, if it diverged) is saved there.

    Returns:
        ``{"point", "status", "synchronized", "metrics", "network", "error",
        "wall_time_s"}``: status ``ok`` (metrics of :meth:`mrms.Result.metrics`),
        ``diverged`` or ``error`` (``error`` says why; metrics empty); ``synchronized``
        the run's verdict (:func:`mrms.results.verdict.verdict`; False when diverged,
        None on error); ``network`` the ``net_*`` cells of what the network did
        (:func:`mrms.results.network.network_columns`; of the partial result when
        diverged, empty without a network or on error). Never raises for a failed run.
    """
    from mrms.errors import SimulationDiverged
    from mrms.scenarios.build import run_experiment
    from mrms.scenarios.experiment import Experiment

    t0 = time.perf_counter()
    point = int(payload["point"])
    _maybe_fault(point)
    save_dir = payload.get("save_dir")
    status, metrics, error = "ok", {}, ""
    network: dict[str, Any] = {}
    synchronized: bool | None = None
    try:
        result = run_experiment(Experiment.from_dict(payload["experiment"]), progress=False)
        metrics = result.metrics()
        synchronized = result.synchronized
        network = _network_cells(result)
        if save_dir:
            _save(result, save_dir)
    except SimulationDiverged as exc:
        status, error, synchronized = "diverged", one_line(exc), False
        if exc.result is not None:
            network = _network_cells(exc.result)
        if save_dir and exc.result is not None:
            _save(exc.result, save_dir)
    except Exception as exc:  # recorded in the table; the sweep goes on
        status, error = "error", one_line(exc)
    return {"point": point, "status": status, "synchronized": synchronized, "metrics": metrics,
            "network": network, "error": error, "wall_time_s": time.perf_counter() - t0}


def _network_cells(result: Any) -> dict[str, Any]:
    """The run's ``net_*`` table cells (empty without a ``[network]`` table; every cell
    empty for an ideal network, which does not run)."""
    from mrms.results.network import network_columns, network_summary

    stats = result.metadata.get("network")
    return network_columns(network_summary(stats)) if isinstance(stats, dict) else {}


def _save(result: Any, folder: str) -> None:
    """A run's folder as one unit: complete, or absent (a rerun replaces a stale one)."""
    from mrms.results._outputs import RUN_MARKERS, write_output_dir

    with write_output_dir(folder, overwrite=True, markers=RUN_MARKERS, option="run folder",
                          what="run") as tmp:
        result.save(tmp)


def _ignore_sigint() -> None:
    """Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_init(parent_pid: int, parent_start: str | None) -> None:
    """Local-pool worker initializer: ignore Ctrl-C, die with the sweep process.

    See :mod:`mrms.sweep._watchdog` for why a watchdog and not a parent-death signal.
    """
    from mrms.sweep._watchdog import watch_parent

    _ignore_sigint()
    watch_parent(parent_pid, parent_start)
