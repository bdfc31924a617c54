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

import contextlib
import dataclasses
import math
import re
from collections.abc import Iterator, Mapping
from typing import Any

from mrms.errors import ConfigError, MrmsError
from mrms.scenarios.experiment import Experiment

__all__ = ["check_experiment", "validate_experiment"]


@contextlib.contextmanager
def _at(key: str, *rewrites: tuple[str, str]) -> Iterator[None]:
    """Re-raise errors inside as :class:`ConfigError` whose message starts with ``key``.

    ``rewrites`` are (regex, replacement) pairs turning a library's own key
    spelling (``rbf.width``, ``inertial-scaling.factor``) into the file's path.
    """
    try:
        yield
    except (MrmsError, TypeError, ValueError) as exc:
        msg = str(exc)
        for pattern, repl in rewrites:
            msg = re.sub(pattern, repl, msg, count=1)
        if not (msg.startswith(key + " ") or msg.startswith(key + ".")
                or msg.startswith(key + ":") or msg.startswith(key + "[")):
            msg = f"{key}: {msg}"
        raise ConfigError(msg) from exc


def _check_gain(key: str, value: Any) -> None:
    def numbers(v: Any) -> bool:
        if isinstance(v, list):
            return all(numbers(x) for x in v)
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    if not numbers(value) or (isinstance(value, list) and not value):
        raise ConfigError(f"{key} must be a number, a list per joint or a list of lists "
                          f"(follower x joint), got {value!r}")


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
    from mrms.scenarios import build as _b
    from mrms.sim.config import InitialConditions, LeaderConfig, SimConfig

    for key in ("name", "description"):
        if not isinstance(getattr(exp, key), str):
            raise ConfigError(f"{key} must be a string, got {getattr(exp, key)!r}")
    with _at("sim"):
        SimConfig(**{**_b._kwargs(SimConfig, exp.sim, "sim"), "progress": False})
    with _at("leader"):
        LeaderConfig(**_b._kwargs(LeaderConfig, exp.leader, "leader"))
    with _at("initial"):
        InitialConditions(**_b._kwargs(InitialConditions, exp.initial, "initial"))
    _check_controller(exp.controller)
    for k, u in enumerate(exp.uncertainty):
        key = f"uncertainty[{k}]"
        kind = re.escape(str(u.get("kind", "")))
        with _at(key, (rf"^{kind}\.", f"{key}."), (rf"^{re.escape(key)}: {kind}\.", f"{key}.")):
            uncertainty_from_dict(u, key=key)
    with _at("topology", (r"^topology data ", "topology "),
             (r"^unknown topology preset ", "topology.preset: unknown preset "),
             (r"^[\w-]+: (\w+) \(", r"topology.\1 (")):
        _b.build_topology(exp.topology)
    _check_trajectory(exp.trajectory)


def _check_controller(spec: Mapping[str, Any]) -> None:
    from mrms.scenarios import build as _b

    for gain in ("kp", "kv"):
        if gain in spec:
            _check_gain(f"controller.{gain}", spec[gain])
    for net in ("rbf_f", "rbf_l"):
        if net in spec and spec[net] is not None and not isinstance(spec[net], Mapping):
            raise ConfigError(f"controller.{net} must be a table of RBF settings, "
                              f"got {spec[net]!r}")
    rbf = spec.get("rbf_f") if isinstance(spec.get("rbf_f"), Mapping) else None
    with _at("controller.rbf_f", (r"^rbf\.", "controller.rbf_f.")):
        if rbf is not None:
            from mrms.control.rbf import RBFSpec

            RBFSpec(**_b._kwargs(RBFSpec, rbf, "controller.rbf_f"))
    rbf = spec.get("rbf_l") if isinstance(spec.get("rbf_l"), Mapping) else None
    with _at("controller.rbf_l", (r"^rbf\.", "controller.rbf_l.")):
        if rbf is not None:
            from mrms.control.rbf import RBFSpec

            RBFSpec(**_b._kwargs(RBFSpec, rbf, "controller.rbf_l"))
    with _at("controller"):
        _b.build_controller(spec)


def _check_trajectory(spec: Mapping[str, Any]) -> None:
    """The arm-independent part of :func:`mrms.scenarios.build.build_trajectory`."""
    from mrms.trajectories.base import _KINDS

    rewrites = ((r"^\w+: '(\w+)' ", r"trajectory.\1 "), (r"^\w+(\.from_dict)?: ", "trajectory: "))
    kind = spec.get("kind")
    kinds = sorted(["paper", "around-home", *_KINDS])
    if kind not in kinds:
        raise ConfigError(f"trajectory.kind must be one of {kinds}, got {kind!r}")
    if kind in ("paper", "around-home"):
        allowed = {"paper": {"kind", "omega"},
                   "around-home": {"kind", "omega", "amplitude", "margin"}}[kind]
        extra = sorted(set(spec) - allowed)
        if extra:
            raise ConfigError(f"trajectory: unknown keys {extra} for kind {kind!r} "
                              f"(valid: {sorted(allowed - {'kind'})})")
        for k in ("omega", "amplitude"):
            if k in spec:
                _check_gain(f"trajectory.{k}", spec[k])
        if "margin" in spec:
            m = spec["margin"]
            if isinstance(m, bool) or not isinstance(m, (int, float)) or not 0 < m <= 1:
                raise ConfigError(f"trajectory.margin must be in (0, 1], got {m!r}")
        if kind == "paper":
            from mrms.trajectories import Sinusoid

            with _at("trajectory", *rewrites):
                Sinusoid.paper(omega=spec.get("omega", 0.5 * math.pi))
        return
    from mrms.trajectories import trajectory_from_dict

    with _at("trajectory", *rewrites):
        trajectory_from_dict(spec)


def validate_experiment(exp: Experiment, *, build: bool = True) -> None:
    """:func:`check_experiment`, then (``build=True``) build the simulator without running.

    Building loads the arms and binds the controller to the team, which
    catches what only the arms can tell: different joint counts, a
    trajectory or per-joint gains of the wrong size, unknown locked joints.

    Raises:
        ConfigError: The first problem, naming the key path.
    """
    check_experiment(exp)
    if not build:
        return
    from mrms.scenarios.build import build_simulator, load_arm_spec

    specs = {"leader_arm": exp.leader_arm} if exp.leader_arm else {}
    specs.update({f"arms[{k}]": a for k, a in enumerate(exp.arms)})
    for key, spec in specs.items():
        with _at(key):
            load_arm_spec(spec)
    try:
        build_simulator(exp, progress=False)
    except (MrmsError, TypeError, ValueError) as exc:
        msg = str(exc)
        tops = [f.name for f in dataclasses.fields(Experiment)]
        if re.match(rf"^({'|'.join(tops)})\b", msg):
            raise ConfigError(msg) from exc
        raise ConfigError(f"team: {msg}") from exc
