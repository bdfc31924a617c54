"""Does a team of any arm synchronize with nothing but the arm? (issue 14's acceptance)

:func:`sync_experiment` is the experiment the acceptance names: the arm, a topology
(``paper5``: a leader and four followers) and ``trajectory.kind = "around-home"``, with
every other setting at its default (the neuro law's settings derived from the arm,
no model uncertainty), run for ``duration`` seconds (4 s). :func:`sync_row` runs one and
reports the numbers of ``docs/tuning.md``'s table: the windowed RMS of ‖𝔼‖, the peak
``|τ|/τ_max`` and ``|q̇|/q̇_max`` over followers and joints, the verdict and, when the
team does not synchronize, why (the verdict's reasons and what the derivation found
infeasible).

The table over the registry and the vendor corpus is written by
``python tests/corpus/sync_table.py`` (the corpus lives with the tests).
"""

from __future__ import annotations

import math
import re
import time
from typing import Any

__all__ = ["ACCEPTANCE_RMS", "REGISTRY_ARMS", "acceptance", "says_which_limit",
           "sync_experiment", "sync_row"]

#: The acceptance's bound on the windowed RMS of ‖𝔼‖ over a 4 s run [rad].
ACCEPTANCE_RMS = 0.01

#: The registry arms of the acceptance: every built-in arm and chain-N up to N = 16.
REGISTRY_ARMS: tuple[str, ...] = ("paper-2link", "panda", "ur3", "ur5", "ur10", "kinova",
                                  "xarm7", "z1", "so100", "talos-arm", "double-pendulum",
                                  "chain-2", "chain-4", "chain-8", "chain-16")


def sync_experiment(name: str, arm: Any, *, duration: float = 4.0,
                    topology: dict[str, Any] | None = None) -> Any:
    """The acceptance's experiment for ``arm`` (a registry name or an ``[[arms]]`` table)."""
    from mrms.scenarios.experiment import Experiment

    return Experiment.from_dict({
        "name": name, "arms": [arm], "topology": topology or {"preset": "paper5"},
        "trajectory": {"kind": "around-home"}, "sim": {"duration": float(duration)},
    })


def _worst(part: dict[str, Any] | None) -> float:
    w = (part or {}).get("worst")
    return float(w["value"]) if w else math.nan


def sync_row(name: str, arm: Any, *, duration: float = 4.0) -> dict[str, Any]:
    """Run :func:`sync_experiment` and return its table row (never raises for a run)."""
    from mrms.scenarios.build import build_simulator
    from mrms.studies._run import run_recorded

    row: dict[str, Any] = {"arm": name, "dof": None, "rms": math.nan, "meets_acceptance": False,
                           "peak_torque_ratio": math.nan,
                           "peak_velocity_ratio": math.nan, "synchronized": False, "why": "",
                           "engine": "", "wall_s": math.nan}
    t0 = time.perf_counter()
    try:
        sim = build_simulator(sync_experiment(name, arm, duration=duration), progress=False)
    except Exception as exc:  # not loadable (refused, a loader gap): say so
        row["why"] = f"not run: {type(exc).__name__}: {str(exc).splitlines()[0][:160]}"
        return row
    row["dof"] = sim.team.nv
    result = run_recorded(sim, empty=True)
    row["wall_s"] = time.perf_counter() - t0
    row["engine"] = sim.engine
    if result is None:
        row["why"] = "diverged before the first sample"
        return row
    verdict = result.verdict()
    limits = result.limit_report() or {}
    row.update(rms=verdict.rms, peak_torque_ratio=_worst(limits.get("effort")),
               peak_velocity_ratio=_worst(limits.get("velocity")),
               synchronized=verdict.synchronized)
    row["meets_acceptance"] = bool(verdict.synchronized and verdict.rms <= ACCEPTANCE_RMS
                             and not row["peak_torque_ratio"] > 1.0)
    why = list(verdict.reasons)
    if not row["meets_acceptance"]:
        why += [w for w in verdict.warnings if w.startswith("arm-aware defaults")]
    row["why"] = "; ".join(why)
    return row


def says_which_limit(row: dict[str, Any]) -> bool:
    """True when a row that misses the acceptance names the limit that prevents it."""
    return bool(re.search(r"(effort|velocity|position) limit", row.get("why", "")))


def acceptance(row: dict[str, Any]) -> tuple[bool, str]:
    """(passed, why) of issue 14's acceptance for one :func:`sync_row`: the team ran and
    synchronized with RMS ‖𝔼‖ <= 0.01 rad inside its effort limits, or the run names the
    limit that makes that impossible."""
    if not row.get("dof"):
        return False, f"{row['arm']}: did not run: {row.get('why', '')}"
    if row["meets_acceptance"]:
        return True, ""
    if says_which_limit(row):
        return True, f"{row['arm']}: limited: {row['why']}"
    return False, f"{row['arm']}: RMS {row['rms']:.3g}, synchronized {row['synchronized']}, " \
                  f"peak torque ratio {row['peak_torque_ratio']:.3g}, and no limit named: " \
                  f"{row['why']}"
