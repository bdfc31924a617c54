"""Per-sample reductions of a result's arrays, in time blocks when the arrays are mapped.

A streamed run's :class:`~mrms.results.Result` maps its arrays from
``result.npz`` (:mod:`mrms.sim._stream`); its metrics must not bring them into
memory whole. :func:`rowwise` applies a per-sample function to blocks of at most
:data:`BLOCK_BYTES` of the largest array and joins the results along time; for
arrays in memory it is one call on the whole arrays. The functions given reduce
each sample on its own (sums over followers or joints), so a sample's value does
not depend on the blocks (``tests/results/test_streamed.py`` compares a streamed
run's summary with the in-memory one's).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

__all__ = ["BLOCK_BYTES", "blocks", "rowwise", "summary_bytes"]

#: Bytes of the largest array per time block.
BLOCK_BYTES = 16 * 1024**2


def _mapped(arrays: tuple[Any, ...]) -> bool:
    return any(isinstance(a, np.memmap) for a in arrays)


def blocks(*arrays: Any) -> Iterator[slice]:
    """Time slices covering ``arrays`` (first axis): one for arrays in memory."""
    T = int(arrays[0].shape[0])
    if not _mapped(arrays) or T == 0:
        yield slice(0, T)
        return
    row = max(max(int(a[:1].nbytes) for a in arrays), 1)
    step = max(1, BLOCK_BYTES // row)
    for start in range(0, T, step):
        yield slice(start, min(T, start + step))


def rowwise(fn: Callable[..., Any], *arrays: Any) -> Any:
    """``fn(*arrays)`` for per-sample functions, evaluated block by block when mapped."""
    out = None
    for s in blocks(*arrays):
        part = np.asarray(fn(*(a[s] for a in arrays)))
        if s.start == 0 and s.stop == arrays[0].shape[0]:
            return part
        if out is None:
            out = np.empty((arrays[0].shape[0], *part.shape[1:]), dtype=part.dtype)
        out[s] = part
    return out


def summary_bytes(samples: int, n: int, m: int, nq: int) -> int:
    """Memory [bytes] the summary of a mapped result of ``samples`` samples of ``n``
    followers needs: ``4 n + 24`` floats per sample (per-follower error and torque norms,
    limit excursions, the windowed series) and two blocks of the largest array. Measured
    (tracemalloc peak of ``summary()`` on a streamed run, paper-2link, pd): 38 MiB for
    200 001 samples of 4 followers (estimate 93 MiB), 59 MiB for 20 001 samples of 64
    followers (estimate 75 MiB)."""
    largest = 8 * samples * (n + 1) * max(m, nq)
    return 8 * samples * (4 * n + 24) + 2 * min(BLOCK_BYTES, largest)
