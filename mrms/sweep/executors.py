"""Where sweep runs execute: a local process pool, or a Dask distributed cluster.

Both take payloads for :func:`mrms.sweep.runner.run_point` and yield its
outcomes in completion order; a run that cannot produce one (its worker
died) yields an ``error`` outcome instead, so a sweep always completes.

Local pool (:class:`LocalExecutor`): a
:class:`concurrent.futures.ProcessPoolExecutor` on a fork server. Workers
import the same mrms as the parent, never a ``mrms/`` folder in the working
directory: the fork server is started with ``python -c``, which puts the
working directory first on its ``sys.path``, and CPython only replaces that
with the parent's ``sys.path`` before the server's preload imports from
3.12.8 and 3.13.1 on (CPython gh-117378). So the fork server imports mrms
once (warm workers) only on those versions; elsewhere it preloads nothing
and each worker imports mrms after multiprocessing has set the parent's
``sys.path`` in it. A worker killed mid-run (SIGKILL, out of memory, a
crash in native code) breaks the pool; the pool is recreated, every run
that was in flight is retried *alone* (so the culprit is known), and a run
whose worker died in each of its ``1 + max_retries`` attempts (the last
ones alone; at least one alone, so a run is never blamed for a neighbour)
is recorded as an error.
Workers die with the sweep, however it ends (SIGKILL included): each
watches the sweep process (:mod:`mrms.sweep._watchdog`); with the workers
gone the fork server and the resource tracker exit too.

Dask (:class:`DaskExecutor`): ``dask.distributed.Client(address)`` and
``client.submit(run_point, payload)``; Dask itself reschedules the runs of
a lost worker (``distributed.scheduler.allowed-failures``) and reports
``KilledWorker`` when it gives up. The sweep starts no process of its own
here; interrupted (Ctrl-C, SIGTERM) it cancels the runs it has queued, and
killed (SIGKILL) its connection closes, so the scheduler forgets them (a run
already executing on a worker finishes: Dask cannot interrupt a task, and its
result is dropped). Dask workers unpickle what they are sent:
keep the scheduler on a private network or use TLS (see docs/guide.md).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import sys
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.sweep._watchdog import parent_token
from mrms.sweep.runner import _worker_init, one_line, run_point

__all__ = ["DaskExecutor", "Executor", "LocalExecutor", "default_workers"]

log = logging.getLogger(__name__)


#: Whether this CPython's fork server sets the parent's ``sys.path`` before its
#: preload imports (gh-117378, fixed in 3.12.8 and 3.13.1). Without that the
#: preload runs with the working directory first on ``sys.path``: a ``mrms/``
#: folder there becomes ``mrms`` in the fork server and in every worker forked
#: from it.
FORKSERVER_PRELOAD_USES_PARENT_PATH = (sys.version_info >= (3, 13, 1)
                                       or (3, 12, 8) <= sys.version_info < (3, 13))
_PRELOAD = ["mrms.sweep._preload"]


def default_workers() -> int:
    """CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _failed(payload: dict[str, Any], message: str) -> dict[str, Any]:
    return {"point": int(payload["point"]), "status": "error", "metrics": {},
            "error": message, "wall_time_s": float("nan")}


class Executor(Protocol):
    """Runs payloads, yields outcomes of :func:`run_point` as they finish."""

    def run(self, payloads: Iterable[dict[str, Any]]) -> Iterator[dict[str, Any]]:
        """Outcomes in completion order, one per payload."""
        ...  # pragma: no cover


