"""Experiment files: TOML in, TOML out, everything checked before a run.

An experiment file holds the tables of :class:`~mrms.scenarios.Experiment`::

    name = "my-experiment"
    arms = ["paper-2link"]
    seed = 0

    [topology]
    preset = "paper5"

    [controller]
    name = "neuro"
    kp = 2.0
    kv = 10.0

    [trajectory]
    kind = "paper"

    [[uncertainty]]
    kind = "inertial-scaling"
    factor = 0.8

    [sim]
    duration = 20.0
    dt = 0.001

:func:`load_experiment_file` rejects, before anything runs, with the file
and key path in the message: TOML syntax errors (with line and column),
files over :data:`MAX_FILE_BYTES`, unknown keys, wrong types, NaN/Inf,
arrays over :data:`MAX_ARRAY_ITEMS` items, out-of-range values, and teams
that do not fit together (the simulator is built, not run).

Relative URDF, package and SRDF paths in ``arms`` / ``leader_arm`` are
resolved against the file's folder (an arm string counts as a path when it
holds a ``/`` or ends in ``.urdf``/``.xml``; other strings are built-in
names). :func:`dump_experiment` writes the inverse:
``load_experiment_text(dump_experiment(exp)) == exp``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import inspect
import math
import re
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from mrms.errors import ConfigError, MrmsError
from mrms.scenarios.experiment import Experiment

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - python 3.10
    import tomli as tomllib

__all__ = [
    "MAX_ARRAY_ITEMS",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "check_experiment",
    "dump_experiment",
    "expand_defaults",
    "load_experiment_file",
    "load_experiment_text",
    "validate_experiment",
]

#: Largest experiment file read [bytes].
MAX_FILE_BYTES = 1024 * 1024
#: Longest array accepted anywhere in an experiment.
MAX_ARRAY_ITEMS = 10_000
#: Deepest nesting of tables and arrays.
MAX_DEPTH = 12

_TOML_LOCATION = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")
_TOML_EOF = re.compile(r"\s*\(at end of document\)\s*$")
_TABLE_ORDER = ("topology", "controller", "trajectory", "sim", "leader", "initial")


# ------------------------------------------------------------------ reading
def load_experiment_file(path: str | Path, *, build: bool = True) -> Experiment:
    """Read and fully validate an experiment file.

    Args:
        path: A ``.toml`` file.
        build: Also build the simulator without running it (loads the arms;
            catches joint-count mismatches between arms, trajectory and
            gains). ``False`` runs only the checks that need no arm.

    Returns:
        The :class:`Experiment`.

    Raises:
        ConfigError: Missing, oversized, non-UTF-8 or malformed file (with
            line and column), or any invalid setting; the message starts
            with the file name and names the key path.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such experiment file"
                          + (" (it is a folder)" if path.is_dir() else ""))
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ConfigError(f"{path}: file is {size} bytes; experiment files are limited to "
                          f"{MAX_FILE_BYTES} bytes")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ConfigError(f"{path}, line {line}: not UTF-8 text (byte {exc.start})") from None
    return load_experiment_text(text, source=str(path), base_dir=path.resolve().parent,
                                build=build)


def load_experiment_text(text: str, *, source: str = "<string>",
                         base_dir: str | Path | None = None, build: bool = True) -> Experiment:
    """Parse and validate experiment TOML held in a string.

    Args:
        text: TOML text.
        source: Name used in error messages (usually the file name).
        base_dir: Folder against which relative arm paths are resolved
            (None: left as written).
        build: See :func:`load_experiment_file`.

    Raises:
        ConfigError: As :func:`load_experiment_file`.
    """
    if len(text) > MAX_FILE_BYTES:
        raise ConfigError(f"{source}: text is longer than {MAX_FILE_BYTES} characters")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}{_toml_location(exc)}: invalid TOML: "
                          f"{_toml_message(exc)}") from None
    try:
        _check_tree(data, "", 0)
        if base_dir is not None:
            data = _resolve_paths(data, Path(base_dir))
        exp = Experiment.from_dict(data)
        validate_experiment(exp, build=build)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from exc
    return exp


def _toml_location(exc: Exception) -> str:
    line, col = getattr(exc, "lineno", None), getattr(exc, "colno", None)
    if line is None:
        m = _TOML_LOCATION.search(str(exc))
        if m:
            line, col = int(m.group(1)), int(m.group(2))
    if line is None:
        return ", at end of file" if _TOML_EOF.search(str(exc)) else ""
    return f", line {line}, column {col}"


def _toml_message(exc: Exception) -> str:
    msg = getattr(exc, "msg", None) or str(exc)
    return _TOML_EOF.sub("", _TOML_LOCATION.sub("", msg))


def _check_tree(value: Any, path: str, depth: int) -> None:
    """Types TOML allows but experiments do not (dates), NaN/Inf, huge arrays, depth."""
    where = path or "the file"
    if depth > MAX_DEPTH:
        raise ConfigError(f"{where} is nested more than {MAX_DEPTH} levels deep")
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where} must be finite, got {value}")
    if isinstance(value, (_dt.date, _dt.time, _dt.datetime)):
        raise ConfigError(f"{where} must be a number, string, boolean, array or table, "
                          f"got the date/time {value.isoformat()}")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _check_tree(v, f"{path}.{k}" if path else str(k), depth + 1)
    elif isinstance(value, list):
        if len(value) > MAX_ARRAY_ITEMS:
            raise ConfigError(f"{where} has {len(value)} items; at most {MAX_ARRAY_ITEMS}")
        for k, v in enumerate(value):
            _check_tree(v, f"{path}[{k}]", depth + 1)


