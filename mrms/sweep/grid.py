"""Sweep grids: ``--grid key=a:b:step`` / ``key=v1,v2`` axes, their product, per-run seeds.

Range syntax ``a:b:step`` gives ``a, a+step, a+2·step, ...`` up to ``b``,
with ``b`` included when it lands on the grid ((b−a)/step a whole number).
The arithmetic is decimal, so ``0.1:0.3:0.1`` is exactly ``0.1, 0.2, 0.3``;
when ``a``, ``b`` and ``step`` are all integers the values are integers.
A comma list ``v1,v2,...`` takes each item as JSON (numbers, ``true``,
``"text"``, per-joint lists ``[1,2]``) or, failing that, as a plain string
(``rk4,euler``); commas inside quotes or brackets do not split.

Runs are the product of the axes (first axis slowest) times the seed
replicas (fastest); a run's index in that product is its ``point``.
Seeds (see :meth:`Sweep.seeds_for`) depend only on the base seed and the
replica (or, with ``independent_seeds``, on the point), never on the worker
count or the order in which runs finish.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from typing import Any

import numpy as np

from mrms import _validate as _v
from mrms.errors import ConfigError
from mrms.scenarios.experiment import Experiment, apply_override, parse_value

__all__ = [
    "MAX_AXIS_VALUES",
    "MAX_CHECKED_POINTS",
    "MAX_RUNS",
    "GridAxis",
    "Sweep",
    "SweepPoint",
    "parse_grid",
]

#: Most values one ``--grid`` axis may have.
MAX_AXIS_VALUES = 10_000
#: Most runs one sweep may have.
MAX_RUNS = 1_000_000
#: Grids with more points have only each axis value checked up front, not every combination.
MAX_CHECKED_POINTS = 20_000
_RESERVED = {"seed": "--seeds / --base-seed", "initial.seed": "--seeds / --base-seed",
             "name": "the experiment file"}
_INT = re.compile(r"^[+-]?\d+$")


@dataclass(frozen=True)
class GridAxis:
    """One swept setting.

    Attributes:
        key: Dotted key path, as in ``--set`` (``controller.kp``).
        values: The values, in order.
    """

    key: str
    values: tuple[Any, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.key, str) or not self.key or any(c.isspace() for c in self.key):
            raise ConfigError(f"--grid: key must be a dotted path such as controller.kp, "
                              f"got {self.key!r}")
        if self.key in _RESERVED:
            raise ConfigError(f"--grid {self.key}: not sweepable; use {_RESERVED[self.key]}")
        if not self.values:
            raise ConfigError(f"--grid {self.key}: no values")
        if len(self.values) > MAX_AXIS_VALUES:
            raise ConfigError(f"--grid {self.key}: {len(self.values)} values; at most "
                              f"{MAX_AXIS_VALUES}")
        seen: set[str] = set()
        for v in self.values:
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"--grid {self.key}: values must be finite, got {v}")
            token = json.dumps(v, sort_keys=True)
            if token in seen:
                raise ConfigError(f"--grid {self.key}: value {v!r} appears twice")
            seen.add(token)
        object.__setattr__(self, "values", tuple(self.values))


def parse_grid(text: str) -> GridAxis:
    """Parse ``KEY=a:b:step`` or ``KEY=v1,v2,...`` (see the module docstring).

    Raises:
        ConfigError: Malformed text, an empty or huge range, a zero step.
    """
    if "=" not in text:
        raise ConfigError(f"--grid expects KEY=a:b:step or KEY=v1,v2,..., got {text!r}")
    key, spec = (s.strip() for s in text.split("=", 1))
    if not spec:
        raise ConfigError(f"--grid {key}: no values after '='")
    if ":" in spec and "," not in spec and not spec.startswith(('"', "[", "{")):
        return GridAxis(key, _range(key, spec))
    items = [s.strip() for s in _split_list(spec)]
    if any(not s for s in items):
        raise ConfigError(f"--grid {key}: empty item in the list {spec!r}")
    return GridAxis(key, tuple(parse_value(s) for s in items))


def _split_list(spec: str) -> list[str]:
    """Split on commas outside JSON strings and brackets (``[1,2],[3,4]`` is two items)."""
    items, depth, quoted, start = [], 0, False, 0
    for i, ch in enumerate(spec):
        if quoted:
            quoted = not (ch == '"' and spec[i - 1] != "\\")
        elif ch == '"':
            quoted = True
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(spec[start:i])
            start = i + 1
    items.append(spec[start:])
    return items


def _range(key: str, spec: str) -> tuple[Any, ...]:
    parts = [p.strip() for p in spec.split(":")]
    if len(parts) != 3:
        raise ConfigError(f"--grid {key}: a range is a:b:step (three numbers), got {spec!r}")
    try:
        a, b, step = (Decimal(p) for p in parts)
    except InvalidOperation:
        raise ConfigError(f"--grid {key}: range bounds and step must be numbers, "
                          f"got {spec!r}") from None
    if not all(x.is_finite() for x in (a, b, step)):
        raise ConfigError(f"--grid {key}: range bounds and step must be finite, got {spec!r}")
    if step <= 0:
        raise ConfigError(f"--grid {key}: the step must be > 0, got {parts[2]}")
    if b < a:
        raise ConfigError(f"--grid {key}: empty range {spec!r} (b < a)")
    n = int((b - a) / step) + 1
    if n > MAX_AXIS_VALUES:
        raise ConfigError(f"--grid {key}: range {spec!r} has {n} values; at most "
                          f"{MAX_AXIS_VALUES}")
    integer = all(_INT.match(p) for p in parts)
    return tuple(int(a + k * step) if integer else float(a + k * step) for k in range(n))


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep.

    Attributes:
        point: Index of the run in the product (axes x replicas).
        params: Swept key -> value.
        replica: Seed replica, ``0 .. seeds-1``.
        seed: The run's ``Experiment.seed`` (plants).
        initial_seed: The run's ``initial.seed`` (initial conditions).
    """

    point: int
    params: dict[str, Any]
    replica: int
    seed: int
    initial_seed: int


