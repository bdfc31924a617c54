"""The fast mode's loop allocates no arrays per step.

Probe: the simulator's observer runs at every recorded sample (every 10 steps
here); it reads tracemalloc's peak since the previous sample minus the memory
held now, i.e. the largest temporary allocation made in those 10 steps. NumPy
array data is traced (its allocator reports to tracemalloc); Pinocchio's own
C++ buffers are not, and views and Python floats are a few hundred bytes.

With 64 followers any temporary of team size (65 × 7 float64, 3.6 kB) would show;
the simple mode, which allocates freely, is the probe's positive control. The
window stays inside the first chunk of the precomputed desired trajectory
(512 steps), which is refilled, not grown, every 512 steps.
"""

from __future__ import annotations

import dataclasses
import tracemalloc

import pytest

from mrms.scenarios import Experiment
from mrms.scenarios.build import build_simulator
from mrms.scenarios.high_dof import (
    HIGH_DOF_CONTROLLER,
    HIGH_DOF_INITIAL,
    HIGH_DOF_SIM,
    HIGH_DOF_TRAJECTORY,
    high_dof_uncertainty,
)
from mrms.sim._native import available

N_FOLLOWERS = 64
#: One team-sized float64 array (65 arms × 7 joints) [bytes].
TEAM_ARRAY_BYTES = (N_FOLLOWERS + 1) * 7 * 8
#: Largest temporary tolerated between two samples [bytes]: view objects, floats and
#: the probe's own bookkeeping, well below one team-sized array.
SLACK_BYTES = 2048


def _largest_temporaries(mode: str, integrator: str, compiled: bool | None = None) -> list[int]:
    exp = Experiment(
        name="panda64", arms=("panda",),
        topology={"generator": "random-tree", "n": N_FOLLOWERS, "seed": 0},
        controller=dict(HIGH_DOF_CONTROLLER), trajectory=dict(HIGH_DOF_TRAJECTORY),
        uncertainty=high_dof_uncertainty(0.35), initial=dict(HIGH_DOF_INITIAL),
        sim={**HIGH_DOF_SIM, "duration": 0.2, "integrator": integrator, "record_every": 10})
    sim = build_simulator(dataclasses.replace(exp), progress=False)
    sim.mode, sim.compiled = mode, compiled
    seen: list[int] = []

    def probe(t: float, q: object) -> None:
        current, peak = tracemalloc.get_traced_memory()
        seen.append(peak - current)
        tracemalloc.reset_peak()

    sim.observer = probe
    tracemalloc.start()
    try:
        sim.run()
    finally:
        tracemalloc.stop()
    return seen[2:]  # the first windows include the set-up


@pytest.mark.parametrize("compiled", [False, True], ids=["python", "compiled"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_fast_loop_allocates_no_arrays(integrator: str, compiled: bool) -> None:
    # compiled: the C++ loop sizes every work array when the engine is built (Engine::setup)
    # and allocates nothing per step; this probe sees the Python side between its calls
    # (one per recorded sample while an observer is set)
    if compiled and not available()[0]:
        pytest.skip(available()[1])
    largest = max(_largest_temporaries("fast", integrator, compiled))
    assert largest < SLACK_BYTES < TEAM_ARRAY_BYTES


def test_the_probe_sees_the_simple_modes_temporaries() -> None:
    assert max(_largest_temporaries("simple", "euler")) > TEAM_ARRAY_BYTES
