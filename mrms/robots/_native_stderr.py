"""What C++ libraries print on the process's stderr (file descriptor 2), captured.

urdfdom prints ``Error: ... at line N in .../joint.cpp`` on fd 2 before
Pinocchio raises its own, vaguer, exception; assimp and coal do the same for
meshes. Python's ``sys.stderr`` never sees these lines, so they appear on the
terminal around mrms's one-line message. :func:`captured` points fd 2 at a
temporary file for the duration of a native call and hands the lines back: the
loader puts the first error into its exception and logs the rest (``mrms -v``).

fd 2 is per process: output other threads write to it during the block is
captured too (logged, not lost).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
from collections.abc import Iterator

__all__ = ["captured", "exception_reason", "first_error"]

log = logging.getLogger("mrms.robots")
_MAX_CAPTURED = 64 * 1024


@contextlib.contextmanager
def captured() -> Iterator[list[str]]:
    """Capture fd 2 during the block; the yielded list holds its non-empty lines after it."""
    lines: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no fd 2 (embedded interpreters): nothing to capture
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read(_MAX_CAPTURED).decode("utf-8", errors="replace")
            lines.extend(line.strip() for line in text.splitlines() if line.strip())
            for line in lines:
                log.info("native library: %s", line)


def first_error(lines: list[str]) -> str:
    """The first ``Error:`` line of urdfdom's output without its prefix ('' if none)."""
    for line in lines:
        if line.lower().startswith("error:"):
            return " ".join(line[len("error:"):].split())
    return ""


def exception_reason(exc: BaseException, limit: int = 300) -> str:
    """``exc``'s message on one line, for a library error that re-raises it: whitespace
    collapsed, only what follows Pinocchio's ``message:`` (its C++ file, line and
    function go), at most ``limit`` characters."""
    reason = " ".join(str(exc).split())
    if "message:" in reason:
        reason = reason.split("message:", 1)[1].strip()
    return reason[:limit]
