"""One policy for every command that writes files (``run``, ``plot``, ``sweep``, ...).

* **Refuse unless asked.** An output that exists is never replaced without
  ``overwrite`` (the CLI's ``--overwrite``); an empty folder counts as absent.
* **With ``overwrite`` the old output goes**, all of it: an output folder is
  replaced as a whole (a run's old ``plots/`` and ``replay.html`` do not
  survive beside a new ``result.npz``). A folder is only replaced if it
  holds what the command writes (one of its ``markers``, e.g. ``result.npz``
  for a run): ``--out ~ --overwrite`` is refused, not obeyed.
* **Regular files and folders only.** A target that is a device node, FIFO,
  socket (directly or through a symlink), or a file where a folder is
  expected, is refused, with or without ``overwrite``.
* **Never over an input.** A target that is one of the command's input files,
  or a folder to be replaced that holds one, is refused.
* **Written as one unit.** A folder is written into a fresh temporary
  sibling and renamed into place when complete (on Linux, swapped with the
  old one in one ``renameat2(RENAME_EXCHANGE)`` call, so no reader ever sees
  a mix or a gap); files are written to a temporary file, fsynced and
  renamed (:mod:`mrms.results._atomic`). A process killed mid-write leaves the
  old output intact and at most a hidden ``.NAME.*.tmp`` sibling.

Checks run twice: when the command starts (so a long run is not wasted on a
target it may not write) and again just before the output is installed.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import logging
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from mrms.errors import OutputError, ResultFileError
from mrms.results._atomic import _fsync_dir, atomic_write_bytes, naming

__all__ = ["RUN_MARKERS", "check_output_dir", "check_output_file", "file_stem", "is_output_dir",
           "remove_output_dir", "run_files", "write_output_bytes", "write_output_dir"]

log = logging.getLogger(__name__)

#: Markers of a run folder written by ``mrms run`` / :meth:`mrms.Result.save`.
RUN_MARKERS: tuple[str, ...] = ("result.npz", "summary.json")


def file_stem(name: str, *, default: str = "experiment", max_length: int = 100) -> str:
    r"""``name`` made safe as one file name in the working folder (for default outputs).

    Every character outside ``A-Z a-z 0-9 . _ -`` (path separators, NUL, spaces,
    control characters, non-ASCII) becomes ``-``; leading dots and dashes go (no
    hidden files, no ``..``, nothing an option parser reads); the result is cut
    to ``max_length`` characters and is ``default`` if nothing is left.

    >>> file_stem("../../etc/x"), file_stem("/abs/x"), file_stem("a\x00b"), file_stem("..")
    ('etc-x', 'abs-x', 'a-b', 'experiment')
    """
    safe = re.sub(r"[^A-Za-z0-9._-]+", "-", name).lstrip(".-")[:max_length].rstrip("-")
    return safe or default


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISDIR, "a folder"), (stat.S_ISREG, "a regular file")):
        if test(mode):
            return name
    return "not a regular file"  # pragma: no cover - no other kinds on POSIX


def _resolve(path: str | os.PathLike[str]) -> Path:
    """``path`` with ``~`` expanded and symlinks followed (a link's target is what is written)."""
    return Path(os.path.realpath(Path(path).expanduser()))


def _inputs(inputs: Iterable[str | os.PathLike[str] | None]) -> list[Path]:
    return [_resolve(p) for p in inputs if p is not None and Path(p).expanduser().exists()]


def _check_parent(target: Path, shown: str, option: str) -> None:
    parent = target.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{option} {shown}: {parent} is {_kind(parent.stat().st_mode)}, not "
                          "a folder; choose another path")


def check_output_file(path: str | os.PathLike[str], *, overwrite: bool,
                      inputs: Iterable[str | os.PathLike[str] | None] = (),
                      option: str = "--out", exists_ok: bool = False) -> Path:
    """Check that a command may write the file ``path``; returns the path to write.

    Args:
        path: The output file (symlinks are followed: their target is written).
        overwrite: Whether an existing regular file may be replaced.
        inputs: The command's input files; ``path`` may not be one of them.
        option: The option that named ``path``, for messages.
        exists_ok: The file may exist without ``overwrite`` (e.g. a sweep
            table continued with ``--resume``); the other checks still apply.

    Raises:
        OutputError: ``path`` exists and ``overwrite`` is false; it is not a
            regular file (device, FIFO, socket, folder); it is an input.
    """
    shown, target = str(path), _resolve(path)
    for inp in _inputs(inputs):
        if inp == target:
            raise OutputError(f"{option} {shown} is an input of this command; writing it would "
                              "destroy what is being read: choose another path")
    if target.exists():
        mode = target.stat().st_mode
        if not stat.S_ISREG(mode):
            raise OutputError(f"{option} {shown} is {_kind(mode)}; mrms writes its outputs to "
                              "regular files only: choose another path")
        if not (overwrite or exists_ok):
            raise OutputError(f"{option} {shown} exists; pass --overwrite to replace it, or "
                              "choose another path")
    else:
        _check_parent(target, shown, option)
    return target


def is_output_dir(path: Path, markers: Sequence[str]) -> bool:
    """Whether the folder ``path`` holds one of ``markers`` (names or glob patterns)."""
    return any(any(True for _ in path.glob(m)) for m in markers)


