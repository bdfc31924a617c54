"""The child process that expands one xacro file, under memory and CPU limits.

Started by :func:`mrms.robots._xacro.expand_xacro` with
:func:`mrms._child.python_module_command`; reads one JSON request on stdin,
writes one JSON answer on stdout: ``{"text": URDF}`` or ``{"error": message}``.

xacro evaluates ``${...}`` expressions, loops over macros and includes other
files, so a small file can expand without bound. Here the address space and
the CPU time are capped (``RLIMIT_AS``, ``RLIMIT_CPU``) before xacro is even
imported, and every file xacro opens (``xacro:include``, ``load_yaml``) must
be a regular file within the size limit, refused like a URDF if it holds a
DTD, entities or XInclude.
"""

from __future__ import annotations

import json
import resource
import sys
from pathlib import Path
from typing import Any


def _cap(which: int, value: int) -> None:
    soft, hard = resource.getrlimit(which)
    if hard != resource.RLIM_INFINITY:
        value = min(value, hard)
    resource.setrlimit(which, (value, hard))


def _guard_files(xacro: Any) -> None:
    """Every file xacro reads passes the checks a URDF does (size, kind, pre-scan)."""
    from mrms.robots.validation._xml import _decode_text, _prescan, read_urdf_bytes

    real_open = open

    def checked_open(file: Any, *args: Any, **kwargs: Any) -> Any:
        mode = args[0] if args else kwargs.get("mode", "r")
        if isinstance(file, (str, Path)) and "r" in mode and "+" not in mode:
            data = read_urdf_bytes(Path(file))  # regular file, size limit, text
            _prescan(_decode_text(data, source=str(file)), source=str(file))
        return real_open(file, *args, **kwargs)

    xacro.open = checked_open  # the module's own open() (parse, load_yaml)


def main() -> int:
    request = json.loads(sys.stdin.read())
    _cap(resource.RLIMIT_AS, int(request["memory"]))
    _cap(resource.RLIMIT_CPU, int(request["cpu_s"]))
    from mrms.errors import MrmsError
    from mrms.robots import _xacro

    try:
        import xacro

        _guard_files(xacro)
    except ImportError:
        pass  # expand_in_process says what to install
    try:
        text = _xacro.expand_in_process(_xacro.XacroJob.from_request(request))
        answer = {"text": text}
    except MemoryError:
        answer = {"error": "memory"}
    except MrmsError as exc:
        answer = {"error": str(exc), "type": type(exc).__name__}
    sys.stdout.write(json.dumps(answer))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
