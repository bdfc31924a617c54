"""``mrms scaling dof|team|mismatch``: the scaling studies of docs/high-dof.md;
``mrms scaling delay|loss|dwell|trigger``: the network studies of docs/network.md."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

ORDER = 30


def _ints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}") from None


def _names(text: str) -> tuple[str, ...]:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def _cmd_scaling(args: argparse.Namespace) -> int:
    from dataclasses import replace

    if args.study == "mismatch":
        from mrms.studies.mismatch import mismatch_table

        arms = args.arms or ("paper-2link", "panda", "ur5", "kinova", "xarm7", "chain-8",
                             "chain-32")
        print(mismatch_table(arms), end="")
        return 0

    if args.study in ("delay", "loss", "dwell", "trigger"):
        return _network_study(args)

    from mrms.studies import FULL, QUICK, dof_cases, run_cases, team_cases, write_outputs

    logging.getLogger("mrms.studies").setLevel(logging.INFO)  # per-run progress on stderr
    settings = QUICK if args.quick else FULL
    if args.duration is not None:
        settings = replace(settings, duration=args.duration)
    if args.dt is not None:
        settings = replace(settings, dt=args.dt)
    if args.controllers:
        settings = replace(settings, controllers=args.controllers)
    quick = ["--quick"] if args.quick else []
    command = " ".join(["mrms scaling", args.study, "--out DIR", *quick]
                       + [f"--{k} {v}" for k, v in (("duration", args.duration), ("dt", args.dt))
                          if v is not None]
                       + [f"--{k} {','.join(map(str, v))}" for k, v in (
                           ("controllers", args.controllers), ("dofs", args.dofs),
                           ("sizes", args.sizes), ("topologies", args.topologies)) if v])
    if args.study == "dof":
        cases = dof_cases(settings, **({"dofs": args.dofs} if args.dofs else {}))
        x, title = "dof", "Residual error and wall time vs DOF (chain-N, 4 followers, paper5)"
    else:
        kw: dict[str, Any] = {}
        if args.sizes:
            kw["sizes"] = args.sizes
        if args.topologies:
            kw["topologies"] = args.topologies
        cases = team_cases(settings, **kw)
        x, title = "n_followers", "Residual error and wall time vs team size (UR5 followers)"
    from mrms.results._outputs import check_output_file
    from mrms.studies.report import output_paths

    for path in output_paths(args.out, f"scaling-{args.study}").values():  # before the runs
        check_output_file(path, overwrite=args.overwrite)
    print(f"{len(cases)} runs of {settings.duration:g} s at dt = {settings.dt:g} s, one at a "
          f"time", file=sys.stderr)
    rows = run_cases(cases)
    paths = write_outputs(rows, args.out, f"scaling-{args.study}", x=x, title=title,
                          command=command)
    for p in paths.values():
        print(f"wrote {p}")
    return 0


def _network_study(args: argparse.Namespace) -> int:
    """``mrms scaling delay|loss|dwell|trigger`` (mrms.studies.network)."""
    from dataclasses import replace

    from mrms.results._outputs import check_output_file
    from mrms.studies.network import FULL_NETWORK, QUICK_NETWORK, run_network_study
    from mrms.studies.network_report import write_network_outputs

    logging.getLogger("mrms.studies").setLevel(logging.INFO)
    settings = QUICK_NETWORK if args.quick else FULL_NETWORK
    if args.duration is not None:
        settings = replace(settings, duration=args.duration)
    if args.scenarios:
        settings = replace(settings, scenarios=args.scenarios)
    for name in ("dt", "controllers", "dofs", "sizes", "topologies", "arms"):
        if getattr(args, name):
            raise SystemExit(f"mrms scaling {args.study}: --{name} is for the dof/team/mismatch "
                             "studies")
    command = " ".join(["mrms scaling", args.study, "--out DIR"]
                       + (["--quick"] if args.quick else [])
                       + ([f"--duration {args.duration}"] if args.duration is not None else [])
                       + ([f"--scenarios {','.join(args.scenarios)}"] if args.scenarios else []))
    for ext in ("csv", "md", "png"):
        check_output_file(Path(args.out) / f"network-{args.study}.{ext}",
                          overwrite=args.overwrite)
    print(f"network study {args.study}: {settings.duration:g} s runs, one at a time",
          file=sys.stderr)
    rows = run_network_study(args.study, settings)
    for p in write_network_outputs(rows, args.out, args.study, command=command).values():
        print(f"wrote {p}")
    return 0


def register(sub: Any) -> None:
    """Add ``mrms scaling``."""
    p = sub.add_parser("scaling", help="scaling studies: error and wall time vs DOF / team "
                                        "size; error vs network delay, loss, dwell, trigger")
    p.add_argument("study", choices=("dof", "team", "mismatch", "delay", "loss", "dwell",
                                     "trigger"),
                   help="dof: chain-N, N = 2..32; team: n = 4..64 UR5 followers; mismatch: "
                        "the uncertainty as accelerations h = M0^-1(...) per arm and recipe "
                        "(prints a Markdown table); delay, loss, dwell, trigger: the network "
                        "studies of docs/network.md (paper-case1, and panda9 for delays)")
    p.add_argument("--out", default="scaling-out", help="output folder (default: scaling-out)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the study's existing files in --out (scaling-STUDY.csv/.md/.png)")
    p.add_argument("--quick", action="store_true",
                   help="1 s runs instead of 10 s (same tables, for CI and smoke tests)")
    p.add_argument("--duration", type=float, help="simulated time per run [s]")
    p.add_argument("--dt", type=float, help="integration step [s]")
    p.add_argument("--controllers", type=_names, help="comma-separated: neuro,pd,oracle")
    p.add_argument("--dofs", type=_ints, help="dof study: comma-separated N (default 2,4,8,16,32)")
    p.add_argument("--sizes", type=_ints, help="team study: follower counts (default 4,...,64)")
    p.add_argument("--topologies", type=_names, help="team study: random-tree,chain")
    p.add_argument("--arms", type=_names, help="mismatch: comma-separated arm names")
    p.add_argument("--scenarios", type=_names,
                   help="delay study: comma-separated scenarios (default paper-case1,panda9)")
    p.set_defaults(func=_cmd_scaling)
