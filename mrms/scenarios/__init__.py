"""Scenarios: experiments as data, the built-in ones, and how to build them."""

from mrms.scenarios.build import build_simulator, run_experiment
from mrms.scenarios.builtin import SCENARIOS, get_scenario, scenario_names
from mrms.scenarios.experiment import CONTROLLERS, Experiment

__all__ = [
    "CONTROLLERS",
    "SCENARIOS",
    "Experiment",
    "build_simulator",
    "get_scenario",
    "run_experiment",
    "scenario_names",
]
