"""``mrms limits``: the resource limits in force (see :mod:`mrms.limits`)."""

from __future__ import annotations

import argparse
import os
from typing import Any

ORDER = 90


def _cmd_limits(args: argparse.Namespace) -> int:
    from mrms import limits

    if args.markdown:
        print(limits.table())
        return 0
    print(f"{'variable':<28} {'in force':>14}  {'default':>14}  limit")
    for lim in limits.LIMITS.values():
        value = lim.value()
        if lim.name == "memory" and value == 0:
            shown = "available"
        else:
            shown = limits.format_bytes(value) if lim.unit == "bytes" else f"{value}{lim.unit}"
        default = ("available" if lim.name == "memory" else limits.format_bytes(lim.default)
                   if lim.unit == "bytes" else f"{lim.default}{lim.unit}")
        mark = " (set)" if os.environ.get(lim.env, "").strip() else ""
        print(f"{lim.env:<28} {shown:>14}  {default:>14}  {lim.title}{mark}")
    return 0


def register(sub: Any) -> None:
    """Add ``mrms limits`` to the ``mrms`` parser."""
    p = sub.add_parser("limits", help="the resource limits in force and how to raise them",
                       description="Inputs larger than these limits are refused before anything "
                       "is parsed or allocated; set the variable to raise a limit.")
    p.add_argument("--markdown", action="store_true",
                   help="the table of docs/reliability.md (defaults and what each bounds)")
    p.set_defaults(func=_cmd_limits)