def _is_registry_name(name: str) -> bool:
    from mrms.robots.chain import parse_chain_name
    from mrms.robots.registry import ARM_SPECS

    return name in ARM_SPECS or parse_chain_name(name) is not None


def _resolve_paths(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """Relative URDF/package/SRDF paths in ``arms``/``leader_arm`` -> absolute."""

    def resolve(p: Any) -> Any:
        if not isinstance(p, str) or not p or Path(p).is_absolute():
            return p
        return str(base / p)

    def resolve_arm(p: Any) -> Any:  # only what looks like a path: names stay names
        if (not isinstance(p, str) or _is_registry_name(p)
                or not ("/" in p or p.lower().endswith((".urdf", ".xml")))):
            return p
        return resolve(p)

    def arm(a: Any) -> Any:
        if isinstance(a, str):
            return resolve_arm(a)
        if isinstance(a, Mapping):
            a = dict(a)
            if "urdf" in a:
                a["urdf"] = resolve_arm(a["urdf"])
            if "srdf" in a:
                a["srdf"] = resolve(a["srdf"])
            if isinstance(a.get("package_dirs"), list):
                a["package_dirs"] = [resolve(p) for p in a["package_dirs"]]
        return a

    data = dict(data)
    if isinstance(data.get("arms"), list):
        data["arms"] = [arm(a) for a in data["arms"]]
    elif isinstance(data.get("arms"), (str, Mapping)):
        data["arms"] = [arm(data["arms"])]
    if data.get("leader_arm"):
        data["leader_arm"] = arm(data["leader_arm"])
    return data


# --------------------------------------------------------------- validating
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


# ------------------------------------------------------------------ writing
def _drop_none(value: Any, path: str) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _drop_none(v, f"{path}.{k}" if path else str(k))
                for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        out = []
        for k, v in enumerate(value):
            if v is None:
                raise ConfigError(f"{path}[{k}] is None, which TOML cannot hold")
            out.append(_drop_none(v, f"{path}[{k}]"))
        return out
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{path} must be finite to be written as TOML, got {value}")
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return value.item()
    return value


def _flat(table: Any) -> bool:
    return isinstance(table, Mapping) and not any(
        isinstance(v, Mapping) or (isinstance(v, list) and v and isinstance(v[0], Mapping))
        for v in table.values())


def dump_experiment(exp: Experiment, *, header: bool = True) -> str:
    """The experiment as TOML text that :func:`load_experiment_text` reads back equal.

    ``None`` entries (library defaults) are left out. Floats are written
    with ``repr``, so they come back bit-identical.

    Args:
        exp: The experiment.
        header: Start with a comment naming the experiment and how to run it.

    Raises:
        ConfigError: A value TOML cannot hold (``None`` inside a list).
    """
    import tomli_w

    data = _drop_none(exp.to_dict(), "")
    top = {k: data[k] for k in ("name", "description", "seed") if k in data}
    arms = data["arms"]
    arm_blocks = all(isinstance(a, Mapping) and _flat(a) for a in arms)
    if not arm_blocks:
        top["arms"] = arms
    if data.get("leader_arm") not in ("", None):
        top["leader_arm"] = data["leader_arm"]
    unc = data.get("uncertainty", [])
    unc_blocks = bool(unc) and all(_flat(u) for u in unc)
    if not unc_blocks:
        top["uncertainty"] = unc
    parts = []
    if header:
        parts.append(f"# mrms experiment {exp.name!r}; run it with: mrms run FILE.toml\n")
    parts.append(tomli_w.dumps(top))
    if arm_blocks:
        parts.extend("\n[[arms]]\n" + tomli_w.dumps(a) for a in arms)
    for key in _TABLE_ORDER:
        if key == "sim" and unc_blocks:
            parts.extend("\n[[uncertainty]]\n" + tomli_w.dumps(u) for u in unc)
        table = data.get(key, {})
        if table or key in ("topology", "controller", "trajectory"):
            parts.append("\n" + tomli_w.dumps({key: table}))
    return "".join(parts)


def expand_defaults(exp: Experiment) -> Experiment:
    """A copy with every default of ``sim``, ``leader``, ``initial`` and the controller written out.

    The copy runs to the same result; it shows every setting there is.
    """
    from mrms.sim.config import InitialConditions, LeaderConfig, SimConfig

    def defaults(cls: type) -> dict[str, Any]:
        return {f.name: f.default for f in dataclasses.fields(cls)
                if f.default is not dataclasses.MISSING and f.name != "progress"}

    data = exp.to_dict()
    data["sim"] = {**defaults(SimConfig), **data["sim"]}
    data["leader"] = {**defaults(LeaderConfig), **data["leader"]}
    data["initial"] = {**defaults(InitialConditions), **data["initial"]}
    ctrl = dict(data["controller"])
    name = ctrl.get("name")
    if name == "neuro":
        from mrms.control.neuro import NeuroSyncConfig

        base = defaults(NeuroSyncConfig)
    else:
        from mrms.control.baselines import (
            ConventionalController,
            OracleController,
            PDController,
        )

        cls = {"pd": PDController, "conventional": ConventionalController,
               "oracle": OracleController}[str(name)]
        base = {p.name: p.default for p in inspect.signature(cls).parameters.values()
                if p.default is not inspect.Parameter.empty}
    base = {k: v for k, v in base.items() if v is not None}
    data["controller"] = {"name": name, **base, **{k: v for k, v in ctrl.items() if k != "name"}}
    return Experiment.from_dict(data)
