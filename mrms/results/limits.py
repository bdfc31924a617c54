"""The followers' actuator and joint limits against what a run recorded.

:func:`limit_report` reads a :class:`~mrms.results.Result` and the limits the
simulator stored in its metadata (``metadata["limits"]``: effort, velocity and
position limits per follower and joint, ``None`` where the description gives
none) and reports, per follower and joint:

* ``effort``: the peak ``|τ| / τ_max`` over the run and the fraction of recorded
  samples at the limit (``|τ| >= τ_max`` to 1e-9, relative: saturated when the
  run saturates, exceeded when it only reports);
* ``velocity``: the peak ``|q̇| / q̇_max`` and the fraction of samples above 1;
* ``position``: the largest excursion beyond ``[lower, upper]`` [rad or m] and the
  fraction of samples outside.

Fractions are over the recorded samples (``sim.record_every``), i.e. fractions of
time at the recording resolution. Ratios are ``None`` where a joint has no limit.
A result saved before limits were recorded has no report (``None``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms.results._blocks import blocks

if TYPE_CHECKING:  # pragma: no cover
    from mrms.results.result import Result

__all__ = ["AT_LIMIT_RTOL", "limit_report"]

#: Relative tolerance of "at the limit" (a saturated torque equals its limit exactly).
AT_LIMIT_RTOL = 1e-9

FloatArray = NDArray[np.float64]


def _limits(rows: Any, n: int, m: int) -> FloatArray:
    """``(n, m)`` limits with ``inf`` for None."""
    out = np.full((n, m), np.inf)
    for i, row in enumerate(rows[:n]):
        for j, v in enumerate(row[:m]):
            if v is not None:
                out[i, j] = float(v)
    return out


def _ratio_table(value: FloatArray, limit: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Peak ratio ``(n, m)`` (NaN where no limit) and fraction of samples at/over 1
    (time block by time block for a mapped result, :mod:`mrms.results._blocks`)."""
    finite = np.isfinite(limit)
    T = value.shape[0]
    if not T:
        return np.full(limit.shape, np.nan), np.full(limit.shape, np.nan)
    peak = np.full(limit.shape, -np.inf)
    count = np.zeros(limit.shape)
    for s in blocks(value):
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.abs(value[s]) / np.where(finite, limit, 1.0)     # (T, n, m)
        peak = np.maximum(peak, np.max(ratio, axis=0))
        count += np.sum(ratio >= 1.0 - AT_LIMIT_RTOL, axis=0)
    return np.where(finite, peak, np.nan), np.where(finite, count / T, np.nan)


def _fraction_over(value: FloatArray, limit: FloatArray) -> FloatArray:
    """Fraction of samples with ``|value| > limit``, ``(n, m)``."""
    count = np.zeros(limit.shape)
    for s in blocks(value):
        with np.errstate(invalid="ignore"):
            count += np.sum(np.abs(value[s]) > limit, axis=0)
    return count / value.shape[0]


def _nan_to_none(a: FloatArray) -> list[list[float | None]]:
    return [[None if not np.isfinite(x) else float(x) for x in row] for row in a]


def _worst(table: FloatArray, names: list[str]) -> dict[str, Any] | None:
    if not np.any(np.isfinite(table)):
        return None
    i, j = np.unravel_index(int(np.nanargmax(table)), table.shape)
    return {"follower": int(i) + 1, "joint": names[j], "value": float(table[i, j])}


def limit_report(result: Result) -> dict[str, Any] | None:
    """Peak ratios, time at or over the limits, and the worst entries (module docstring).

    Returns:
        ``{"torque_limits", "saturated", "effort": {...}, "velocity": {...},
        "position": {...}}``; each part has ``peak_ratio`` (or ``max_excursion``),
        ``fraction`` (n lists of m), ``worst`` (follower 1-based, joint name, value) and
        ``exceeded`` (bool). None if the result has no limits in its metadata.
    """
    md = result.metadata.get("limits")
    if not isinstance(md, dict):
        return None
    n, m = result.n_followers, result.dof
    names = list(result.metadata.get("joint_names") or [f"joint[{j}]" for j in range(m)])
    tau = result.tau[:, 1:, :]
    dq = result.dq[:, 1:, :]
    eff = _limits(md.get("effort", []), n, m)
    vel = _limits(md.get("velocity", []), n, m)
    peak_e, frac_e = _ratio_table(tau, eff)
    peak_v, frac_v = _ratio_table(dq, vel)
    over_v = np.where(np.isfinite(vel), _fraction_over(dq, vel), np.nan) \
        if dq.shape[0] else frac_v
    saturated = bool(md.get("saturated", False))
    if saturated:  # at the limit is saturated, not exceeded; a saturated run never exceeds
        exceeded_e = False
    else:
        with np.errstate(invalid="ignore"):
            exceeded_e = bool(np.any(np.nan_to_num(peak_e, nan=0.0) > 1.0 + AT_LIMIT_RTOL))
        frac_e = np.where(np.isfinite(eff), _fraction_over(tau, eff * (1 + AT_LIMIT_RTOL)),
                          np.nan) if tau.shape[0] else frac_e
    lower = _limits(md.get("lower", []), n, m)
    upper = _limits(md.get("upper", []), n, m)
    lower = np.where(np.isfinite(lower), lower, -np.inf)
    idx = md.get("position_index") or [None] * m
    excursion = np.full((n, m), np.nan)
    frac_p = np.full((n, m), np.nan)
    for j, qi in enumerate(idx[:m]):
        if qi is None:
            continue
        s = np.array(result.q[:, 1:, int(qi)])                        # (T, n)
        below = np.maximum(lower[:, j][None, :] - s, 0.0)
        above = np.maximum(s - upper[:, j][None, :], 0.0)
        out = np.maximum(below, above)
        has = np.isfinite(lower[:, j]) | np.isfinite(upper[:, j])
        if s.shape[0]:
            excursion[:, j] = np.where(has, np.max(out, axis=0), np.nan)
            frac_p[:, j] = np.where(has, np.mean(out > 0, axis=0), np.nan)
    return {
        "torque_limits": md.get("torque_limits", "report"),
        "saturated": saturated,
        "effort": {"peak_ratio": _nan_to_none(peak_e), "fraction": _nan_to_none(frac_e),
                   "worst": _worst(peak_e, names), "exceeded": exceeded_e,
                   "fraction_meaning": "saturated" if saturated else "exceeded"},
        "velocity": {"peak_ratio": _nan_to_none(peak_v), "fraction": _nan_to_none(over_v),
                     "worst": _worst(peak_v, names),
                     "exceeded": bool(np.any(np.nan_to_num(peak_v, nan=0.0) > 1.0))},
        "position": {"max_excursion": _nan_to_none(excursion), "fraction": _nan_to_none(frac_p),
                     "worst": _worst(excursion, names),
                     "exceeded": bool(np.any(np.nan_to_num(excursion, nan=0.0) > 0.0))},
    }
