"""Tests of mrms.control.lyapunov: closed-form blocks against SciPy on the dense system."""

from __future__ import annotations

import numpy as np
import pytest

from mrms.control.lyapunov import (
    LyapunovBlocks,
    b1t_p_e,
    b2t_p_e,
    residual_set_radius,
    solve_lyapunov_blocks,
)
from mrms.errors import ConfigError, DimensionError
from mrms.reproduce.example1 import lyap_paper  # SciPy's Bartels-Stewart: the reference

# Named tolerances.
CLOSED_FORM_RTOL = 1e-12  # closed form vs scipy's Bartels-Stewart, relative to max |P|
RESIDUAL_TOL = 1e-10  # |P A + A^T P + Q|
EIG_RTOL = 1e-12  # analytic block eigenvalues vs numpy eigvalsh
PRODUCT_RTOL = 1e-12  # blockwise B^T P E vs the dense product

SIZES = [(n, m) for n in (1, 2, 3, 4) for m in (1, 2, 3)]


def _random_blocks(rng: np.random.Generator, n: int, m: int) -> LyapunovBlocks:
    kp = rng.uniform(0.2, 8.0, (n, m))
    kv = rng.uniform(0.2, 8.0, (n, m))
    q_p = rng.uniform(0.5, 5.0, (n, m))
    q_v = rng.uniform(0.5, 5.0, (n, m))
    q_pv = rng.uniform(-0.4, 0.4, (n, m)) * np.sqrt(q_p * q_v)
    return solve_lyapunov_blocks(kp, kv, q_p, q_v, q_pv=q_pv)


def _dense_b1(h: np.ndarray, m: int) -> np.ndarray:
    n = h.shape[0]
    return np.vstack([np.zeros((n * m, n * m)), -np.kron(h, np.eye(m))])


def _dense_b2(b: np.ndarray, m: int) -> np.ndarray:
    n = b.shape[0]
    return np.vstack([np.zeros((n * m, m)), np.kron(b[:, None], np.eye(m))])


@pytest.mark.parametrize(("n", "m"), SIZES)
def test_closed_form_matches_scipy_on_dense_system(n: int, m: int) -> None:
    rng = np.random.default_rng(100 * n + m)
    for _ in range(3):
        blocks = _random_blocks(rng, n, m)
        p_ref = lyap_paper(blocks.dense_A(), blocks.dense_Q())
        p = blocks.dense_P()
        assert np.max(np.abs(p - p_ref)) <= CLOSED_FORM_RTOL * np.max(np.abs(p_ref))
        # The default diagonal Q as well.
        diag = solve_lyapunov_blocks(blocks.kp, blocks.kv, 2.0, 3.0)
        p_ref = lyap_paper(diag.dense_A(), diag.dense_Q())
        assert np.max(np.abs(diag.dense_P() - p_ref)) <= CLOSED_FORM_RTOL * np.max(np.abs(p_ref))


@pytest.mark.parametrize(("n", "m"), SIZES)
def test_residual_blockwise_and_dense(n: int, m: int) -> None:
    blocks = _random_blocks(np.random.default_rng(7 * n + m), n, m)
    assert blocks.residual() < RESIDUAL_TOL
    assert blocks.residual("dense") < RESIDUAL_TOL
    # A wrong P has a large residual in both evaluations.
    wrong = LyapunovBlocks(
        p11=blocks.p11 * 1.01,
        p12=blocks.p12,
        p22=blocks.p22,
        kp=blocks.kp,
        kv=blocks.kv,
        q_p=blocks.q_p,
        q_v=blocks.q_v,
        q_pv=blocks.q_pv,
    )
    assert wrong.residual() > 1e-4
    assert wrong.residual("dense") == pytest.approx(wrong.residual(), rel=1e-12)


