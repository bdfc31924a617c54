"""Network studies: synchronization against delay, loss, dwell time and trigger threshold.

``mrms scaling delay|loss|dwell|trigger`` (``docs/network.md``) runs one built-in
scenario (``paper-case1``, and ``panda9`` for delays) with one network setting swept:

* ``delay``: a constant delay on every edge; then the largest delay that keeps the
  team synchronized, by bisection between the last synchronized and the first
  unsynchronized grid delay; next to each run the linear theory's steady-state
  error (:func:`mrms.network.theory.delay_error`), and on paper-case1 the ``oracle``
  law (the theory's own setting) at :data:`ORACLE_DELAYS`;
* ``loss``: Bernoulli loss probability on every edge, and Gilbert–Elliott bursts of
  the same mean rate (bursts of ``max(20, p / (1 − p))`` send instants on average);
  next to each run the linear theory at a delay equal to the measured mean age of
  what the law used (hold-last-value turns losses into extra delay);
* ``dwell``: paper-case1's graph split into two graphs that each lack a spanning tree
  rooted at the leader (their union is the graph), switched every ``dwell`` seconds,
  with ``on_down = "hold"`` and ``"forget"``;
* ``trigger``: event-triggered sending with absolute thresholds, with the ``oracle``
  and the ``neuro`` law (Euler, where the bound is stated): messages per second
  against the error, and how far each run moves from continuous communication
  (:func:`deviation`) against the a-priori bound (:mod:`mrms.network.theory`).

Every case is an :class:`~mrms.scenarios.Experiment` with a ``[network]`` table;
:func:`run_network_case` runs one and returns its table row (:data:`NETWORK_COLUMNS`).
"Synchronized" is the verdict of :func:`synchronized`.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from mrms import _validate as _v
from mrms.scenarios.builtin import get_scenario
from mrms.scenarios.experiment import Experiment
from mrms.studies._run import run_timed

__all__ = [
    "BURST",
    "DELAYS",
    "DWELLS",
    "DWELL_GRAPHS",
    "FULL_NETWORK",
    "LOSSES",
    "NETWORK_COLUMNS",
    "NETWORK_STUDIES",
    "ORACLE_DELAYS",
    "QUICK_NETWORK",
    "THRESHOLDS",
    "TRIGGER_LAWS",
    "NetworkCase",
    "NetworkStudySettings",
    "bisect_delay",
    "deviation",
    "experiment_json",
    "largest_synchronized_delay",
    "network_cases",
    "run_network_case",
    "run_network_study",
    "sync_tolerance",
    "synchronized",
    "with_theory_total",
]

log = logging.getLogger(__name__)

#: The studies ``mrms scaling`` runs on the network layer.
NETWORK_STUDIES: tuple[str, ...] = ("delay", "loss", "dwell", "trigger")
#: Constant delays [s] per scenario.
DELAYS: dict[str, tuple[float, ...]] = {
    "paper-case1": (0.0, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5),
    "panda9": (0.0, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05),
}
#: Constant delays [s] of the oracle-law check of the delay study (paper-case1).
ORACLE_DELAYS: tuple[float, ...] = (0.0, 0.01, 0.05, 0.1, 0.2)
#: Loss probabilities (Bernoulli, and Gilbert-Elliott with the same mean rate).
LOSSES: tuple[float, ...] = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.99)
#: Mean length of a Gilbert-Elliott burst [send instants].
BURST = 20.0
#: Dwell times [s] of the switching study.
DWELLS: tuple[float, ...] = (0.001, 0.005, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
#: paper5 split into two graphs without a spanning tree rooted at the leader whose
#: union is paper5: graph 0 reaches followers 3, 1, 2 (not 4), graph 1 reaches 4, 1.
DWELL_GRAPHS: tuple[tuple[tuple[int, int], ...], ...] = (
    ((0, 3), (3, 1), (3, 2)),
    ((0, 4), (4, 1), (2, 1), (2, 3)),
)
#: Absolute trigger thresholds (Euclidean over [q ⊖ q_sent, q̇ − q̇_sent]).
THRESHOLDS: tuple[float, ...] = (0.0, 1e-4, 3e-4, 1e-3, 3e-3, 0.01, 0.03, 0.1)

#: Laws of the trigger study (the a-priori bound is proven for the oracle law only).
TRIGGER_LAWS: tuple[str, ...] = ("oracle", "neuro")

#: Columns of the network studies' tables, in order.
NETWORK_COLUMNS: tuple[str, ...] = (
    "study", "scenario", "controller", "variant", "x", "duration_s", "dt_s", "integrator",
    "sync_rms", "sync_max", "tolerance", "synchronized", "theory", "theory_total",
    "deviation_max",
    "messages_per_s", "lost_fraction",
    "delay_mean_s", "age_mean_s", "age_max_s", "jointly_connected", "diverged", "wall_s",
)


def sync_tolerance(arm: Any) -> float:
    """The tolerance on the windowed RMS of ‖𝔼‖: ``0.01 min_j min(upper_j − lower_j, 2π)``
    over the arm's joints (0.0628 for the paper's arm), the library's verdict criterion."""
    import numpy as np

    span = np.asarray(arm.upper_limits, dtype=float) - np.asarray(arm.lower_limits, dtype=float)
    span = np.where(np.isfinite(span), np.minimum(span, 2 * math.pi), 2 * math.pi)
    return 0.01 * float(np.min(span))