def check_output_dir(path: str | os.PathLike[str], *, overwrite: bool, markers: Sequence[str],
                     inputs: Iterable[str | os.PathLike[str] | None] = (),
                     option: str = "--out", what: str = "output", alternative: str = "") -> Path:
    """Check that a command may write (or replace) the folder ``path``; returns it.

    Args:
        path: The output folder (symlinks are followed).
        overwrite: Whether an existing, non-empty folder may be replaced.
        markers: Names (or glob patterns) of what the command writes there; a
            non-empty folder is only replaced if it holds one of them.
        inputs: The command's input files; none may be inside a folder that
            would be replaced.
        option: The option that named ``path``, for messages.
        what: What the folder holds, for messages (e.g. ``"run"``).
        alternative: Another way out, for the message (e.g. ``", or --resume
            to reuse its runs"``).

    Raises:
        OutputError: The folder exists, is not empty and ``overwrite`` is
            false; it holds no marker; it is not a folder; it holds an input.
    """
    shown, target = str(path), _resolve(path)
    if not target.exists():
        _check_parent(target, shown, option)
        return target
    mode = target.stat().st_mode
    if not stat.S_ISDIR(mode):
        raise OutputError(f"{option} {shown} is {_kind(mode)}, not a folder: choose another path")
    if not any(target.iterdir()):
        return target
    if not overwrite:
        raise OutputError(f"{option} {shown} already holds a {what}; pass --overwrite to replace "
                          f"it (everything in the folder goes){alternative}, or choose another "
                          "path")
    for inp in _inputs(inputs):
        if inp == target or target in inp.parents:
            raise OutputError(f"{option} {shown} holds {inp}, an input of this command; "
                              "replacing the folder would destroy it: choose another path")
    if not is_output_dir(target, markers):
        raise OutputError(f"{option} {shown} is a folder that holds no {what} (none of "
                          f"{', '.join(markers)}); mrms does not replace it, even with "
                          "--overwrite: choose another path")
    return target


def run_files(path: str | os.PathLike[str]) -> list[Path]:
    """The files of a saved run given as its folder or its ``result.npz`` (inputs of readers)."""
    p = Path(path)
    folder = p if p.is_dir() else p.parent
    return [p if p.is_file() else folder / "result.npz", folder / "summary.json"]


def remove_output_dir(path: str | os.PathLike[str], *, markers: Sequence[str],
                      inputs: Iterable[str | os.PathLike[str] | None] = (),
                      option: str = "--out", what: str = "output") -> None:
    """Delete an old output folder (``overwrite`` given), after :func:`check_output_dir`'s checks.

    For outputs filled in place over a long time (a sweep's saved runs, the
    paper's runs), so that an interruption can be resumed.
    """
    target = check_output_dir(path, overwrite=True, markers=markers, inputs=inputs,
                              option=option, what=what)
    if target.exists():
        shutil.rmtree(target)


@contextlib.contextmanager
def write_output_dir(path: str | os.PathLike[str], *, overwrite: bool, markers: Sequence[str],
                     inputs: Iterable[str | os.PathLike[str] | None] = (),
                     option: str = "--out", what: str = "output") -> Iterator[Path]:
    """Yield an empty temporary folder; on success it becomes ``path``, as one unit.

    The checks of :func:`check_output_dir` run on entry; the old folder, if
    any, is replaced only after the ``with`` block finished without an
    exception (then it is deleted). On an exception the temporary folder is
    removed and ``path`` is left as it was.
    """
    inputs = list(inputs)
    target = check_output_dir(path, overwrite=overwrite, markers=markers, inputs=inputs,
                              option=option, what=what)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    except OSError as exc:
        raise naming(exc, target) from exc
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700 folders
        yield tmp
        _fsync_dir(tmp)
        _install(tmp, target)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        # a write into the temporary folder (a full disk names no file): name the output
        if isinstance(exc, OSError) and (exc.filename is None
                                         or str(exc.filename).startswith(str(tmp))):
            raise naming(exc, target) from exc
        if type(exc) in (ResultFileError, OutputError) and str(tmp) in str(exc):
            # e.g. Result.save into the temporary folder: name the output the user gave
            raise type(exc)(str(exc).replace(str(tmp), str(target))) from exc
        raise


def write_output_bytes(path: str | os.PathLike[str], data: bytes, *, overwrite: bool,
                       inputs: Iterable[str | os.PathLike[str] | None] = (),
                       option: str = "--out") -> Path:
    """Check (:func:`check_output_file`) and write ``data`` to ``path`` atomically."""
    target = check_output_file(path, overwrite=overwrite, inputs=inputs, option=option)
    atomic_write_bytes(target, data)
    return target


# --------------------------------------------------------------- internals
def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _install(tmp: Path, target: Path) -> None:
    """Put the finished folder ``tmp`` at ``target``; delete what was there."""
    try:
        os.rename(tmp, target)  # target absent, or an empty folder: atomic
    except OSError as exc:
        if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
            raise
        if _exchange(tmp, target):  # tmp now holds the old folder
            shutil.rmtree(tmp, ignore_errors=True)
        else:  # two renames: for a moment target is absent (never a mix)
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old",
                                        dir=target.parent))
            os.rename(target, old / target.name)
            os.rename(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
    _fsync_dir(target.parent)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically with Linux's ``renameat2``; False where unavailable."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP):  # old kernel or file system
        return False
    raise OSError(err, os.strerror(err), str(b))
