"""One study run to its end: a run that diverged still gives its table row."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Literal, overload

if TYPE_CHECKING:
    from mrms.results import Result
    from mrms.scenarios.experiment import Experiment


@overload
def run_recorded(sim: Any, *, empty: Literal[False] = False) -> Result: ...
@overload
def run_recorded(sim: Any, *, empty: Literal[True]) -> Result | None: ...


def run_recorded(sim: Any, *, empty: bool = False) -> Result | None:
    """Run the :class:`~mrms.sim.Simulator` ``sim``: its result, or the recorded part of
    a run that diverged.

    A :class:`~mrms.errors.SimulationDiverged` without a recorded result (it diverged
    before the first sample) is re-raised, or gives ``None`` when ``empty``.
    """
    from mrms.errors import SimulationDiverged

    try:
        result: Result = sim.run()
    except SimulationDiverged as exc:
        if exc.result is None and not empty:
            raise
        return exc.result
    return result


def run_timed(experiment: Experiment) -> tuple[Any, Result, float]:
    """Run ``experiment`` quietly: its :class:`~mrms.sim.Simulator`, its result (the
    recorded part when it diverged, see :func:`run_recorded`) and the wall time of the
    run [s]."""
    from mrms.scenarios.build import build_simulator

    sim = build_simulator(experiment, progress=False)
    t0 = time.perf_counter()
    result = run_recorded(sim)
    return sim, result, time.perf_counter() - t0
