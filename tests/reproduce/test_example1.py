"""Example 1 (reproduce/example1.py): both readings of the paper's ``lyap`` and Figure 1."""

from __future__ import annotations

import numpy as np
import pytest

from mrms.errors import ConfigError, DimensionError
from mrms.reproduce.example1 import example1_gains, example1_grid, lyap_matlab, lyap_paper

RESIDUAL_TOL = 1e-10  # |P A + A^T P + Q| (as tests/control/test_lyapunov.py)


def test_lyap_conventions_differ_in_general() -> None:
    rng = np.random.default_rng(5)
    a = rng.standard_normal((4, 4))
    a -= (np.max(np.linalg.eigvals(a).real) + 1.0) * np.eye(4)  # Hurwitz, not symmetric
    q = np.diag([1.0, 2.0, 3.0, 4.0])
    x = lyap_matlab(a, q)
    p = lyap_paper(a, q)
    assert np.max(np.abs(a @ x + x @ a.T + q)) < RESIDUAL_TOL
    assert np.max(np.abs(p @ a + a.T @ p + q)) < RESIDUAL_TOL
    assert np.max(np.abs(x - p)) > 1e-2
    # Symmetric A: the two problems coincide.
    s = -(a @ a.T) - np.eye(4)
    np.testing.assert_allclose(lyap_matlab(s, q), lyap_paper(s, q), rtol=1e-12, atol=1e-14)
    # Companion 2x2 (Example 1): different X and P ...
    a2 = np.array([[0.0, 1.0], [-2.0, -0.7]])
    x2, p2 = lyap_matlab(a2, 5 * np.eye(2)), lyap_paper(a2, 5 * np.eye(2))
    assert np.max(np.abs(x2 - p2)) > 1.0
    # ... but with Q = q I the same spectrum (equal trace and determinant).
    np.testing.assert_allclose(np.linalg.eigvalsh(x2), np.linalg.eigvalsh(p2), rtol=1e-12)
    # Not so for Q != q I.
    q2 = np.diag([1.0, 3.0])
    ev_x = np.linalg.eigvalsh(lyap_matlab(a2, q2))
    ev_p = np.linalg.eigvalsh(lyap_paper(a2, q2))
    assert np.max(np.abs(ev_x - ev_p)) > 0.1


def test_example1_grid_matches_pointwise_scipy_and_figure1_trends() -> None:
    kp, kv = example1_gains()
    assert kp.shape == (100,) and kv.shape == (10,)
    assert kp[0] == pytest.approx(0.1) and kp[-1] == pytest.approx(10.0)
    assert kv[-1] == pytest.approx(1.0)
    exact = example1_grid(kp, kv, q=5.0, convention="exact")
    assert exact.shape == (100, 10)
    for i in (0, 17, 99):
        for j in (0, 4, 9):
            a = np.array([[0.0, 1.0], [-kp[i], -kv[j]]])
            ref = np.linalg.eigvalsh(lyap_paper(a, 5.0 * np.eye(2)))[-1]
            assert exact[i, j] == pytest.approx(ref, rel=1e-12)
    matlab = example1_grid(kp, kv, q=5.0, convention="matlab")
    np.testing.assert_allclose(matlab, exact, rtol=1e-10)  # Q = qI: same spectrum
    # Figure 1: lambda_max first decreases then increases with Kp (interior minimum) ...
    best = np.argmin(exact, axis=0)
    assert np.all((best > 0) & (best < kp.size - 1))
    # ... and decreases as Kv increases.
    assert np.all(np.diff(exact, axis=1) < 0)


def test_errors() -> None:
    with pytest.raises(DimensionError, match=r"A must be square"):
        lyap_paper(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(DimensionError, match=r"Q of the same shape"):
        lyap_matlab(np.eye(2), np.eye(3))
    with pytest.raises(ConfigError, match=r"convention must be one of \['exact', 'matlab'\], "
                                          r"got 'octave'"):
        example1_grid([1.0], [1.0], convention="octave")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"kp_values must be finite numbers > 0, got "
                                          r"kp_values\[0\] = 0\.0"):
        example1_grid([0.0, 1.0], [1.0])
    with pytest.raises(DimensionError, match=r"kv_values must be a non-empty 1-D array"):
        example1_grid([1.0], [])
    with pytest.raises(ConfigError, match=r"q must be a finite number > 0"):
        example1_grid([1.0], [1.0], q=-5.0)
