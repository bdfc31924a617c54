"""The runs behind ``mrms paper``: the paper's cases and the Table 1 sweep.

Each run is a built-in scenario plus overrides; results are saved under
``OUT/runs/<run name>/`` so every figure can be regenerated from files.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrms.reproduce.paper_data import PAPER_TABLE1_KP

__all__ = [
    "GRID_LEADER_RBF",
    "LAYOUTS",
    "NEURO_CASES",
    "RATES",
    "START_STATES",
    "RunSpec",
    "layout_overrides",
    "paper_runs",
    "run_all",
    "run_name",
]

#: The two readings of the learning rate: Γ as the rate, and the paper's 1/Γ.
RATES: tuple[str, ...] = ("direct", "inverse")

#: The two leader-estimator layouts: the paper-literal "line" of 7 centres (the
#: scenarios' default) and a 5⁴ grid over the leader's state.
LAYOUTS: tuple[str, ...] = ("line", "grid")

#: The grid estimator: 5 centres per input over q = (1, 1) ± 0.25 rad, q̇ ± 2 rad/s, which
#: hold the paper's leader orbits (amplitude 0.2 rad, speed up to 0.2 · 3π = 1.9 rad/s).
GRID_LEADER_RBF: dict[str, Any] = {
    "layout": "grid", "n_nodes": 5, "width": 1.0,
    "input_scale": [0.25, 0.25, 2.0, 2.0], "input_center": [1.0, 1.0, 0.0, 0.0],
}

#: Start states of the Kp sensitivity table: the scenarios' (offsets 0.05-0.1 rad at the
#: leader's velocity) and larger offsets (0.3-0.6 rad) at rest.
START_STATES: dict[str, tuple[str, ...]] = {
    "near": (),
    "rest": ("initial.offset=0.6", "initial.at_rest=true"),
}

#: The neuro law's runs of each case (Case 3 is the conventional law's).
NEURO_CASES: tuple[str, ...] = ("paper-case1", "paper-case2", "paper-case4-low",
                                "paper-case4-high")


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario name, overrides and the output folder name."""

    name: str
    scenario: str
    overrides: tuple[str, ...] = ()


def layout_overrides(layout: str) -> tuple[str, ...]:
    """Overrides selecting the leader-estimator ``layout`` (``"line"``: none)."""
    if layout == "line":
        return ()
    return (f"controller.rbf_l={json.dumps(GRID_LEADER_RBF, separators=(',', ':'))}",)


def run_name(base: str, rate: str | None = None, layout: str = "line") -> str:
    """``base-rate`` for the line layout (the first round's names), ``base-rate-grid``."""
    name = base if rate is None else f"{base}-{rate}"
    return name if layout == "line" else f"{name}-{layout}"


def paper_runs(quick: bool) -> list[RunSpec]:
    """Every run of the reproduction (shorter ones when ``quick``).

    Line layout (names of the first round): ``paper-caseN-RATE``, ``paper-case3``,
    ``table1-kpK-RATE``; the grid layout adds ``-grid``. Also: ``plant1.1-RATE[-grid]``
    (the neuro law on Case 3's plant), ``kprest-kpK-direct[-grid]`` (the Kp sweep from
    larger offsets at rest), ``onleader-case1-direct[-grid]`` (followers started on the
    leader) and ``oracle-case1[-onleader]`` (the exact-model law).
    """
    common: tuple[str, ...] = ("sim.duration=4", "sim.dt=0.002") if quick else ()
    plant11 = 'uncertainty=[{"kind":"inertial-scaling","factor":1.1}]'
    runs = []
    for layout in LAYOUTS:
        lay = common + layout_overrides(layout)
        for rate in RATES:
            r = (f"controller.rate={rate}",)
            for case in NEURO_CASES:
                runs.append(RunSpec(run_name(case, rate, layout), case, lay + r))
            runs.append(RunSpec(run_name("plant1.1", rate, layout), "paper-case1",
                                lay + r + (plant11,)))
        runs.append(RunSpec(run_name("onleader-case1", "direct", layout), "paper-case1",
                            lay + ("controller.rate=direct", "initial.offset=0")))
    runs.append(RunSpec("paper-case3", "paper-case3", common))
    runs.append(RunSpec("oracle-case1", "paper-case1", common + ("controller=oracle",)))
    runs.append(RunSpec("oracle-case1-onleader", "paper-case1",
                        common + ("controller=oracle", "initial.offset=0")))
    for layout in LAYOUTS:
        lay = common + layout_overrides(layout)
        for kp in PAPER_TABLE1_KP:
            for rate in RATES:
                runs.append(RunSpec(run_name(f"table1-kp{kp:g}", rate, layout), "paper-case1",
                                    lay + (f"controller.kp={kp}", f"controller.rate={rate}")))
            runs.append(RunSpec(run_name(f"kprest-kp{kp:g}", "direct", layout), "paper-case1",
                                lay + START_STATES["rest"]
                                + (f"controller.kp={kp}", "controller.rate=direct")))
    return runs


def _payloads(specs: Sequence[RunSpec], out: Path) -> list[dict[str, Any]]:
    """Sweep payloads (:func:`mrms.sweep.runner.run_point`): one point per run."""
    from mrms.scenarios.builtin import get_scenario

    return [{"point": k,
             "experiment": get_scenario(s.scenario).with_overrides(list(s.overrides)).to_dict(),
             "save_dir": str(out / "runs" / s.name)}
            for k, s in enumerate(specs)]


def run_all(specs: Sequence[RunSpec], out: Path, *, workers: int | None = None,
            on_done: Callable[[dict[str, Any]], None] | None = None) -> dict[str, dict[str, Any]]:
    """Run ``specs`` with the sweep machinery; returns summaries by run name.

    Each run is one sweep point (:func:`mrms.sweep.runner.run_point`): its
    result, or its partial result if it diverged, is saved under
    ``out/runs/<name>``; with several workers the sweep's
    :class:`~mrms.sweep.executors.LocalExecutor` retries runs whose worker died.
    """
    from mrms.sweep.executors import LocalExecutor
    from mrms.sweep.runner import run_point

    payloads = _payloads(specs, Path(out))
    workers = workers or min(len(specs), os.cpu_count() or 1)
    outcomes = (map(run_point, payloads) if workers <= 1
                else LocalExecutor(workers).run(payloads))
    done: dict[str, dict[str, Any]] = {}
    for outcome in outcomes:
        name = specs[outcome["point"]].name
        done[name] = {"name": name, "status": outcome["status"], "error": outcome["error"],
                      "synchronized": outcome.get("synchronized"), **outcome["metrics"]}
        if on_done:
            on_done(done[name])
    return done
