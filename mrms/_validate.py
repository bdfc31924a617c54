"""Argument checks of the whole library, with one message catalogue (after scipy's ``_lib/_util``).

Every check takes the value and its *key path* -- where the value sits in an
experiment (``"sim.dt"``, ``"controller.rbf_f.width"``, ``"uncertainty[1].mass"``)
or, for plain Python calls, ``Class.argument`` -- and returns the value
converted (a ``float``, an ``int``, a float array...). A bad value raises
:class:`~mrms.errors.ConfigError` (or :class:`~mrms.errors.DimensionError` for a
shape) whose message starts with the key path and says what is valid:

==================  =============================================================
check               message
==================  =============================================================
:func:`real`        ``sim.dt must be a finite number > 0, got -1``
:func:`integer`     ``sim.record_every must be an integer >= 1, got 2.5``
:func:`reals`       ``controller.kp must be finite numbers > 0, got controller.kp[1] = -2.0``
:func:`boolean`     ``uncertainty[0].link_relative must be true or false, got 1``
:func:`string`      ``name must be a string, got 3``
:func:`choice`      ``sim.integrator must be one of ['rk4', 'euler'], got 'rk5' (did you
                    mean 'rk4'?)``
:func:`known_keys`  ``controller: unknown key 'kpp' (did you mean 'kp'?); valid keys:
                    ['kp', 'kv', ...]``
:func:`table`       ``controller must be a table, got 3``
==================  =============================================================

Names are compared with :func:`difflib.get_close_matches` (:func:`suggest`), so a
misspelt scenario, arm, key or kind gets the closest valid name as a suggestion.
Checks take ``error=`` for packages with their own error class
(:class:`~mrms.errors.TopologyError`); the message is the same.

Key paths of objects that appear in several places
--------------------------------------------------
An :class:`~mrms.control.rbf.RBFSpec` is ``controller.rbf_f`` in one experiment
and ``controller.rbf_l`` in another; a :class:`~mrms.trajectories.Sinusoid` may
be built by the user (``Sinusoid.omega``) or from an experiment's
``trajectory`` table. Such classes name their fields with :func:`key`
(``key("rbf", "width")``), which uses the innermost active :func:`scope` as the
root instead of the class's own default; the code that builds them from data
enters ``with scope("controller.rbf_f"):``. :func:`at` is :func:`scope` plus a
guarantee that any :class:`ValueError`/:class:`TypeError` leaving the block
names the key (it is re-raised as :class:`ConfigError` prefixed ``"key: "``
when its message does not start with the key already).
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import difflib
import math
import numbers
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from mrms.errors import ConfigError, DimensionError, MrmsError

__all__ = [
    "array",
    "at",
    "boolean",
    "choice",
    "from_table",
    "integer",
    "is_real",
    "join",
    "key",
    "known_keys",
    "finite_tree",
    "known_names",
    "names_key",
    "output",
    "range_text",
    "real",
    "reals",
    "register",
    "required_keys",
    "scope",
    "string",
    "strings",
    "suggest",
    "table",
    "to_table",
]

_D = TypeVar("_D")

_ROOT: contextvars.ContextVar[str | None] = contextvars.ContextVar("mrms_validate_root",
                                                                   default=None)


# ------------------------------------------------------------------ key paths
def join(root: str, *parts: str | int) -> str:
    """``join("arms", 0, "urdf") == "arms[0].urdf"``; an empty root is left out."""
    out = root
    for p in parts:
        if isinstance(p, int):
            out = f"{out}[{p}]"
        elif not out:
            out = p
        elif p.startswith("["):
            out = f"{out}{p}"
        else:
            out = f"{out}.{p}"
    return out


def key(default_root: str, *parts: str | int) -> str:
    """The key path of a field: under the active :func:`scope`, else under ``default_root``."""
    root = _ROOT.get()
    return join(default_root if root is None else root, *parts)


@contextlib.contextmanager
def scope(root: str) -> Iterator[None]:
    """Objects validated inside name their fields under ``root`` (see the module docstring)."""
    token = _ROOT.set(root)
    try:
        yield
    finally:
        _ROOT.reset(token)


def names_key(message: str, path: str) -> bool:
    """True when ``message`` starts with the key path ``path`` (``"sim.dt must..."``)."""
    return message == path or any(message.startswith(path + c) for c in " .:[")


@contextlib.contextmanager
def at(path: str, *, config_error: bool = False) -> Iterator[None]:
    """:func:`scope` ``path``; errors leaving the block name it.

    An error whose message does not start with ``path`` gets the prefix
    ``"path: "``: an :class:`~mrms.errors.MrmsError` keeps its class (a
    :class:`~mrms.errors.TopologyError` stays one), a plain :class:`ValueError` or
    :class:`TypeError` becomes a :class:`ConfigError`; both are chained to the
    original. ``config_error=True``: every error becomes a :class:`ConfigError`
    (validating a file, where any problem is a problem of the configuration).
    """
    try:
        with scope(path):
            yield
    except (MrmsError, TypeError, ValueError) as exc:
        msg = str(exc)
        if names_key(msg, path) and isinstance(exc, MrmsError) and (
                not config_error or isinstance(exc, ConfigError)):
            raise
        text = msg if names_key(msg, path) else f"{path}: {msg}"
        new: Exception = ConfigError(text)
        if isinstance(exc, MrmsError) and not config_error:
            with contextlib.suppress(TypeError):
                new = type(exc)(text)
        raise new from exc


# ---------------------------------------------------------------- suggestions
def suggest(name: object, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices`` to ``name``, else ``""``.

    >>> suggest("sinusiod", ["sinusoid", "multisine", "paper"])
    " (did you mean 'sinusoid'?)"
    >>> suggest("xyz", ["sinusoid"])
    ''
    """
    if not isinstance(name, str):
        return ""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


