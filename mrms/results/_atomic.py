"""Atomic file writes: a reader never sees a half-written file.

Data goes to a temporary file in the destination folder, is flushed and
fsynced, then renamed over the destination with :func:`os.replace` (atomic
on POSIX). A process killed mid-write leaves at most a stray ``.tmp`` file,
never a corrupt destination; the folder is fsynced so the rename survives a
crash.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_text", "naming", "usual_mode"]


def naming(exc: OSError, path: str | os.PathLike[str]) -> OSError:
    """``exc`` as the same kind of OSError naming ``path`` (the destination the user gave)
    instead of a hidden temporary file, or nothing (a full disk fails a write() that has
    no file name)."""
    if exc.errno is None:
        return exc
    named = type(exc)(exc.errno, exc.strerror or os.strerror(exc.errno), os.fspath(path))
    named.__cause__ = exc
    return named


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "wb") -> Iterator[IO]:  # type: ignore[type-arg]
    """Context manager yielding a file object whose content replaces ``path`` on success."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise naming(exc, path) from exc
    try:
        os.fchmod(fd, usual_mode())  # mkstemp creates 0600 files
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and (exc.filename in (None, tmp)):
            raise naming(exc, path) from exc
        raise


def usual_mode() -> int:
    """The mode a new file gets from ``open()``: 0666 & ~umask (read without changing it
    for long: ``os.umask`` can only be read by setting it)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_with(path: str | Path, writer: Callable[[IO], None]) -> None:  # type: ignore[type-arg]
    """Call ``writer(fileobj)`` and atomically install what it wrote at ``path``."""
    with atomic_write(path, "wb") as fh:
        writer(fh)
