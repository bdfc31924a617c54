"""Scaling studies: residual synchronization error and wall time versus DOF and team size.

Both studies run the high-DOF recipe of :mod:`mrms.scenarios.high_dof` (the same
uncertainty, leader path and gains) and change one thing:

* :func:`dof_cases`: the arm, ``chain-N`` for N = 2, 4, 8, 16, 32 (a generated
  spatial N-link arm of 10 kg total), 4 followers on the ``paper5`` topology;
* :func:`team_cases`: the team size, n = 4, 8, 16, 32, 64 UR5 followers on a
  seeded random spanning tree and on a chain (where information must travel
  n hops from the leader).

Every case is an :class:`~mrms.scenarios.Experiment`; :func:`run_cases` runs
them one after the other (the machine may be shared, and wall time is one of
the measured columns) and returns one row per case.

Besides the paper's windowed RMS of ‖𝔼‖ (which grows like ``sqrt(n m)`` even
when every joint synchronizes equally well, since 𝔼 stacks ``2 n m`` errors),
the rows give the same RMS per error entry (``/ sqrt(2 n m)``) and the
followers' tracking error to the leader ``q_i − q_l`` (RMS and max over the
window, joints and followers), which is what "information travelling far"
degrades on a chain.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.scenarios.experiment import Experiment
from mrms.scenarios.high_dof import (
    HIGH_DOF_CONTROLLER,
    HIGH_DOF_INITIAL,
    HIGH_DOF_TRAJECTORY,
    high_dof_uncertainty,
)
from mrms.studies._run import run_timed

__all__ = [
    "COLUMNS",
    "DOFS",
    "FULL",
    "QUICK",
    "TEAM_SIZES",
    "TEAM_TOPOLOGIES",
    "Case",
    "StudySettings",
    "controller_spec",
    "dof_cases",
    "run_case",
    "run_cases",
    "team_cases",
]

log = logging.getLogger(__name__)

#: Degrees of freedom of the DOF study (``chain-N``).
DOFS: tuple[int, ...] = (2, 4, 8, 16, 32)
#: Follower counts of the team-size study.
TEAM_SIZES: tuple[int, ...] = (4, 8, 16, 32, 64)
#: Topology generators of the team-size study.
TEAM_TOPOLOGIES: tuple[str, ...] = ("random-tree", "chain")
#: Laws compared (the oracle knows the true dynamics: the floor).
CONTROLLERS: tuple[str, ...] = ("neuro", "pd", "oracle")
#: Seed of the random spanning trees.
TREE_SEED = 7
#: Total mass of the generated ``chain-N`` arms [kg] (robots/chain.py); payload 2 % of it.
CHAIN_PAYLOAD_KG = 0.2
#: UR5 payload (as in the ``ur5x5`` scenario) [kg].
UR5_PAYLOAD_KG = 0.4

#: Columns of the result tables, in order.
COLUMNS: tuple[str, ...] = (
    "study", "arm", "dof", "n_followers", "topology", "controller", "duration_s", "dt_s",
    "sync_rms", "sync_rms_per_entry", "sync_max", "tracking_rms_rad", "tracking_max_rad",
    "wall_s", "diverged",
)


@dataclass(frozen=True)
class StudySettings:
    """Simulated time and step of every case of a study.

    Attributes:
        duration: Simulated time [s]; metrics over its second half.
        dt: Integration step [s] (RK4).
        controllers: Laws to run per case.
    """

    duration: float
    dt: float
    controllers: tuple[str, ...] = CONTROLLERS

    def __post_init__(self) -> None:
        for key in ("duration", "dt"):
            _v.real(getattr(self, key), f"study {key}", 0.0, low_open=True)
        bad = [c for c in self.controllers if c not in CONTROLLERS]
        if bad or not self.controllers:
            raise ConfigError(f"study controllers must be among {list(CONTROLLERS)}, "
                              f"got {list(self.controllers)}")


#: The full studies: 10 s at dt = 2 ms. The gains' fastest closed-loop mode is about
#: 48 rad/s (0.1 rad per step); at dt = 1 ms the DOF study gives the same three digits
#: (docs/high-dof.md). Both studies take minutes on a 2-core machine.
FULL = StudySettings(duration=10.0, dt=2e-3)
#: A smoke run of the same tables (CI, examples): 1 s at dt = 2 ms.
QUICK = StudySettings(duration=1.0, dt=2e-3)


@dataclass(frozen=True)
class Case:
    """One run of a study: its table keys and its experiment."""

    study: str
    arm: str
    dof: int
    n_followers: int
    topology: str
    controller: str
    experiment: Experiment = field(repr=False)


def controller_spec(name: str) -> dict[str, Any]:
    """The high-DOF controller table for law ``name`` (same kp, kv for every law: given
    ones are copied, derived ones are derived alike for every law)."""
    if name == "neuro":
        return dict(HIGH_DOF_CONTROLLER)
    _v.choice(name, "study controller", CONTROLLERS)
    return {"name": name, **{k: HIGH_DOF_CONTROLLER[k] for k in ("kp", "kv")
                             if k in HIGH_DOF_CONTROLLER}}


def _experiment(name: str, arm: str, topology: dict[str, Any], controller: str,
                payload_kg: float, settings: StudySettings) -> Experiment:
    return Experiment(
        name=name, arms=(arm,), topology=topology, controller=controller_spec(controller),
        trajectory=dict(HIGH_DOF_TRAJECTORY), uncertainty=high_dof_uncertainty(payload_kg),
        sim={"duration": float(settings.duration), "dt": float(settings.dt),
             "integrator": "rk4", "record_every": max(1, int(round(0.01 / settings.dt)))},
        initial=dict(HIGH_DOF_INITIAL), seed=0,
        description=f"scaling study: {arm}, {topology}, {controller}",
    )


def dof_cases(settings: StudySettings, dofs: Sequence[int] = DOFS) -> list[Case]:
    """``chain-N`` teams of 4 followers on ``paper5``, one case per N and law."""
    cases = []
    for n_dof in dofs:
        _v.integer(n_dof, "DOF (chain-N)", 1, 64)
        for ctrl in settings.controllers:
            arm = f"chain-{n_dof}"
            exp = _experiment(f"dof-{arm}-{ctrl}", arm, {"preset": "paper5"}, ctrl,
                              CHAIN_PAYLOAD_KG, settings)
            cases.append(Case("dof", arm, n_dof, 4, "paper5", ctrl, exp))
    return cases


def team_cases(settings: StudySettings, sizes: Sequence[int] = TEAM_SIZES,
               topologies: Sequence[str] = TEAM_TOPOLOGIES) -> list[Case]:
    """UR5 teams of n followers on each topology, one case per n, topology and law."""
    cases = []
    for topo in topologies:
        _v.choice(topo, "team topology", TEAM_TOPOLOGIES)
    for n in sizes:
        _v.integer(n, "team size", 1)
        for topo in topologies:
            spec: dict[str, Any] = ({"generator": "random-tree", "n": n, "seed": TREE_SEED}
                                    if topo == "random-tree" else {"generator": "chain", "n": n})
            for ctrl in settings.controllers:
                exp = _experiment(f"team-{n}-{topo}-{ctrl}", "ur5", spec, ctrl,
                                  UR5_PAYLOAD_KG, settings)
                cases.append(Case("team", "ur5", 6, n, topo, ctrl, exp))
    return cases


def run_case(case: Case) -> dict[str, Any]:
    """Run one case and return its table row (see :data:`COLUMNS`)."""
    _, result, wall = run_timed(case.experiment)
    exp = case.experiment
    row: dict[str, Any] = {
        "study": case.study, "arm": case.arm, "dof": case.dof, "n_followers": case.n_followers,
        "topology": case.topology, "controller": case.controller,
        "duration_s": float(exp.sim["duration"]), "dt_s": float(exp.sim["dt"]),
        "wall_s": wall, "diverged": bool(result.diverged),
    }
    m = result.metrics()
    n, dof = case.n_followers, case.dof
    row["sync_rms"] = m["sync_error_rms_window"]
    row["sync_max"] = m["sync_error_max_window"]
    row["sync_rms_per_entry"] = m["sync_error_rms_window"] / math.sqrt(2 * n * dof)
    row["tracking_rms_rad"], row["tracking_max_rad"] = _tracking(result)
    return row


def _tracking(result: Any) -> tuple[float, float]:
    """RMS and max of q_i − q_l over the window, from E_p = (H ⊗ I) (q − 1 ⊗ q_l)."""
    mask = result.window_mask()
    if not np.any(mask):
        return math.nan, math.nan
    ep = result.e_p[mask]                              # (T, n, m)
    delta = np.linalg.solve(result.H, ep)              # H⁻¹ per sample and joint
    return float(np.sqrt(np.mean(delta**2))), float(np.max(np.abs(delta)))


def run_cases(cases: Iterable[Case]) -> list[dict[str, Any]]:
    """Run ``cases`` one after the other; one row per case, in order."""
    rows = []
    cases = list(cases)
    for k, case in enumerate(cases, 1):
        row = run_case(case)
        log.info("[%d/%d] %s %s n=%d %s %s: RMS %.4g, wall %.1f s", k, len(cases), case.study,
                 case.arm, case.n_followers, case.topology, case.controller, row["sync_rms"],
                 row["wall_s"])
        rows.append(row)
    return rows