# ---------------------------------------------------------------- the checks
def range_text(low: float | None = None, high: float | None = None, *,
               low_open: bool = False, high_open: bool = False) -> str:
    """``"> 0"``, ``">= 1"``, ``"<= 10"`` or ``"in (0, 1]"`` for messages."""
    if low is not None and high is not None:
        return (f"in {'(' if low_open else '['}{_num(low)}, {_num(high)}"
                f"{')' if high_open else ']'}")
    if low is not None:
        return f"{'>' if low_open else '>='} {_num(low)}"
    if high is not None:
        return f"{'<' if high_open else '<='} {_num(high)}"
    return ""


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


def _inside(x: float, low: float | None, high: float | None, low_open: bool,
            high_open: bool) -> bool:
    if low is not None and (x <= low if low_open else x < low):
        return False
    return not (high is not None and (x >= high if high_open else x > high))


def is_real(value: object) -> bool:
    """True for a real number (NaN and inf included), not for a bool or a string."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


_is_real = is_real


def real(value: Any, key: str, low: float | None = None, high: float | None = None, *,
         low_open: bool = False, high_open: bool = False, unit: str = "",
         finite: bool = True, error: type[Exception] = ConfigError) -> float:
    """A finite real number in the given range, as ``float``.

    Booleans, strings, NaN and infinities are refused (``finite=False``: any real
    number, NaN included, no range).

    >>> real(2, "sim.dt", 0, low_open=True)
    2.0
    >>> real(-1, "sim.dt", 0, low_open=True, unit="s")
    Traceback (most recent call last):
    ...
    mrms.errors.ConfigError: sim.dt must be a finite number > 0 [s], got -1
    """
    units = f" [{unit}]" if unit else ""
    if not finite:
        if not _is_real(value):
            raise error(f"{key} must be a number{units}, got {value!r}")
        return float(value)
    rng = range_text(low, high, low_open=low_open, high_open=high_open)
    if not _is_real(value) or not math.isfinite(value) or not _inside(
            float(value), low, high, low_open, high_open):
        raise error(f"{key} must be a finite number{' ' + rng if rng else ''}{units}, "
                    f"got {value!r}")
    return float(value)


def integer(value: Any, key: str, low: int | None = None, high: int | None = None, *,
            error: type[Exception] = ConfigError) -> int:
    """An integer (not a bool) in ``[low, high]``, as ``int``."""
    rng = range_text(low, high)
    if (not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_))
            or not _inside(float(value), low, high, False, False)):
        raise error(f"{key} must be an integer{' ' + rng if rng else ''}, got {value!r}")
    return int(value)


def reals(value: Any, key: str, low: float | None = None, high: float | None = None, *,
          low_open: bool = False, high_open: bool = False, ndim: int | None = None,
          empty: bool = False,
          index_note: Callable[[tuple[int, ...]], str] | None = None) -> NDArray[np.float64]:
    """A number or a (nested) list of numbers, all finite and in range, as a new float array.

    ``ndim`` bounds the number of dimensions (``ndim=1``: a number or a flat list).
    The message names the first bad entry: ``"kp must be finite numbers > 0, got
    kp[1, 0] = -2.0"`` (``index_note(index)`` adds e.g. ``" (follower 2, joint index 0)"``);
    non-numbers: ``"kp must be a number or a list of numbers"``.
    """
    rng = range_text(low, high, low_open=low_open, high_open=high_open)
    what = {0: "a number", 1: "a number or a flat list of numbers"}.get(
        ndim if ndim is not None else -1, "a number or a list of numbers")
    if isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise ConfigError(f"{key} must be {what}, got {value!r}")
    try:
        raw = np.asarray(value)
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key} must be {what}, got {value!r}") from exc
    if raw.dtype.kind not in "iuf" or (arr.size == 0 and not empty):
        raise ConfigError(f"{key} must be {what}, got {value!r}")
    if ndim is not None and arr.ndim > ndim:
        raise ConfigError(f"{key} must be {what}, got shape {arr.shape}")
    ok = np.isfinite(arr)
    if low is not None:
        ok &= (arr > low) if low_open else (arr >= low)
    if high is not None:
        ok &= (arr < high) if high_open else (arr <= high)
    if not np.all(ok):
        rng = " " + rng if rng else ""
        if arr.ndim == 0:
            shown = value.item() if isinstance(value, np.ndarray) else value
            raise ConfigError(f"{key} must be a finite number{rng}, got {shown!r}")
        idx = tuple(int(i) for i in np.argwhere(~ok)[0])
        note = f" ({index_note(idx)})" if index_note is not None else ""
        raise ConfigError(f"{key} must be finite numbers{rng}, got "
                          f"{key}[{', '.join(map(str, idx))}] = {float(arr[idx])!r}{note}")
    return arr


def array(value: Any, key: str, *, what: str = "a number or an array of numbers"
          ) -> NDArray[np.float64]:
    """``value`` as a new float64 array, any values (NaN and inf pass; limits may be
    unbounded): only the conversion is checked (``"KEY must be WHAT, got VALUE"``)."""
    if isinstance(value, (str, bytes)):
        raise ConfigError(f"{key} must be {what}, got {value!r}")
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key} must be {what}, got {value!r}") from exc


def output(out: Any, shape: tuple[int, ...], *, key: str = "out") -> NDArray[np.float64]:
    """The ``out=`` buffer of a numerical function: ``out`` itself when it is a float64
    array of ``shape``, a new empty one when None, else :class:`DimensionError`."""
    if out is None:
        return np.empty(shape)
    if not isinstance(out, np.ndarray) or out.shape != tuple(shape) or out.dtype != np.float64:
        raise DimensionError(f"{key} must be a float64 array of shape {tuple(shape)}, got "
                             f"{getattr(out, 'dtype', type(out).__name__)} {np.shape(out)}")
    return out


def register(registry: dict[str, _D], name: str, item: _D, what: str,
             same: Callable[[_D, _D], bool]) -> None:
    """Add ``item`` under ``name``; re-adding the same item (``same(old, new)``, e.g. a
    module reloaded) is allowed, another one is a :class:`TypeError` naming the first."""
    old = registry.get(name)
    if old is not None and not same(old, item):
        raise TypeError(f"{what} {name!r} is already used by {_describe(old)}")
    registry[name] = item


def _describe(item: object) -> str:
    if isinstance(item, type):
        return f"{item.__module__}.{item.__qualname__}"
    return str(getattr(item, "description", item))


def boolean(value: Any, key: str) -> bool:
    """``True`` or ``False`` (not 0/1)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{key} must be true or false, got {value!r}")
    return bool(value)


