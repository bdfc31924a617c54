"""Tests of mrms.control.adaptive: projection keeps the weight bound, the printed law does not."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mrms.control.adaptive import (
    clip_to_ball,
    learning_rate,
    paper_literal_projection,
    projected_update,
    weight_derivative,
)
from mrms.control.rbf import RBFNetwork, RBFSpec
from mrms.errors import ConfigError, DimensionError

# Named tolerances.
BALL_RTOL = 1e-12  # ||theta|| <= M (1 + BALL_RTOL) after clip_to_ball
TANGENT_TOL = 1e-12  # <theta, projected G> = 0 on the boundary (relative)


def _frob(theta: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("bpq,bpq->b", theta, theta))


def _integrate(
    law, *, clip: bool, steps: int = 4000, dt: float = 0.01, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Explicit Euler of theta' = law(theta, -r g phi^T) with random, outward-biased g.

    Returns the per-step norms (steps, B) and the radii (B,).
    """
    rng = np.random.default_rng(seed)
    net = RBFNetwork.from_spec(RBFSpec(layout="line", n_nodes=8, width=0.8), 4, 2)
    n = 3
    radius = np.array([1.0, 1.5, 2.0])
    theta = np.zeros((n, 2, net.n_features))
    grad = np.empty_like(theta)
    phi = np.empty((n, net.n_features))
    bias = rng.standard_normal((n, 2))  # persistent component drives theta outward
    norms = np.empty((steps, n))
    rate = learning_rate(20.0, "direct")
    for t in range(steps):
        x = rng.uniform(-1.0, 1.0, (n, 4))
        net.features(x, out=phi)
        g = -(bias + 0.5 * rng.standard_normal((n, 2)))
        weight_derivative(g, phi, rate, out=grad)
        law(theta, grad, radius, out=grad)
        theta += dt * grad
        if clip:
            clip_to_ball(theta, radius)
        norms[t] = _frob(theta)
    return norms, radius


def test_standard_projection_keeps_bound_along_run() -> None:
    norms, radius = _integrate(projected_update, clip=True)
    assert np.all(norms <= radius * (1.0 + BALL_RTOL))
    assert np.all(norms.max(axis=0) >= radius * (1.0 - 1e-9))  # the bound was active
    # Without the clip each explicit step overshoots at second order in dt (the update
    # is tangential), and the overshoots accumulate: the clip is needed in discrete time.
    norms_nc, _ = _integrate(projected_update, clip=False)
    assert np.all(norms_nc.max(axis=0) > radius)


def test_paper_literal_law_leaves_the_ball() -> None:
    norms, radius = _integrate(paper_literal_projection, clip=False)
    assert np.any(norms.max(axis=0) > 2.0 * radius)


def test_paper_literal_law_constructed_case() -> None:
    # On the boundary with an outward update, (43) gives c_f = 0: the step leaves the ball.
    radius = 1.0
    theta = np.zeros((1, 2, 3))
    theta[0, 0, 0] = radius
    grad = 0.3 * theta.copy()  # purely outward
    literal = paper_literal_projection(theta, grad, radius)
    np.testing.assert_array_equal(literal, grad)
    assert _frob(theta + 0.1 * literal)[0] > radius
    standard = projected_update(theta, grad, radius)
    np.testing.assert_allclose(standard, 0.0, atol=1e-15)
    assert _frob(theta + 0.1 * standard)[0] <= radius
    # An inward update on the boundary: the printed law switches on and pushes further in.
    inward = -grad
    np.testing.assert_allclose(
        paper_literal_projection(theta, inward, radius), 2.0 * inward, rtol=1e-15
    )
    np.testing.assert_array_equal(projected_update(theta, inward, radius), inward)


def test_paper_literal_matches_printed_formula() -> None:
    # (42): theta' = -r g phi^T - c (r/M^2) (h_hat^T g) theta, h_hat = theta phi,
    # c = 1 iff ||theta|| = M and h_hat^T g > 0.
    rng = np.random.default_rng(8)
    r, radius = 0.05, 2.0
    for _ in range(20):
        theta = rng.standard_normal((1, 2, 5))
        theta *= radius / _frob(theta)[0]
        phi = rng.uniform(0.0, 1.0, 5)
        g = rng.standard_normal(2)
        h_hat = theta[0] @ phi
        c = 1.0 if h_hat @ g > 0 else 0.0
        printed = -r * np.outer(g, phi) - c * r * (h_hat @ g) / radius**2 * theta[0]
        grad = weight_derivative(g[None], phi[None], r)
        np.testing.assert_allclose(
            paper_literal_projection(theta, grad, radius)[0], printed, rtol=1e-12, atol=1e-15
        )