def synchronized(result: Any, arm: Any) -> tuple[bool, float]:
    """(synchronized, tolerance): the library's verdict (:func:`mrms.results.verdict.verdict`)
    where this mrms has it; else the same criterion on the error alone: not diverged and
    windowed RMS ‖𝔼‖ <= :func:`sync_tolerance` of the leader's arm."""
    try:
        from mrms.results.verdict import verdict  # type: ignore[import-not-found,unused-ignore]
    except ImportError:
        tol = sync_tolerance(arm)
        rms = result.metrics()["sync_error_rms_window"]
        return (not result.diverged) and math.isfinite(rms) and rms <= tol, tol
    v = verdict(result)
    return bool(v.synchronized), float(v.tolerance)


@dataclass(frozen=True)
class NetworkStudySettings:
    """How long each run is.

    Attributes:
        duration: Simulated time [s] of every run (metrics over its second half).
        scenarios: Scenarios of the delay study (the others use ``paper-case1``).
        bisection: Bisection steps for the largest synchronized delay (0: none).
    """

    duration: float = 20.0
    scenarios: tuple[str, ...] = ("paper-case1", "panda9")
    bisection: int = 6

    def __post_init__(self) -> None:
        _v.real(self.duration, "study duration", 0.0, low_open=True, unit="s")
        for s in self.scenarios:
            _v.choice(s, "study scenario", tuple(DELAYS))
        _v.integer(self.bisection, "study bisection", 0, 30)


#: The full studies: 20 s runs, as the paper cases.
FULL_NETWORK = NetworkStudySettings()
#: A smoke run of the same tables: 1 s runs, no bisection.
QUICK_NETWORK = NetworkStudySettings(duration=1.0, bisection=0)


@dataclass(frozen=True)
class NetworkCase:
    """One run of a network study: its table keys, its experiment, its theory value."""

    study: str
    scenario: str
    variant: str
    x: float
    experiment: Experiment = field(repr=False)
    theory: float = math.nan


def _experiment(scenario: str, duration: float, network: dict[str, Any],
                label: str, overrides: Sequence[str] = ()) -> Experiment:
    base = get_scenario(scenario).with_overrides([f"sim.duration={duration}", *overrides])
    data = base.to_dict()
    data["network"] = network
    data["name"] = f"{scenario}-{label}"
    data["description"] = f"network study: {scenario}, {label}"
    return Experiment.from_dict(data)


