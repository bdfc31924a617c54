"""``mrms tune``: refine the arm-aware defaults by a short, budgeted search.

The derived settings (:mod:`mrms.control.tuning`) come from a linear model of each
joint's loop and conservative bounds on the start transient. :func:`tune` checks and
refines them on the experiment itself: it simulates a few seconds for a handful of
candidate targets and keeps the best one that stays within the arm's limits.

Search space (the :class:`~mrms.control.tuning.TuningTargets` knobs that matter most):

* ``bandwidth``: the derived per-joint bandwidths times a factor ``s`` in
  ``[0.5, 1.5]`` (log-uniform),
* ``integral_ratio`` κ in ``[2, 8]`` (log-uniform),
* ``stiffness_share`` f in ``[0.1, 0.5]`` (uniform).

Objective: the windowed RMS of ‖𝔼‖ (the verdict's measure, second half of the run) of a
``duration``-second run; a candidate whose run diverges, or exceeds an effort (when
torques are not saturated), velocity or position limit, is infeasible. The best feasible
candidate wins; the derived settings are candidate 0, so the result is never worse than
them on this objective, and a tie keeps them.

Budget: ``budget`` runs (default 12) of ``duration`` seconds (default 4 s, at most the
experiment's own duration), one at a time; candidates 1.. are drawn from a
``numpy.random.default_rng(seed)`` stream, so the search is deterministic for a seed
(the runs themselves are deterministic).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrms import _validate as _v
from mrms.errors import ConfigError, SimulationDiverged

__all__ = ["Candidate", "TuneResult", "tune"]

log = logging.getLogger(__name__)

#: Search box of the bandwidth factor, κ and f (see the module docstring).
BANDWIDTH_FACTOR = (0.5, 1.5)
INTEGRAL_RATIO = (2.0, 8.0)
STIFFNESS_SHARE = (0.1, 0.5)


@dataclass(frozen=True)
class Candidate:
    """One evaluated point of the search.

    Attributes:
        index: 0 for the derived settings, then in evaluation order.
        factor: Bandwidth factor ``s`` (1 for the derived settings).
        integral_ratio: κ.
        stiffness_share: f.
        rms: Windowed RMS of ‖𝔼‖ [rad] (NaN if the run diverged).
        feasible: Within every limit and not diverged.
        why: The verdict's reasons that concern limits or divergence ("" if none).
    """

    index: int
    factor: float
    integral_ratio: float
    stiffness_share: float
    rms: float
    feasible: bool
    why: str = ""


@dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` found.

    Attributes:
        experiment: The experiment with the best candidate's tuning targets in
            ``controller.tuning`` (the derivation then gives exactly the settings run).
        best: The winning :class:`Candidate`.
        candidates: Every evaluated candidate, in order.
        duration: Simulated time per run [s].
    """

    experiment: Any
    best: Candidate
    candidates: tuple[Candidate, ...] = field(default_factory=tuple)
    duration: float = 0.0

    def table(self) -> str:
        """The candidates as a Markdown table (best marked)."""
        lines = ["| # | bandwidth factor | κ | f | RMS ‖𝔼‖ [rad] | within limits |",
                 "|---|---|---|---|---|---|"]
        for c in self.candidates:
            mark = " **best**" if c.index == self.best.index else ""
            ok = "yes" if c.feasible else f"no: {c.why}"
            lines.append(f"| {c.index}{mark} | {c.factor:.3g} | {c.integral_ratio:.3g} | "
                         f"{c.stiffness_share:.3g} | {c.rms:.4g} | {ok} |")
        return "\n".join(lines) + "\n"


def _limit_reasons(result: Any) -> str:
    v = result.verdict()
    return "; ".join(r for r in v.reasons if "RMS" not in r)


