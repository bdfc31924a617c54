r"""The verdict of a run: did the team synchronize, within the arms' limits?

One function, :func:`verdict`, decides it for every summary, CLI output and sweep
row (and for later studies: use it, do not re-implement it). A run is
**synchronized** when all of these hold:

1. it did not diverge, and every recorded error is finite;
2. the windowed RMS of ‖𝔼(t)‖ (the metrics window: the second half of the run,
   :meth:`~mrms.results.Result.metrics`) is at most the tolerance ``tol`` [rad]:
   ``sim.sync_tolerance`` if set, else 1 % of the smallest joint range of the
   followers, ``tol = 0.01 · min_j min(upper_j − lower_j, 2π)`` (a joint without
   position limits counts as 2π, so ``tol <= 0.0628``): an error that is small next
   to how far the joints can move;
3. no follower exceeded an effort limit (:mod:`mrms.results.limits`) in a run
   that applies torques as commanded (``sim.torque_limits = "report"``); a
   saturating run (``"urdf"`` or a list) cannot exceed them, and with ``"none"``
   effort is not part of the verdict;
4. no follower exceeded a velocity limit, or left its position limits.

Otherwise it is not, and ``reasons`` says why, one sentence per failed condition,
naming the follower, joint and number. ``warnings`` holds what does not decide the
verdict (time spent saturated, effort beyond the limits with ``"none"``). A result
without recorded limits (saved by an older mrms) is judged on 1 and 2 only, with a
warning saying so.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mrms.results.limits import limit_report

if TYPE_CHECKING:  # pragma: no cover
    from mrms.results.result import Result

__all__ = ["FULL_RANGE", "RANGE_FRACTION", "Verdict", "sync_tolerance", "verdict"]

#: The default tolerance is this fraction of the smallest joint range.
RANGE_FRACTION = 0.01
#: Range [rad] of a joint without position limits (and the largest range counted).
FULL_RANGE = 2.0 * math.pi


@dataclass(frozen=True)
class Verdict:
    """Whether a run synchronized (see the module docstring for the criterion).

    Attributes:
        synchronized: The verdict.
        reasons: Why not, one sentence per failed condition (empty if synchronized).
        warnings: Findings that do not decide the verdict.
        tolerance: The tolerance on the windowed RMS of ‖𝔼‖ [rad].
        rms: The windowed RMS of ‖𝔼‖ [rad] (NaN without samples in the window).
    """

    synchronized: bool
    reasons: tuple[str, ...]
    warnings: tuple[str, ...]
    tolerance: float
    rms: float

    def describe(self) -> str:
        """The verdict in words, one line."""
        if self.synchronized:
            return (f"synchronized: windowed RMS ‖𝔼‖ {self.rms:.3g} <= tolerance "
                    f"{self.tolerance:.3g} rad, within the limits")
        return "not synchronized: " + "; ".join(self.reasons)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (lists for tuples)."""
        d = asdict(self)
        d["reasons"], d["warnings"] = list(self.reasons), list(self.warnings)
        return d


def sync_tolerance(result: Result) -> float:
    """The tolerance [rad] the verdict applies to ``result`` (criterion 2)."""
    given = result.metadata.get("sync_tolerance")
    if isinstance(given, (int, float)) and not isinstance(given, bool) and given > 0:
        return float(given)
    limits = result.metadata.get("limits")
    smallest = FULL_RANGE
    if isinstance(limits, dict):
        for lo_row, up_row in zip(limits.get("lower", []), limits.get("upper", []),
                                  strict=False):
            for lo, up in zip(lo_row, up_row, strict=False):
                if lo is not None and up is not None and up > lo:
                    smallest = min(smallest, float(up) - float(lo))
    return RANGE_FRACTION * smallest


def _who(worst: dict[str, Any] | None) -> str:
    if not worst:
        return ""
    return f"follower {worst['follower']}, joint {worst['joint']!r}"


def verdict(result: Result) -> Verdict:
    """Judge ``result`` by the criterion of the module docstring."""
    reasons: list[str] = []
    warnings: list[str] = []
    tol = sync_tolerance(result)
    rms = float("nan")
    if result.diverged:
        div = result.metadata.get("divergence") or {}
        reasons.append(f"the simulation diverged ({div.get('message', 'no detail')})")
    if result.t.size and result.window_mask().any():
        rms = float(result.metrics()["sync_error_rms_window"])
    if not math.isfinite(rms):
        if not result.diverged:
            reasons.append("no finite synchronization error in the metrics window")
    elif rms > tol:
        reasons.append(f"windowed RMS ‖𝔼‖ {rms:.3g} rad is above the tolerance {tol:.3g} rad")
    ctrl = result.metadata.get("controller")
    derivation = ctrl.get("derivation") if isinstance(ctrl, dict) else None
    if isinstance(derivation, dict):
        warnings.extend(f"arm-aware defaults: {x}" for x in derivation.get("infeasible") or [])
        warnings.extend(f"arm-aware defaults: {x}" for x in derivation.get("notes") or [])
    report = limit_report(result)
    if report is None:
        warnings.append("the result records no limits (saved by an older mrms): judged on "
                        "the synchronization error only")
        return Verdict(not reasons, tuple(reasons), tuple(warnings), tol, rms)
    eff = report["effort"]
    mode = report["torque_limits"]
    peak_e = _peak(eff)
    if report["saturated"]:
        frac = _max_fraction(eff)
        if frac > 0:
            warnings.append(f"torques saturated at the effort limits {frac:.1%} of the time "
                            f"at worst ({_who(_worst_fraction(result, eff))})")
    elif eff["exceeded"]:
        text = (f"{_who(eff['worst'])} needed {peak_e:.3g} × its effort limit "
                f"({_max_fraction(eff):.1%} of the time at worst)")
        if mode == "none":
            warnings.append(text + "; sim.torque_limits = 'none' leaves effort out of the verdict")
        else:
            reasons.append(text + "; lower the gains or the initial offset, or set "
                           "sim.torque_limits = 'urdf' to saturate")
    vel = report["velocity"]
    if vel["exceeded"]:
        reasons.append(f"{_who(vel['worst'])} reached {_peak(vel):.3g} × its velocity limit "
                       f"({_max_fraction(vel):.1%} of the time at worst)")
    pos = report["position"]
    if pos["exceeded"]:
        w = pos["worst"] or {}
        reasons.append(f"{_who(w)} left its position limits by {float(w.get('value', 0.0)):.3g} "
                       f"({_max_fraction(pos):.1%} of the time at worst)")
    return Verdict(not reasons, tuple(reasons), tuple(warnings), tol, rms)


def _peak(part: dict[str, Any]) -> float:
    w = part.get("worst")
    return float(w["value"]) if w else float("nan")


def _max_fraction(part: dict[str, Any]) -> float:
    vals = [x for row in part["fraction"] for x in row if x is not None]
    return float(max(vals)) if vals else 0.0


def _worst_fraction(result: Result, part: dict[str, Any]) -> dict[str, Any] | None:
    frac = np.array([[np.nan if x is None else x for x in row] for row in part["fraction"]])
    if not np.any(np.isfinite(frac)):
        return None
    names = list(result.metadata.get("joint_names") or [])
    i, j = np.unravel_index(int(np.nanargmax(frac)), frac.shape)
    return {"follower": int(i) + 1, "joint": names[j] if j < len(names) else f"joint[{j}]",
            "value": float(frac[i, j])}
