"""Checks of a result's arrays and metadata, shared by :class:`Result` and its reader.

:func:`check_shapes` runs on the arrays of a :class:`~mrms.results.Result` and,
before any data is read, on the shapes the ``.npy`` headers of a
``result.npz`` declare (:func:`check_declared`, which also refuses a file
whose arrays would not fit in memory). :func:`check_times` and
:func:`check_metadata` run on what was read, before any reader uses it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms._memory import check_fits
from mrms.errors import ResultFileError
from mrms.results._npz import Member

__all__ = ["MAX_ABS_TIME_S", "check_declared", "check_metadata", "check_shapes", "check_times",
           "network_members", "parse_json"]

#: Largest |t| [s] a result may hold (about 31 700 years): spans and steps stay finite.
MAX_ABS_TIME_S = 1e12
#: Longest ``metadata_json`` and ``save_id`` strings read [bytes of the ``.npy`` data].
_MAX_STRING_BYTES = {"metadata_json": 64 * 1024**2, "save_id": 4096, "recording": 64}


def check_shapes(shapes: dict[str, tuple[int, ...]]) -> tuple[int, int, int, int]:
    """Check the arrays' shapes against each other; returns ``(T, n, nq, nv)``.

    Args:
        shapes: Array key (:data:`~mrms.results.ARRAY_KEYS`) -> shape.

    Raises:
        ResultFileError: A shape that does not fit the others (named, with the
            shape expected).
    """
    t, h, q, dq = shapes["t"], shapes["H"], shapes["q"], shapes["dq"]
    if len(t) != 1:
        raise ResultFileError(f"result array 't' must have shape (T,), got {t}")
    if len(h) != 2:
        raise ResultFileError(f"result array 'H' must have shape (n, n), got {h}")
    T, n = t[0], h[0]
    if len(q) != 3 or q[:2] != (T, n + 1):
        raise ResultFileError(f"result array 'q' must have shape (T={T}, n+1={n + 1}, nq), "
                              f"got {q}")
    nq = q[2]
    nv = dq[2] if len(dq) == 3 else -1
    expected = {
        "dq": (T, n + 1, nv), "tau": (T, n + 1, nv), "e_p": (T, n, nv), "e_v": (T, n, nv),
        "t": (T,), "H": (n, n), "b": (n,), "q_desired": (T, nq), "leader_acc": (T, nv),
        "leader_acc_est": (T, nv), "theta_f_norm": (T, n), "theta_l_norm": (T,),
    }
    for key, shape in expected.items():
        if tuple(shapes[key]) != shape:
            raise ResultFileError(f"result array {key!r} must have shape {shape}, "
                                  f"got {tuple(shapes[key])}")
    return T, n, nq, nv


def network_members(members: dict[str, Member], path: Path) -> tuple[str, ...]:
    """The network arrays (``net_*``) of a ``result.npz``: none, or all of them.

    Raises:
        ResultFileError: Some but not all of :data:`~mrms.results.network.NETWORK_KEYS`.
    """
    if not any(k.startswith("net_") for k in members):
        return ()
    from mrms.results.network import NETWORK_KEYS

    for k in NETWORK_KEYS:
        if k not in members:
            raise ResultFileError(f"{path}: network array {k!r} missing (a result with a "
                                  f"network holds all of {list(NETWORK_KEYS)})")
    return NETWORK_KEYS


def check_declared(members: dict[str, Member], keys: tuple[str, ...], path: Path, *,
                   extra: tuple[str, ...] = (), mapped: tuple[str, ...] = ()
                   ) -> tuple[int, int, int, int]:
    """Kinds, shapes and total size of a ``result.npz``'s arrays, from their headers alone.

    Nothing beyond the headers has been decompressed when this runs, so a
    deflate bomb declaring a 4 GiB ``q`` in 4 MB is refused for what it
    declares, as is a file whose arrays would not fit in the memory there is.

    Args:
        members: The headers (:func:`mrms.results._npz.member_headers`).
        keys: The arrays every result holds.
        path: The file, for messages.
        extra: The network arrays (:func:`network_members`), checked and counted too.
        mapped: Arrays that will be mapped from the file, not read: not counted.

    Returns:
        ``(T, n, nq, nv)``.

    Raises:
        ResultFileError: Missing arrays, other dtypes than float64, strings of
            another kind or too long, shapes that do not fit each other, or
            more memory than there is (:func:`mrms._memory.check_fits`).
    """
    missing = [k for k in (*keys, "metadata_json") if k not in members]
    if missing:
        raise ResultFileError(f"{path}: missing arrays {missing}")
    for k in (*keys, *extra):
        if members[k].dtype != np.float64:
            raise ResultFileError(f"{path}: array {k!r} must be float64, got {members[k].dtype}")
    for k, most in _MAX_STRING_BYTES.items():
        m = members.get(k)
        if m is not None and (m.dtype.kind != "U" or m.shape != () or m.nbytes > most):
            what = "a JSON string" if k == "metadata_json" else "a string"
            raise ResultFileError(f"{path}: {k!r} must be {what} of at most {most} bytes, got "
                                  f"{m.dtype} of shape {m.shape}")
    try:
        dims = check_shapes({k: members[k].shape for k in keys})
    except ResultFileError as exc:
        raise ResultFileError(f"{path}: {exc}") from None
    if extra:
        from mrms.results.network import network_shapes

        T, n, _nq, nv = dims
        sent: Any = _Shape(members["net_sent"].shape)  # the edge count E is read from it
        for k, shape in network_shapes(T, n, nv, {"net_sent": sent}).items():
            if members[k].shape != shape:
                raise ResultFileError(f"{path}: result array {k!r} must have shape {shape}, "
                                      f"got {members[k].shape}")
    total = sum(members[k].nbytes
                for k in (*keys, *extra, "metadata_json", "save_id")
                if k in members and k not in mapped)
    check_fits(total, where=str(path), what="reading this result", error=ResultFileError,
               hint=f"its arrays declare {dims[0]} samples of {dims[1] + 1} arms")
    return dims


class _Shape:
    """What :func:`~mrms.results.network.network_shapes` reads of ``net_sent``: its shape."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.shape = shape
        self.ndim = len(shape)