@settings(max_examples=100, deadline=None)
@given(
    arrays(np.float64, (4, 3, 5), elements=st.floats(-10, 10, allow_nan=False)),
    arrays(np.float64, (4, 3, 5), elements=st.floats(-10, 10, allow_nan=False)),
    st.floats(0.1, 10.0),
)
def test_projection_never_increases_norm_on_boundary(
    theta: np.ndarray, grad: np.ndarray, radius: float
) -> None:
    norms = _frob(theta)
    if np.any(norms < 1e-6):
        theta = theta + 1.0
        norms = _frob(theta)
    theta = theta * (radius / norms)[:, None, None]  # on the sphere
    out = projected_update(theta, grad, radius)
    ddt = 2.0 * np.einsum("bpq,bpq->b", theta, out)  # d/dt ||theta||^2
    scale = radius * (_frob(grad) + 1.0)
    assert np.all(ddt <= TANGENT_TOL * scale)
    # Inward or tangential updates pass unchanged; outward ones become tangential.
    outward = np.einsum("bpq,bpq->b", theta, grad) > 0
    np.testing.assert_array_equal(out[~outward], grad[~outward])
    assert np.all(np.abs(ddt[outward]) <= TANGENT_TOL * scale[outward])


def test_projection_inside_ball_is_identity_and_out_in_place() -> None:
    rng = np.random.default_rng(9)
    theta = rng.standard_normal((5, 2, 4))
    grad = rng.standard_normal((5, 2, 4))
    big = 10.0 * _frob(theta).max()
    np.testing.assert_array_equal(projected_update(theta, grad, big), grad)
    # Per-follower radii: only follower 2 sits on its boundary.
    radius = np.full(5, big)
    radius[2] = _frob(theta)[2]
    grad[2] = theta[2]  # outward
    buf = grad.copy()
    res = projected_update(theta, buf, radius, out=buf)
    assert res is buf
    np.testing.assert_allclose(buf[2], 0.0, atol=1e-15)
    np.testing.assert_array_equal(np.delete(buf, 2, axis=0), np.delete(grad, 2, axis=0))
    out = np.empty_like(grad)
    assert projected_update(theta, grad, radius, out=out) is out


def test_projection_keeps_per_joint_block_structure() -> None:
    net = RBFNetwork.from_spec(RBFSpec(layout="per-joint", n_nodes=4), 6, 3)
    assert net.mask is not None
    rng = np.random.default_rng(10)
    theta = rng.standard_normal((2, 3, net.n_features)) * net.mask
    theta *= (1.0 / _frob(theta))[:, None, None]
    phi = net.features(rng.uniform(-1, 1, (2, 6)))
    g = rng.standard_normal((2, 3))
    grad = weight_derivative(g, phi, 0.5, mask=net.mask)
    np.testing.assert_array_equal(grad[:, ~net.mask], 0.0)
    np.testing.assert_allclose(grad, -0.5 * g[:, :, None] * phi[:, None, :] * net.mask)
    active = np.zeros(2, dtype=int)
    for sign in (1.0, -1.0):
        out = projected_update(theta, sign * grad, 1.0)  # theta is on the boundary
        np.testing.assert_array_equal(out[:, ~net.mask], 0.0)
        active += np.any(out != sign * grad, axis=(1, 2))
    np.testing.assert_array_equal(active, 1)  # per follower, one sign is outward: projected


def test_joint_projection_through_reshape_view() -> None:
    # The paper projects the block-diagonal Xi jointly: reshape (n, m, q) -> (1, n*m, q).
    rng = np.random.default_rng(11)
    theta = rng.standard_normal((3, 2, 4))
    grad = theta.copy()  # outward for the whole stack
    radius = float(np.linalg.norm(theta))
    joint = projected_update(theta.reshape(1, 6, 4), grad.reshape(1, 6, 4), radius)
    np.testing.assert_allclose(joint, 0.0, atol=1e-14)
    per_follower = projected_update(theta, grad, radius)  # each block is inside
    np.testing.assert_array_equal(per_follower, grad)


