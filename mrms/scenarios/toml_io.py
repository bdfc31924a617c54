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
names). The checks are :mod:`mrms.scenarios.validate`; writing is
:mod:`mrms.scenarios.toml_write` (:func:`dump_experiment`, re-exported
here with the checks): ``load_experiment_text(dump_experiment(exp)) == exp``.
"""

from __future__ import annotations

import datetime as _dt
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.scenarios.experiment import Experiment
from mrms.scenarios.toml_write import dump_experiment, expand_defaults
from mrms.scenarios.validate import check_experiment, validate_experiment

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
                                build=build, default_name=path.stem)


def load_experiment_text(text: str, *, source: str = "<string>",
                         base_dir: str | Path | None = None, build: bool = True,
                         default_name: str | None = None) -> Experiment:
    """Parse and validate experiment TOML held in a string.

    Args:
        text: TOML text.
        source: Name used in error messages (usually the file name).
        base_dir: Folder against which relative arm paths are resolved
            (None: left as written).
        build: See :func:`load_experiment_file`.
        default_name: ``name`` when the text gives none (a file's stem); None: the
            library's :data:`~mrms.scenarios.experiment.DEFAULT_NAME`.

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
    except RecursionError:  # tomllib recurses per nested array or inline table
        raise ConfigError(f"{source}: arrays or tables nested too deep to read (an "
                          f"experiment nests at most {MAX_DEPTH} levels)") from None
    try:
        _v.finite_tree(data, root="the file", each=_check_node)
        if base_dir is not None:
            data = _resolve_paths(data, Path(base_dir))
        if default_name is not None and isinstance(data, dict) and "name" not in data:
            data = {"name": default_name, **data}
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


def _check_node(value: Any, where: str, depth: int) -> None:
    """Types TOML allows but experiments do not (dates), huge arrays, depth (NaN/Inf:
    :func:`mrms._validate.finite_tree`, which calls this on every node)."""
    if depth > MAX_DEPTH:
        raise ConfigError(f"{where} is nested more than {MAX_DEPTH} levels deep")
    if isinstance(value, (_dt.date, _dt.time, _dt.datetime)):
        raise ConfigError(f"{where} must be a number, string, boolean, array or table, "
                          f"got the date/time {value.isoformat()}")
    if isinstance(value, list) and len(value) > MAX_ARRAY_ITEMS:
        raise ConfigError(f"{where} has {len(value)} items; at most {MAX_ARRAY_ITEMS}")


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
                or not ("/" in p or p.lower().endswith((".urdf", ".xml", ".xacro")))):
            return p
        return resolve(p)

    def resolve_package_dir(p: Any) -> Any:  # "NAME=DIR" maps a package: resolve DIR only
        if isinstance(p, str) and "=" in p and "/" not in p.split("=", 1)[0]:
            name, folder = p.split("=", 1)
            return f"{name}={resolve(folder)}"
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
                a["package_dirs"] = [resolve_package_dir(p) for p in a["package_dirs"]]
        return a

    data = dict(data)
    if isinstance(data.get("arms"), list):
        data["arms"] = [arm(a) for a in data["arms"]]
    elif isinstance(data.get("arms"), (str, Mapping)):
        data["arms"] = [arm(data["arms"])]
    if data.get("leader_arm"):
        data["leader_arm"] = arm(data["leader_arm"])
    return data
