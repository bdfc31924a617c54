"""``mrms paper``: regenerate the paper reproduction (figures, tables, report)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

ORDER = 20


def _cmd_paper(args: argparse.Namespace) -> int:
    from mrms.cli._exit import EXIT_OK, runs_failed
    from mrms.reproduce import reproduce_paper

    done = reproduce_paper(Path(args.out), quick=args.quick, workers=args.workers,
                           doc=Path(args.doc) if args.doc else None, resume=args.resume,
                           overwrite=args.overwrite)
    print(f"wrote {done.report} and the figures and tables beside it")
    if done.failed:
        name, reason = next(iter(done.failed.items()))
        return runs_failed(len(done.failed), done.n_runs, f"{name}: {reason}",
                           f"{done.report} and {done.report.parent / 'cases.csv'}")
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``mrms paper``."""
    p = sub.add_parser("paper", help="reproduce the paper's figures, Table 1 and Example 1")
    p.add_argument("--out", default="paper-out", help="output folder (default: paper-out)")
    p.add_argument("--quick", action="store_true", help="shorter runs, same files (for CI)")
    p.add_argument("--workers", type=int, help="processes for the runs (default: all cores)")
    p.add_argument("--doc", help="also write the report as this Markdown file (figures beside it)")
    p.add_argument("--resume", action="store_true",
                   help="reuse runs already in OUT/runs and run only the missing ones")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing OUT (everything in it goes; with --resume it is "
                   "reused) and an existing --doc file with its figure folder")
    p.set_defaults(func=_cmd_paper)
