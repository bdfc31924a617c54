"""``mrms tune``: refine the arm-aware defaults of an experiment by a short search."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

ORDER = 15


def _cmd_tune(args: argparse.Namespace) -> int:
    from mrms.cli._exit import EXIT_OK
    from mrms.cli.cmd_core import _load_experiment
    from mrms.scenarios.toml_write import dump_experiment
    from mrms.studies.tune import tune

    exp = _load_experiment(args.experiment)
    if args.set:
        exp = exp.with_overrides(list(args.set))
    inputs = [args.experiment] if Path(args.experiment).is_file() else []
    if args.out:  # before the runs: a long search is not wasted on a target it may not write
        from mrms.results._outputs import check_output_file

        check_output_file(args.out, overwrite=args.overwrite, inputs=inputs)
    if not args.quiet:
        logging.getLogger("mrms.studies.tune").setLevel(logging.INFO)
    print(f"tuning {exp.name}: {args.budget} runs of {args.duration:g} s (seed {args.seed})",
          file=sys.stderr)
    found = tune(exp, budget=args.budget, duration=args.duration, seed=args.seed)
    print(found.table(), end="")
    best = found.best
    if not best.feasible:
        print("mrms: no candidate stayed within the limits; the derived settings are kept: "
              f"{best.why}", file=sys.stderr)
    text = dump_experiment(found.experiment)
    if args.out:
        from mrms.results._outputs import write_output_bytes

        write_output_bytes(args.out, text.encode("utf-8"), overwrite=args.overwrite,
                           inputs=inputs)
        print(f"wrote {args.out} (candidate {best.index}: run it with mrms run {args.out})")
    else:
        sys.stdout.write("\n" + text)
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``mrms tune``."""
    p = sub.add_parser(
        "tune", help="refine the derived controller settings by a short simulated search",
        description="Simulates DURATION seconds for BUDGET candidate tuning targets "
        "(bandwidth factor 0.5-1.5, integral ratio 2-8, stiffness share 0.1-0.5; the derived "
        "settings first) and keeps the one with the smallest windowed RMS of the "
        "synchronization error among those within every limit (docs/tuning.md). "
        "Deterministic for a seed.")
    p.add_argument("experiment", help="built-in scenario name or .toml file (neuro law, gains "
                   "left to the derivation)")
    p.add_argument("--budget", type=int, default=12, help="number of runs (default 12)")
    p.add_argument("--duration", type=float, default=4.0,
                   help="simulated time per run [s] (default 4, at most the experiment's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the candidates (default 0)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a setting of the experiment first")
    p.add_argument("--out", help="write the tuned experiment here (default: print it)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    p.add_argument("--quiet", action="store_true", help="no per-candidate progress")
    p.set_defaults(func=_cmd_tune)