def check_times(t: NDArray[np.float64]) -> None:
    """Recorded times: finite, within ±:data:`MAX_ABS_TIME_S`, strictly increasing.

    Raises:
        ResultFileError: Naming the first sample that breaks the rule.
    """
    if t.size == 0:
        return
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        k = int(bad[0])
        raise ResultFileError(f"result array 't' must hold finite times, got t[{k}] = "
                              f"{float(t[k])!r}")
    far = np.flatnonzero(np.abs(t) > MAX_ABS_TIME_S)
    if far.size:
        k = int(far[0])
        raise ResultFileError(f"result array 't' must hold times within ±{MAX_ABS_TIME_S:g} s, "
                              f"got t[{k}] = {float(t[k])!r}")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        k = int(back[0])
        raise ResultFileError(f"result array 't' must be strictly increasing, got t[{k}] = "
                              f"{float(t[k])!r} then t[{k + 1}] = {float(t[k + 1])!r}")


def parse_json(text: str, path: Path, key: str) -> Any:
    """``json.loads`` of the string ``key`` of ``path``, every failure a ResultFileError."""
    try:
        return json.loads(text)
    except RecursionError:
        raise ResultFileError(f"{path}: not a valid result file: {key!r} is JSON nested too "
                              "deep to read") from None
    except ValueError as exc:
        raise ResultFileError(f"{path}: not a valid result file: {key!r} is not valid JSON "
                              f"({exc})") from exc


#: Metadata keys mrms reads back, with the JSON types each may have (None: null).
_METADATA_TYPES: dict[str, tuple[type | None, ...]] = {
    "scenario": (str,), "integrator": (str, None), "git_commit": (str, None),
    "diverged": (bool,), "divergence": (dict, None), "controller": (dict, str),
    "controller_config": (dict, None), "topology": (dict, None), "trajectory": (dict, None),
    "leader": (dict, None), "initial": (dict, None), "sim": (dict, None),
    "experiment": (dict, None), "versions": (dict, None), "engine": (dict, None),
    "arm_sources": (list, None), "uncertainty": (list, None),
    "team_seed": (int, None), "seed": (int, None),
}
_TYPE_WORDS: dict[type | None, str] = {
    dict: "an object", list: "a list", str: "a string", bool: "true or false",
    int: "an integer", None: "null"}


def _is(value: Any, kind: type | None) -> bool:
    if kind is None:
        return value is None
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def check_metadata(md: dict[str, Any], *, n: int, nq: int, nv: int) -> None:
    """Types of the metadata keys mrms reads back, and counts against the arrays' shapes.

    Unknown keys are kept as they are (newer mrms versions may add some).

    Raises:
        ResultFileError: Naming the key, what it must be and what it is.
    """
    def bad(key: str, must: str) -> ResultFileError:
        return ResultFileError(f"metadata {key!r} must be {must}, got {_short(md[key])}")

    for key, kinds in _METADATA_TYPES.items():
        if key in md and not any(_is(md[key], k) for k in kinds):
            raise bad(key, " or ".join(_TYPE_WORDS[k] for k in kinds))
    for key, expected in (("n_followers", n), ("dof", nv), ("nq", nq)):
        if key in md and not (_is(md[key], int) and md[key] == expected):
            raise bad(key, f"{expected} (from the arrays' shapes)")
    for key in ("dt_s", "duration_s", "wall_time_s"):
        if key in md and md[key] is not None and not _is_number(md[key]):
            raise bad(key, "a number")
    if md.get("dt_s") is not None and not (math.isfinite(md["dt_s"]) and md["dt_s"] > 0):
        raise bad("dt_s", "a finite number > 0")
    if "record_every" in md and not (_is(md["record_every"], int) and md["record_every"] >= 1):
        raise bad("record_every", "an integer >= 1")
    if "arms" in md and not (isinstance(md["arms"], list) and len(md["arms"]) == n + 1
                             and all(isinstance(a, str) for a in md["arms"])):
        raise bad("arms", f"a list of {n + 1} arm names (leader first)")
    if "joint_names" in md and not (isinstance(md["joint_names"], list)
                                    and all(isinstance(a, str) for a in md["joint_names"])):
        raise bad("joint_names", "a list of joint names")
    if isinstance(md.get("arm_sources"), list) and not all(
            isinstance(x, (dict, str)) or x is None for x in md["arm_sources"]):
        raise bad("arm_sources", "a list of objects")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
