"""Sweep workers die with the sweep: a watchdog thread on the sweep process itself.

Why not the parent-death signal (``prctl(PR_SET_PDEATHSIG)``): it fires when
the process that *forked* the worker dies, and local-pool workers are forked
by multiprocessing's fork server, not by the sweep. The fork server in turn
lives as long as any worker holds its "alive" pipe (multiprocessing hands that
pipe to every child it starts), so after a ``kill -9`` of the sweep the fork
server, the workers and the resource tracker (whose pipe they also hold) keep
each other alive: a parent-death signal would never fire.

So each worker watches the sweep process directly. On Linux (>= 5.3) it opens
a pidfd of the sweep and a daemon thread blocks in ``select`` on it (no
polling, no CPU): the pidfd becomes readable when the sweep ends, however it
ends (SIGKILL, SIGTERM, a crash, the OOM killer), and the worker then kills
itself with SIGKILL. Once the workers are gone, the fork server sees the end
of its "alive" pipe and exits, and so does the resource tracker. Elsewhere
the thread polls the sweep's PID every :data:`POLL_S` seconds. A recycled PID
is not mistaken for the sweep: the sweep's start time (``/proc/PID/stat``) is
compared too.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import threading
import time

__all__ = ["POLL_S", "parent_token", "watch_parent"]

#: Polling period [s] where pidfds are not available.
POLL_S = 0.5


def _start_time(pid: int) -> str | None:
    """Field 22 of ``/proc/PID/stat`` (start time in clock ticks), or None if unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            data = fh.read()
    except OSError:
        return None
    # The command name (field 2) is in parentheses and may contain spaces.
    fields = data[data.rfind(b")") + 2:].split()
    return fields[19].decode() if len(fields) > 19 else None


def parent_token() -> tuple[int, str | None]:
    """What a worker needs to watch this process: ``(pid, start time)``."""
    pid = os.getpid()
    return pid, _start_time(pid)


def _alive(pid: int, start: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process: the PID was reused
        return False
    return start is None or _start_time(pid) in (start, None)


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _wait(pid: int, start: str | None, pidfd: int | None) -> None:
    if pidfd is not None:
        with contextlib.suppress(OSError, ValueError):
            select.select([pidfd], [], [])
            _die()
    while _alive(pid, start):
        time.sleep(POLL_S)
    _die()


def watch_parent(pid: int, start: str | None) -> None:
    """Start the watchdog of this worker: it SIGKILLs itself when process ``pid`` ends.

    Args:
        pid: The sweep process (from :func:`parent_token` in the sweep).
        start: Its start time, to tell a recycled PID apart (None: unknown).
    """
    pidfd = None
    opener = getattr(os, "pidfd_open", None)
    if opener is not None:
        try:
            pidfd = opener(pid)
        except ProcessLookupError:
            _die()  # the sweep is already gone
        except OSError:  # pragma: no cover - kernel < 5.3, or not permitted
            pidfd = None
    if not _alive(pid, start):  # checked after opening: the pidfd is of the sweep itself
        _die()
    threading.Thread(target=_wait, args=(pid, start, pidfd), daemon=True,
                     name="mrms-sweep-watchdog").start()