@dataclass(frozen=True)
class Sweep:
    """A base experiment, the swept axes and the seed replicas.

    Attributes:
        base: The experiment every run starts from.
        axes: Swept settings (may be empty: only seeds vary).
        seeds: Number of seed replicas; None: one run per grid point with
            the experiment's own ``seed`` and ``initial.seed``.
        base_seed: Root of the derived seeds (default: ``base.seed``).
        independent_seeds: Derive seeds from the point index instead of the
            replica. By default, replica r gets the same seeds at every grid
            point (common random numbers: gains are compared on the same
            plants and initial states).
    """

    base: Experiment
    axes: tuple[GridAxis, ...] = ()
    seeds: int | None = None
    base_seed: int | None = None
    independent_seeds: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "axes", tuple(self.axes))
        keys = [a.key for a in self.axes]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ConfigError(f"--grid: keys given more than once: {dup}")
        if self.seeds is not None:
            _v.integer(self.seeds, "--seeds", 1)
        if self.base_seed is not None:
            _v.integer(self.base_seed, "--base-seed", 0)
        if self.n_runs > MAX_RUNS:
            raise ConfigError(f"the sweep has {self.n_runs} runs; at most {MAX_RUNS}")

    @property
    def n_replicas(self) -> int:
        """Seed replicas per grid point."""
        return self.seeds or 1

    @property
    def n_points(self) -> int:
        """Grid points (product of the axes' sizes)."""
        return math.prod(len(a.values) for a in self.axes)

    @property
    def n_runs(self) -> int:
        """Total runs."""
        return self.n_points * self.n_replicas

    @property
    def keys(self) -> tuple[str, ...]:
        """Swept keys, in axis order."""
        return tuple(a.key for a in self.axes)

    def seeds_for(self, point: int, replica: int) -> tuple[int, int]:
        """(``seed``, ``initial.seed``) of one run.

        Without ``seeds``: the base experiment's own. Otherwise the two words
        of ``SeedSequence(base_seed).spawn(K)[k].generate_state(2)`` with
        ``k`` the replica (or the point with ``independent_seeds``).
        """
        if self.seeds is None:
            from mrms.sim.config import InitialConditions

            return self.base.seed, int(self.base.initial.get("seed", InitialConditions.seed))
        root = self.base.seed if self.base_seed is None else self.base_seed
        k = point if self.independent_seeds else replica
        state = np.random.SeedSequence(root, spawn_key=(k,)).generate_state(2, dtype=np.uint32)
        return int(state[0]), int(state[1])

    def points(self) -> list[SweepPoint]:
        """Every run, in point order."""
        out = []
        combos = itertools.product(*(a.values for a in self.axes))
        for g, combo in enumerate(combos):
            for r in range(self.n_replicas):
                p = g * self.n_replicas + r
                seed, iseed = self.seeds_for(p, r)
                out.append(SweepPoint(p, dict(zip(self.keys, combo, strict=True)), r, seed, iseed))
        return out

    def experiment(self, run: SweepPoint) -> Experiment:
        """The experiment of one run: base + swept values + seeds."""
        return _with_values(self.base, run.params, run.seed, run.initial_seed)

    def check(self) -> None:
        """Validate the sweep before anything runs.

        Every value of every axis, then every combination (up to
        :data:`MAX_CHECKED_POINTS` grid points), with the arm-free checks of
        :func:`~mrms.scenarios.validate.check_experiment`; then the first run
        is built (arms loaded, nothing run) to catch joint-count mismatches.

        Raises:
            ConfigError: A bad key (``--grid controller.kpp=1: controller: unknown
                keys ['kpp']``) or value (``--grid controller.kp=-1: controller.kp
                must be > 0``), or a bad combination of values.
        """
        from mrms.scenarios.validate import check_experiment

        for axis in self.axes:  # one axis at a time first: names the key and value
            for value in axis.values:
                try:
                    check_experiment(_with_values(self.base, {axis.key: value}, None, None))
                except ConfigError as exc:
                    raise ConfigError(f"--grid {axis.key}={_show(value)}: {exc}") from exc
        if len(self.axes) >= 2 and self.n_points <= MAX_CHECKED_POINTS:
            self._check_combinations()
        from mrms.scenarios.validate import validate_experiment

        first = SweepPoint(0, {a.key: a.values[0] for a in self.axes}, 0, *self.seeds_for(0, 0))
        try:  # load the arms and build the first run's simulator (nothing runs)
            validate_experiment(self.experiment(first), build=True)
        except ConfigError as exc:
            where = ", ".join(f"{k}={_show(v)}" for k, v in first.params.items())
            raise ConfigError(f"--grid {where}: {exc}" if where else str(exc)) from exc

    def _check_combinations(self) -> None:
        from mrms.scenarios.validate import check_experiment

        for combo in itertools.product(*(a.values for a in self.axes)):
            params = dict(zip(self.keys, combo, strict=True))
            try:
                check_experiment(_with_values(self.base, params, None, None))
            except ConfigError as exc:
                where = ", ".join(f"{k}={_show(v)}" for k, v in params.items())
                raise ConfigError(f"--grid {where}: {exc}") from exc


def _show(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def _with_values(base: Experiment, params: dict[str, Any], seed: int | None,
                 initial_seed: int | None) -> Experiment:
    data = base.to_dict()
    for key, value in params.items():
        apply_override(data, f"{key}={json.dumps(value)}")
    if seed is not None:
        data["seed"] = seed
    if initial_seed is not None:
        data["initial"] = {**data.get("initial", {}), "seed": initial_seed}
    return Experiment.from_dict(data)