def string(value: Any, key: str, *, empty: bool = True,
           error: type[Exception] = ConfigError) -> str:
    """A string (non-empty unless ``empty``)."""
    if not isinstance(value, str):
        raise error(f"{key} must be a string, got {value!r}")
    if not empty and not value:
        raise error(f"{key} must not be empty")
    return value


def sequence(value: Any, key: str, what: str) -> list[Any]:
    """A list (or tuple, or other sequence) of ``what``, as a new ``list``; a string or a
    table is refused, not taken item by item.

    >>> sequence({"edge": [0, 1]}, "network.edges", "tables")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mrms.errors.ConfigError: network.edges must be a list of tables, got {'edge': [0, 1]}
    >>> sequence(("a", "b"), "names", "names")
    ['a', 'b']
    """
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise ConfigError(f"{key} must be a list of {what}, got {value!r}")
    return list(value)


def strings(value: Any, key: str) -> tuple[str, ...]:
    """A list of strings (a single string is refused: it is almost always a slip)."""
    if isinstance(value, str) or not isinstance(value, (list, tuple)) or not all(
            isinstance(x, str) for x in value):
        raise ConfigError(f"{key} must be a list of strings, got {value!r}")
    return tuple(value)


def choice(value: Any, key: str, choices: Collection[str], *,
           error: type[Exception] = ConfigError) -> str:
    """One of ``choices``; the message lists them all and suggests the closest.

    >>> choice("rk5", "sim.integrator", ("rk4", "euler"))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mrms.errors.ConfigError: sim.integrator must be one of ['rk4', 'euler'], got 'rk5' (did...
    """
    if not isinstance(value, str) or value not in choices:
        raise error(f"{key} must be one of {list(choices)}, got {value!r}"
                    f"{suggest(value, choices)}")
    return value