@pytest.mark.parametrize(("n", "m"), SIZES)
def test_lambda_extremes_match_eigvalsh(n: int, m: int) -> None:
    blocks = _random_blocks(np.random.default_rng(11 * n + m), n, m)
    ev = np.linalg.eigvalsh(blocks.dense_P())
    assert blocks.lambda_max() == pytest.approx(ev[-1], rel=EIG_RTOL)
    assert blocks.lambda_min() == pytest.approx(ev[0], rel=EIG_RTOL)
    lo, hi = blocks.block_eigenvalues()
    np.testing.assert_allclose(np.sort(np.concatenate([lo.ravel(), hi.ravel()])), ev, rtol=1e-11)
    assert blocks.lambda_min() > 0.0
    assert blocks.lambda_min_q() == pytest.approx(
        np.linalg.eigvalsh(blocks.dense_Q())[0], rel=EIG_RTOL
    )


@pytest.mark.parametrize(("n", "m"), SIZES)
def test_adaptive_law_products_match_dense(n: int, m: int) -> None:
    rng = np.random.default_rng(13 * n + m)
    blocks = _random_blocks(rng, n, m)
    h = rng.standard_normal((n, n)) + (n + 1.0) * np.eye(n)  # nonsingular
    assert abs(np.linalg.det(h)) > 1e-3
    b = rng.integers(0, 2, n).astype(float)
    b[0] = 1.0
    e = rng.standard_normal(2 * n * m)
    e_p = e[: n * m].reshape(n, m)  # follower-major
    e_v = e[n * m :].reshape(n, m)
    pe = blocks.dense_P() @ e
    s = blocks.weighted_error(e_p, e_v)
    np.testing.assert_allclose(s.ravel(), pe[n * m :], rtol=PRODUCT_RTOL, atol=1e-14)
    ref1 = _dense_b1(h, m).T @ pe
    np.testing.assert_allclose(b1t_p_e(s, h).ravel(), ref1, rtol=1e-11, atol=1e-12)
    ref2 = _dense_b2(b, m).T @ pe
    np.testing.assert_allclose(b2t_p_e(s, b), ref2, rtol=1e-11, atol=1e-12)


def test_out_arguments_are_used() -> None:
    rng = np.random.default_rng(0)
    blocks = _random_blocks(rng, 3, 2)
    e_p, e_v = rng.standard_normal((2, 3, 2))
    ref = blocks.p12 * e_p + blocks.p22 * e_v
    buf = np.empty((3, 2))
    assert blocks.weighted_error(e_p, e_v, out=buf) is buf
    np.testing.assert_allclose(buf, ref, rtol=1e-14)
    e_p2 = e_p.copy()
    blocks.weighted_error(e_p2, e_v, out=e_p2)  # in place over e_p
    np.testing.assert_allclose(e_p2, ref, rtol=1e-14)
    h = np.eye(3) * 2.0
    out1 = np.empty((3, 2))
    assert b1t_p_e(ref, h, out=out1) is out1
    np.testing.assert_allclose(out1, -2.0 * ref)
    out2 = np.empty(2)
    assert b2t_p_e(ref, np.ones(3), out=out2) is out2
    np.testing.assert_allclose(out2, ref.sum(axis=0))


def test_closed_form_special_case() -> None:
    # Q = q I: p12 = q/(2k), p22 = q(1+k)/(2kc), p11 = q(c^2+k+k^2)/(2kc).
    k, c, q = 2.0, 10.0, 5.0
    blocks = solve_lyapunov_blocks(k, kv=c, q_p=q, q_v=q)
    assert blocks.shape == (1, 1)
    assert blocks.p12[0, 0] == pytest.approx(q / (2 * k))
    assert blocks.p22[0, 0] == pytest.approx(q * (1 + k) / (2 * k * c))
    assert blocks.p11[0, 0] == pytest.approx(q * (c * c + k + k * k) / (2 * k * c))


def test_broadcasting_and_shape() -> None:
    blocks = solve_lyapunov_blocks(2.0, np.array([1.0, 2.0, 3.0]), shape=(4, 3))
    assert blocks.shape == (4, 3)
    assert blocks.n_followers == 4
    assert blocks.n_joints == 3
    np.testing.assert_array_equal(blocks.kv[2], [1.0, 2.0, 3.0])
    assert solve_lyapunov_blocks(1.0, [1.0, 2.0]).shape == (1, 2)
    assert not blocks.p11.flags.writeable


