"""From an :class:`Experiment` (plain data) to a ready :class:`Simulator`."""

from __future__ import annotations

import inspect
import json
from collections.abc import Mapping
from typing import Any

from mrms import _validate as _v
from mrms.control.base import Controller, controller_from_dict
from mrms.errors import ConfigError
from mrms.scenarios.experiment import Experiment

__all__ = ["build_configs", "build_controller", "build_network", "build_simulator", "build_team",
           "build_topology", "build_trajectory", "load_arm_spec", "run_experiment"]


def build_topology(spec: Mapping[str, Any], *, key: str = "topology") -> Any:
    """A :class:`Topology` from ``{"preset"}``, ``{"generator", "n", ...}`` or edges."""
    from mrms.team.topology import GENERATORS, Topology

    spec = _v.table(spec, key)
    with _v.at(key):
        if "preset" in spec:
            _v.known_keys(spec, key, ("preset",), where="next to 'preset'")
            return Topology.preset(spec["preset"])
        if "generator" in spec:
            gen = _v.choice(spec.pop("generator"), _v.join(key, "generator"),
                            sorted(GENERATORS))
            maker = getattr(Topology, GENERATORS[gen])
            _v.known_keys(spec, key, ["generator", *inspect.signature(maker).parameters],
                          where=f"for generator {gen!r}")
            return maker(**spec)
        if "edges" in spec:
            return Topology.from_dict(spec)
    raise ConfigError(f"{key} needs 'preset', 'generator' or 'edges'")


def build_trajectory(spec: Mapping[str, Any], arm: Any) -> Any:
    """The leader's desired trajectory for ``arm`` from its table (any registered kind,
    :func:`mrms.trajectories.trajectory_kinds`)."""
    from mrms.trajectories import trajectory_from_dict

    return trajectory_from_dict(spec, arm)


def build_controller(spec: Mapping[str, Any]) -> Controller:
    """A controller from ``{"name": ..., params}`` (any registered law,
    :func:`mrms.control.controller_names`)."""
    return controller_from_dict(spec)


def load_arm_spec(spec: str | Mapping[str, Any]) -> Any:
    """An :class:`Arm` from an ``arms`` entry: a name/path or a table of load_arm arguments."""
    from mrms.robots.loader import load_arm

    if isinstance(spec, str):
        return load_arm(spec)
    kwargs = dict(spec)
    return load_arm(kwargs.pop("urdf"), **kwargs)


def build_team(exp: Experiment) -> Any:
    """Arms, plants and topology of ``exp``."""
    from mrms.plant.uncertainty import uncertainty_from_dict
    from mrms.team.team import Team

    cache: dict[str, Any] = {}

    def arm(spec: Any) -> Any:
        key = json.dumps(spec, sort_keys=True)
        if key not in cache:
            cache[key] = load_arm_spec(spec)
        return cache[key]

    topology = build_topology(exp.topology)
    unc = [uncertainty_from_dict(u, key=f"uncertainty[{k}]") for k, u in enumerate(exp.uncertainty)]
    followers = [arm(a) for a in exp.arms]
    leader = arm(exp.leader_arm) if exp.leader_arm else followers[0]
    return Team.build(followers, topology, uncertainty=unc, leader=leader, seed=exp.seed)


def build_configs(exp: Experiment, *, progress: bool | None = None) -> tuple[Any, Any, Any]:
    """The :class:`SimConfig`, :class:`LeaderConfig` and :class:`InitialConditions` of ``exp``."""
    from mrms.sim.config import InitialConditions, LeaderConfig, SimConfig, leader_table

    sim = _v.from_table(SimConfig, {**exp.sim, "progress": progress}, "sim")
    return (sim, _v.from_table(LeaderConfig, leader_table(exp.leader), "leader"),
            _v.from_table(InitialConditions, exp.initial, "initial"))


def build_network(exp: Experiment) -> Any:
    """The :class:`~mrms.network.NetworkConfig` of ``exp`` (None without a ``[network]``
    table); its seed defaults to the experiment's ``seed``."""
    if not exp.network:
        return None
    from mrms.network import NetworkConfig

    table = dict(exp.network)
    table.setdefault("seed", exp.seed)
    return NetworkConfig.from_dict(table, "network")


def build_simulator(exp: Experiment, *, progress: bool | None = None) -> Any:
    """The :class:`Simulator` for ``exp`` (validates everything before running)."""
    from mrms.sim.simulator import Simulator

    sim, leader, initial = build_configs(exp, progress=progress)
    network = build_network(exp)
    team = build_team(exp)
    trajectory = build_trajectory(exp.trajectory, team.leader)
    controller = build_controller(exp.controller)
    return Simulator(team, controller, trajectory, sim=sim, leader=leader, initial=initial,
                     network=network, metadata={"scenario": exp.name, "seed": exp.seed,
                                                "experiment": exp.to_dict()})


def run_experiment(exp: Experiment, *, progress: bool | None = None) -> Any:
    """Build and run ``exp``; returns the :class:`Result`."""
    return build_simulator(exp, progress=progress).run()
