"""Divergence: when a run has diverged, the error that says so, and whether a smaller dt helps.

Every loop uses the same three pieces: :func:`bound_gate` (the cheap test of every
step: is every entry of the state within the bound? NaN fails it),
:func:`first_violation` (which arm and joint, when the gate fails) and
:func:`diverged_error` (the :class:`~mrms.errors.SimulationDiverged` to return);
the simulator then adds the advice of :func:`dt_hint`.

A divergence has two kinds of cause. A step too large for the fastest
dynamics (stiff joints, high gains) goes away with a smaller ``dt``; a
degenerate model, an unstable controller or a physical blow-up does not. The
"try a smaller dt" advice is only true for the first, so it is measured, not
guessed: :func:`dt_hint` runs the same simulation again with ``dt / 4`` (then
``dt / 16``) up to a little past the divergence and reports what happened. The probe runs only
when it is cheap (at most :data:`PROBE_MAX_STEPS` steps); otherwise the
message says that the step size was not checked.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from mrms.control._serial import bound_square_sum
from mrms.errors import SimulationDiverged

__all__ = ["PROBE_DT_FACTORS", "PROBE_MAX_STEPS", "Violation", "bound_gate", "diverged_error",
           "dt_hint", "first_violation"]

FloatArray = NDArray[np.float64]

#: The probe steps tried, as fractions of the run's dt (the next only if the previous failed).
PROBE_DT_FACTORS = (4, 16)
#: Largest number of steps of all probes together (about 4 x the steps of a run that diverged
#: at 20 s of dt = 1 ms, plus nothing for dt / 16); a probe costs seconds, once per failed run.
PROBE_MAX_STEPS = 100_000

_MODEL_ADVICE = ("look at the arm (mrms inspect: findings, mass matrix) and the controller "
                 "(smaller gains or a smaller projection radius)")


class Violation(NamedTuple):
    """The first entry of a state that is non-finite or beyond the bound."""

    #: 0 = the leader, 1..n = the followers
    arm: int
    #: the joint's name (or its coordinate index as a string)
    joint: str
    #: what is wrong, e.g. ``"velocity 1.2e+03 rad/s (bound 1000)"``
    what: str


def bound_gate(y: FloatArray, bound: float) -> Callable[[], bool]:
    """A function that is True while every entry of ``y`` (read at each call) is within
    ``bound``: one dot product, and the exact maximum only when the norm could exceed it
    (every ``|entry| <= ‖y‖₂``; NaN and inf fail both comparisons). The dot product stays
    on the calling thread (:mod:`mrms.control._serial`: a large team's state has more
    than the 10,000 entries OpenBLAS runs on all its threads)."""
    buf = np.zeros_like(y)
    bound2 = bound * bound
    square_sum, amax, absolute = bound_square_sum(y), np.maximum.reduce, np.absolute

    def within() -> bool:
        return bool(square_sum() <= bound2 or amax(absolute(y, out=buf)) <= bound)

    return within


def first_violation(ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray, arm: Any,
                    bound: float) -> Violation | None:
    """The first (arm index, joint name, what) that is non-finite or beyond ``bound``."""
    # fast path (every step): NaN compares False, so a non-finite value takes the slow path
    # (not Python's max(), which drops a NaN that is not first)
    if all(np.abs(x).max() <= bound for x in (ql, vl, Q, V)):
        return None
    names = arm.joint_names
    for idx, (q, v) in enumerate([(ql, vl)] + list(zip(Q, V, strict=True))):
        if np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.all(np.abs(v) <= bound) \
                and np.all(np.abs(q) <= bound):
            continue
        s_bad = ~np.isfinite(v) | (np.abs(v) > bound)
        if s_bad.any():
            j = int(np.argmax(s_bad))
            return Violation(idx, names[j], f"velocity {float(v[j]):.6g} rad/s (bound {bound:g})")
        jq = int(np.argmax(~np.isfinite(q) | (np.abs(q) > bound)))
        joint = next((jt.name for jt in arm.joints if jt.idx_q <= jq < jt.idx_q +
                      (2 if jt.kind == "continuous" else 1)), str(jq))
        return Violation(idx, joint, f"position coordinate {float(q[jq]):.6g} (bound {bound:g})")
    return None


def diverged_error(t: float, bad: Violation | tuple[int, str, str]) -> SimulationDiverged:
    """The exception for a divergence at ``t`` [s]; :meth:`Simulator.run` adds the measured
    dt advice (:func:`dt_hint`) before raising it."""
    arm_index, joint, what = bad
    who = "the leader" if arm_index == 0 else f"follower {arm_index}"
    return SimulationDiverged(
        f"simulation diverged at t = {t:.4f} s: {who}, joint {joint!r}: {what}.",
        time=t, arm=arm_index, joint=joint,
    )


def dt_hint(sim: Any, t_diverged: float) -> str:
    """The advice for a run of ``sim`` (a Simulator) that diverged at ``t_diverged`` [s]."""
    from mrms.sim.simulator import Simulator

    cfg = sim.sim
    horizon = min(cfg.duration, t_diverged + max(10 * cfg.dt, 0.1 * t_diverged))
    budget = PROBE_MAX_STEPS
    failed: list[str] = []
    for factor in PROBE_DT_FACTORS:
        dt = cfg.dt / factor
        steps = int(round(horizon / dt))
        if steps > budget or horizon < dt:
            break
        budget -= steps
        probe = Simulator(sim.team, sim.controller, sim.trajectory,
                          sim=dataclasses.replace(cfg, dt=dt, duration=horizon, progress=False,
                                                  record_every=max(1, steps)),
                          leader=sim.leader_cfg, initial=sim.initial, mode=sim.mode,
                          threads=sim.threads, network=sim.network_config)
        probe.advise_dt = False  # a probe reports its own divergence plainly
        try:
            probe.run()
        except SimulationDiverged as exc:
            failed.append(f"dt = {dt:g} s diverges too, at t = {exc.time:.4f} s")
            continue
        return (f"A smaller dt helps: with dt = {dt:g} s the same run passes t = {horizon:.4g} s "
                f"without diverging (set sim.dt, e.g. --dt {dt:g}).")
    if failed:
        return f"A smaller dt was tried and did not help ({'; '.join(failed)}): {_MODEL_ADVICE}."
    return (f"Whether a smaller dt helps was not checked (it would take more than "
            f"{PROBE_MAX_STEPS} steps); {_MODEL_ADVICE}.")
