"""Built-in scenarios (``mrms run NAME``): the paper's cases.

Choices the paper leaves open (initial states, Q, M_θ, the RBF layout, the
leader's own controller, integrator and step) take the library defaults
documented in ``docs/paper-reproduction.md``.
"""

from __future__ import annotations

import copy
import math

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.scenarios.experiment import Experiment

__all__ = ["SCENARIOS", "get_scenario", "scenario_names"]

_PAPER_GAINS = {"kp": 2.0, "kv": 10.0, "gamma_f": 20.0, "gamma_l": 20.0}
#: Everything else the neuro law needs, written out: the paper's Q = 5 I (Example 1) and
#: the first round's choices for what the paper leaves open (projection radius 100, rate
#: Γ, error inputs, "line" layouts of 7 nodes: the follower network over errors of
#: ±0.5 rad and ±1 rad/s, the leader estimator over the paper arm's home (1, 1) ± 0.5 rad
#: and ± 1 rad/s). Arm-aware defaults (docs/tuning.md) do not apply to the paper cases.
_PAPER_NEURO = {
    **_PAPER_GAINS, "rate": "direct", "q_p": 5.0, "q_v": 5.0, "m_theta_f": 100.0,
    "m_theta_l": 100.0, "nn_input": "error",
    "rbf_f": {"layout": "line", "n_nodes": 7, "width": 1.0,
              "input_scale": [0.5, 0.5, 1.0, 1.0], "input_center": [0.0, 0.0, 0.0, 0.0]},
    "rbf_l": {"layout": "line", "n_nodes": 7, "width": 1.0,
              "input_scale": [0.5, 0.5, 1.0, 1.0], "input_center": [1.0, 1.0, 0.0, 0.0]},
}
_PAPER_F = ({"kind": "inertial-scaling", "factor": 0.8},)   # f = 0.2 (M0 q̈ + C0 q̇ + G0)
_PAPER_SIM = {"duration": 20.0, "dt": 1e-3, "integrator": "rk4", "record_every": 10}


def _paper(name: str, description: str, *, topology: str = "paper5", omega: float = 0.5 * math.pi,
           controller: dict | None = None, uncertainty: tuple = _PAPER_F) -> Experiment:
    return Experiment(
        name=name, description=description, arms=("paper-2link",),
        topology={"preset": topology},
        controller=controller or {"name": "neuro", **copy.deepcopy(_PAPER_NEURO)},
        trajectory={"kind": "paper", "omega": omega}, uncertainty=uncertainty,
        sim=dict(_PAPER_SIM),
    )


SCENARIOS: dict[str, Experiment] = {
    e.name: e
    for e in (
        _paper("paper-case1", "Paper Case 1: 5 arms (Figure 2), neuro-agent law, f = 0.2(...)"),
        _paper("paper-case2", "Paper Case 2: 9 arms (Figure 8), neuro-agent law",
               topology="paper9"),
        _paper("paper-case3", "Paper Case 3: conventional law (ĥ = 0.6 h, 0.8 q̈_l), ΔM = 0.1 M0",
               controller={"name": "conventional", "kp": 2.0, "kv": 10.0, "h_factor": 0.6,
                           "leader_acc_factor": 0.8},
               uncertainty=({"kind": "inertial-scaling", "factor": 1.1},)),
        _paper("paper-case4-low", "Paper Case 4: leader at 0.05 Hz", omega=0.1 * math.pi),
        _paper("paper-case4-high", "Paper Case 4: leader at 1.5 Hz", omega=3.0 * math.pi),
    )
}
# issue 5: the high-DOF teams
SCENARIOS.update(__import__("mrms.scenarios.high_dof", fromlist=["SCENARIOS"]).SCENARIOS)


def scenario_names() -> tuple[str, ...]:
    """Names accepted by ``mrms run``."""
    return tuple(SCENARIOS)


def get_scenario(name: str) -> Experiment:
    """The built-in scenario ``name``.

    Raises:
        ConfigError: Unknown name (lists the scenarios).
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ConfigError(
            f"unknown scenario {name!r}{_v.suggest(name, SCENARIOS)}; built-in scenarios: "
            f"{', '.join(SCENARIOS)} (or pass an experiment file)"
        ) from None
