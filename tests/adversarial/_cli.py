"""The mrms CLI in a child process, and its one-line refusal: shared by the adversarial tests.

:func:`run_mrms` runs ``python -m mrms.cli.main ARGS`` (Agg backend, 600 s timeout),
optionally with its address space capped (``RLIMIT_AS``) so that a run that reads or
allocates what an input declares fails; :func:`one_line_exit_2` checks what every
refusal must look like: exit status 2 and exactly one line ``mrms: error: ...`` on stderr.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

GiB = 1024**3


def run_mrms(*argv: str, cap: int | None = None, cwd: Path | None = None,
             env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``mrms ARGV`` in a child process; ``cap``: its address-space limit [bytes]."""
    def limit() -> None:
        if cap:
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    return subprocess.run([sys.executable, "-m", "mrms.cli.main", *argv], capture_output=True,
                          text=True, timeout=600, preexec_fn=limit, cwd=cwd,
                          env={**os.environ, "MPLBACKEND": "Agg", **(env or {})})


def one_line_exit_2(proc: subprocess.CompletedProcess[str]) -> str:
    """The one stderr line of a refusal (exit status 2, ``mrms: error: ...``, not an
    internal error)."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrms: error: "), proc.stderr
    assert "internal error" not in lines[0]
    return lines[0]
