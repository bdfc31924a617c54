"""An experiment as data: everything a run needs, validated, as plain tables.

An :class:`Experiment` is a frozen dataclass of plain values (strings,
numbers, lists, dicts), so it converts to and from TOML/JSON and takes
``--set key=value`` overrides with dotted key paths
(``controller.kp=3``, ``sim.dt=0.002``, ``controller=oracle``).
:func:`mrms.scenarios.build.build_simulator` turns it into a simulator.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from mrms import _validate as _v
from mrms.control.base import controller_class, controller_names
from mrms.errors import ConfigError

__all__ = ["ARM_KEYS", "CONTROLLERS", "DEFAULT_NAME", "Experiment", "apply_override",
           "parse_value"]

#: ``name`` of an experiment file that gives none (the file's stem is used when read).
DEFAULT_NAME = "experiment"

#: The built-in laws ``controller.name`` accepts (every registered law is accepted:
#: :func:`mrms.control.controller_names`).
CONTROLLERS: tuple[str, ...] = controller_names()
#: Keys of an arm table in ``arms`` / ``leader_arm`` (arguments of :func:`mrms.load_arm`).
ARM_KEYS: tuple[str, ...] = ("urdf", "package_dirs", "lock_joints", "srdf", "home", "gravity",
                             "name", "armature", "ee_frame", "xacro_args", "xacro_properties",
                             "repair_inertia",
                             "inertia_from", "density", "total_mass", "link_masses")


@dataclass(frozen=True)
class Experiment:
    """A complete, runnable description of one team run.

    Attributes:
        name: Scenario name (recorded as ``scenario`` in the results).
        arms: Follower arms, cycled over the followers: built-in names, URDF
            paths, or tables ``{"urdf": PATH_OR_NAME, "package_dirs": [...],
            "lock_joints": [...], ...}`` with the keys :data:`ARM_KEYS`.
        leader_arm: The leader's arm, same forms (default: the first of ``arms``).
        topology: ``{"preset": NAME}``, ``{"generator": KIND, "n": N, ...}``
            or ``{"n_followers": N, "edges": [[j, i, w], ...]}``.
        uncertainty: Follower uncertainty models as tables with a ``kind``.
        controller: ``{"name": NAME, ...parameters}``.
        trajectory: ``{"kind": ...}``: ``paper`` (``omega``), ``around-home``
            (``omega``, ``amplitude``, ``margin``) or any kind of
            :func:`mrms.trajectories.trajectory_from_dict`.
        sim: :class:`mrms.sim.SimConfig` fields.
        leader: :class:`mrms.sim.LeaderConfig` fields.
        initial: :class:`mrms.sim.InitialConditions` fields.
        network: The ``[network]`` table (:class:`mrms.network.NetworkConfig`: delays,
            losses, switching and failing links, event-triggered sending); empty: none.
            Its ``seed`` defaults to ``seed``.
        seed: Root seed of the plants' random draws (and of the network's).
        description: One line for ``mrms scenarios``.
    """

    name: str
    arms: tuple[str | dict[str, Any], ...]
    topology: dict[str, Any]
    controller: dict[str, Any]
    trajectory: dict[str, Any]
    uncertainty: tuple[dict[str, Any], ...] = ()
    leader_arm: str | dict[str, Any] = ""
    sim: dict[str, Any] = field(default_factory=dict)
    leader: dict[str, Any] = field(default_factory=dict)
    initial: dict[str, Any] = field(default_factory=dict)
    network: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    description: str = ""

    def __post_init__(self) -> None:
        _v.string(self.name, "name")
        _v.string(self.description, "description")
        arms: Any = self.arms
        if isinstance(arms, (str, Mapping)):
            arms = (arms,)
        if not isinstance(arms, Sequence) or not arms:
            raise ConfigError(f"arms must be a non-empty list of arm names or paths, got {arms!r}")
        object.__setattr__(self, "arms", tuple(_check_arm(a, f"arms[{k}]")
                                               for k, a in enumerate(arms)))
        if self.leader_arm != "":
            object.__setattr__(self, "leader_arm", _check_arm(self.leader_arm, "leader_arm"))
        for key in ("topology", "controller", "trajectory", "sim", "leader", "initial",
                    "network"):
            object.__setattr__(self, key, _v.table(getattr(self, key), key))
        unc = self.uncertainty
        if isinstance(unc, Mapping) or not isinstance(unc, Sequence):
            raise ConfigError(f"uncertainty must be a list of tables, got {unc!r}")
        for k, u in enumerate(unc):
            if not isinstance(u, Mapping):
                raise ConfigError(f"uncertainty[{k}] must be a table with a 'kind', got {u!r}")
        object.__setattr__(self, "uncertainty", tuple(dict(u) for u in unc))
        controller_class(self.controller.get("name"))
        object.__setattr__(self, "seed", _v.integer(self.seed, "seed", 0))
        _v.finite_tree(self.to_dict())

    # ---------------------------------------------------------- plain data
    def to_dict(self) -> dict[str, Any]:
        """Plain nested dictionary (TOML/JSON friendly)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple):
                value = [copy.deepcopy(v) for v in value]
            out[f.name] = copy.deepcopy(value)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Experiment:
        """Build from :meth:`to_dict` output; unknown keys are refused.

        ``arms``, ``topology`` and ``trajectory`` are required; a missing ``controller``
        is the neuro law with every setting derived from the arm (``{"name": "neuro"}``,
        ``docs/tuning.md``) and a missing ``name`` is :data:`DEFAULT_NAME`.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"an experiment must be a table, got {type(data).__name__}")
        _v.known_keys(data, "", [f.name for f in fields(cls)])
        _v.required_keys(data, "", ("arms", "topology", "trajectory"))
        kwargs = dict(data)
        kwargs.setdefault("name", DEFAULT_NAME)
        kwargs.setdefault("controller", {"name": "neuro"})
        if isinstance(kwargs.get("arms"), list):
            kwargs["arms"] = tuple(kwargs["arms"])
        if isinstance(kwargs.get("uncertainty"), list):
            kwargs["uncertainty"] = tuple(kwargs["uncertainty"])
        return cls(**kwargs)

    def with_overrides(self, overrides: Sequence[str]) -> Experiment:
        """A copy with ``key.path=value`` overrides applied (see :func:`apply_override`)."""
        data = self.to_dict()
        for item in overrides:
            apply_override(data, item)
        return Experiment.from_dict(data)


def parse_value(text: str) -> Any:
    """Parse an override value: JSON if it parses (numbers, lists, true), else a string."""
    try:
        return json.loads(text)
    except RecursionError:
        from mrms.scenarios.toml_io import MAX_DEPTH

        raise ConfigError(f"--set value {text[:40]!r}...: nested too deep to read (an "
                          f"experiment nests at most {MAX_DEPTH} levels)") from None
    except ValueError:
        return text


def apply_override(data: dict[str, Any], item: str) -> None:
    """Apply ``key.path=value`` to a nested experiment dictionary in place.

    ``controller=NAME`` switches the law and keeps the gains ``kp``/``kv``
    (other parameters belong to the old law and are dropped).

    Raises:
        ConfigError: Malformed override or unknown top-level key.
    """
    if "=" not in item:
        raise ConfigError(f"--set expects key=value, got {item!r}")
    key, raw = item.split("=", 1)
    key = key.strip()
    value = parse_value(raw.strip())
    if not key:
        raise ConfigError(f"--set expects key=value, got {item!r}")
    parts = key.split(".")
    top = parts[0]
    _v.known_keys({top: value}, f"--set {key}", [f.name for f in fields(Experiment)])
    if parts == ["controller"]:
        controller_class(value, key="--set controller")
        old = data.get("controller", {})
        data["controller"] = {"name": value, **{k: old[k] for k in ("kp", "kv") if k in old}}
        return
    node: Any = data
    for p in parts[:-1]:
        if isinstance(node, list):
            try:
                node = node[int(p)]
            except (ValueError, IndexError) as exc:
                raise ConfigError(f"--set {key}: no element {p!r}") from exc
            continue
        if p not in node or not isinstance(node[p], (dict, list)):
            node[p] = {}
        node = node[p]
    last = parts[-1]
    if isinstance(node, list):
        try:
            node[int(last)] = value
        except (ValueError, IndexError) as exc:
            raise ConfigError(f"--set {key}: no element {last!r}") from exc
    else:
        node[last] = value


def _check_arm(arm: Any, key: str) -> Any:
    """A copy of one ``arms`` entry: a non-empty string or a table of :data:`ARM_KEYS`."""
    if isinstance(arm, str):
        return _v.string(arm, key, empty=False)
    if not isinstance(arm, Mapping):
        raise ConfigError(f"{key} must be an arm name, a URDF path or a table with 'urdf', "
                          f"got {arm!r}")
    _v.known_keys(arm, key, ARM_KEYS)
    if not isinstance(arm.get("urdf"), str) or not arm["urdf"]:
        raise ConfigError(f"{key}.urdf must be a URDF path or built-in name, got "
                          f"{arm.get('urdf')!r}")
    for k in ("package_dirs", "lock_joints"):
        _v.strings(arm.get(k, []), f"{key}.{k}")
    for k in ("srdf", "name", "ee_frame"):
        if k in arm:
            _v.string(arm[k], f"{key}.{k}")
    if "gravity" in arm:
        _v.real(arm["gravity"], f"{key}.gravity", 0)
    if "repair_inertia" in arm:
        _v.boolean(arm["repair_inertia"], f"{key}.repair_inertia")
    if "armature" in arm:
        value = arm["armature"]
        values = (list(value.values()) if isinstance(value, Mapping)
                  else list(value) if isinstance(value, Sequence) and not isinstance(value, str)
                  else [value])
        if not values or not all(_v.is_real(v) for v in values):
            raise ConfigError(f"{key}.armature must be a number [kg m² or kg], a list of "
                              f"numbers (one per joint) or a table joint -> number, got {value!r}")
    for xkey in ("xacro_args", "xacro_properties"):
        if xkey not in arm:
            continue
        value = arm[xkey]
        ok = (isinstance(value, Mapping)
              and all(isinstance(v, (str, int, float, bool)) for v in value.values())) or (
            isinstance(value, Sequence) and not isinstance(value, str)
            and all(isinstance(v, str) and ":=" in v for v in value))
        if not ok:
            raise ConfigError(f"{key}.{xkey} must be a table name -> value or a list of "
                              f"'name:=value', got {value!r}")
    _check_inertia_keys(arm, key)
    if "home" in arm and not isinstance(arm["home"], (Sequence, Mapping)):
        raise ConfigError(f"{key}.home must be a list of joint values or a table "
                          f"joint -> value, got {arm['home']!r}")
    return copy.deepcopy(dict(arm))


def _check_inertia_keys(arm: Mapping[str, Any], key: str) -> None:
    """The types of ``inertia_from``, ``density``, ``total_mass``, ``link_masses``
    (their values are checked by ``load_arm``)."""
    if "inertia_from" in arm and not isinstance(arm["inertia_from"], str):
        raise ConfigError(f"{key}.inertia_from must be 'collision' or 'visual', got "
                          f"{arm['inertia_from']!r}")
    for k in ("density", "total_mass"):
        if k in arm:
            _v.real(arm[k], f"{key}.{k}", unit="kg/m³" if k == "density" else "kg",
                    finite=False)
    if "link_masses" in arm:
        value = arm["link_masses"]
        if not isinstance(value, Mapping) or not all(_v.is_real(v) for v in value.values()):
            raise ConfigError(f"{key}.link_masses must be a table link -> mass [kg], got "
                              f"{value!r}")
    given = [k for k in ("density", "total_mass", "link_masses") if k in arm]
    if given and "inertia_from" not in arm:
        raise ConfigError(f"{key}: {', '.join(given)} only apply with inertia_from = "
                          "'collision' or 'visual'")