def tune(exp: Any, *, budget: int = 12, duration: float = 4.0, seed: int = 0) -> TuneResult:
    """Search the neuro law's tuning targets for ``exp`` (see the module docstring).

    Args:
        exp: An :class:`~mrms.scenarios.Experiment` whose controller is the neuro law.
        budget: Number of runs, >= 1 (the first is the derived settings).
        duration: Simulated time per run [s] (at most the experiment's).
        seed: Seed of the candidates.

    Returns:
        The :class:`TuneResult`.

    Raises:
        ConfigError: Not the neuro law, a controller that sets gains itself (nothing
            left to tune), or bad arguments.
    """
    from mrms.control.tuning import TuningTargets
    from mrms.scenarios.build import build_simulator

    budget = _v.integer(budget, "--budget", 1)
    duration = _v.real(duration, "--duration", 0, low_open=True, unit="s")
    seed = _v.integer(seed, "--seed", 0)
    if exp.controller.get("name") != "neuro":
        raise ConfigError(f"mrms tune tunes the neuro law; {exp.name!r} has controller "
                          f"{exp.controller.get('name')!r}")
    fixed = [k for k in ("kp", "kv", "gamma_f", "gamma_l", "q_p", "q_v") if k in exp.controller]
    if fixed:
        raise ConfigError(f"mrms tune derives the gains itself, but {exp.name!r} sets "
                          f"controller.{', controller.'.join(fixed)}; remove them to tune")
    full = float(exp.sim.get("duration", 20.0))
    duration = min(duration, full)
    base_targets = TuningTargets.from_dict(exp.controller.get("tuning") or {})
    short = dataclasses.replace(exp, sim={**exp.sim, "duration": duration})
    # the derived bandwidths of this run, the search's reference
    ref = build_simulator(short, progress=False).controller
    omega0 = np.asarray(ref.derivation.bandwidth if ref.derivation is not None
                        else base_targets.bandwidth, dtype=float)
    rng = np.random.default_rng(seed)
    points = [(1.0, base_targets.integral_ratio, base_targets.stiffness_share)]
    for _ in range(budget - 1):
        s = math.exp(rng.uniform(*np.log(BANDWIDTH_FACTOR)))
        kappa = math.exp(rng.uniform(*np.log(INTEGRAL_RATIO)))
        f = rng.uniform(*STIFFNESS_SHARE)
        points.append((s, kappa, f))
    candidates: list[Candidate] = []
    for k, (s, kappa, f) in enumerate(points):
        targets = {**base_targets.to_dict(), "integral_ratio": float(kappa),
                   "stiffness_share": float(f)}
        if k > 0:
            targets["bandwidth"] = [float(w) for w in s * omega0]
        trial = dataclasses.replace(short, controller={**exp.controller, "tuning": targets})
        try:
            result = build_simulator(trial, progress=False).run()
            rms = float(result.metrics()["sync_error_rms_window"])
            why = _limit_reasons(result)
        except SimulationDiverged as exc:
            rms, why = float("nan"), f"diverged at t = {exc.time:.3g} s"
        feasible = not why and math.isfinite(rms)
        cand = Candidate(k, float(s), float(kappa), float(f), rms, feasible, why)
        log.info("tune: candidate %d: s=%.3g kappa=%.3g f=%.3g rms=%.4g %s", k, s, kappa, f,
                 rms, "ok" if feasible else why)
        candidates.append(cand)
    ok = [c for c in candidates if c.feasible]
    best = min(ok, key=lambda c: (c.rms, c.index)) if ok else candidates[0]
    targets = {**base_targets.to_dict(), "integral_ratio": best.integral_ratio,
               "stiffness_share": best.stiffness_share}
    if best.index > 0:
        targets["bandwidth"] = [float(w) for w in best.factor * omega0]
    defaults = TuningTargets().to_dict()
    targets = {k: v for k, v in targets.items() if k not in defaults or defaults[k] != v}
    controller = {k: v for k, v in exp.controller.items() if k != "tuning"}
    if targets:
        controller["tuning"] = targets
    tuned = dataclasses.replace(exp, controller=controller)
    return TuneResult(experiment=tuned, best=best, candidates=tuple(candidates),
                      duration=duration)
