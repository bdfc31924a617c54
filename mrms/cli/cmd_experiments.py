"""Experiment commands: ``config show|check``, ``sweep``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

ORDER = 10


def _experiment(target: str, overrides: list[str] | None) -> Any:
    """A built-in scenario or an experiment file, with ``--set`` overrides, validated."""
    from mrms.cli.cmd_core import _load_experiment
    from mrms.scenarios.validate import validate_experiment

    exp = _load_experiment(target)  # files are fully validated as they load
    if overrides:
        exp = exp.with_overrides(overrides)
        validate_experiment(exp)
    return exp


def _cmd_config_show(args: argparse.Namespace) -> int:
    from mrms.scenarios.toml_write import (
        derivation_comment,
        dump_experiment,
        expand_defaults_derivation,
    )

    exp = _experiment(args.target, args.set)
    notes = ""
    if args.defaults:
        exp, derivation = expand_defaults_derivation(exp)
        notes = derivation_comment(derivation)
    sys.stdout.write(_run_header(args.target) + notes + dump_experiment(exp))
    return 0


def _run_header(target: str) -> str:
    """Comment lines naming a saved run's arm descriptions and their hashes ('' otherwise)."""
    from mrms.scenarios.from_result import is_run_path

    if not is_run_path(target):
        return ""
    from mrms.results.provenance import distinct_sources, roles_text
    from mrms.results.result import Result

    md = Result.load(target).metadata
    lines = [f"# written back from the saved run {target}"]
    for idx, origin in distinct_sources(md):
        lines.append(f"# {roles_text(idx)}: {origin.describe()}")
    if md.get("git_commit") or md.get("versions"):
        v = md.get("versions") or {}
        lines.append("# made with " + ", ".join(f"{k} {v[k]}" for k in sorted(v))
                     + (f", git {md['git_commit']}" if md.get("git_commit") else ""))
    return "\n".join(lines) + "\n"