def _delay_theory(scenario: str, tau: float, law: str | None = None) -> float:
    """The linear theory's steady error at delay ``tau`` for the scenario's gains (and
    its law, or ``law``: the ``neuro`` law's feed-forward is the delayed one, the
    ``oracle``'s the leader's acceleration now)."""
    from mrms.network.theory import delay_error
    from mrms.scenarios.build import build_topology, build_trajectory, load_arm_spec

    exp = get_scenario(scenario)
    ctl = exp.controller
    kp, kv = ctl.get("kp"), ctl.get("kv")
    if not isinstance(kp, (int, float)) or not isinstance(kv, (int, float)):
        return math.nan
    arm = load_arm_spec(exp.arms[0])
    traj = build_trajectory(exp.trajectory, arm)
    amp, omega = getattr(traj, "amplitude", None), getattr(traj, "omega", None)
    if amp is None or omega is None:
        return math.nan
    return delay_error(build_topology(exp.topology), float(kp), float(kv), tau, amp, omega,
                       delayed_feedforward=(law or ctl.get("name")) == "neuro")


def network_cases(study: str, settings: NetworkStudySettings) -> list[NetworkCase]:
    """The grid of ``study`` (one of :data:`NETWORK_STUDIES`)."""
    _v.choice(study, "network study", NETWORK_STUDIES)
    d = settings.duration
    cases: list[NetworkCase] = []
    if study == "delay":
        for sc in settings.scenarios:
            for tau in DELAYS[sc]:
                cases.append(NetworkCase("delay", sc, "constant", tau,
                                         _experiment(sc, d, {"delay": tau}, f"delay-{tau:g}"),
                                         _delay_theory(sc, tau)))
            if sc == "paper-case1":
                # the oracle law (exact model, leader acceleration now): the linear
                # theory's own setting, a check of the layer against it
                for tau in ORACLE_DELAYS:
                    cases.append(NetworkCase(
                        "delay", sc, "oracle", tau,
                        _experiment(sc, d, {"delay": tau}, f"delay-{tau:g}-oracle",
                                    ["controller=oracle"]),
                        _delay_theory(sc, tau, "oracle")))
    elif study == "loss":
        for p in LOSSES:
            cases.append(NetworkCase("loss", "paper-case1", "bernoulli", p,
                                     _experiment("paper-case1", d, {"loss": p}, f"loss-{p:g}")))
            if 0 < p < 1:
                # the same mean rate p in bursts of BURST instants on average (longer
                # where p_good_bad would exceed 1: bursts of p / (1 - p) instants)
                pbg = min(1.0 / BURST, (1.0 - p) / p)
                pgb = p * pbg / (1.0 - p)
                ge = {"kind": "gilbert-elliott", "p_good_bad": pgb, "p_bad_good": pbg}
                cases.append(NetworkCase("loss", "paper-case1", "gilbert-elliott", p,
                                         _experiment("paper-case1", d, {"loss": ge},
                                                     f"bursty-{p:g}")))
    elif study == "dwell":
        graphs = [[list(e) for e in g] for g in DWELL_GRAPHS]
        # a run shorter than one cycle never has both graphs: the leader cannot reach
        # every follower and the simulator refuses it (mrms.network.graphs)
        dwells = [dw for dw in DWELLS if len(DWELL_GRAPHS) * dw <= d * (1 + 1e-12)]
        if len(dwells) < len(DWELLS):
            log.info("dwell study: %g s runs leave out dwells %s (longer than half the run)",
                     d, [dw for dw in DWELLS if dw not in dwells])
        for on_down in ("hold", "forget"):
            for dw in dwells:
                net = {"schedule": {"graphs": graphs, "dwell": dw, "on_down": on_down}}
                cases.append(NetworkCase("dwell", "paper-case1", on_down, dw,
                                         _experiment("paper-case1", d, net,
                                                     f"dwell-{dw:g}-{on_down}")))
    else:
        own = get_scenario("paper-case1").controller.get("name")
        for law in TRIGGER_LAWS:
            # the scenario's own law keeps its settings (``controller=neuro`` would reset
            # them to the law's defaults, which derive other gains from the arm)
            law_set = [] if law == own else [f"controller={law}"]
            for thr in THRESHOLDS:
                cases.append(NetworkCase("trigger", "paper-case1", law, thr,
                                         _experiment("paper-case1", d,
                                                     {"trigger": {"threshold": thr}},
                                                     f"trigger-{thr:g}-{law}",
                                                     ["sim.integrator=euler", *law_set]),
                                         _trigger_theory(thr)))
    return cases


