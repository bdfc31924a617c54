"""Print the vendor corpus as a Markdown table: each description, what loading it gives, and the
counts (the table in docs/guide.md comes from this script).

    python tests/corpus/report.py            # after python tests/corpus/fetch.py
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make `tests` importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.corpus import entries  # noqa: E402


def main() -> int:
    import mrms
    from mrms.errors import MrmsError

    logging.disable(logging.WARNING)
    rows, counts = [], {"urdf": [0, 0], "mjcf": [0, 0]}
    files: dict[str, dict[str, bool]] = {"urdf": {}, "mjcf": {}}
    plain: dict[str, bool] = {}  # file -> loads with some options other than inertia_from
    estimated: set[str] = set()  # files that load with inertia_from
    missing = [e.id for e in entries() if not e.available]
    if missing:
        print(f"corpus not fetched ({len(missing)} entries missing): run "
              "python tests/corpus/fetch.py", file=sys.stderr)
        return 1
    for e in entries():
        kind = "mjcf" if e.format == "mjcf" else "urdf"
        options = ", ".join(f"{k}" for k in e.load_kwargs() if k != "geometry") or "-"
        try:
            arm = mrms.load_arm(e.file, **e.load_kwargs())
            codes = sorted({f.code for f in arm.findings if f.severity != "info"}
                           | {f.code for f in arm.findings if f.code in e.findings})
            outcome = f"loads, {arm.nv} DOF" + (f" ({', '.join(codes)})" if codes else "")
            counts[kind][0] += 1
            files[kind][str(e.file)] = True
            if "inertia_from" in e.options:
                estimated.add(e.id.split("/")[0] + "/" + e.path)
            else:
                plain[e.id.split("/")[0] + "/" + e.path] = True
        except MrmsError as exc:
            files[kind].setdefault(str(e.file), False)
            reason = str(exc).split(": ", 2)[-1]
            outcome = f"refused: {reason[:90]}{'...' if len(reason) > 90 else ''}"
        counts[kind][1] += 1
        agrees = "yes" if outcome.startswith("loads") == (e.expect == "loads") else "NO"
        rows.append(f"| `{e.id}` | {e.format} | {options} | {outcome} | {agrees} |")
    print("| entry | format | options | outcome | as expected |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))
    print()
    for kind, (ok, total) in counts.items():
        distinct = files[kind]
        print(f"{kind.upper()}: {ok} of {total} entries load; {sum(distinct.values())} of "
              f"{len(distinct)} distinct files load with some user options")
        refused = sorted(f for f, ok in distinct.items() if not ok)
        if refused:
            print(f"  refused with every option tried: {', '.join(_short(f) for f in refused)}")
    only = sorted(f for f in estimated if f not in plain)
    if only:
        print(f"URDF files that load only with inertia_from (kinematics-only): {len(only)}")
    return 0


def _short(path: str) -> str:
    """The last two parts of a path: enough to name a corpus file."""
    parts = Path(path).parts
    return "/".join(parts[-2:])


if __name__ == "__main__":
    sys.exit(main())
