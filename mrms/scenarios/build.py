"""From an :class:`Experiment` (plain data) to a ready :class:`Simulator`."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

from mrms.control.base import Controller
from mrms.errors import ConfigError
from mrms.scenarios.experiment import Experiment

__all__ = ["build_controller", "build_simulator", "build_team", "build_topology",
           "build_trajectory", "load_arm_spec", "run_experiment"]


def _kwargs(cls: type, data: Mapping[str, Any], key: str,
            skip: tuple[str, ...] = ()) -> dict[str, Any]:
    allowed = [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]
    unknown = sorted(set(data) - set(allowed) - set(skip))
    if unknown:
        raise ConfigError(f"{key}: unknown keys {unknown}; valid: {allowed}")
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items() if k not in skip}


def build_topology(spec: Mapping[str, Any]) -> Any:
    """A :class:`Topology` from ``{"preset"}``, ``{"generator", "n", ...}`` or edges."""
    from mrms.team.topology import Topology

    spec = dict(spec)
    if "preset" in spec:
        extra = sorted(set(spec) - {"preset"})
        if extra:
            raise ConfigError(f"topology: unknown keys {extra} next to 'preset'")
        return Topology.preset(spec["preset"])
    if "generator" in spec:
        gen = spec.pop("generator")
        makers = {"chain": Topology.chain, "star": Topology.star, "ring": Topology.ring,
                  "balanced-tree": Topology.balanced_tree,
                  "random-tree": Topology.random_spanning_tree, "k-nearest": Topology.k_nearest}
        if gen not in makers:
            raise ConfigError(f"topology.generator must be one of {sorted(makers)}, got {gen!r}")
        try:
            return makers[gen](**spec)
        except TypeError as exc:
            raise ConfigError(f"topology: bad parameters for generator {gen!r}: {exc}") from exc
    if "edges" in spec:
        return Topology.from_dict(spec)
    raise ConfigError("topology needs 'preset', 'generator' or 'edges'")


def build_trajectory(spec: Mapping[str, Any], arm: Any) -> Any:
    """The leader's desired trajectory for ``arm`` from its table."""
    from mrms.trajectories import Sinusoid, around_home, trajectory_from_dict

    spec = dict(spec)
    kind = spec.get("kind")
    if kind == "paper":
        extra = sorted(set(spec) - {"kind", "omega"})
        if extra:
            raise ConfigError(f"trajectory: unknown keys {extra} for kind 'paper' (valid: omega)")
        if arm.nv != 2:
            raise ConfigError(f"trajectory kind 'paper' is for 2-joint arms; {arm.name} has "
                              f"{arm.nv} joints (use kind 'around-home')")
        return Sinusoid.paper(omega=float(spec.get("omega", 0.5 * math.pi)))
    if kind == "around-home":
        allowed = {"kind", "omega", "amplitude", "margin"}
        extra = sorted(set(spec) - allowed)
        if extra:
            raise ConfigError(f"trajectory: unknown keys {extra} for kind 'around-home' "
                              f"(valid: {sorted(allowed - {'kind'})})")
        params = {k: v for k, v in spec.items() if k != "kind"}
        return around_home(arm.s_home, arm.lower_limits, arm.upper_limits, arm.velocity_limits,
                           joint_names=list(arm.joint_names), **params)
    return trajectory_from_dict(spec)


def build_controller(spec: Mapping[str, Any]) -> Controller:
    """A controller from ``{"name": ..., params}``."""
    from mrms.control.baselines import ConventionalController, OracleController, PDController
    from mrms.control.neuro import NeuroSyncConfig, NeuroSyncController
    from mrms.control.rbf import RBFSpec

    spec = dict(spec)
    name = spec.pop("name", None)
    if name == "neuro":
        params = _kwargs(NeuroSyncConfig, spec, "controller")
        for key in ("rbf_f", "rbf_l"):
            if key in params and params[key] is not None:
                if not isinstance(params[key], Mapping):
                    raise ConfigError(f"controller.{key} must be a table")
                params[key] = RBFSpec(**_kwargs(RBFSpec, params[key], f"controller.{key}"))
        return NeuroSyncController(NeuroSyncConfig(**params))
    classes = {"pd": PDController, "conventional": ConventionalController,
               "oracle": OracleController}
    if name not in classes:
        raise ConfigError(f"controller.name must be one of {['neuro', *classes]}, got {name!r}")
    import inspect

    allowed = [p for p in inspect.signature(classes[name]).parameters]
    unknown = sorted(set(spec) - set(allowed))
    if unknown:
        raise ConfigError(f"controller: unknown keys {unknown} for {name!r}; valid: {allowed}")
    return classes[name](**spec)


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


def build_simulator(exp: Experiment, *, progress: bool | None = None) -> Any:
    """The :class:`Simulator` for ``exp`` (validates everything before running)."""
    from mrms.sim.config import InitialConditions, LeaderConfig, SimConfig
    from mrms.sim.simulator import Simulator

    sim = SimConfig(**{**_kwargs(SimConfig, exp.sim, "sim"), "progress": progress})
    leader = LeaderConfig(**_kwargs(LeaderConfig, exp.leader, "leader"))
    initial = InitialConditions(**_kwargs(InitialConditions, exp.initial, "initial"))
    team = build_team(exp)
    trajectory = build_trajectory(exp.trajectory, team.leader)
    controller = build_controller(exp.controller)
    return Simulator(team, controller, trajectory, sim=sim, leader=leader, initial=initial,
                     metadata={"scenario": exp.name, "seed": exp.seed,
                               "experiment": exp.to_dict()})


def run_experiment(exp: Experiment, *, progress: bool | None = None) -> Any:
    """Build and run ``exp``; returns the :class:`Result`."""
    return build_simulator(exp, progress=progress).run()