def _trigger_theory(threshold: float) -> float:
    """The oracle law's bound on the change of ‖𝔼‖ (:func:`oracle_sync_bound`)."""
    from mrms.network.theory import oracle_sync_bound
    from mrms.scenarios.build import build_topology

    exp = get_scenario("paper-case1")
    return oracle_sync_bound(build_topology(exp.topology), float(exp.controller["kp"]),
                             float(exp.controller["kv"]), threshold, 2)["sync"]


def run_network_case(case: NetworkCase) -> dict[str, Any]:
    """Run one case; its row of :data:`NETWORK_COLUMNS`."""
    return _run_case(case)[0]


def _run_case(case: NetworkCase) -> tuple[dict[str, Any], Any]:
    sim, result, wall = run_timed(case.experiment)
    m = result.metrics()
    ok, tol = synchronized(result, sim.team.leader)
    net = result.summary().get("network", {})
    exp = case.experiment
    return {
        "study": case.study, "scenario": case.scenario,
        "controller": exp.controller.get("name", ""), "variant": case.variant, "x": case.x,
        "duration_s": float(exp.sim["duration"]), "dt_s": float(exp.sim.get("dt", 1e-3)),
        "integrator": str(exp.sim.get("integrator", "rk4")),
        "sync_rms": m["sync_error_rms_window"], "sync_max": m["sync_error_max_window"],
        "tolerance": tol, "synchronized": bool(ok), "theory": case.theory,
        "messages_per_s": _f(net.get("messages_per_s")),
        "lost_fraction": _f(net.get("lost_fraction")),
        "delay_mean_s": _f(net.get("delay_mean_s")), "age_mean_s": _f(net.get("age_mean_s")),
        "age_max_s": _f(net.get("age_max_s")),
        "jointly_connected": net.get("jointly_connected"),
        "theory_total": math.nan, "deviation_max": math.nan,
        "diverged": bool(result.diverged), "wall_s": wall,
    }, result


def deviation(result: Any, reference: Any) -> float:
    """``max_t ‖𝔼(t) − 𝔼_ref(t)‖`` over the recorded samples (the true errors, all
    followers' ``[e_p; e_v]`` stacked): how far a run moved from ``reference``."""
    import numpy as np

    d = np.sum((result.e_p - reference.e_p) ** 2 + (result.e_v - reference.e_v) ** 2,
               axis=(1, 2))
    return float(np.sqrt(np.max(d)))


def _f(x: Any) -> float:
    return math.nan if x is None else float(x)