class LocalExecutor:
    """A local process pool that survives dying workers (see the module docstring).

    Args:
        workers: Worker processes (default: the usable CPUs).
        max_retries: Attempts after the first for a run whose worker died (a
            run is always retried alone at least once before it is blamed).
    """

    def __init__(self, workers: int | None = None, *, max_retries: int = 2) -> None:
        if workers is not None:
            workers = _v.integer(workers, "--workers", 1)
        max_retries = _v.integer(max_retries, "--retries", 0)
        self.workers = workers or default_workers()
        self.max_retries = max_retries

    def _pool(self) -> ProcessPoolExecutor:
        ctx: Any
        if "forkserver" in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context("forkserver")
            # See the module docstring: preloading on an older CPython would import
            # a mrms/ folder of the working directory into every worker.
            ctx.set_forkserver_preload(_PRELOAD if FORKSERVER_PRELOAD_USES_PARENT_PATH else [])
        else:  # pragma: no cover - not POSIX
            ctx = multiprocessing.get_context("spawn")
        return ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_worker_init,
                                   initargs=parent_token())

    def run(self, payloads: Iterable[dict[str, Any]]) -> Iterator[dict[str, Any]]:
        """Outcomes in completion order; see the class docstring for dying workers."""
        pending = deque(payloads)
        suspects: deque[dict[str, Any]] = deque()  # were in flight when the pool broke
        attempts: dict[int, int] = {}
        inflight: dict[Future[dict[str, Any]], tuple[dict[str, Any], bool]] = {}
        pool = self._pool()

        def submit(queue: deque[dict[str, Any]], alone: bool) -> None:
            p = queue[0]  # stays queued if the pool turns out to be broken
            fut = pool.submit(run_point, p)
            queue.popleft()
            attempts[p["point"]] = attempts.get(p["point"], 0) + 1
            inflight[fut] = (p, alone)

        def settle(fut: Future[dict[str, Any]]) -> Iterator[dict[str, Any]]:
            p, alone = inflight.pop(fut)
            try:
                yield fut.result()
            except BrokenProcessPool:
                n = attempts[p["point"]]
                if alone and n > self.max_retries:
                    yield _failed(p, f"WorkerDied: the worker process died (killed or crashed) "
                                     f"in each of {n} attempts")
                elif alone:
                    suspects.appendleft(p)
                else:
                    suspects.append(p)
            except Exception as exc:  # e.g. a payload that cannot be pickled
                yield _failed(p, one_line(exc))

        finished = False
        try:
            while pending or suspects or inflight:
                broken = False
                try:
                    if suspects:
                        if not inflight:
                            submit(suspects, True)
                    else:
                        while pending and len(inflight) < 2 * self.workers:
                            submit(pending, False)
                except BrokenProcessPool:  # it broke since the last wait
                    broken = True
                if not broken:
                    done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                    broken = any(isinstance(f.exception(), BrokenProcessPool) for f in done)
                    for fut in done:
                        yield from settle(fut)
                if broken:
                    log.warning("a sweep worker died; restarting the pool and retrying the "
                                "run(s) that were in flight one at a time")
                    wait(list(inflight), timeout=60)
                    for fut in list(inflight):
                        if fut.done():
                            yield from settle(fut)
                        else:  # pragma: no cover - the pool should have failed it
                            p, _alone = inflight.pop(fut)
                            suspects.append(p)
                    _discard(pool)
                    pool = self._pool()
            finished = True
        finally:
            if not finished:  # interrupted: do not wait for the runs in flight
                _terminate(pool)
            pool.shutdown(wait=finished, cancel_futures=True)


def _discard(pool: ProcessPoolExecutor) -> None:
    """Shut a broken pool down and SIGKILL its remaining workers.

    CPython's own clean-up of a broken pool can miss a worker spawned while
    the pool was breaking and then wait for it forever (also at interpreter
    exit); killing every worker it still has unblocks it.
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        try:
            if proc.is_alive():
                proc.kill()
        except Exception:  # noqa: BLE001 - already gone
            pass


def _terminate(pool: ProcessPoolExecutor) -> None:
    procs = getattr(pool, "_processes", None) or {}
    for proc in list(procs.values()):
        try:
            proc.terminate()
        except Exception:  # noqa: BLE001 - already gone
            pass


class DaskExecutor:
    """Runs on a Dask distributed cluster.

    Args:
        address: Scheduler address, e.g. ``tcp://scheduler-host:8786`` or
            ``tls://scheduler:8786``.
        client: An existing ``dask.distributed.Client`` to use instead
            (not closed afterwards).
        window: Runs submitted ahead of the finished ones (None: 4 per
            worker thread, at least 16).
        timeout: Seconds to wait for the scheduler when connecting.
    """

    def __init__(self, address: str | None = None, *, client: Any = None,
                 window: int | None = None, timeout: float = 20.0) -> None:
        if client is None and not address:
            raise ConfigError("--executor dask needs --scheduler ADDRESS "
                              "(e.g. tcp://scheduler-host:8786)")
        self.address = address
        self.client = client
        self.window = window
        self.timeout = timeout

    def _connect(self) -> Any:
        try:
            from dask.distributed import Client
        except ImportError as exc:
            raise ConfigError("--executor dask needs dask[distributed]: "
                              "pip install 'mrms[cluster]'") from exc
        try:
            return Client(self.address, timeout=f"{self.timeout}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"--scheduler {self.address}: cannot connect to the Dask "
                              f"scheduler ({one_line(exc)})") from exc

    def run(self, payloads: Iterable[dict[str, Any]]) -> Iterator[dict[str, Any]]:
        """Outcomes in completion order; lost runs come back as ``error`` outcomes."""
        from dask.distributed import as_completed

        client = self.client or self._connect()
        try:
            window = self.window
            if window is None:
                threads = sum(client.nthreads().values()) or 1
                window = max(16, 4 * threads)
            todo = deque(payloads)
            owner: dict[str, dict[str, Any]] = {}

            def submit() -> Any:
                p = todo.popleft()
                fut = client.submit(run_point, p, pure=False)
                owner[fut.key] = p
                return fut

            first = [submit() for _ in range(min(window, len(todo)))]
            live = set(first)
            stream = as_completed(first)
            finished = False
            try:
                for fut in stream:
                    live.discard(fut)
                    p = owner.pop(fut.key)
                    try:
                        out = fut.result()
                    except Exception as exc:  # KilledWorker, lost connection, ...
                        out = _failed(p, one_line(exc))
                    fut.release()
                    if todo:
                        nxt = submit()
                        live.add(nxt)
                        stream.add(nxt)
                    yield out
                finished = True
            finally:
                if not finished and live:  # interrupted (Ctrl-C, SIGTERM): nothing left queued
                    with contextlib.suppress(Exception):
                        client.cancel(list(live))
        finally:
            if self.client is None:
                client.close()
