"""Figures from the command line: ``mrms plot`` (a run, runs, or a sweep) and ``mrms compare``."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

ORDER = 15

_METRIC_HELP = ("sweep metric to plot (default sync_error_rms_window; also sync_error_max_window, "
                "sync_error_l2_window, sync_error_final, position_error_rms_window, "
                "control_effort_rms, wall_time_s)")


def _formats(args: argparse.Namespace) -> tuple[str, ...]:
    return tuple(args.format or ("png",))


def _into_folder(folder: Path, policy: dict[str, Any],
                 prepare: Callable[[], Callable[[Path], list[Path]]]) -> list[Path]:
    """The files a writer writes into ``folder``, as one unit; their installed paths.

    The output ``policy`` is checked first, then ``prepare()`` loads the inputs and
    returns the writer, which writes into a temporary folder that then becomes
    ``folder`` (:func:`mrms.results._outputs.write_output_dir`): a refused output costs
    no loading, an input that does not load leaves no folder behind."""
    from mrms.results._outputs import check_output_dir, write_output_dir

    check_output_dir(folder, **policy)
    write = prepare()
    with write_output_dir(folder, **policy) as tmp:
        return [folder / p.name for p in write(tmp)]


def _compare(paths: list[str], out: str | None, args: argparse.Namespace) -> list[Path]:
    from mrms.analysis.compare import COMPARE_FILES, compare_runs, run_labels
    from mrms.results._outputs import run_files
    from mrms.results.result import Result

    policy = {"overwrite": args.overwrite, "markers": [f"{m}*" for m in COMPARE_FILES],
              "inputs": [f for p in paths for f in run_files(p)], "what": "comparison"}
    return _into_folder(Path(out) if out else Path("compare"), policy, lambda: functools.partial(
        compare_runs, [Result.load(p) for p in paths], labels=run_labels(paths),
        formats=_formats(args), dpi=args.dpi))


def _cmd_plot(args: argparse.Namespace) -> int:
    from mrms.errors import ConfigError

    targets = list(args.targets)
    csvs = [t for t in targets if Path(t).suffix.lower() == ".csv"]
    if csvs:
        if len(targets) != 1:
            raise ConfigError(f"plot one sweep table at a time, got {targets}")
        from mrms.analysis.sweep_plots import plot_sweep
        from mrms.sweep.table import sidecar_path

        axes = [a.strip() for a in args.axes.split(",")] if args.axes else None
        csv = Path(targets[0])
        policy = {"overwrite": args.overwrite, "markers": ["sweep_*"],
                  "inputs": [csv, sidecar_path(csv)], "what": "set of sweep plots"}
        paths = _into_folder(
            Path(args.out) if args.out else csv.with_name(csv.stem + "-plots"), policy,
            lambda: functools.partial(plot_sweep, csv, metric=args.metric, axes=axes,
                                      formats=_formats(args), dpi=args.dpi))
    elif len(targets) > 1:
        _no_sweep_options(args)
        paths = _compare(targets, args.out, args)
    else:
        _no_sweep_options(args)
        from mrms.analysis.plots import FIGURES, TABLES, plot_result
        from mrms.results._outputs import run_files
        from mrms.results.result import Result

        policy = {"overwrite": args.overwrite,
                  "markers": [*(f"{stem}.*" for stem in FIGURES), *TABLES],
                  "inputs": run_files(targets[0]), "what": "set of plots"}
        paths = _into_folder(
            Path(args.out) if args.out else Path(targets[0]) / "plots", policy,
            lambda: functools.partial(plot_result, Result.load(targets[0]),
                                      formats=_formats(args), dpi=args.dpi))
    for p in paths:
        print(p)
    return 0


def _no_sweep_options(args: argparse.Namespace) -> None:
    from mrms.errors import ConfigError

    if args.axes or args.metric != "sync_error_rms_window":
        raise ConfigError("--metric and --axes are for sweep tables (mrms plot SWEEP.csv)")


def _cmd_compare(args: argparse.Namespace) -> int:
    paths = _compare(list(args.runs), args.out, args)
    table = next(p for p in paths if p.name == "compare.md")
    print(table.read_text(encoding="utf-8"))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _output_options(p: Any, out_help: str) -> None:
    p.add_argument("--out", help=out_help)
    p.add_argument("--format", action="append", choices=("png", "pdf", "svg"),
                   help="image format (repeatable; default png)")
    p.add_argument("--dpi", type=float, default=150,
                   help="resolution of PNG figures [dots per inch] (default 150)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace existing figures (the whole output folder goes)")


def register(sub: Any) -> None:
    """Add ``mrms plot`` and ``mrms compare`` to the ``mrms`` parser."""
    plot = sub.add_parser(
        "plot", help="figures of a saved run, of several runs side by side, or of a sweep CSV",
        description="mrms plot DIR: the standard figures and per-follower tables of a run. "
        "mrms plot A B [...]: the same as mrms compare A B. mrms plot SWEEP.csv: the metric "
        "against the swept value (mean and 95%% interval over seeds) or a heatmap of two "
        "swept keys.")
    plot.add_argument("targets", nargs="+", metavar="DIR_OR_CSV",
                      help="run folder(s) holding result.npz, or one sweep table (.csv)")
    _output_options(plot, "folder for the files (default DIR/plots; for several runs "
                    "./compare; for a sweep SWEEP-plots beside the CSV)")
    plot.add_argument("--metric", default="sync_error_rms_window", help=_METRIC_HELP)
    plot.add_argument("--axes", metavar="KEY[,KEY]",
                      help="sweep keys to plot against when the sweep has more than two "
                      "(the others are pooled)")
    plot.set_defaults(func=_cmd_plot)

    cmp = sub.add_parser(
        "compare", help="compare runs: overlaid errors and every summary metric side by side",
        description="Overlays ‖𝔼(t)‖ and the per-joint position errors of the runs and "
        "tabulates every summary metric with its ratio to the first run (PNG and Markdown).")
    cmp.add_argument("runs", nargs="+", metavar="RUN", help="two or more run folders")
    _output_options(cmp, "folder for the figures and tables (default ./compare)")
    cmp.set_defaults(func=_cmd_compare)
