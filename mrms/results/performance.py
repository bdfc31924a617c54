r"""The synchronization literature's standard metrics of a run, team-wide and per follower.

Beside the windowed RMS / max / L2 of ‖𝔼‖ (:meth:`mrms.results.Result.metrics`), papers
on multi-arm synchronization report how fast the team gets close and what it costs:

``settling_time`` [s]
    The time after which the error stays inside the band ``ε`` for the rest of the run:
    the first recorded sample ``t_k`` with ``‖𝔼(t_j)‖ <= ε`` for every ``j >= k`` (per
    follower: ``‖[e_i^p, e_i^v]‖``, the same ``ε``). None (``null``) when the last
    sample is outside the band: the run never settled (then ``settled`` is false;
    ``settled`` says it, so ``null_reasons`` keeps meaning "not finite").
``rms_after_settling``
    RMS of the same norm from ``settling_time`` to the end (None if it never settled).
``torque_peak`` [N·m]
    Largest ``|τ_ij|`` over the run (followers only; the leader is the reference).
``torque_rms`` [N·m]
    RMS over the run of ``‖τ_i(t)‖`` (team: over followers and time).
``control_energy`` [N²·m²·s]
    ``∫ ‖τ_i‖² dt`` over the run (trapezoid on the recorded samples; team: the sum).

The band ``ε`` [rad, rad/s]: ``sim.sync_tolerance`` when the run set one, else the
default tolerance of the synchronization verdict, 1 % of the smallest joint range
(ranges capped at 2π; 2π for continuous joints; :func:`default_band`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.results._blocks import rowwise

__all__ = ["default_band", "performance", "settling_index"]


def default_band(result: Any) -> float:
    """The band ε [rad]: the verdict's tolerance (:func:`mrms.results.verdict.sync_tolerance`:
    ``sim.sync_tolerance`` if set, else 1 % of the smallest joint range, capped at 2π)."""
    from mrms.results.verdict import sync_tolerance

    return sync_tolerance(result)


def settling_index(norm: NDArray[np.float64], band: float) -> int | None:
    """First index after which ``norm`` stays ``<= band``; None if its last value is above.

    Args:
        norm: A non-negative time series ``(T,)`` (NaN counts as outside).
        band: The band ε.
    """
    inside = np.asarray(norm <= band)
    if not inside.size or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return int(outside[-1] + 1) if outside.size else 0


def _settle(t: NDArray[np.float64], norm: NDArray[np.float64],
            band: float) -> tuple[float | None, float | None]:
    k = settling_index(norm, band)
    if k is None:
        return None, None
    return float(t[k]), float(np.sqrt(np.mean(norm[k:] ** 2)))


def _torque(t: NDArray[np.float64], sq: NDArray[np.float64],
            peak: NDArray[np.float64]) -> dict[str, float]:
    """Peak, RMS and energy of one or more followers' torques from ``sq = ‖τ_i‖²`` and
    ``peak = max_j |τ_ij|`` per sample, ``(T, k)`` each."""
    if not sq.size:
        nan = float("nan")
        return {"torque_peak": nan, "torque_rms": nan, "control_energy": nan}
    energy = float(np.sum(np.trapezoid(sq, t, axis=0))) if t.size > 1 else 0.0
    return {"torque_peak": float(np.max(peak)),
            "torque_rms": float(np.sqrt(np.mean(sq))),
            "control_energy": energy}


def performance(result: Any, band: float | None = None) -> dict[str, Any]:
    """Settling time, RMS after it, peak / RMS torque and control energy (module docstring).

    Args:
        result: A :class:`~mrms.results.Result`.
        band: The band ε [rad]; default :func:`default_band`.

    Returns:
        ``{"band": ε, "team": {...}, "followers": [{...}, ...]}`` with the keys
        ``settled``, ``settling_time``, ``rms_after_settling``, ``torque_peak``, ``torque_rms``,
        ``control_energy`` (each follower's entry also has ``follower``, 1-based as in
        the paper, ``rms_window`` and ``max_window``). Unsettled values are None.
    """
    eps = float(default_band(result) if band is None else band)
    t = result.t
    team_norm = result.sync_error_norm()
    ts, rms_after = _settle(t, team_norm, eps)
    sq = result._torque_sq()                                                 # (T, n)
    peak = rowwise(lambda tau: np.max(np.abs(tau[:, 1:, :]), axis=2), result.tau)
    team: dict[str, Any] = {"settled": ts is not None, "settling_time": ts,
                            "rms_after_settling": rms_after, **_torque(t, sq, peak)}
    per = np.sqrt(result._follower_sq())                                    # (T, n)
    mask = result.window_mask()
    followers = []
    for i in range(result.n_followers):
        ts_i, rms_i = _settle(t, per[:, i], eps)
        win = per[mask, i]
        followers.append({
            "follower": i + 1,
            "rms_window": float(np.sqrt(np.mean(win**2))) if win.size else float("nan"),
            "max_window": float(np.max(win)) if win.size else float("nan"),
            "settled": ts_i is not None, "settling_time": ts_i, "rms_after_settling": rms_i,
            **_torque(t, sq[:, i:i + 1], peak[:, i:i + 1]),
        })
    return {"band": eps, "team": team, "followers": followers}
