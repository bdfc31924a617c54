"""Resource limits: what mrms refuses up front, from what an input declares.

A file from a stranger can declare a 1000-joint arm, a 4 GiB array behind a
4 MB deflate stream, or a team of 10¹² followers. mrms checks such sizes
*before* any parser (Pinocchio, urdfdom, xacro, the MJCF reader) or any large
allocation runs, and refuses with the number, the limit and how to raise it::

    arm.urdf: the description has 1000 movable joints, more than the limit of 128
    (MRMS_MAX_JOINTS); if this is intended, raise it: MRMS_MAX_JOINTS=1000

Every limit has a default (chosen far above the real inputs it must never
refuse: the vendor corpus of ``tests/corpus`` peaks at 470 XML elements and
26 joints) and an environment variable that overrides it. Environment
variables reach sweep workers too; from Python, :func:`override` sets them
for a block::

    with mrms.limits.override(joints=500):
        arm = mrms.load_arm("snake.urdf")

The table of limits, with their defaults and what each bounds, is in
``docs/reliability.md`` ("Limits"); ``mrms limits`` prints the limits in force.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass

from mrms._validate import range_text
from mrms.errors import ConfigError, MrmsError

__all__ = ["LIMITS", "Limit", "check", "format_bytes", "get", "override", "table"]

KiB, MiB, GiB = 1024, 1024**2, 1024**3


@dataclass(frozen=True)
class Limit:
    """One resource limit.

    Attributes:
        name: Short name (``joints``); the variable is ``MRMS_MAX_<NAME>``.
        default: The value without an override.
        unit: ``"bytes"``, ``"s"`` or ``""`` (a count).
        what: What is counted, as it reads in a message ("movable joints").
        title: The limit in the documentation's table ("joints per arm").
        why: What the limit protects, for the documentation.
    """

    name: str
    default: int
    unit: str
    what: str
    title: str
    why: str

    @property
    def env(self) -> str:
        """The environment variable that overrides the default."""
        return "MRMS_MAX_" + self.name.upper()

    def value(self) -> int:
        """The limit in force: the environment variable if set, else the default.

        Raises:
            ConfigError: The variable is set but is not an integer >= 1 (bytes
                may carry a K/M/G/KiB/MiB/GiB suffix).
        """
        raw = os.environ.get(self.env, "").strip()
        if not raw:
            return self.default
        parsed = _parse(raw, self.unit == "bytes")
        if parsed is None or parsed < 1:
            suffix = " (bytes; K/M/G/KiB/MiB/GiB suffixes are understood)" \
                if self.unit == "bytes" else ""
            raise ConfigError(f"{self.env} must be an integer {range_text(1)}{suffix}, "
                              f"got {raw!r}")
        return parsed


_SUFFIX = {"": 1, "k": 1000, "m": 1000**2, "g": 1000**3, "t": 1000**4,
           "kib": KiB, "mib": MiB, "gib": GiB, "tib": 1024**4, "b": 1}


def _parse(text: str, allow_suffix: bool) -> int | None:
    m = re.fullmatch(r"(\d+)\s*([a-zA-Z]*)", text.replace("_", ""))
    if not m:
        return None
    factor = _SUFFIX.get(m.group(2).lower()) if allow_suffix else (1 if not m.group(2) else None)
    return None if factor is None else int(m.group(1)) * factor


LIMITS: dict[str, Limit] = {lim.name: lim for lim in (
    Limit("description_bytes", 20 * MiB, "bytes", "bytes", "size of a description",
          "one URDF, SRDF, xacro or MJCF file (and each file xacro includes), and the URDF a "
          "xacro file expands to"),
    Limit("xml_elements", 100_000, "", "XML elements", "XML elements of a description",
          "counted while parsing, before the tree grows further (about 0.5 kB each)"),
    Limit("joints", 128, "", "movable joints", "movable joints of an arm",
          "Pinocchio's data grow as the cube of the joint count (about 70 n³ bytes: 65 GiB "
          "for 1000 joints, measured by `python benchmarks/pinocchio_memory.py`)"),
    Limit("links", 1024, "", "links (URDF) or bodies (MJCF)", "links or bodies of an arm",
          "fixed links included"),
    Limit("xacro_memory", 2 * GiB, "bytes", "bytes of address space", "xacro expansion memory",
          "address space of the child process that expands a xacro file (xacro evaluates "
          "expressions and loops)"),
    Limit("xacro_cpu_s", 60, "s", "CPU seconds", "xacro expansion CPU time",
          "CPU time of that child process"),
    Limit("followers", 4096, "", "followers", "followers of a team",
          "checked before anything of size n is built: the topology's matrices hold n² "
          "numbers (4096 followers: 128 MiB each)"),
    Limit("replay_frames", 20_000, "", "animation frames", "frames of a replay",
          "HTML or window: frames = simulated duration x fps / speed (11 minutes at 30 fps)"),
    Limit("stream_chunk", 64 * MiB, "bytes", "bytes", "chunk of a streamed recording",
          "what a run streamed to disk (`mrms run --stream`, `Simulator(stream_to=...)`) "
          "holds of its recording in memory before appending it to the file"),
    Limit("memory", 0, "bytes", "bytes", "memory of a run or a result",
          "estimated from what the input declares before anything large is allocated; by "
          "default the memory available at that moment (free memory, cgroup and "
          "RLIMIT_AS/RLIMIT_DATA headroom, whichever is least)"),
)}


def get(name: str) -> int:
    """The value in force of the limit ``name`` (see :data:`LIMITS`)."""
    return LIMITS[name].value()


def format_bytes(n: float) -> str:
    """``1.5 GiB``, ``300 MiB``, ``12 kiB``, ``512 B``."""
    for unit, size in (("TiB", 1024**4), ("GiB", GiB), ("MiB", MiB), ("kiB", KiB)):
        if abs(n) >= size:
            value = n / size
            return f"{value:.0f} {unit}" if abs(value) >= 1000 else f"{value:.3g} {unit}"
    return f"{int(n)} B"


def check(name: str, value: int, *, where: str, what: str = "", hint: str = "",
          error: type[MrmsError] = ConfigError) -> None:
    """Refuse ``value`` if it exceeds the limit ``name``.

    Args:
        name: A key of :data:`LIMITS`.
        value: What the input declares.
        where: The file or key the value comes from (starts the message).
        what: Replaces the limit's own wording ("the description has 1000 movable joints").
        hint: Another way out, appended ("or pass a larger --speed").
        error: The exception class (an :class:`~mrms.errors.MrmsError`).

    Raises:
        error: ``value`` is larger than the limit in force.
    """
    lim = LIMITS[name]
    limit = lim.value()
    if value <= limit:
        return
    shown = format_bytes(value) if lim.unit == "bytes" else f"{value}"
    cap = format_bytes(limit) if lim.unit == "bytes" else f"{limit}"
    what = what or f"{shown} {lim.what}"
    raise error(f"{where}: {what}, more than the limit of {cap} ({lim.env}); if this is "
                f"intended, raise it: {lim.env}={value}" + (f"; {hint}" if hint else ""))


@contextlib.contextmanager
def override(**values: int) -> Iterator[None]:
    """Set limits (by name) for the duration of the block, through their variables.

    Child processes started inside the block (sweep workers) see them too.
    """
    unknown = sorted(set(values) - set(LIMITS))
    if unknown:
        raise ConfigError(f"unknown limit(s) {unknown}; limits are {sorted(LIMITS)}")
    saved = {LIMITS[k].env: os.environ.get(LIMITS[k].env) for k in values}
    try:
        for k, v in values.items():
            os.environ[LIMITS[k].env] = str(int(v))
        yield
    finally:
        for env, old in saved.items():
            if old is None:
                os.environ.pop(env, None)
            else:
                os.environ[env] = old


def table() -> str:
    """The limits as a Markdown table (the one in docs/reliability.md)."""
    rows = ["| limit | variable | default | bounds |", "|---|---|---|---|"]
    for lim in LIMITS.values():
        if lim.name == "memory":
            default = "available memory"
        elif lim.unit == "bytes":
            default = format_bytes(lim.default)
        else:
            default = f"{lim.default:,}".replace(",", " ") + (f" {lim.unit}" if lim.unit else "")
        rows.append(f"| {lim.title} | `{lim.env}` | {default} | {lim.why} |")
    return "\n".join(rows)
