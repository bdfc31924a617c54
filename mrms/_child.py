"""Child Python processes that import the same mrms as their parent.

``python -m pkg.mod`` and ``python -c CODE`` put the *working directory* first
on ``sys.path``. Started from a folder that holds a ``mrms/`` directory (the
parent of a clone, say), such a child imports that folder instead of the
installed package: a regular package there shadows any install, and even a
plain directory (``mrms/robots/`` of a clone) shadows subpackages of an
editable install, whose finder runs after the path finder. The commands built
here first set the child's ``sys.path`` to the parent's (the working
directory only where the parent has it too, as multiprocessing's spawn does)
and only then import anything.
"""

from __future__ import annotations

import os
import sys

__all__ = ["parent_sys_path", "python_module_command"]


def parent_sys_path() -> list[str]:
    """This process's ``sys.path`` with ``''`` (the working directory) made absolute."""
    cwd = os.getcwd()
    return [cwd if entry == "" else entry for entry in sys.path]


def python_module_command(module: str, *args: str, unbuffered: bool = False) -> list[str]:
    """Argv that runs ``python -m module args...`` with the parent's ``sys.path``.

    The bootstrap uses only ``sys`` (built in, cannot be shadowed) before it
    replaces ``sys.path``; ``runpy`` then runs ``module`` as ``__main__`` with
    ``sys.argv[1:] == args``.

    Args:
        module: Dotted module name, e.g. ``"mrms.viz._server_main"``.
        *args: Command-line arguments for the module.
        unbuffered: Add ``-u`` (unbuffered stdout/stderr).

    Returns:
        The argv list for :class:`subprocess.Popen`.
    """
    boot = (f"import sys; sys.path[:] = {parent_sys_path()!r}; import runpy; "
            f"runpy.run_module({module!r}, run_name='__main__', alter_sys=True)")
    return [sys.executable, *(["-u"] if unbuffered else []), "-c", boot, *args]
