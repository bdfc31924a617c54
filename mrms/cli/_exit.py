"""Exit statuses of the ``mrms`` command, one place (documented in docs/guide.md).

==========================  ====  ==================================================
name                        code  meaning
==========================  ====  ==================================================
``EXIT_OK``                 0     done; every run the command made worked
``EXIT_ERROR``              2     bad input or a library error (one ``mrms: error:``
                                  line; also argparse's code for a bad command line)
``EXIT_RUNS_FAILED``        3     a command of many runs (``sweep``, ``paper``)
                                  finished and wrote its outputs, but some runs
                                  failed with an error; each failed row carries
                                  its reason, stderr shows the count and the first
``EXIT_DIVERGED``           4     ``mrms run``: the simulation diverged; with
                                  ``--out`` the partial result (flagged
                                  ``diverged``) is saved
``EXIT_NOT_SYNCHRONIZED``   5     ``mrms run``: the run finished but the team did
                                  not synchronize (the verdict of
                                  :func:`mrms.results.verdict.verdict`; the
                                  reasons are on stderr, the result is saved)
``EXIT_INTERNAL``           70    a bug in mrms (``EX_SOFTWARE``); rerun with
                                  ``MRMS_DEBUG=1`` for the traceback
``EXIT_INTERRUPTED``        130   interrupted (Ctrl-C: 128 + SIGINT)
``EXIT_TERMINATED``         143   stopped by SIGTERM (128 + SIGTERM), cleaned up as
                                  for Ctrl-C: a sweep's workers stopped, no
                                  half-written output left, ``--resume`` works
==========================  ====  ==================================================

A diverged or unsynchronized run inside a sweep or the paper reproduction is a
result (status ``diverged``, column ``synchronized``, with its reason), not a
failure of the command.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["EXIT_DIVERGED", "EXIT_ERROR", "EXIT_INTERNAL", "EXIT_INTERRUPTED",
           "EXIT_NOT_SYNCHRONIZED", "EXIT_OK", "EXIT_RUNS_FAILED", "EXIT_TERMINATED",
           "Terminated", "runs_failed", "sigterm_unwinds"]

EXIT_OK = 0
EXIT_ERROR = 2
EXIT_RUNS_FAILED = 3
EXIT_DIVERGED = 4
EXIT_NOT_SYNCHRONIZED = 5
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM received: unwinds like Ctrl-C (every ``finally`` and clean-up runs)."""


@contextlib.contextmanager
def sigterm_unwinds() -> Iterator[None]:
    """Inside the block SIGTERM raises :class:`Terminated` in the main thread.

    Without it SIGTERM ends the process at once: a sweep's pool is not shut
    down, temporary output folders stay behind. Outside the main thread (where
    Python cannot set handlers) the block changes nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def runs_failed(n_failed: int, n_runs: int, first: str, where: str) -> int:
    """Say on stderr how many runs failed and why the first did; return :data:`EXIT_RUNS_FAILED`.

    Args:
        n_failed: Runs with status ``error``.
        n_runs: Runs of the command.
        first: The first failed run and its reason, e.g. ``"point 0: ValueError: ..."``.
        where: Where every reason is written, e.g. ``"the 'error' column of x.csv"``.
    """
    print(f"mrms: error: {n_failed} of {n_runs} runs failed; first, {first} "
          f"(every reason is in {where})", file=sys.stderr)
    return EXIT_RUNS_FAILED
