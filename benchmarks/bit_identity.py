"""Bit-identity check of the simulator: content digests of result files, and their comparison.

A refactoring must not change a single bit of any result. This script runs a fixed
set of short cases -- every built-in scenario (``mrms scenarios``) in both execution
modes (``fast`` and ``simple``) with both integrators (``rk4`` and ``euler``), plus
variants that reach what the built-ins do not (the ``pd``/``oracle``/``conventional``
laws, distributed consensus, other network inputs and layouts, an active projection,
a kinematic leader with disturbances, a 16-joint chain, the per-plant friction
fallback, two threads) -- saves each result with :meth:`mrms.Result.save`, and prints
one SHA-256 digest per case over the result arrays (``mrms.results.ARRAY_KEYS``) in the
saved ``result.npz`` (name, dtype, shape and bytes; the metadata and the random
``save_id`` are left out: they hold the wall time and per-save identifiers).

``fast`` cases run the Python fast loop (``compiled=False``); where the compiled
extension (``mrms.sim._native_ext``, issue 20) is built, ``compiled`` cases run it too,
on every case it covers (the others are left out and said so).

Usage (from the repository root, in the project's venv)::

    python benchmarks/bit_identity.py digest                  # print the digests
    python benchmarks/bit_identity.py digest --json base.json # ... and store them
    python benchmarks/bit_identity.py compare base.json new.json
    python benchmarks/bit_identity.py compare main            # revision main vs this tree
    python benchmarks/bit_identity.py compare REV_A REV_B     # two git revisions

``compare`` takes digest files or git revisions (anything ``git rev-parse`` knows;
``WORKTREE`` is the working tree with its uncommitted changes, the default second
side). A revision is exported with ``git archive`` into a temporary folder (and its
compiled extension built there with ``setup.py build_ext --inplace`` when it has a
``setup.py``, unless ``--no-native``) and the cases run there in a subprocess whose
``PYTHONPATH`` puts that copy of ``mrms`` first (so the installed editable package is
not used; checked). The exit code is 0 when
every case common to both sides is bit-identical, 1 otherwise; the last line reads
``bit-identical: N scenarios`` (the number of built-in scenarios covered) or lists
the cases that differ and in which arrays.

Options: ``--duration S`` (default 0.2 s of simulated time per case, recorded every
step), ``--only SUBSTRING`` (cases whose label contains it, comma-separated), ``--list``.
The cases only use the public scenario API (``get_scenario``, ``build_simulator``,
``Simulator.mode``/``threads``), so the same script runs against older revisions.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
WORKTREE = "WORKTREE"
#: Simulated time per case [s]; the projection variant needs ~0.2 s to reach its ball.
DEFAULT_DURATION = 0.2


@dataclasses.dataclass(frozen=True)
class Case:
    """One run: a built-in scenario with changes, in one mode with one integrator."""

    label: str
    scenario: str
    mode: str
    integrator: str
    changes: Callable[[Any], dict[str, Any]] | None = None
    threads: int = 1
    #: fast mode only: run the compiled extension (True) or the Python loop (False)
    compiled: bool = False


def _neuro(change: dict[str, Any]) -> Callable[[Any], dict[str, Any]]:
    return lambda exp: {"controller": {**exp.controller, **change}}


def _law(law: dict[str, Any]) -> Callable[[Any], dict[str, Any]]:
    return lambda exp: {"controller": dict(law)}


def _kinematic_disturbed(exp: Any) -> dict[str, Any]:
    unc = tuple(exp.uncertainty) + ({"kind": "disturbance", "signal": "noise",
                                     "amplitude": 0.3, "frequency": 2.0},)
    return {"leader": {"mode": "kinematic"}, "uncertainty": unc}


def _extra_friction(exp: Any) -> dict[str, Any]:
    unc = tuple(exp.uncertainty) + ({"kind": "joint-friction", "viscous": 0.1, "coulomb": 0.2,
                                     "smoothing": 0.2, "spread": 0.5},)
    return {"uncertainty": unc}


def _chain16(exp: Any) -> dict[str, Any]:
    return {"arms": ("chain-16",), "leader_arm": "", "topology": {"preset": "paper5"}}


def _grid_paper(exp: Any) -> dict[str, Any]:
    return {"controller": {**exp.controller, "rbf_f": {"layout": "grid", "n_nodes": 2},
                           "rbf_l": {"layout": "line", "n_nodes": 3}}}


def _network(table: dict[str, Any]) -> Callable[[Any], dict[str, Any]]:
    return lambda exp: {"network": dict(table)}


#: Networks of issue 18 (revisions without a network layer skip these cases).
_BURSTY = {"delay": {"kind": "uniform", "min": 0.0, "max": 0.01},
           "loss": {"kind": "gilbert-elliott", "p_good_bad": 0.05, "p_bad_good": 0.3}}
_TRIGGERED = {"delay": 0.001, "trigger": {"threshold": 0.003, "relative": 0.01, "leader": True}}
_SWITCHING = {"delay": 0.0015, "schedule": {
    "graphs": [[[2, 1], [3, 1], [0, 3], [0, 4]], [[4, 1], [3, 2], [2, 3], [0, 4]]],
    "dwell": 0.02, "on_down": "forget", "failures": [{"edge": [0, 4], "at": 0.05, "until": 0.09}]}}


#: (label, scenario, changes) beyond the plain built-ins, run in both modes.
_VARIANTS: tuple[tuple[str, str, Callable[[Any], dict[str, Any]], tuple[str, ...]], ...] = (
    ("pd", "mixed6", _law({"name": "pd", "kp": 400.0, "kv": 40.0}), ("rk4", "euler")),
    ("oracle", "mixed6", _law({"name": "oracle", "kp": 400.0, "kv": 40.0}), ("rk4", "euler")),
    ("conventional", "mixed6", _law({"name": "conventional", "kp": 400.0, "kv": 40.0}),
     ("rk4", "euler")),
    ("pd-distributed", "paper-case1", _law({"name": "pd", "mode": "distributed", "sweeps": 4}),
     ("rk4",)),
    ("distributed", "panda9", _neuro({"mode": "distributed", "sweeps": 3}), ("rk4",)),
    ("state-input", "panda9", _neuro({"nn_input": "state"}), ("rk4",)),
    ("both-inputs", "panda9", _neuro({"nn_input": "both",
                                      "rbf_f": {"layout": "line", "n_nodes": 7}}), ("rk4",)),
    ("dense-line", "panda9", _neuro({"rbf_f": {"layout": "line", "n_nodes": 7}}), ("rk4",)),
    ("per-joint-gains", "panda9",
     _neuro({"kp": [400.0, 300.0, 200.0, 400.0, 300.0, 200.0, 100.0]}), ("rk4",)),
    ("per-joint-grid", "panda9",
     _neuro({"rbf_f": {"layout": "per-joint", "n_nodes": 4, "joint_layout": "grid"}}), ("rk4",)),
    ("per-joint-leader", "panda9", _neuro({"rbf_l": {"layout": "per-joint", "n_nodes": 3}}),
     ("rk4",)),
    ("projection", "panda9", _neuro({"m_theta_f": 35.0, "m_theta_l": 35.0}), ("rk4", "euler")),
    ("projection-split", "panda9", _neuro({"m_theta_f": 35.0, "m_theta_l": 50.0}), ("rk4",)),
    ("inverse-rate", "paper-case1", _neuro({"rate": "inverse"}), ("euler",)),
    ("state-input", "kinova5", _neuro({"nn_input": "state"}), ("rk4",)),
    ("kinematic-disturbed", "panda9", _kinematic_disturbed, ("rk4", "euler")),
    ("kinematic", "kinova5", lambda exp: {"leader": {"mode": "kinematic"}}, ("rk4", "euler")),
    ("extra-friction", "ur5x5", _extra_friction, ("rk4",)),
    ("chain16", "panda9", _chain16, ("rk4", "euler")),
    ("grid", "paper-case1", _grid_paper, ("rk4",)),
    ("net-bursty", "paper-case1", _network(_BURSTY), ("rk4", "euler")),
    ("net-triggered", "paper-case1", _network(_TRIGGERED), ("rk4",)),
    ("net-switching", "paper-case1", _network(_SWITCHING), ("rk4",)),
    # the derived defaults (per-joint leader estimator) under a network (compiled since issue-18b)
    ("net-derived", "panda9", _network(_BURSTY), ("rk4", "euler")),
)


def cases() -> list[Case]:
    """Every case, in a fixed order."""
    from mrms.scenarios.builtin import scenario_names

    out: list[Case] = []
    for name in scenario_names():
        for integrator in ("rk4", "euler"):
            for mode in ("fast", "simple"):
                out.append(Case(f"{name}/{integrator}/{mode}", name, mode, integrator))
    for label, name, change, integrators in _VARIANTS:
        for integrator in integrators:
            for mode in ("fast", "simple"):
                out.append(Case(f"{name}+{label}/{integrator}/{mode}", name, mode, integrator,
                                change))
    for name in ("panda9", "mixed6"):
        out.append(Case(f"{name}/euler/fast-2threads", name, "fast", "euler", threads=2))
    compiled = [dataclasses.replace(c, label=c.label[:-len("/fast")] + "/compiled",
                                    compiled=True)
                for c in out if c.label.endswith("/fast")]
    return out + compiled


def _native_available() -> bool:
    try:
        from mrms.sim import _native
    except ImportError:
        return False
    return bool(_native.available()[0])


def _array_digests(npz_path: Path) -> dict[str, str]:
    import numpy as np

    from mrms.results.result import ARRAY_KEYS  # (also in revisions before its re-export)

    out: dict[str, str] = {}
    with np.load(npz_path, allow_pickle=False) as npz:
        for key in sorted(npz.files):
            # metadata_json, save_id: not what the simulator computed; net_*: the network
            # layer's arrays (issue 18)
            if key not in ARRAY_KEYS and not key.startswith("net_"):
                continue
            a = np.ascontiguousarray(npz[key])
            h = hashlib.sha256()
            h.update(f"{key}|{a.dtype.str}|{a.shape}|".encode())
            h.update(a.tobytes())
            out[key] = h.hexdigest()
    return out


def _combined(arrays: dict[str, str]) -> str:
    h = hashlib.sha256()
    for key in sorted(arrays):
        h.update(f"{key}={arrays[key]};".encode())
    return h.hexdigest()


def run_case(case: Case, duration: float, workdir: Path) -> dict[str, Any] | None:
    """Run ``case`` and digest its saved result file (None: the compiled loop does not
    cover this case)."""
    from mrms.errors import SimulationDiverged
    from mrms.scenarios.build import build_simulator
    from mrms.scenarios.builtin import get_scenario

    exp = get_scenario(case.scenario)
    changes = case.changes(exp) if case.changes is not None else {}
    sim_cfg = {**exp.sim, **changes.pop("sim", {}), "duration": duration,
               "integrator": case.integrator, "record_every": 1}
    if any(f not in {x.name for x in dataclasses.fields(exp)} for f in changes):
        return None  # an older revision without this feature (e.g. no network layer)
    exp = dataclasses.replace(exp, sim=sim_cfg, **changes)
    sim = build_simulator(exp, progress=False)
    sim.mode, sim.threads = case.mode, case.threads
    if hasattr(sim, "compiled"):  # issue 20's engine choice; older revisions have none
        sim.compiled = case.compiled
    elif case.compiled:
        return None
    if case.compiled:
        from mrms.sim import _native

        if _native.plan(sim, sim.threads).reason:
            return None
    diverged = False
    try:
        result = sim.run()
    except SimulationDiverged as exc:  # the partial result is a result too
        result, diverged = exc.result, True
    out_dir = workdir / case.label.replace("/", "_")
    result.save(out_dir)
    arrays = _array_digests(out_dir / "result.npz")
    return {"digest": _combined(arrays), "arrays": arrays, "diverged": diverged,
            "samples": int(result.t.shape[0])}


def _selected(only: str | None) -> list[Case]:
    chosen = cases()
    if only:
        parts = [p for p in only.split(",") if p]
        chosen = [c for c in chosen if any(p in c.label for p in parts)]
    return chosen


def digest(duration: float, only: str | None, quiet: bool = False) -> dict[str, Any]:
    """Digests of every selected case: ``{"cases": {label: {...}}, "source": ...}``."""
    import mrms

    results: dict[str, Any] = {}
    native = _native_available()
    with tempfile.TemporaryDirectory(prefix="mrms-bitid-") as tmp:
        for case in _selected(only):
            if case.compiled and not native:
                continue
            entry = run_case(case, duration, Path(tmp))
            if entry is None:
                if not quiet:
                    print(f"{'(not compiled)':16}  {case.label}", flush=True)
                continue
            results[case.label] = entry
            if not quiet:
                print(f"{entry['digest'][:16]}  {case.label}", flush=True)
    return {"source": str(Path(mrms.__file__).resolve().parent), "duration": duration,
            "cases": results}


# ------------------------------------------------------------------ comparing
def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


def _export(rev: str, dest: Path) -> str:
    """``git archive`` of ``rev`` extracted into ``dest``; returns the full commit id."""
    commit = _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    archive = dest.with_suffix(".tar")
    with archive.open("wb") as fh:
        subprocess.run(["git", "-C", str(REPO), "archive", commit], check=True, stdout=fh)
    with tarfile.open(archive) as tar:
        if hasattr(tarfile, "data_filter"):  # Python >= 3.10.12 / 3.11.4
            tar.extractall(dest, filter="data")
        else:  # pragma: no cover - older Pythons: our own git archive
            tar.extractall(dest)
    archive.unlink()
    return commit


def _build_native(src: Path) -> None:
    """Build the compiled extension of an exported revision in place (if it has one)."""
    if not (src / "setup.py").is_file():
        return
    print(f"building the compiled extension in {src} ...", flush=True)
    proc = subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"],
                          cwd=str(src), capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"warning: the extension did not build; its cases are left out\n"
              f"{proc.stderr[-2000:]}", flush=True)


def _digest_of(side: str, duration: float, only: str | None, tmp: Path,
               native: bool = True) -> dict[str, Any]:
    """Digests of one side: a JSON file of :func:`digest`, a git revision, or WORKTREE."""
    path = Path(side)
    if path.is_file():
        return dict(json.loads(path.read_text()))
    if side == WORKTREE:
        src, label = REPO, WORKTREE
    else:
        src = tmp / f"rev-{len(list(tmp.iterdir()))}"
        src.mkdir()
        label = _export(side, src)
        if native:
            _build_native(src)
    out = tmp / f"{src.name}.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(src), *filter(None, [os.environ.get("PYTHONPATH")])])}
    cmd = [sys.executable, str(Path(__file__).resolve()), "digest", "--quiet",
           "--duration", repr(duration), "--json", str(out), "--expect-source", str(src)]
    if only:
        cmd += ["--only", only]
    print(f"running the cases on {side} ({label}) ...", flush=True)
    subprocess.run(cmd, check=True, env=env, cwd=str(src))
    data = dict(json.loads(out.read_text()))
    data["revision"] = label
    return data


def compare(a: dict[str, Any], b: dict[str, Any]) -> tuple[list[str], list[str], list[str]]:
    """(identical labels, differing labels with the arrays that differ, one-sided labels)."""
    same, differ = [], []
    ca, cb = a["cases"], b["cases"]
    for label in ca:
        if label not in cb:
            continue
        if ca[label]["digest"] == cb[label]["digest"]:
            same.append(label)
            continue
        arrays = sorted(k for k in set(ca[label]["arrays"]) | set(cb[label]["arrays"])
                        if ca[label]["arrays"].get(k) != cb[label]["arrays"].get(k))
        differ.append(f"{label}: {', '.join(arrays)}")
    one_sided = sorted(set(ca) ^ set(cb))
    return same, differ, one_sided


def _engines(labels: list[str]) -> str:
    n = sum(label.endswith("/compiled") for label in labels)
    return f"; {n} of them on the compiled loop" if n else "; compiled loop not compared"


def _scenarios_of(labels: list[str]) -> int:
    return len({label.split("/")[0].split("+")[0] for label in labels})


def _iter_lines(same: list[str], differ: list[str], one_sided: list[str]) -> Iterator[str]:
    if one_sided:
        yield f"only on one side (not compared): {', '.join(one_sided)}"
    for line in differ:
        yield f"DIFFERENT {line}"
    if differ:
        yield (f"NOT bit-identical: {len(differ)} of {len(same) + len(differ)} cases differ "
               f"({len(same)} identical)")
    else:
        yield (f"bit-identical: {_scenarios_of(same)} scenarios ({len(same)} cases: modes, "
               f"integrators, laws and variants{_engines(same)})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_d = sub.add_parser("digest", help="run the cases and print their digests")
    p_c = sub.add_parser("compare", help="compare two digest files or git revisions")
    p_c.add_argument("a", help="digest file, git revision or WORKTREE")
    p_c.add_argument("b", nargs="?", default=WORKTREE,
                     help="digest file, git revision or WORKTREE (default)")
    for p in (p_d, p_c):
        p.add_argument("--duration", type=float, default=DEFAULT_DURATION,
                       help="simulated time per case [s] (default %(default)s)")
        p.add_argument("--only", help="comma-separated substrings of case labels")
    p_c.add_argument("--no-native", action="store_true",
                     help="do not build the compiled extension of exported revisions")
    p_d.add_argument("--json", help="also write the digests to this file")
    p_d.add_argument("--quiet", action="store_true", help=argparse.SUPPRESS)
    p_d.add_argument("--expect-source", help=argparse.SUPPRESS)
    p_d.add_argument("--list", action="store_true", help="list the case labels and stop")
    args = parser.parse_args(argv)
    if args.command == "digest":
        if args.list:
            for case in _selected(args.only):
                print(case.label)
            return 0
        if args.expect_source:
            import mrms

            got = Path(mrms.__file__).resolve().parent
            want = (Path(args.expect_source) / "mrms").resolve()
            if got != want:
                print(f"error: imported mrms from {got}, expected {want}", file=sys.stderr)
                return 2
        data = digest(args.duration, args.only, quiet=args.quiet)
        if args.json:
            Path(args.json).write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        print(f"{len(data['cases'])} cases, "
              f"{_scenarios_of(list(data['cases']))} scenarios, from {data['source']}")
        return 0
    with tempfile.TemporaryDirectory(prefix="mrms-bitid-") as tmp:
        da = _digest_of(args.a, args.duration, args.only, Path(tmp), not args.no_native)
        db = _digest_of(args.b, args.duration, args.only, Path(tmp), not args.no_native)
    if da.get("duration") != db.get("duration"):
        print(f"warning: durations differ ({da.get('duration')} vs {db.get('duration')})")
    lines = list(_iter_lines(*compare(da, db)))
    print("\n".join(lines))
    return 1 if lines[-1].startswith("NOT") else 0


if __name__ == "__main__":
    sys.exit(main())
