"""Writing experiments as TOML: :func:`dump_experiment`, :func:`expand_defaults`.

``load_experiment_text(dump_experiment(exp)) == exp``
(:mod:`mrms.scenarios.toml_io` reads).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from mrms.control.base import controller_class
from mrms.errors import ConfigError
from mrms.scenarios.experiment import Experiment

__all__ = ["derivation_comment", "dump_experiment", "expand_defaults", "expand_defaults_derivation"]

_TABLE_ORDER = ("topology", "controller", "trajectory", "sim", "leader", "initial", "network")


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


def expand_defaults(exp: Experiment, *, derive: bool = True) -> Experiment:
    """See :func:`expand_defaults_derivation` (the same, without the derivation)."""
    return expand_defaults_derivation(exp, derive=derive)[0]


def derivation_comment(derivation: Any) -> str:
    """``# ...`` lines saying how the derived controller settings came about: the
    bandwidth per joint [rad/s] and which limit set it, the start transient's estimated
    peak torque against the effort limit, and what the derivation found infeasible
    (``docs/tuning.md``); '' for None."""
    if derivation is None:
        return ""

    def nums(values: Any) -> str:
        return ", ".join(f"{float(v):.4g}" for v in values)

    lines = ["# controller settings derived from the arm, trajectory and run (docs/tuning.md):",
             f"#   bandwidth ω per joint [rad/s]: {nums(derivation.bandwidth)}",
             f"#   set by (per joint): {', '.join(derivation.binding)}",
             f"#   start transient's peak |τ| [N·m]: {nums(derivation.torque_estimate)}",
             f"#   effort limits [N·m]: {nums(derivation.effort_limits)}"]
    lines += [f"#   infeasible: {s}" for s in derivation.infeasible]
    lines += [f"#   note: {s}" for s in derivation.notes]
    return "\n".join(lines) + "\n"


def expand_defaults_derivation(exp: Experiment, *, derive: bool = True
                               ) -> tuple[Experiment, Any]:
    """A copy with every default of ``sim``, ``leader``, ``initial`` and the controller written out.

    Args:
        exp: The experiment.
        derive: Also write the controller settings derived from the arm and the
            trajectory (``docs/tuning.md``; builds the simulator, loading the arms);
            False writes only the library's fixed defaults.

    The copy runs to the same result; it shows every setting there is.

    Returns:
        ``(copy, derivation)``: the :class:`mrms.control.tuning.Derivation` of the
        controller's derived settings, or None (nothing derived, or ``derive=False``).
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
    if derive:
        from mrms.scenarios.build import build_simulator

        controller = build_simulator(exp, progress=False).controller
        data["controller"] = {**controller.to_config(), "name": name}
        return (Experiment.from_dict(_drop_none(data, "")),
                getattr(controller, "derivation", None))
    base = {k: v for k, v in controller_class(name).parameters().items() if v is not None}
    data["controller"] = {"name": name, **base, **{k: v for k, v in ctrl.items() if k != "name"}}
    return Experiment.from_dict(data), None
