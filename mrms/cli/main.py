"""The ``mrms`` command line.

Every library error (:class:`mrms.MrmsError`) prints one line,
``mrms: error: <message>``, and exits with status 2; no traceback.
Set ``MRMS_DEBUG=1`` to see tracebacks. The exit statuses (0, 2, 3 for
failed runs of a sweep, 4 for a diverged run, 70, 130, 143) are defined and
explained in :mod:`mrms.cli._exit`. Subcommands live in
``mrms/cli/cmd_*.py`` modules, each with a ``register(subparsers)``.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import logging
import os
import pkgutil
import sys
from collections.abc import Sequence
from typing import Any

from mrms.cli._exit import (
    EXIT_DIVERGED,
    EXIT_ERROR,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_NOT_SYNCHRONIZED,
    EXIT_OK,
    EXIT_RUNS_FAILED,
    EXIT_TERMINATED,
    Terminated,
    sigterm_unwinds,
)
from mrms.errors import MrmsError, SimulationDiverged

__all__ = ["EXIT_DIVERGED", "EXIT_ERROR", "EXIT_INTERNAL", "EXIT_INTERRUPTED",
           "EXIT_NOT_SYNCHRONIZED", "EXIT_OK", "EXIT_RUNS_FAILED", "EXIT_TERMINATED", "main"]


def _parser() -> argparse.ArgumentParser:
    from mrms import __version__

    p = argparse.ArgumentParser(prog="mrms", description="Synchronized control of multiple "
                                "robotic manipulators (leader-follower, RBF neuro-agents).")
    p.add_argument("--version", action="version", version=f"mrms {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log diagnostics to stderr")
    sub = p.add_subparsers(dest="command", required=True)
    for module in _command_modules():
        module.register(sub)
    return p


def _command_modules() -> list[Any]:
    """Every ``mrms.cli.cmd_*`` module, in their ``ORDER``; each has ``register(sub)``."""
    import mrms.cli as pkg

    mods = [importlib.import_module(f"mrms.cli.{info.name}")
            for info in pkgutil.iter_modules(pkg.__path__) if info.name.startswith("cmd_")]
    return sorted(mods, key=lambda m: (getattr(m, "ORDER", 100), m.__name__))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mrms`` console script; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    debug = bool(os.environ.get("MRMS_DEBUG"))
    try:
        with sigterm_unwinds():
            return int(args.func(args))
    except SimulationDiverged as exc:
        if debug:
            raise
        print(f"mrms: error: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except MrmsError as exc:
        if debug:
            raise
        print(f"mrms: error: {_bounded(str(exc))}", file=sys.stderr)
        return EXIT_ERROR
    except BrokenPipeError:  # e.g. `mrms robots | head`
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return EXIT_OK
    except OSError as exc:  # the system refused: a full or read-only disk, a path gone
        if debug:
            raise
        print(f"mrms: error: {_bounded(_os_message(exc))}", file=sys.stderr)
        return EXIT_ERROR
    except Terminated:
        print("mrms: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("mrms: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug: still one line unless debugging
        if debug:
            raise
        print(f"mrms: internal error ({type(exc).__name__}: {_bounded(str(exc))}); rerun with "
              "MRMS_DEBUG=1 for a traceback and please report it", file=sys.stderr)
        return EXIT_INTERNAL


#: errnos of a write the file system refused, and what to do about them
_WRITE_ERRNOS = {errno.ENOSPC: "free some space or choose another disk",
                 errno.EDQUOT: "free some space or choose another disk",
                 errno.EFBIG: "choose another disk",
                 errno.EROFS: "choose a writable folder",
                 errno.EACCES: "choose a folder you may write to",
                 errno.EPERM: "choose a folder you may write to"}
#: longest error line printed; longer messages keep their start and end
MAX_MESSAGE_CHARS = 2000


def _os_message(exc: OSError) -> str:
    """``PATH: reason (what to do)`` for an OSError that reached the command line."""
    what = exc.strerror or str(exc)
    where = f"{exc.filename}: " if exc.filename else ""
    hint = _WRITE_ERRNOS.get(exc.errno or 0)
    return f"{where}{what}" + (f" ({hint})" if hint else "")


def _bounded(message: str) -> str:
    """``message``, or its start and end around a note of what was cut if it is too long."""
    if len(message) <= MAX_MESSAGE_CHARS:
        return message
    head, tail = message[:1200], message[-600:]
    cut = len(message) - len(head) - len(tail)
    return f"{head} [... {cut} characters cut; MRMS_DEBUG=1 shows all ...] {tail}"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
