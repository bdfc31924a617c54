"""Dot products that stay on the calling thread: the multi-threaded OpenBLAS trap.

``np.vdot`` (and ``np.dot`` of two vectors) calls OpenBLAS's ``ddot``, which runs a
product of more than :data:`DOT_SERIAL_MAX` entries on all its threads
(``kernel/x86_64/ddot.c``: ``n <= 10000`` stays on one); ``np.dot(A, x)`` calls
``dgemv``, which does so from :data:`MATVEC_SERIAL_LIMIT` entries of ``A``
(``interface/gemv.c``: ``m n < 2304 · GEMM_MULTITHREAD_THRESHOLD``, 4 by default), and
a matrix product ``dgemm`` beyond :data:`MATMUL_SERIAL_MAX` multiply-adds. In a loop
that calls them every step on a loaded 2-core machine the threads' hand-off costs far
more than the sum: an 11,375-entry ``np.vdot`` (the compact weights of 64 Panda
followers and the leader estimator) took 1.6–8.6 ms against 5 µs on one thread (load
5), the RBF features' ``(65, 58) @ (58, 175)`` 23 ms a call (a 64-follower Euler run
of the Python fast loop: 3.5 s for 0.1 s, 0.72 s split). Above the limit the helpers
here split the product into pieces that stay below it, each one BLAS call on the
calling thread:

* :func:`square_sum` / :func:`bound_square_sum`: ``‖x‖²`` as ``np.vdot(x, x)`` up to
  :data:`DOT_SERIAL_MAX` entries (the same call, so the same bits), else the sum, in
  order, of ``np.vdot`` over consecutive pieces of :data:`DOT_PIECE` entries. A
  threaded ``ddot`` adds one partial sum per thread, so its bits depend on the thread
  count; the pieces' sum does not.
* :func:`bound_matvec`: ``np.dot(A, x, out=out)`` for a C-contiguous ``(b, k)`` matrix,
  split into blocks of rows below the limit (starting at multiples of 4 rows, none of a
  single row; blocks of 4 rows of 2,304 entries or more still reach the limit).
  ``dgemv`` computes every row's product by itself (one thread per block of rows when
  threaded), so the blocks give the same bits as the whole call, threaded or not
  (``tests/control/test_serial.py`` checks it at sizes on both sides of the limit).
* :func:`bound_matmul`: ``np.dot(A, W, out=out)`` in blocks of rows, the same way; the
  bits are those of one single-threaded ``dgemm`` (a threaded one differs in the last
  bits of some entries, so there the old bits are not kept: they depended on the
  thread count).

The ``bound_*`` functions bind fixed buffers once (the fast loop's) and return a
callable that allocates nothing per call. :data:`ENABLED` = False makes them return
the plain BLAS calls (the old code path, for ``benchmarks/bench_blas_trap.py``); it is
read when a function is bound (by :func:`square_sum` at each call).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import cast

import numpy as np
from numpy.typing import NDArray

from mrms.errors import DimensionError

__all__ = ["DOT_PIECE", "DOT_SERIAL_MAX", "ENABLED", "MATMUL_SERIAL_MAX", "MATVEC_SERIAL_LIMIT",
           "bound_matmul", "bound_matvec", "bound_square_sum", "square_sum"]

FloatArray = NDArray[np.float64]

#: Largest ``ddot`` OpenBLAS runs on the calling thread [entries].
DOT_SERIAL_MAX = 10_000
#: Piece of a longer ``‖x‖²`` [entries]: below the limit, a multiple of the kernel's 32.
DOT_PIECE = 8192
#: Smallest ``dgemv`` OpenBLAS may run on all its threads [entries of the matrix].
MATVEC_SERIAL_LIMIT = 9216
#: Largest ``dgemm`` OpenBLAS runs on the calling thread [multiply-adds m n k]
#: (``interface/gemm.c``: ``SMP_THRESHOLD_MIN`` 65536 · ``GEMM_MULTITHREAD_THRESHOLD`` 4).
MATMUL_SERIAL_MAX = 65536 * 4
#: False: the helpers are the plain (possibly threaded) BLAS calls (the old code path).
ENABLED = True


def _flat(x: FloatArray) -> FloatArray:
    """``x`` as one flat array (a view when ``x`` is contiguous, else a copy)."""
    return x.reshape(-1)


def square_sum(x: FloatArray) -> float:
    """``‖x‖²``, the sum of squares of every entry of ``x``, on the calling thread.

    Equal bit for bit to ``np.vdot(x, x)`` up to :data:`DOT_SERIAL_MAX` entries; above,
    the in-order sum of ``np.vdot`` over pieces of :data:`DOT_PIECE` entries. NaN and
    inf propagate as in ``np.vdot``.
    """
    flat = _flat(x)
    n = flat.size
    if n <= DOT_SERIAL_MAX or not ENABLED:
        return float(np.vdot(flat, flat))
    total = 0.0
    for i in range(0, n, DOT_PIECE):
        piece = flat[i:i + DOT_PIECE]
        total += float(np.vdot(piece, piece))
    return total


def bound_square_sum(x: FloatArray) -> Callable[[], float]:
    """:func:`square_sum` of the array ``x``, read at each call (allocation-free when ``x``
    is C-contiguous; otherwise each call flattens a copy, as ``np.vdot`` does)."""
    if not x.flags.c_contiguous:
        return functools.partial(square_sum, x)
    flat = _flat(x)
    vdot = np.vdot
    if not ENABLED or flat.size <= DOT_SERIAL_MAX:
        return cast(Callable[[], float], functools.partial(vdot, flat, flat))
    pieces = tuple(flat[i:i + DOT_PIECE] for i in range(0, flat.size, DOT_PIECE))

    def total() -> float:
        s = 0.0
        for p in pieces:
            s += vdot(p, p)
        return s

    return total


def _row_blocks(b: int, per_row: int, limit: int) -> list[tuple[int, int]]:
    """``(start, stop)`` of the row blocks of a product of ``b`` rows that costs
    ``per_row`` a row: below ``limit`` where 4 rows fit, starts at multiples of 4 (BLAS
    works on groups of 4 rows), and no block of a single row (NumPy hands a 1-row
    product to another BLAS routine, which sums in another order)."""
    rows = max(4, (limit - 1) // max(per_row, 1) // 4 * 4)
    starts = list(range(0, b, rows))
    if len(starts) > 1 and b - starts[-1] == 1:
        if rows > 4:
            starts[-1] -= 4            # the last block takes 5 rows
        else:
            starts.pop()               # 4-row blocks: the last one takes 5
    return list(zip(starts, [*starts[1:], b], strict=True))


def bound_matvec(a: FloatArray, x: FloatArray, out: FloatArray) -> Callable[[], None]:
    """``np.dot(a, x, out=out)`` of a C-contiguous ``(b, k)`` matrix ``a``, ``(k,)``
    vector ``x`` and ``(b,)`` output, in blocks of rows that stay on the calling thread.

    Raises:
        DimensionError: If the shapes do not match or ``a``/``out`` are not C-contiguous.
    """
    if a.ndim != 2 or x.shape != (a.shape[1],) or out.shape != (a.shape[0],):
        raise DimensionError(f"bound_matvec needs a (b, k) matrix, a (k,) vector and a (b,) "
                             f"output; got {a.shape}, {x.shape}, {out.shape}")
    if not (a.flags.c_contiguous and out.flags.c_contiguous):
        raise DimensionError("bound_matvec needs a C-contiguous matrix and output")
    return _by_rows(a, x, out, a.shape[1], MATVEC_SERIAL_LIMIT)


def bound_matmul(a: FloatArray, w: FloatArray, out: FloatArray) -> Callable[[], None]:
    """``np.dot(a, w, out=out)`` of a C- or F-contiguous ``(b, k)`` matrix ``a`` (a
    transposed view is fine), a ``(k, n)`` matrix ``w`` and a C-contiguous ``(b, n)``
    output, in blocks of rows of :data:`MATMUL_SERIAL_MAX` multiply-adds at most.

    Single-threaded ``dgemm`` gives every block the same bits as the whole product on
    one thread; a threaded ``dgemm`` sums some entries in another order (seen: 275 of
    the 11,375 features of 64 Panda followers differ in the last bits), so where the
    old call ran threaded the result is the single-threaded one, not the old bits.

    Raises:
        DimensionError: If the shapes do not match, ``out`` is not C-contiguous or ``a``
            (when it is split) neither C- nor F-contiguous.
    """
    if (a.ndim != 2 or w.ndim != 2 or a.shape[1] != w.shape[0]
            or out.shape != (a.shape[0], w.shape[1])):
        raise DimensionError(f"bound_matmul needs (b, k) and (k, n) matrices and a (b, n) "
                             f"output; got {a.shape}, {w.shape}, {out.shape}")
    if not out.flags.c_contiguous:
        raise DimensionError("bound_matmul needs a C-contiguous output")
    return _by_rows(a, w, out, a.shape[1] * w.shape[1], MATMUL_SERIAL_MAX + 1)


def _by_rows(a: FloatArray, x: FloatArray, out: FloatArray, per_row: int, limit: int
             ) -> Callable[[], None]:
    """``np.dot(a, x, out=out)``, split by rows when it costs ``limit`` or more.

    Rows of a C-contiguous ``a`` are views. A transposed (F-contiguous) ``a`` such as
    the features' ``Z`` is copied block by block into its own transposed buffers at
    each call (NumPy would copy a strided row block into a temporary itself: an
    allocation per call); the product then reads them as it read ``a``."""
    dot, copyto = np.dot, np.copyto
    if not ENABLED or a.shape[0] * per_row < limit:
        return functools.partial(dot, a, x, out=out)
    spans = _row_blocks(a.shape[0], per_row, limit)
    if a.flags.c_contiguous:
        blocks = tuple((a[i:j], out[i:j]) for i, j in spans)

        def product() -> None:
            for block, part in blocks:
                dot(block, x, out=part)

        return product
    if not a.T.flags.c_contiguous:
        raise DimensionError("a product split by rows needs a C- or F-contiguous matrix")
    at = a.T
    staged = tuple((at[:, i:j], np.zeros((at.shape[0], j - i)), out[i:j]) for i, j in spans)

    def staged_product() -> None:
        for src, buf, part in staged:
            copyto(buf, src)
            dot(buf.T, x, out=part)

    return staged_product