def test_residual_set_radius() -> None:
    blocks = solve_lyapunov_blocks(2.0, 10.0, q_p=2.0, q_v=4.0, shape=(3, 2))
    radius = residual_set_radius(blocks, 0.5)
    assert radius == pytest.approx(2.0 * blocks.lambda_max() * 0.5 / 2.0)
    assert residual_set_radius(blocks, 0.0) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": 0.0, "kv": 1.0},
            r"kp must be finite numbers > 0, "
            r"got kp\[0, 0\] = 0\.0 \(follower 1, joint index 0\)"),
        ({"kp": [[1.0, -2.0]], "kv": 1.0}, r"kp\[0, 1\] = -2\.0 \(follower 1, joint index 1\)"),
        ({"kp": 1.0, "kv": np.nan}, r"kv must be finite numbers > 0"),
        ({"kp": 1.0, "kv": 1.0, "q_p": np.inf}, r"q_p must be finite numbers > 0"),
        ({"kp": 1.0, "kv": 1.0, "q_v": -1.0}, r"q_v must be finite numbers > 0"),
        ({"kp": 1.0, "kv": 1.0, "q_pv": np.nan},
            r"q_pv must be finite numbers, "
            r"got q_pv\[0, 0\] = nan"),
        ({"kp": 1.0, "kv": 1.0, "q_pv": 2.0}, r"Q block .* must be positive definite"),
        ({"kp": "x", "kv": 1.0}, r"kp must be a number or an \(n, m\) array"),
    ],
)
def test_solve_config_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        solve_lyapunov_blocks(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"kp": np.ones((2, 2, 2)), "kv": 1.0},
            r"kp must be a number or an array of shape \(n, m\)",
        ),
        (
            {"kp": np.ones((2, 3)), "kv": np.ones((2, 2))},
            r"do not broadcast .*kp\(2, 3\), kv\(2, 2\)",
        ),
        ({"kp": np.ones((2, 3)), "kv": 1.0, "shape": (4, 3)}, r"do not broadcast .* \(4, 3\)"),
        ({"kp": 1.0, "kv": 1.0, "shape": (0, 3)}, r"shape must be \(n, m\) with n, m >= 1"),
        ({"kp": np.ones((0, 2)), "kv": 1.0}, r"n, m >= 1"),
    ],
)
def test_solve_dimension_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(DimensionError, match=match):
        solve_lyapunov_blocks(**kwargs)


def test_other_errors() -> None:
    blocks = solve_lyapunov_blocks(1.0, 1.0, shape=(2, 3))
    with pytest.raises(DimensionError, match=r"e_p must have shape \(n, m\) = \(2, 3\)"):
        blocks.weighted_error(np.zeros((3, 2)), np.zeros((2, 3)))
    with pytest.raises(DimensionError, match=r"out must be a float64 array of shape \(2, 3\)"):
        blocks.weighted_error(np.zeros((2, 3)), np.zeros((2, 3)), out=np.zeros(6))
    with pytest.raises(ConfigError, match=r"method must be one of \['blockwise', 'dense'\], "
                                          r"got 'sparse'"):
        blocks.residual("sparse")  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match=r"H shape \(n, n\)"):
        b1t_p_e(np.zeros((2, 3)), np.eye(3))
    with pytest.raises(DimensionError, match=r"b shape \(n,\)"):
        b2t_p_e(np.zeros((2, 3)), np.ones(3))
    with pytest.raises(ConfigError, match=r"chi0 must be a finite number >= 0"):
        residual_set_radius(blocks, -1.0)
    with pytest.raises(DimensionError, match=r"same shape \(n, m\)"):
        LyapunovBlocks(
            p11=np.ones((2, 2)),
            p12=np.ones((2, 2)),
            p22=np.ones((2, 3)),
            kp=np.ones((2, 2)),
            kv=np.ones((2, 2)),
            q_p=np.ones((2, 2)),
            q_v=np.ones((2, 2)),
            q_pv=np.zeros((2, 2)),
        )