def bisect_delay(scenario: str, rows: Sequence[dict[str, Any]], settings: NetworkStudySettings
                 ) -> list[dict[str, Any]]:
    """Rows of a bisection for the largest synchronized delay of ``scenario`` between the
    largest grid delay that synchronized and the next one (variant ``"bisection"``), down
    to the run's evaluation grid (finer delays give the same run)."""
    mine = sorted((r for r in rows if r["scenario"] == scenario and r["variant"] == "constant"),
                  key=lambda r: r["x"])
    lo = next((r["x"] for r in reversed(mine) if r["synchronized"]), None)
    hi = next((r["x"] for r in mine if lo is not None and r["x"] > lo
               and not r["synchronized"]), None)
    out: list[dict[str, Any]] = []
    if lo is None or hi is None:
        return out
    # a message is seen at the first evaluation at or after its arrival: delays are
    # resolved to the evaluation grid (dt / 2 with RK4, dt with Euler), no finer
    sim = get_scenario(scenario).sim
    grid = float(sim.get("dt", 1e-3)) * (0.5 if sim.get("integrator", "rk4") == "rk4" else 1.0)
    for _ in range(settings.bisection):
        if hi - lo <= grid * (1 + 1e-9):
            break
        mid = 0.5 * (lo + hi)
        case = NetworkCase("delay", scenario, "bisection", mid,
                           _experiment(scenario, settings.duration, {"delay": mid},
                                       f"delay-{mid:g}"), _delay_theory(scenario, mid))
        row = run_network_case(case)
        log.info("bisection %s: delay %.4g s -> %s (RMS %.4g)", scenario, mid,
                 "synchronized" if row["synchronized"] else "not synchronized", row["sync_rms"])
        out.append(row)
        if row["synchronized"]:
            lo = mid
        else:
            hi = mid
    return out


def largest_synchronized_delay(rows: Sequence[dict[str, Any]], scenario: str
                               ) -> tuple[float | None, float | None]:
    """(largest delay seen synchronized, smallest delay seen not synchronized) of ``rows``."""
    mine = [r for r in rows if r["scenario"] == scenario and r["study"] == "delay"
            and r["variant"] in ("constant", "bisection")]
    ok = [r["x"] for r in mine if r["synchronized"]]
    bad = [r["x"] for r in mine if not r["synchronized"]]
    lo = max(ok) if ok else None
    hi = min((x for x in bad if lo is None or x > lo), default=None)
    return lo, hi


def run_network_study(study: str, settings: NetworkStudySettings) -> list[dict[str, Any]]:
    """Every case of ``study`` one after the other, plus the delay bisections."""
    rows = []
    cases = network_cases(study, settings)
    continuous: dict[str, Any] = {}
    for k, case in enumerate(cases, 1):
        row, result = _run_case(case)
        if study == "trigger":
            # threshold 0 comes first: continuous communication, the reference
            if case.x == 0.0:
                continuous[case.variant] = result
            row["deviation_max"] = deviation(result, continuous[case.variant])
        if study == "loss" and math.isfinite(row["age_mean_s"]):
            # hold-last-value makes a loss an extra delay: the linear theory at the
            # mean age of what the law used (geometric, dt p / (1 - p) for Bernoulli)
            row["theory"] = _delay_theory(case.scenario, row["age_mean_s"])
        log.info("[%d/%d] %s %s %s x=%g: RMS %.4g (%s), %s msg/s, wall %.1f s", k, len(cases),
                 study, case.scenario, case.variant, case.x, row["sync_rms"],
                 "synchronized" if row["synchronized"] else "not synchronized",
                 f"{row['messages_per_s']:.4g}", row["wall_s"])
        rows.append(row)
    if study == "delay":
        for sc in settings.scenarios:
            rows += bisect_delay(sc, rows, settings)
    return with_theory_total(rows)


def with_theory_total(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Fill ``theory_total = sqrt(rms_0² + theory²)``, ``rms_0`` the error of the same
    scenario with the setting at 0 (an ideal network): the linear theory predicts only
    what the network adds; this assumes the two parts uncorrelated over the window
    (checked with the oracle law in ``docs/network.md``)."""
    base = {(r["study"], r["scenario"], r["controller"]): r["sync_rms"] for r in rows
            if r["x"] == 0.0 and r["study"] in ("delay", "loss")}
    out = []
    for r in rows:
        r = dict(r)
        b = base.get((r["study"], r["scenario"], r["controller"]), math.nan)
        th = r.get("theory", math.nan)
        if isinstance(th, float) and math.isfinite(th) and math.isfinite(b):
            r["theory_total"] = math.hypot(b, th)
        out.append(r)
    return out


def experiment_json(case: NetworkCase) -> str:
    """The case's ``[network]`` table as JSON (for ``--set network=...``)."""
    return json.dumps(case.experiment.network)
