"""Scenarios: experiments as data, the built-in ones, and how to build them."""

from mrms.scenarios.build import build_simulator, run_experiment
from mrms.scenarios.builtin import SCENARIOS, get_scenario, scenario_names
from mrms.scenarios.experiment import CONTROLLERS, Experiment
from mrms.scenarios.toml_io import load_experiment_file
from mrms.scenarios.toml_write import dump_experiment

__all__ = [
    "CONTROLLERS",
    "SCENARIOS",
    "Experiment",
    "build_simulator",
    "dump_experiment",
    "get_scenario",
    "load_experiment_file",
    "run_experiment",
    "scenario_names",
]
