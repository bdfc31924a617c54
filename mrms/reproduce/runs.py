"""The runs behind ``mrms paper``: the paper's cases and the Table 1 sweep.

Each run is a built-in scenario plus overrides; results are saved under
``OUT/runs/<run name>/`` so every figure can be regenerated from files.
"""

from __future__ import annotations

import concurrent.futures as cf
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


def _run_one(spec: RunSpec, out: str) -> dict[str, Any]:
    from mrms.errors import SimulationDiverged
    from mrms.scenarios.build import build_simulator
    from mrms.scenarios.builtin import get_scenario

    exp = get_scenario(spec.scenario).with_overrides(list(spec.overrides))
    folder = Path(out) / "runs" / spec.name
    try:
        result = build_simulator(exp, progress=False).run()
    except SimulationDiverged as exc:
        if exc.result is not None:
            exc.result.metadata["run"] = spec.name
            exc.result.save(folder)
        return {"name": spec.name, "status": "diverged", "error": str(exc)}
    result.metadata["run"] = spec.name
    result.save(folder)
    return {"name": spec.name, "status": "ok", **result.metrics()}


def run_all(specs: Sequence[RunSpec], out: Path, *, workers: int | None = None,
            on_done: Callable[[dict[str, Any]], None] | None = None) -> dict[str, dict[str, Any]]:
    """Run ``specs`` in a process pool; returns summaries by run name."""
    workers = workers or min(len(specs), os.cpu_count() or 1)
    done: dict[str, dict[str, Any]] = {}
    if workers <= 1:
        for s in specs:
            done[s.name] = _run_one(s, str(out))
            if on_done:
                on_done(done[s.name])
        return done
    with cf.ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(_run_one, s, str(out)): s for s in specs}
        for fut in cf.as_completed(futures):
            spec = futures[fut]
            try:
                summary = fut.result()
            except Exception as exc:  # a crashed worker is recorded, not fatal
                summary = {"name": spec.name, "status": "error", "error": repr(exc)}
            done[spec.name] = summary
            if on_done:
                on_done(summary)
    return done