def finite_tree(value: Any, key: str = "", *, root: str = "value",
                each: Callable[[Any, str, int], None] | None = None, depth: int = 0) -> None:
    """Every float in a tree of tables and lists is finite (no NaN, no inf).

    ``key`` is the path of ``value`` (``""``: the whole tree, called ``root`` in
    messages); ``each(node, where, depth)`` runs first on every node, parents
    before their children (the TOML reader checks depth, dates and array sizes
    there).

    >>> finite_tree({"sim": {"dt": float("nan")}})
    Traceback (most recent call last):
    ...
    mrms.errors.ConfigError: sim.dt must be finite, got nan
    """
    where = key or root
    if each is not None:
        each(value, where, depth)
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where} must be finite, got {value}")
    if isinstance(value, Mapping):
        for k, v in value.items():
            finite_tree(v, f"{key}.{k}" if key else str(k), root=root, each=each,
                        depth=depth + 1)
    elif isinstance(value, (list, tuple)):
        for k, v in enumerate(value):
            finite_tree(v, f"{key}[{k}]", root=root, each=each, depth=depth + 1)


def table(value: Any, key: str, *, error: type[Exception] = ConfigError) -> dict[str, Any]:
    """A mapping (TOML table), as a new ``dict``."""
    if not isinstance(value, Mapping):
        raise error(f"{key} must be a table, got {value!r}")
    return dict(value)


def known_keys(data: Mapping[str, Any], key: str, valid: Iterable[str], *,
               where: str = "", error: type[Exception] = ConfigError) -> None:
    """Refuse keys of ``data`` that are not in ``valid`` (each with a suggestion).

    ``"controller: unknown key 'kpp' (did you mean 'kp'?); valid keys: ['kp', 'kv']"``;
    ``where`` adds context after the keys (``"for kind 'paper'"``).
    """
    allowed = list(valid)
    unknown = [k for k in data if k not in allowed]
    if not unknown:
        return
    listed = ", ".join(f"{k!r}{suggest(k, allowed)}" for k in sorted(map(str, unknown)))
    prefix = f"{key}: " if key else ""
    raise error(f"{prefix}unknown key{'s' if len(unknown) > 1 else ''} {listed}"
                f"{' ' + where if where else ''}; valid keys: {allowed}")


def known_names(given: Iterable[str], key: str, valid: Iterable[str], *,
                noun: str = "joints", error: type[Exception] = ConfigError) -> None:
    """Refuse names that ``valid`` does not hold (joints of an arm, links, frames):
    ``"home: unknown joints ['elbw'] (did you mean 'elbow'?); the arm's joints are [...]"``."""
    names = list(valid)
    unknown = sorted(set(given) - set(names))
    if unknown:
        hint = suggest(unknown[0], names)
        raise error(f"{key}: unknown {noun} {unknown}{hint}; the arm's {noun} are {names}")


def required_keys(data: Mapping[str, Any], key: str, required: Iterable[str], *,
                  where: str = "", error: type[Exception] = ConfigError) -> None:
    """Refuse ``data`` without every key of ``required``."""
    missing = [k for k in required if k not in data]
    if missing:
        prefix = f"{key}: " if key else ""
        listed = repr(missing[0]) if len(missing) == 1 else repr(missing)
        raise error(f"{prefix}missing key{'s' if len(missing) > 1 else ''} {listed}"
                    f"{' ' + where if where else ''}")


def from_table(cls: type[_D], data: Any, key: str, *, exclude: Collection[str] = (),
               extra: Collection[str] = (), where: str = "") -> _D:
    """A frozen dataclass ``cls`` from a table of its fields, checked by ``cls`` itself.

    Unknown keys are refused (with suggestions; ``extra`` names keys the caller
    handles, ``exclude`` fields that may not be given); lists become tuples; ``cls``
    is constructed under :func:`at` ``key``, so its own checks name ``key.field``.
    """
    data = table(data, key)
    names = [f.name for f in dataclasses.fields(cls)  # type: ignore[arg-type]
             if f.init and not f.name.startswith("_") and f.name not in exclude]
    known_keys({k: v for k, v in data.items() if k not in extra}, key, names, where=where)
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()
              if k not in extra}
    with at(key):
        return cls(**kwargs)


def to_table(obj: Any, plain: Callable[[str, Any], Any]) -> dict[str, Any]:
    """The fields of the dataclass ``obj`` as a table (the way back of :func:`from_table`):
    unset (None) fields left out, every other one as ``plain(name, value)`` writes it."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is not None:
            out[f.name] = plain(f.name, value)
    return out
