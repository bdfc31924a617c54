"""Does a team of every registry arm and every loadable corpus arm synchronize with nothing
but the arm? Writes the table of docs/tuning.md (issue 14's acceptance).

    python tests/corpus/sync_table.py --out docs/tuning        # after tests/corpus/fetch.py

Each arm runs :func:`mrms.studies.sync.sync_experiment`: the arm, ``paper5`` (a leader and
four followers), ``trajectory.kind = "around-home"``, 4 s, everything else at its
default (the neuro law's settings derived from the arm, no model uncertainty). Corpus
entries expected to load that do not (loader gaps) are listed as not run, with why.
Writes ``sync-table.md`` and ``sync-table.csv`` into ``--out`` (refused if present,
unless ``--overwrite``), and prints the Markdown.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make `tests` importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.corpus import entries  # noqa: E402

COLUMNS = ("arm", "dof", "rms", "meets_acceptance", "peak_torque_ratio", "peak_velocity_ratio",
           "synchronized", "engine", "wall_s", "why")


def rows(duration: float = 4.0, *, registry: bool = True, corpus: bool = True,
         only: str = "") -> list[dict]:
    """Table rows for the registry arms then the corpus entries expected to load."""
    from mrms.studies.sync import REGISTRY_ARMS, sync_row

    todo: list[tuple[str, object]] = []
    if registry:
        todo += [(name, name) for name in REGISTRY_ARMS]
    if corpus:
        for e in entries(expect="loads"):
            if not e.available:
                todo.append((e.id, None))
                continue
            todo.append((e.id, e.arm_table()))
    out = []
    for name, arm in todo:
        if only and only not in name:
            continue
        if arm is None:
            out.append({"arm": name, "why": "not run: the corpus is not fetched "
                        "(python tests/corpus/fetch.py)"})
            continue
        t0 = time.perf_counter()
        row = sync_row(name, arm, duration=duration)
        print(f"{name}: rms {row['rms']:.3g}, synchronized {row['synchronized']} "
              f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
        out.append(row)
    return out


def _cell(key: str, value: object) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if key in ("rms",):
        return f"{value:.3g}"
    if key in ("peak_torque_ratio", "peak_velocity_ratio"):
        return f"{value:.2f}"
    if key == "wall_s":
        return f"{value:.1f}"
    return str(value).replace("|", "/")


def markdown(table: list[dict], duration: float) -> str:
    ran = [r for r in table if r.get("dof")]
    ok = [r for r in ran if r.get("meets_acceptance")]
    head = ("| arm | DOF | RMS ‖𝔼‖ [rad] | RMS <= 0.01, within effort | peak τ/τ_max | "
            "peak q̇/q̇_max | synchronized | loop | wall [s] | why not / what limits |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n")
    body = "".join("| " + " | ".join(_cell(k, r.get(k)) for k in COLUMNS) + " |\n" for r in table)
    return (f"{len(ran)} arms ran ({duration:g} s each), {len(ok)} synchronized with RMS ‖𝔼‖ "
            f"<= 0.01 rad inside their effort limits; {len(table) - len(ran)} not run.\n\n"
            + head + body)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="folder for sync-table.md/.csv (default: print only)")
    parser.add_argument("--overwrite", action="store_true")
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--only", default="", help="arms whose name contains this")
    parser.add_argument("--no-registry", action="store_true")
    parser.add_argument("--no-corpus", action="store_true")
    args = parser.parse_args(argv)
    logging.disable(logging.WARNING)
    paths = {}
    if args.out:
        from mrms.results._outputs import check_output_file

        paths = {ext: Path(args.out) / f"sync-table.{ext}" for ext in ("md", "csv")}
        for p in paths.values():
            check_output_file(p, overwrite=args.overwrite)
    table = rows(args.duration, registry=not args.no_registry, corpus=not args.no_corpus,
                 only=args.only)
    text = markdown(table, args.duration)
    print(text, end="")
    if paths:
        import csv
        import io

        from mrms.results._outputs import write_output_bytes

        Path(args.out).mkdir(parents=True, exist_ok=True)
        command = "python tests/corpus/sync_table.py --out " + args.out
        write_output_bytes(paths["md"], (f"<!-- written by: {command} -->\n" + text).encode(),
                           overwrite=args.overwrite)
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
        writer.writeheader()
        for r in table:
            writer.writerow({k: r.get(k, "") for k in COLUMNS})
        write_output_bytes(paths["csv"], buf.getvalue().encode(), overwrite=args.overwrite)
        for p in paths.values():
            print(f"wrote {p}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
