"""The fast loop reports the path it took, and every built-in case takes the one it should.

A fast kernel that silently fell back to ``Controller.compute`` (or a leader that
stopped being batched with the followers) would still give the right numbers, so
the equality tests would stay green; these tests pin the path instead
(``Simulator.path``, also in ``metadata["engine"]["path"]``).
"""

from __future__ import annotations

import dataclasses

import pytest

from mrms.control.kernel import ComputeKernel, Kernel
from mrms.control.neuro import NeuroSyncController
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario

FAST = {"engine": "python", "kernel": "neuro/closure", "leader": "merged",
        "projection": "clip-on-entry"}


def _path(name: str, integrator: str = "rk4", **changes) -> dict[str, str]:  # type: ignore[no-untyped-def]
    exp = get_scenario(name)
    change = changes.pop("controller", {})
    controller = change if "name" in change else {**exp.controller, **change}
    exp = dataclasses.replace(exp, controller=controller,
                              sim={**exp.sim, "duration": 0.004, "integrator": integrator},
                              **changes)
    sim = build_simulator(exp, progress=False)
    sim.compiled = False
    result = sim.run()
    assert result.metadata["engine"]["path"] == sim.path
    return sim.path


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("name", ["paper-case1", "paper-case2", "paper-case4-low", "panda9",
                                  "ur5x5", "xarm7-ring", "mixed6"])
def test_builtin_scenarios_take_the_shortest_path(name: str, integrator: str) -> None:
    assert _path(name, integrator) == {**FAST, "integrator": f"{integrator}-stacked"}


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_continuous_joints_take_the_general_kernel_on_the_manifold(integrator: str) -> None:
    assert _path("kinova5", integrator) == {
        "engine": "python", "kernel": "neuro/general", "leader": "merged",
        "integrator": f"{integrator}-manifold", "projection": "kernel"}


@pytest.mark.parametrize(("name", "changes", "expected"), [
    ("paper-case3", {}, {"kernel": "compute", "leader": "separate", "projection": "kernel"}),
    ("mixed6", {"controller": {"name": "pd", "kp": 400.0, "kv": 40.0}},
     {"kernel": "pd", "leader": "merged", "projection": "kernel"}),
    ("mixed6", {"controller": {"name": "oracle", "kp": 400.0, "kv": 40.0}},
     {"kernel": "compute", "leader": "separate", "projection": "kernel"}),
    # a per-joint leader estimator has a fast kernel too (issue 14: the derived default)
    ("panda9", {"controller": {"rbf_l": {"layout": "per-joint", "n_nodes": 3}}},
     {"kernel": "neuro/general", "leader": "merged", "projection": "kernel"}),
    ("panda9", {"controller": {"mode": "distributed", "sweeps": 3}},
     {"kernel": "neuro/general", "leader": "merged", "projection": "kernel"}),
    ("panda9", {"controller": {"nn_input": "state"}},
     {"kernel": "neuro/general", "leader": "merged", "projection": "kernel"}),
    ("panda9", {"leader": {"mode": "kinematic"}},
     {"kernel": "neuro/closure", "leader": "separate", "projection": "clip-on-entry"}),
    ("panda9", {"arms": ("chain-16",), "topology": {"preset": "paper5"}},
     {"kernel": "neuro/closure+direct-features", "leader": "merged",
      "projection": "clip-on-entry"}),
    ("panda9", {"controller": {"m_theta_f": 35.0, "m_theta_l": 50.0}},
     {"kernel": "neuro/closure", "leader": "merged", "projection": "kernel"}),
], ids=["conventional", "pd", "oracle", "per-joint-leader", "distributed", "state-input",
        "kinematic", "chain16-direct", "two-radii"])
def test_variants_report_their_path(name: str, changes: dict, expected: dict) -> None:
    assert _path(name, **changes) == {"engine": "python", "integrator": "rk4-stacked",
                                      **expected}


def test_a_kernel_that_falls_back_is_seen(monkeypatch) -> None:
    # positive control: the neuro law losing its kernel keeps the numbers but not the path
    def plain(self, state, adaptive, tau, d_adaptive, *, threads=1, acceleration=None):  # type: ignore[no-untyped-def]
        return None if acceleration is not None else ComputeKernel(self, state, adaptive, tau,
                                                                   d_adaptive)

    monkeypatch.setattr(NeuroSyncController, "kernel", plain)
    monkeypatch.setattr(NeuroSyncController, "kernel_state", lambda self, adaptive: adaptive)
    path = _path("panda9")
    assert path["kernel"] == "compute" and path["leader"] == "separate"
    assert path != {**FAST, "integrator": "rk4-stacked"}


def test_every_kernel_implements_the_protocol() -> None:
    exp = dataclasses.replace(get_scenario("panda9"), sim={"duration": 0.002})
    for controller in (exp.controller, {"name": "pd"}, {"name": "oracle"}):
        sim = build_simulator(dataclasses.replace(exp, controller=controller), progress=False)
        sim.compiled = False
        sim.run()
        from mrms.sim._fast import FastLoop

        loop = FastLoop(sim.setup())
        ad = sim.controller.kernel_state(sim.controller.initial_state())
        loop._allocate(ad)
        kern = loop.stages[0].kernel
        assert isinstance(kern, Kernel), type(kern)
        assert kern.path == sim.path["kernel"]
