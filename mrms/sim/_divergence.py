"""What to tell the user when a run diverges: does a smaller time step help?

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
from typing import Any

__all__ = ["PROBE_DT_FACTORS", "PROBE_MAX_STEPS", "dt_hint"]

#: The probe steps tried, as fractions of the run's dt (the next only if the previous failed).
PROBE_DT_FACTORS = (4, 16)
#: Largest number of steps of all probes together (about 4 x the steps of a run that diverged
#: at 20 s of dt = 1 ms, plus nothing for dt / 16); a probe costs seconds, once per failed run.
PROBE_MAX_STEPS = 100_000

_MODEL_ADVICE = ("look at the arm (mrms inspect: findings, mass matrix) and the controller "
                 "(smaller gains or a smaller projection radius)")


def dt_hint(sim: Any, t_diverged: float) -> str:
    """The advice for a run of ``sim`` (a Simulator) that diverged at ``t_diverged`` [s]."""
    from mrms.errors import SimulationDiverged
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
                          threads=sim.threads)
        probe._probing = True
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
