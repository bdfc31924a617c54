"""One study run to its end: a run that diverged still gives its table row."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mrms.results import Result
    from mrms.scenarios.experiment import Experiment


def run_timed(experiment: Experiment) -> tuple[Any, Result, float]:
    """Run ``experiment`` quietly: its :class:`~mrms.sim.Simulator`, its result (the
    recorded part when it diverged) and the wall time of the run [s].

    A :class:`~mrms.errors.SimulationDiverged` without a recorded result is re-raised.
    """
    from mrms.errors import SimulationDiverged
    from mrms.scenarios.build import build_simulator

    sim = build_simulator(experiment, progress=False)
    t0 = time.perf_counter()
    try:
        result = sim.run()
    except SimulationDiverged as exc:
        if exc.result is None:
            raise
        result = exc.result
    return sim, result, time.perf_counter() - t0
