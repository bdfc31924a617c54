"""The runs behind ``mrms paper``: the paper's cases and the Table 1 sweep.

Each run is a built-in scenario plus overrides; results are saved under
``OUT/runs/<run name>/`` so every figure can be regenerated from files.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrms.reproduce.paper_data import PAPER_TABLE1_KP

__all__ = ["RATES", "RunSpec", "paper_runs", "run_all"]

#: The two readings of the learning rate: Γ as the rate, and the paper's 1/Γ.
RATES: tuple[str, ...] = ("direct", "inverse")


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario name, overrides and the output folder name."""

    name: str
    scenario: str
    overrides: tuple[str, ...] = ()


def paper_runs(quick: bool) -> list[RunSpec]:
    """Every run of the reproduction (shorter ones when ``quick``)."""
    common: tuple[str, ...] = ("sim.duration=4", "sim.dt=0.002") if quick else ()
    runs = []
    for rate in RATES:
        for case in ("paper-case1", "paper-case2", "paper-case4-low", "paper-case4-high"):
            runs.append(RunSpec(f"{case}-{rate}", case, common + (f"controller.rate={rate}",)))
    runs.append(RunSpec("paper-case3", "paper-case3", common))
    for rate in RATES:
        for kp in PAPER_TABLE1_KP:
            runs.append(RunSpec(f"table1-kp{kp:g}-{rate}", "paper-case1",
                                common + (f"controller.kp={kp}", f"controller.rate={rate}")))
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
                      **outcome["metrics"]}
        if on_done:
            on_done(done[name])
    return done