def _cmd_config_check(args: argparse.Namespace) -> int:
    from mrms._memory import budget_bytes
    from mrms.limits import format_bytes
    from mrms.scenarios.validate import validate_experiment

    exp = _experiment(args.target, args.set)
    need = validate_experiment(exp).check_memory(where=f"{args.target}: sim",
                                                 streamed=args.stream)
    budget, source = budget_bytes()
    how = (f"{need['samples']} recorded samples streamed to disk, "
           f"{format_bytes(need['recording'])} of them in memory at a time"
           if args.stream else f"{need['samples']} recorded samples")
    print(f"{args.target}: ok ({exp.name}: {len(exp.arms)} arm kind(s), controller "
          f"{exp.controller['name']}); memory: about {format_bytes(need['total'])} "
          f"({how}), {format_bytes(budget)} there ({source})")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from mrms.cli._exit import EXIT_OK, runs_failed
    from mrms.errors import ConfigError
    from mrms.results._outputs import file_stem
    from mrms.sweep import DaskExecutor, LocalExecutor, Sweep, parse_grid, run_sweep

    exp = _experiment(args.experiment, args.set)
    axes = tuple(parse_grid(g) for g in args.grid or ())
    sweep = Sweep(exp, axes, seeds=args.seeds, base_seed=args.base_seed,
                  independent_seeds=args.independent_seeds)
    if args.executor == "dask":
        if args.workers is not None:
            raise ConfigError("--workers is for the local executor; a Dask cluster has its own")
        executor: Any = DaskExecutor(args.scheduler)
    else:
        if args.scheduler:
            raise ConfigError("--scheduler needs --executor dask")
        executor = LocalExecutor(args.workers, max_retries=args.retries)
    out = Path(args.out) if args.out else Path(f"{file_stem(exp.name)}-sweep.csv")
    from mrms.cli.cmd_core import experiment_inputs

    summary = run_sweep(sweep, out, executor=executor, resume=args.resume,
                        overwrite=args.overwrite, progress=False if args.quiet else None,
                        save_dir=args.save_results,
                        inputs=experiment_inputs(args.experiment, exp))
    counts = ", ".join(f"{summary.counts.get(k, 0)} {k}" for k in ("ok", "diverged", "error"))
    resumed = f" ({summary.n_resumed} from before)" if summary.n_resumed else ""
    print(f"sweep {exp.name}: {summary.n_runs} runs{resumed}: {counts}; wrote {out}")
    if summary.n_failed:
        return runs_failed(summary.n_failed, summary.n_runs, summary.first_error,
                           f"the 'error' column of {out}")
    return EXIT_OK


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``mrms`` parser."""
    cfg = sub.add_parser("config", help="print or check an experiment as TOML")
    csub = cfg.add_subparsers(dest="config_command", required=True)
    show = csub.add_parser("show", help="print a scenario or experiment file as TOML "
                           "(runs back to the same result with `mrms run FILE.toml`)")
    show.add_argument("target", help="built-in scenario name, .toml file, or a saved run's folder "
                      "(its experiment, re-runnable)")
    show.add_argument("--set", action="append", metavar="KEY=VALUE",
                      help="override a setting first, e.g. controller.kp=3")
    show.add_argument("--defaults", action="store_true",
                      help="also write every default value (sim, leader, initial, controller)")
    show.set_defaults(func=_cmd_config_show)
    check = csub.add_parser("check", help="validate a scenario or experiment file, run nothing")
    check.add_argument("target", help="built-in scenario name or .toml file")
    check.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a setting")
    check.add_argument("--stream", action="store_true",
                       help="estimate the memory of the run streamed to disk (mrms run --stream)")
    check.set_defaults(func=_cmd_config_check)

    sw = sub.add_parser(
        "sweep", help="run a grid of settings x seeds into a CSV, locally or on Dask",
        description="Runs the product of the --grid axes times --seeds replicas; one CSV row "
        "per run, appended as each finishes. Ranges a:b:step include b when it lands on the "
        "grid (decimal arithmetic: 0.1:0.3:0.1 is 0.1, 0.2, 0.3); lists are v1,v2,...")
    sw.add_argument("experiment", help="built-in scenario name or .toml file")
    sw.add_argument("--grid", action="append", metavar="KEY=a:b:step|v1,v2,...",
                    help="swept setting (repeatable), e.g. controller.kp=0.5:6:0.5")
    sw.add_argument("--seeds", type=int, metavar="K",
                    help="seed replicas per grid point, derived with numpy SeedSequence "
                    "(default: one run with the experiment's own seeds)")
    sw.add_argument("--base-seed", type=int, help="root of the derived seeds "
                    "(default: the experiment's seed)")
    sw.add_argument("--independent-seeds", action="store_true",
                    help="different seeds at every grid point (default: replica k gets the "
                    "same seeds at every point, common random numbers)")
    sw.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override a setting of the base experiment, e.g. sim.duration=2")
    sw.add_argument("--out", help="CSV file (default NAME-sweep.csv in the working folder, "
                    "NAME being the experiment's name made safe as a file name)")
    sw.add_argument("--resume", action="store_true",
                    help="continue an interrupted sweep: run only the points missing from --out")
    sw.add_argument("--overwrite", action="store_true",
                    help="replace an existing --out (and the runs of an earlier sweep under "
                    "--save-results)")
    sw.add_argument("--workers", type=int, help="local worker processes (default: all CPUs)")
    sw.add_argument("--retries", type=int, default=2,
                    help="attempts after the first for a run whose worker process died "
                    "(default 2; it is retried alone at least once)")
    sw.add_argument("--executor", choices=("local", "dask"), default="local",
                    help="local process pool (default) or a Dask distributed cluster")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="Dask scheduler, e.g. tcp://scheduler-host:8786 (with --executor dask)")
    sw.add_argument("--save-results", metavar="DIR",
                    help="also save every run's result.npz under DIR/point-NNNNNN")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_cmd_sweep)
