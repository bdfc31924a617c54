"""mrms.control._serial: single-threaded dot products equal the BLAS calls they replace.

The helpers must give the same bits as ``np.vdot`` / ``np.dot`` wherever those ran on
one thread (every size up to the OpenBLAS limits: the simulator's decisions and
recorded norms must not move), and above the limits a deterministic value that does
not depend on the BLAS thread count (checked in subprocesses with
``OPENBLAS_NUM_THREADS`` 1 and 2).
"""

from __future__ import annotations

import functools
import json
import math
import os
import subprocess
import sys
import textwrap
import tracemalloc
from collections.abc import Callable

import numpy as np
import pytest

from mrms.control import _serial
from mrms.control._serial import (
    DOT_PIECE,
    DOT_SERIAL_MAX,
    MATMUL_SERIAL_MAX,
    MATVEC_SERIAL_LIMIT,
    bound_matmul,
    bound_matvec,
    bound_square_sum,
    square_sum,
)
from mrms.errors import DimensionError

#: sizes on both sides of the ddot limit, a multiple of the piece and a ragged tail
SIZES = (1, 7, 1225, DOT_SERIAL_MAX - 1, DOT_SERIAL_MAX, DOT_SERIAL_MAX + 1, 11_375,
         3 * DOT_PIECE, 79_625)


