"""Validation of an :class:`~mrms.scenarios.Experiment` before anything runs.

:func:`check_experiment` runs every builder's own checks without loading an
arm, with messages that start with the key path (``sim.dt``,
``controller.rbf_f.width``, ``uncertainty[1].mass``);
:func:`validate_experiment` then builds the simulator without running it,
which catches what only the arms can tell (joint counts, locked joints).
Reading files is :mod:`mrms.scenarios.toml_io`, writing them
:mod:`mrms.scenarios.toml_write`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from mrms import _validate as _v
from mrms.errors import ConfigError, MrmsError
from mrms.scenarios.experiment import Experiment

__all__ = ["check_experiment", "validate_experiment"]


def check_experiment(exp: Experiment) -> None:
    """Check every nested table of ``exp`` without loading any arm.

    Runs the validation of the builders (:class:`~mrms.sim.SimConfig`,
    :class:`~mrms.sim.LeaderConfig`, :class:`~mrms.sim.InitialConditions`,
    the controller and its RBF layouts, uncertainty models, topology and
    arm-independent trajectories) with messages naming the key path.

    Raises:
        ConfigError: The first invalid setting found.
    """
    from mrms.plant.uncertainty import uncertainty_from_dict
    from mrms.scenarios.build import (
        build_configs,
        build_controller,
        build_network,
        build_topology,
    )
    from mrms.trajectories import check_trajectory_dict

    for key in ("name", "description"):
        _v.string(getattr(exp, key), key)
    build_configs(exp, progress=False)
    with _v.at("controller", config_error=True):
        build_controller(exp.controller)
    for k, u in enumerate(exp.uncertainty):
        with _v.at(f"uncertainty[{k}]", config_error=True):
            uncertainty_from_dict(u, key=f"uncertainty[{k}]")
    with _v.at("topology", config_error=True):
        build_topology(exp.topology)
    with _v.at("trajectory", config_error=True):
        check_trajectory_dict(exp.trajectory)
    with _v.at("network", config_error=True):
        build_network(exp)


def validate_experiment(exp: Experiment, *, build: bool = True) -> Any:
    """:func:`check_experiment`, then (``build=True``) build the simulator without running.

    Building loads the arms and binds the controller to the team, which
    catches what only the arms can tell: different joint counts, a
    trajectory or per-joint gains of the wrong size, unknown locked joints.
    Whether the run fits in memory is machine-dependent and not checked here
    (:meth:`~mrms.sim.Simulator.check_memory`; ``mrms config check`` and every
    run do).

    Returns:
        The :class:`~mrms.sim.Simulator` built (``None`` with ``build=False``).

    Raises:
        ConfigError: The first problem, naming the key path.
    """
    check_experiment(exp)
    if not build:
        return None
    from mrms.scenarios.build import build_simulator, load_arm_spec

    specs = {"leader_arm": exp.leader_arm} if exp.leader_arm else {}
    specs.update({f"arms[{k}]": a for k, a in enumerate(exp.arms)})
    for key, spec in specs.items():
        with _v.at(key, config_error=True):
            load_arm_spec(spec)
    try:
        simulator = build_simulator(exp, progress=False)
    except (MrmsError, TypeError, ValueError) as exc:
        msg = str(exc)
        named = any(_v.names_key(msg, f.name) for f in dataclasses.fields(Experiment))
        raise ConfigError(msg if named else f"team: {msg}") from exc
    return simulator
