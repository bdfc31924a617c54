"""How much memory this process may still use, and refusing what does not fit.

:func:`available_bytes` is the least of: the system's available memory
(``MemAvailable`` of ``/proc/meminfo``), the headroom of the process's
cgroup (``memory.max - memory.current``), and the headroom under the
process's ``RLIMIT_AS`` and ``RLIMIT_DATA`` soft limits. ``MRMS_MAX_MEMORY``
(:mod:`mrms.limits`) replaces it by a fixed budget.

:func:`check_fits` refuses an estimate larger than that, with both numbers
and what to do instead, before anything large is allocated.
"""

from __future__ import annotations

import os
import resource
from pathlib import Path

from mrms import limits
from mrms.errors import ConfigError, MrmsError

__all__ = ["available_bytes", "budget_bytes", "check_fits"]


def _proc_kib(path: str, key: str) -> int | None:
    """Bytes of the ``key: N kB`` line of a /proc file, or None where it cannot be read."""
    try:
        with open(path) as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _meminfo(key: str) -> int | None:
    return _proc_kib("/proc/meminfo", key)


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _cgroup_headroom() -> int | None:
    """cgroup v2 (``memory.max``) or v1 (``memory.limit_in_bytes``) headroom, if limited."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        if parts[0] == "0" and parts[1] == "":  # v2
            base = Path("/sys/fs/cgroup") / parts[2].lstrip("/")
            limit, used = _read_int(base / "memory.max"), _read_int(base / "memory.current")
        elif "memory" in parts[1].split(","):  # v1
            base = Path("/sys/fs/cgroup/memory") / parts[2].lstrip("/")
            limit = _read_int(base / "memory.limit_in_bytes")
            used = _read_int(base / "memory.usage_in_bytes")
        else:
            continue
        if limit is not None and used is not None and limit < 1 << 60:
            return max(0, limit - used)
    return None


def _status_kib(key: str) -> int | None:
    return _proc_kib("/proc/self/status", key)


def _rlimit_headroom() -> int | None:
    out = None
    for which, used_key in ((resource.RLIMIT_AS, "VmSize"), (resource.RLIMIT_DATA, "VmData")):
        soft, _hard = resource.getrlimit(which)
        if soft == resource.RLIM_INFINITY:
            continue
        used = _status_kib(used_key) or 0
        room = max(0, soft - used)
        out = room if out is None else min(out, room)
    return out


def available_bytes() -> int:
    """What this process may still allocate [bytes] (see the module docstring)."""
    candidates = [c for c in (_meminfo("MemAvailable"), _cgroup_headroom(), _rlimit_headroom())
                  if c is not None]
    if not candidates:  # pragma: no cover - not Linux
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))
    return min(candidates)


def budget_bytes() -> tuple[int, str]:
    """The memory budget [bytes] and where it comes from (for messages)."""
    env = limits.LIMITS["memory"].env
    fixed = limits.get("memory")
    if fixed:
        return fixed, f"the budget {env}"
    return available_bytes(), f"available memory; {env} sets a budget"


def check_fits(need: int, *, where: str, what: str, hint: str = "",
               error: type[MrmsError] = ConfigError) -> None:
    """Refuse ``need`` bytes if they exceed the budget.

    Args:
        need: The estimate [bytes].
        where: The file or command (starts the message).
        what: What needs the memory ("the run's recording").
        hint: How to need less ("record less often: sim.record_every").
        error: The exception class.

    Raises:
        error: ``need`` is larger than :func:`budget_bytes`.
    """
    budget, source = budget_bytes()
    if need <= budget:
        return
    raise error(f"{where}: {what} needs about {limits.format_bytes(need)} of memory, more than "
                f"the {limits.format_bytes(budget)} there is ({source})"
                + (f"; {hint}" if hint else ""))