def test_clip_to_ball() -> None:
    rng = np.random.default_rng(12)
    theta = rng.standard_normal((4, 2, 3))
    norms = _frob(theta)
    radius = np.array([norms[0] * 2.0, norms[1] * 0.5, norms[2], norms[3] * 0.1])
    before = theta.copy()
    assert clip_to_ball(theta, radius) is theta
    after = _frob(theta)
    np.testing.assert_array_equal(theta[0], before[0])
    np.testing.assert_allclose(theta[2], before[2], rtol=1e-15)  # on the sphere already
    np.testing.assert_allclose(after[[1, 3]], radius[[1, 3]], rtol=1e-15)
    np.testing.assert_allclose(theta[1] / before[1], 0.5, rtol=1e-15)  # same direction


def test_learning_rate_conventions() -> None:
    assert learning_rate(20.0, "inverse") == pytest.approx(0.05)
    assert learning_rate(20, "direct") == 20.0
    assert isinstance(learning_rate(np.float64(4.0), "inverse"), float)


@pytest.mark.parametrize("gamma", [0.0, -1.0, float("nan"), float("inf"), True, "20"])
def test_learning_rate_rejects_bad_gamma(gamma: object) -> None:
    with pytest.raises(
        ConfigError, match=r"gamma \(the adaptation gain Γ\) must be a finite number > 0"
    ):
        learning_rate(gamma, "inverse")  # type: ignore[arg-type]


def test_learning_rate_rejects_unknown_convention() -> None:
    with pytest.raises(
        ConfigError, match=r"convention must be one of \['direct', 'inverse'\], got 'paper'"
    ):
        learning_rate(20.0, "paper")  # type: ignore[arg-type]


def test_error_paths() -> None:
    theta = np.zeros((2, 3, 4))
    with pytest.raises(DimensionError, match=r"theta must have shape \(B, p, q\), got \(3, 4\)"):
        projected_update(np.zeros((3, 4)), np.zeros((3, 4)), 1.0)
    with pytest.raises(DimensionError, match=r"grad must have the shape of theta \(2, 3, 4\)"):
        paper_literal_projection(theta, np.zeros((2, 3, 5)), 1.0)
    with pytest.raises(DimensionError, match=r"radius must be a number or have shape \(B=2,\)"):
        projected_update(theta, theta, np.ones(3))
    with pytest.raises(ConfigError, match=r"radius must be a finite number > 0, got 0\.0"):
        projected_update(theta, theta, 0.0)
    with pytest.raises(ConfigError, match=r"radius must be finite numbers > 0, "
                                          r"got radius\[1\] = nan"):
        clip_to_ball(theta, np.array([1.0, np.nan]))
    with pytest.raises(DimensionError, match=r"out must not share memory with theta"):
        projected_update(theta, theta.copy(), 1.0, out=theta)
    with pytest.raises(DimensionError, match=r"out must be a float64 array of shape \(2, 3, 4\)"):
        projected_update(theta, theta, 1.0, out=np.zeros((2, 3)))
    with pytest.raises(TypeError, match=r"writeable float64 numpy array"):
        clip_to_ball([[[1.0]]], 1.0)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match=r"theta must have shape \(B, p, q\)"):
        clip_to_ball(np.zeros((2, 2)), 1.0)
    with pytest.raises(DimensionError, match=r"pe must have shape \(B, p\) and phi \(B, q\)"):
        weight_derivative(np.zeros((2, 3)), np.zeros((3, 4)), 1.0)
    with pytest.raises(DimensionError, match=r"mask must have shape \(3, 4\)"):
        weight_derivative(np.zeros((2, 3)), np.zeros((2, 4)), 1.0, mask=np.ones((4, 3), bool))
    with pytest.raises(DimensionError, match=r"out must be a float64 array of shape \(2, 3, 4\)"):
        weight_derivative(np.zeros((2, 3)), np.zeros((2, 4)), 1.0, out=np.zeros((2, 3, 5)))


@pytest.mark.parametrize("shape", [(7,), (8, 7, 175), (10_001,)])
def test_squared_norm_is_the_sum_of_squares_of_every_entry(shape: tuple[int, ...]) -> None:
    from mrms.control.adaptive import squared_norm

    x = np.random.default_rng(3).standard_normal(shape)
    want = float(np.sum(x.astype(np.longdouble) ** 2))        # extended precision reference
    assert squared_norm(x) == pytest.approx(want, rel=1e-13)
    assert squared_norm(np.zeros(shape)) == 0.0
    view = np.zeros(2 * x.size)[x.size:].reshape(shape)           # a view of a bigger buffer
    view[...] = x
    assert squared_norm(view) == squared_norm(x)