def _adversarial(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(n)
    x = rng.standard_normal(n)
    cases = {"random": x, "zeros": np.zeros(n), "scaled": x * 1e150,   # overflows to inf
             "tiny": x * 1e-160,                                       # subnormal squares
             "mixed": x * np.logspace(-100, 100, n)}
    for name, value in (("inf", np.inf), ("-inf", -np.inf), ("nan", np.nan)):
        y = x.copy()
        y[n // 2] = value
        cases[name] = y
    return cases


@pytest.mark.parametrize("n", [s for s in SIZES if s <= DOT_SERIAL_MAX])
def test_square_sum_is_vdot_bit_for_bit_up_to_the_limit(n: int) -> None:
    for name, x in _adversarial(n).items():
        want = np.vdot(x, x)
        got = square_sum(x)
        assert np.array_equal(np.float64(got), want, equal_nan=True), name
        assert np.array_equal(np.float64(bound_square_sum(x)()), want, equal_nan=True), name


@pytest.mark.parametrize("n", [s for s in SIZES if s > DOT_SERIAL_MAX])
def test_square_sum_above_the_limit_is_the_in_order_sum_of_pieces(n: int) -> None:
    for name, x in _adversarial(n).items():
        pieces = [x[i:i + DOT_PIECE] for i in range(0, n, DOT_PIECE)]
        assert all(p.size <= DOT_SERIAL_MAX for p in pieces)
        want = 0.0
        for p in pieces:
            want += float(np.vdot(p, p))
        got = square_sum(x)
        assert np.array_equal(np.float64(got), np.float64(want), equal_nan=True), name
        assert np.array_equal(np.float64(bound_square_sum(x)()), np.float64(got),
                              equal_nan=True), name
        if np.all(np.isfinite(x)) and np.isfinite(got):
            exact = math.fsum(v * v for v in x.tolist())    # an independent sum
            assert got == pytest.approx(exact, rel=1e-13, abs=1e-300), name
    # the callers' NaN/inf semantics: NaN fails every comparison, inf exceeds any bound
    x = np.ones(n)
    x[-1] = np.nan
    assert not square_sum(x) <= 1e300
    x[-1] = -np.inf
    assert square_sum(x) == np.inf


def test_square_sum_takes_any_shape_and_layout() -> None:
    x = np.random.default_rng(5).standard_normal((65, 7, 25))            # 11,375 entries
    assert square_sum(x) == square_sum(x.reshape(-1))
    strided = np.random.default_rng(6).standard_normal((30_000, 2))[:, 0]  # not contiguous
    assert square_sum(strided) == pytest.approx(square_sum(strided.copy()), rel=1e-14)
    assert bound_square_sum(strided)() == square_sum(strided)
    assert square_sum(strided[:9000]) == np.vdot(strided[:9000], strided[:9000])


def _temporaries(f: Callable[[], object], calls: int) -> int:
    """The largest temporary allocation [bytes] of ``calls`` calls of ``f`` (after one)."""
    f()
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        for _ in range(calls):
            f()
        current, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak - current


def test_bound_square_sum_reads_the_array_at_each_call_and_allocates_nothing() -> None:
    x = np.ones((64, 7, 25))
    f = bound_square_sum(x)
    assert f() == 11_200.0
    x[3, 2, 1] = 3.0
    assert f() == 11_208.0
    assert _temporaries(f, 100) < 1024   # Python floats only, no array (one would be 89.6 kB)


#: (rows, row length): below and above the dgemv limit, row counts not multiples of 4,
#: rows longer than a block's budget
MATVEC_SHAPES = ((9, 175), (52, 175), (53, 175), (64, 175), (65, 175), (455, 25),
                 (1001, 175), (3, 5000), (6, 3000), (0, 25))


@pytest.mark.parametrize("shape", MATVEC_SHAPES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_bound_matvec_equals_np_dot_bit_for_bit(shape: tuple[int, int]) -> None:
    b, k = shape
    rng = np.random.default_rng(b * 1000 + k)
    a = rng.standard_normal((b, k))
    if b > 2:
        a[1, k // 2] = np.nan
        a[2, 0] = np.inf
    for x in (np.ones(k), rng.standard_normal(k)):
        want = np.dot(a, x)
        out = np.full(b, -1.0)
        product = bound_matvec(a, x, out)
        # split exactly where dgemv may thread (else the one plain call)
        assert isinstance(product, functools.partial) == (a.size < MATVEC_SERIAL_LIMIT)
        product()
        assert np.array_equal(out, want, equal_nan=True)
        a[...] = rng.standard_normal((b, k))       # the bound arrays are read at each call
        bound_matvec(a, x, out)()
        assert np.array_equal(out, np.dot(a, x))


def test_bound_matvec_refuses_arrays_it_cannot_split() -> None:
    with pytest.raises(DimensionError, match=r"\(b, k\) matrix, a \(k,\) vector and a \(b,\) "
                                             r"output; got \(4, 3\), \(2,\), \(4,\)"):
        bound_matvec(np.zeros((4, 3)), np.zeros(2), np.zeros(4))
    with pytest.raises(DimensionError, match="C-contiguous matrix and output"):
        bound_matvec(np.zeros((3, 4)).T, np.zeros(3), np.zeros(4))


def test_disabled_helpers_are_the_plain_blas_calls(monkeypatch: pytest.MonkeyPatch) -> None:
    """The old code path the benchmark times: ``ENABLED = False`` at bind time."""
    x = np.ones(20_000)
    a, v, out = np.ones((100, 175)), np.ones(175), np.zeros(100)
    assert not isinstance(bound_square_sum(x), functools.partial)     # split: a closure
    monkeypatch.setattr(_serial, "ENABLED", False)
    f, g = bound_square_sum(x), bound_matvec(a, v, out)
    assert isinstance(f, functools.partial) and f.func is np.vdot
    assert isinstance(g, functools.partial) and g.func is np.dot and g.keywords == {"out": out}
    big = np.zeros((65, 175))
    h = bound_matmul(np.ones((65, 58)), np.ones((58, 175)), big)
    assert isinstance(h, functools.partial) and h.func is np.dot and h.keywords == {"out": big}
    assert square_sum(x) == np.vdot(x, x)
    assert f() == 20_000.0
    g()
    assert np.all(out == 175.0)


_THREADS_PROBE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from mrms.control._serial import bound_matmul, bound_matvec, square_sum
    rng = np.random.default_rng(11)
    out = {}
    for n in (11_375, 79_625):
        x = rng.standard_normal(n)
        out[f"square_sum {n}"] = float(square_sum(x)).hex()
    for b, k in ((65, 175), (455, 25), (1001, 175)):
        a, v = rng.standard_normal((b, k)), rng.standard_normal(k)
        split = np.zeros(b)
        bound_matvec(a, v, split)()
        out[f"matvec {b}x{k}"] = split.tobytes().hex()
        out[f"np.dot {b}x{k}"] = np.dot(a, v).tobytes().hex()
    # the fused RBF features of 64 / 128 Panda followers: (rows, 58) @ (58, 175), Z held
    # transposed as in mrms.control._features; every row count 1..139 once
    for b in (65, 129, *range(1, 140)):
        zt, w = rng.standard_normal((58, b)), rng.standard_normal((58, 175))
        split = np.zeros((b, 175))
        bound_matmul(zt.T, w, split)()
        out[f"matmul {b}"] = split.tobytes().hex()
        out[f"np.dot {b}"] = np.dot(zt.T, w).tobytes().hex()
    json.dump(out, sys.stdout)
""")


def _probe(threads: int) -> dict[str, str]:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": str(threads)}
    done = subprocess.run([sys.executable, "-c", _THREADS_PROBE], env=env, check=True,
                          capture_output=True, text=True, timeout=120)
    return json.loads(done.stdout)


def test_results_do_not_depend_on_the_blas_thread_count() -> None:
    """Above the limits the helpers' bits are the same with 1 and 2 BLAS threads, and
    the split products equal one ``np.dot`` call on one thread (a threaded ``dgemm``
    may differ in the last bits: only the single-threaded result is reproducible)."""
    one, two = _probe(1), _probe(2)
    for key in one:
        if not key.startswith("np.dot"):
            assert one[key] == two[key], key                      # the helpers' bits
        if key.startswith(("matvec", "matmul")):                 # == one call, 1 thread
            assert one[key] == one["np.dot" + key[6:]], key



def test_bound_matvec_equals_np_dot_at_every_row_count() -> None:
    """Every remainder of the row blocks (NumPy gives a 1-row product to ddot, which
    sums differently: the blocks must never leave one row alone)."""
    rng = np.random.default_rng(12)
    for k in (25, 175, 3000):
        for b in range(1, 140 if k < 1000 else 14):
            a, x, out = rng.standard_normal((b, k)), rng.standard_normal(k), np.zeros(b)
            bound_matvec(a, x, out)()
            assert np.array_equal(out, np.dot(a, x)), (b, k)


def test_bound_matmul_is_np_dot_below_the_limit_and_close_above() -> None:
    rng = np.random.default_rng(13)
    for b, k, n in ((9, 58, 175), (25, 58, 175), (65, 58, 175), (4097, 3, 25), (6, 700, 100)):
        zt, w = rng.standard_normal((k, b)), rng.standard_normal((k, n))
        out = np.full((b, n), np.nan)
        product = bound_matmul(zt.T, w, out)
        assert isinstance(product, functools.partial) == (b * k * n <= MATMUL_SERIAL_MAX)
        product()
        full = np.dot(zt.T, w)
        if b * k * n <= MATMUL_SERIAL_MAX:
            assert np.array_equal(out, full)
        else:   # a threaded dgemm rounds some entries differently (measured 2e-14)
            np.testing.assert_allclose(out, full, rtol=1e-12, atol=1e-12 * np.abs(full).max())
        zt[...] = 0.0                                  # the bound arrays are read at each call
        product()
        assert not out.any()


def test_bound_matmul_refuses_arrays_it_cannot_split() -> None:
    with pytest.raises(DimensionError, match=r"\(b, k\) and \(k, n\) matrices and a \(b, n\) "
                                             r"output; got \(4, 3\), \(2, 5\), \(4, 5\)"):
        bound_matmul(np.zeros((4, 3)), np.zeros((2, 5)), np.zeros((4, 5)))
    with pytest.raises(DimensionError, match="C-contiguous output"):
        bound_matmul(np.zeros((4, 3)), np.zeros((3, 5)), np.zeros((5, 4)).T)


def test_bound_matmul_of_a_transposed_matrix_allocates_nothing() -> None:
    """The features' Z is held transposed: NumPy would copy each strided row block into
    a temporary (11 kB a block of 24 rows); the staged blocks allocate nothing."""
    zt, w = np.random.default_rng(14).standard_normal((58, 65)), np.ones((58, 175))
    out = np.zeros((65, 175))
    product = bound_matmul(zt.T, w, out)
    assert not isinstance(product, functools.partial)            # split: 660k multiply-adds
    assert _temporaries(product, 10) < 1024
    with pytest.raises(DimensionError, match="C- or F-contiguous matrix"):
        bound_matmul(np.zeros((130, 116))[::2, ::2], w, out)
