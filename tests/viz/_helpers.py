"""Helpers and named thresholds of the viz tests (one place, with their reasons)."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import psutil

from mrms.results.result import Result

# --- thresholds ----------------------------------------------------------------
#: Seconds a server may take to disappear after its owner closed it or died
#: (terminate + wait is immediate; the orphan watchdog polls every 0.5 s). Only
#: a failure guard: ``gone`` returns as soon as the process is gone, so it is
#: generous enough for a machine under heavy load.
SERVER_GONE_TIMEOUT_S = 60.0
#: Safety net for child processes (a hung child fails instead of hanging CI).
SUBPROCESS_TIMEOUT_S = 180
#: Float32 transforms in the scene: positions of order 1 m agree to ~1e-7.
FLOAT32_ATOL = 1e-5
#: Screenshot checks: a pixel is "coloured" when max-min of its RGB exceeds
#: this (the white background and grey grid are below ~10); arm hues are
#: matched within HUE_TOL_DEG (follower hues are >= 35° apart for 4 followers).
SATURATION_MIN = 60
HUE_TOL_DEG = 20.0
#: An arm counts as drawn if its screen box holds this many pixels of its hue.
MIN_ARM_PIXELS = 40
#: Two animation frames differ if this many pixels changed.
MIN_CHANGED_PIXELS = 200

#: Simulated time of the shared paper-case1 run [s]: the browser test looks at 3 s.
PAPER_DURATION_S = 3.5


def synthetic_result(arms: list[str], q: np.ndarray, *, t: np.ndarray | None = None,
                     errors: np.ndarray | None = None, **metadata: Any) -> Result:
    """A :class:`Result` with the given configurations (T, n+1, nq) and zeros elsewhere.

    ``errors`` (T, n) sets e_p[..., 0] so that ‖[e_p, e_v]‖ equals it.
    """
    T, n_arms, nq = q.shape
    n, nv = n_arms - 1, nq
    t = np.arange(T) * 0.01 if t is None else t
    z = np.zeros
    e_p = z((T, n, nv))
    if errors is not None:
        e_p[..., 0] = errors
    return Result(t=t.astype(float), q=q.astype(float), dq=z((T, n_arms, nv)),
                  tau=z((T, n_arms, nv)), e_p=e_p, e_v=z((T, n, nv)), H=np.eye(n), b=np.ones(n),
                  q_desired=z((T, nq)), leader_acc=z((T, nv)), leader_acc_est=z((T, nv)),
                  theta_f_norm=z((T, n)), theta_l_norm=z(T),
                  metadata={"arms": arms, "scenario": "synthetic", **metadata})


def listening_addresses(pid: int) -> list[tuple[str, int]]:
    """(ip, port) of every listening TCP socket of process ``pid``."""
    conns = psutil.Process(pid).net_connections(kind="inet")
    return [(c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN]


def ss_listening(pid: int) -> list[tuple[str, int]] | None:
    """The same from ``ss -ltnp`` (None if ss is unavailable): an independent reading."""
    try:
        out = subprocess.run(["ss", "-H", "-ltnp"], capture_output=True, text=True,
                             timeout=30, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    found = []
    for line in out.splitlines():
        if f"pid={pid}," not in line:
            continue
        local = line.split()[3]
        host, _, port = local.rpartition(":")
        found.append((host.strip("[]"), int(port)))
    return found


def gone(pid: int, timeout: float = SERVER_GONE_TIMEOUT_S) -> bool:
    """True once ``pid`` no longer runs (exited, or a zombie nobody reaped yet)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return True
        except psutil.NoSuchProcess:
            return True
        time.sleep(0.1)
    return False


def child_env() -> dict[str, str]:
    """Environment for child Python processes that import this checkout."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env
