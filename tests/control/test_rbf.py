"""Tests of mrms.control.rbf: layouts, batched features against a naive formula, masks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mrms.control.rbf import RBFNetwork, RBFSpec
from mrms.errors import ConfigError, DimensionError

# Named tolerances.
FEATURE_RTOL = 1e-12  # expansion ||z||^2 - 2 z.c + ||c||^2 vs direct differences
CENTRE_TOL = 1e-14  # phi_k(c_k) = 1

SPECS = {
    "line": (RBFSpec(layout="line", n_nodes=9, width=0.7, input_scale=(1.0, 2.0, 0.5, 3.0)), 4, 2),
    "line-1node": (RBFSpec(layout="line", n_nodes=1), 3, 1),
    "grid": (RBFSpec(layout="grid", n_nodes=4, width=0.8, input_center=0.3), 3, 2),
    "per-joint-line": (
        RBFSpec(layout="per-joint", n_nodes=5, width=(0.5, 0.6, 0.7, 0.8, 0.9, 1.0)),
        6,
        3,
    ),
    "per-joint-grid": (
        RBFSpec(layout="per-joint", n_nodes=9, joint_layout="grid", input_scale=2.0),
        4,
        2,
    ),
}


def _net(key: str) -> RBFNetwork:
    spec, d, m = SPECS[key]
    return RBFNetwork.from_spec(spec, d, m)


def _naive_features(net: RBFNetwork, x: np.ndarray) -> np.ndarray:
    """Per-follower, per-node loop straight from the formula (Sec. 3A)."""
    out = np.empty((x.shape[0], net.n_features))
    for b in range(x.shape[0]):
        if net.layout == "per-joint":
            m = net.output_dim
            n_joint = net.n_features // m
            for k in range(m):
                xk = np.array([x[b, k], x[b, m + k]])
                wk = np.array([net.widths[k], net.widths[m + k]])
                for j in range(n_joint):
                    diff = (xk - net.centers[k, j]) / wk
                    out[b, k * n_joint + j] = np.exp(-np.sum(diff * diff))
        else:
            for j in range(net.n_features):
                diff = (x[b] - net.centers[j]) / net.widths
                out[b, j] = np.exp(-np.sum(diff * diff))
    return out


def _all_centres(net: RBFNetwork) -> np.ndarray:
    """Full input vectors placing every node of the network exactly at its centre."""
    if net.layout != "per-joint":
        return np.array(net.centers)
    m = net.output_dim
    n_joint = net.n_features // m
    x = np.tile(np.array(net.input_center), (n_joint, 1))
    for k in range(m):
        x[:, k] = net.centers[k, :, 0]
        x[:, m + k] = net.centers[k, :, 1]
    return x


@pytest.mark.parametrize("key", list(SPECS))
def test_batched_features_match_naive_loop(key: str) -> None:
    net = _net(key)
    rng = np.random.default_rng(1)
    x = rng.uniform(-2.0, 2.0, (7, net.input_dim)) * np.asarray(net.widths)
    phi = net.features(x)
    assert phi.shape == (7, net.n_features)
    np.testing.assert_allclose(phi, _naive_features(net, x), rtol=FEATURE_RTOL, atol=1e-300)
    # Batched evaluation equals evaluating follower by follower (BLAS may round the
    # batched product differently in the last bits).
    rows = np.vstack([net.features(x[b : b + 1]) for b in range(x.shape[0])])
    np.testing.assert_allclose(phi, rows, rtol=FEATURE_RTOL, atol=1e-300)


@pytest.mark.parametrize("key", list(SPECS))
def test_features_in_unit_interval_and_one_at_centres(key: str) -> None:
    net = _net(key)
    rng = np.random.default_rng(2)
    lo = np.asarray(net.input_center) - 1.5 * np.asarray(net.widths)
    hi = np.asarray(net.input_center) + 1.5 * np.asarray(net.widths)
    phi = net.features(rng.uniform(lo, hi, (50, net.input_dim)))
    assert np.all(phi > 0.0) and np.all(phi <= 1.0)
    xc = _all_centres(net)
    phi_c = net.features(xc)
    if net.layout == "per-joint":
        n_joint = net.n_features // net.output_dim
        for k in range(net.output_dim):
            diag = phi_c[np.arange(n_joint), k * n_joint + np.arange(n_joint)]
            np.testing.assert_allclose(diag, 1.0, atol=CENTRE_TOL)
    else:
        np.testing.assert_allclose(np.diag(phi_c), 1.0, atol=CENTRE_TOL)
    assert np.all(phi_c <= 1.0)


def test_features_radially_symmetric() -> None:
    # Isotropic widths: phi_k depends only on ||x - c_k||.
    net = RBFNetwork.from_spec(RBFSpec(layout="line", n_nodes=6, width=0.6), 5, 2)
    rng = np.random.default_rng(3)
    rot, _ = np.linalg.qr(rng.standard_normal((5, 5)))
    for k in range(net.n_features):
        c = np.asarray(net.centers[k])
        delta = rng.standard_normal((4, 5)) * 0.4
        x = np.vstack([c + delta, c - delta, c + delta @ rot.T])
        f = net.features(x)[:, k]
        np.testing.assert_allclose(f[:4], f[4:8], rtol=1e-13)
        np.testing.assert_allclose(f[:4], f[8:], rtol=1e-12)
        np.testing.assert_allclose(f[:4], np.exp(-np.sum(delta**2, axis=1) / 0.36), rtol=1e-12)


def test_line_layout_is_the_box_diagonal() -> None:
    spec = RBFSpec.from_box([-1.0, 0.0, 2.0], [1.0, 4.0, 3.0], layout="line", n_nodes=5)
    assert spec.input_center == (0.0, 2.0, 2.5)
    assert spec.input_scale == (1.0, 2.0, 0.5)
    net = RBFNetwork.from_spec(spec, 3, 1)
    t = np.linspace(0.0, 1.0, 5)[:, None]
    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 4.0, 3.0])
    np.testing.assert_allclose(net.centers, lo + t * (hi - lo), atol=1e-15)
    np.testing.assert_allclose(net.widths, [1.0, 2.0, 0.5])  # width 1 in half-box units
    assert net.mask is None
    # A single node sits at the box centre.
    one = RBFNetwork.from_spec(RBFSpec(n_nodes=1, input_center=(1.0, 2.0)), 2, 1)
    np.testing.assert_array_equal(one.centers, [[1.0, 2.0]])


def test_grid_node_count_and_order() -> None:
    net = RBFNetwork.from_spec(RBFSpec(layout="grid", n_nodes=3, input_scale=2.0), 4, 2)
    assert net.n_features == 3**4
    assert net.centers.shape == (81, 4)
    assert len({tuple(c) for c in net.centers}) == 81
    np.testing.assert_array_equal(net.centers[0], [-2.0, -2.0, -2.0, -2.0])
    np.testing.assert_array_equal(net.centers[1], [-2.0, -2.0, -2.0, 0.0])  # last dim fastest
    np.testing.assert_array_equal(net.centers[-1], [2.0, 2.0, 2.0, 2.0])


def test_grid_guard_against_exponential_growth() -> None:
    spec = RBFSpec(layout="grid", n_nodes=5)
    assert RBFNetwork.from_spec(spec, 5, 2).n_features == 3125  # <= 4096
    with pytest.raises(
        ConfigError, match=r"needs 5\*\*6 = 15625 nodes, more than rbf.max_nodes=4096"
    ):
        RBFNetwork.from_spec(spec, 6, 3)
    with pytest.raises(
        ConfigError, match=r"grows exponentially .*layout='line'.*layout='per-joint'"
    ):
        RBFNetwork.from_spec(spec, 6, 3)
    assert RBFNetwork.from_spec(RBFSpec(layout="grid", n_nodes=5, max_nodes=20000), 6, 3)


def test_per_joint_mask_and_locality() -> None:
    net = _net("per-joint-line")
    m, n_joint = 3, 5
    assert net.n_features == m * n_joint
    assert net.centers.shape == (m, n_joint, 2)
    assert net.mask is not None and net.mask.shape == (m, m * n_joint)
    expected = np.kron(np.eye(m, dtype=bool), np.ones((1, n_joint), dtype=bool))
    np.testing.assert_array_equal(net.mask, expected)
    assert not net.mask.flags.writeable

    rng = np.random.default_rng(4)
    theta = rng.standard_normal((4, m, m * n_joint)) * net.mask  # block diagonal
    x = rng.uniform(-1.0, 1.0, (4, 2 * m))
    y = net.output(theta, net.features(x))
    for k in range(m):
        x2 = rng.uniform(-1.0, 1.0, (4, 2 * m))
        x2[:, k] = x[:, k]
        x2[:, m + k] = x[:, m + k]
        y2 = net.output(theta, net.features(x2))
        np.testing.assert_array_equal(y2[:, k], y[:, k])  # depends only on (a_k, b_k)
        assert np.all(np.abs(y2 - y)[:, [j for j in range(m) if j != k]].max(axis=0) > 0)


def test_per_joint_grid_layout() -> None:
    net = _net("per-joint-grid")
    assert net.n_features == 2 * 9
    pts = {tuple(c) for c in net.centers[0]}
    assert pts == {(a, b) for a in (-2.0, 0.0, 2.0) for b in (-2.0, 0.0, 2.0)}


def test_output_matches_loop_and_out_is_reused() -> None:
    net = _net("line")
    rng = np.random.default_rng(5)
    x = rng.standard_normal((6, 4))
    theta = rng.standard_normal((6, 2, net.n_features))
    phi_buf = np.empty((6, net.n_features))
    phi = net.features(x, out=phi_buf)
    assert phi is phi_buf
    y_buf = np.empty((6, 2))
    y = net.output(theta, phi, out=y_buf)
    assert y is y_buf
    ref = np.array([theta[b] @ phi[b] for b in range(6)])
    np.testing.assert_allclose(y, ref, rtol=1e-14)
    # Reusing the buffers (cached workspace) gives the same numbers.
    x2 = rng.standard_normal((6, 4))
    np.testing.assert_allclose(net.features(x2, out=phi_buf), _naive_features(net, x2), rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.float64, (3, 6), elements=st.floats(-1e6, 1e6, allow_nan=False)),
    st.sampled_from(["line", "grid", "per-joint"]),
    st.floats(0.05, 5.0),
)
def test_features_never_outside_unit_interval(x: np.ndarray, layout: str, width: float) -> None:
    net = RBFNetwork.from_spec(RBFSpec(layout=layout, n_nodes=4, width=width), 6, 3)  # type: ignore[arg-type]
    phi = net.features(x)
    assert np.all(phi >= 0.0) and np.all(phi <= 1.0)
    assert np.all(np.isfinite(phi))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_nodes": 0}, r"rbf.n_nodes must be an integer >= 1, got 0"),
        ({"n_nodes": 2.5}, r"rbf.n_nodes must be an integer >= 1, got 2.5"),
        ({"n_nodes": True}, r"rbf.n_nodes must be an integer >= 1, got True"),
        ({"layout": "ring"},
         r"rbf.layout must be one of \['grid', 'line', 'per-joint'\], got 'ring'"),
        ({"joint_layout": "x"}, r"rbf.joint_layout must be one of \['grid', 'line'\], got 'x'"),
        ({"width": 0.0}, r"rbf.width must be a finite number > 0, got 0.0"),
        ({"width": (1.0, -1.0)},
         r"rbf.width must be finite numbers > 0, got rbf.width\[1\] = -1.0"),
        ({"input_scale": float("inf")}, r"rbf.input_scale must be a finite number > 0"),
        ({"input_center": float("nan")}, r"rbf.input_center must be a finite number"),
        ({"input_center": "0"},
         r"rbf.input_center must be a number or a flat list of numbers, got '0'"),
        ({"max_nodes": 0}, r"rbf.max_nodes must be an integer >= 1, got 0"),
        ({"n_nodes": 5000}, r"rbf.n_nodes=5000 exceeds rbf.max_nodes=4096"),
        (
            {"layout": "per-joint", "joint_layout": "grid", "n_nodes": 10},
            r"rbf.n_nodes must be a perfect square .* got 10; nearest: 9 or 16",
        ),
    ],
)
def test_spec_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        RBFSpec(**kwargs)


def test_spec_normalises_sequences() -> None:
    spec = RBFSpec(width=np.array([1, 2]), input_scale=[3, 4])
    assert spec.width == (1.0, 2.0) and spec.input_scale == (3.0, 4.0)
    assert hash(spec) == hash(RBFSpec(width=(1.0, 2.0), input_scale=(3.0, 4.0)))
    with pytest.raises(ConfigError, match=r"rbf.hi must be > rbf.lo in every dimension"):
        RBFSpec.from_box([0.0, 1.0], [1.0, 1.0])
    with pytest.raises(ConfigError, match=r"rbf.lo and rbf.hi must have the same length"):
        RBFSpec.from_box([0.0, 1.0], [1.0, 2.0, 3.0])


def test_network_dimension_errors() -> None:
    with pytest.raises(DimensionError, match=r"input_dim must be an integer >= 1, got 0"):
        RBFNetwork.from_spec(RBFSpec(), 0, 1)
    with pytest.raises(DimensionError, match=r"output_dim must be an integer >= 1"):
        RBFNetwork.from_spec(RBFSpec(), 2, -1)
    with pytest.raises(DimensionError, match=r"rbf.width has 2 entries but .* input_dim=3"):
        RBFNetwork.from_spec(RBFSpec(width=(1.0, 1.0)), 3, 1)
    with pytest.raises(DimensionError, match=r"needs input_dim == 2 \* output_dim .* input_dim=5"):
        RBFNetwork.from_spec(RBFSpec(layout="per-joint"), 5, 2)
    with pytest.raises(ConfigError, match=r"per-joint' with rbf.n_nodes=100 .* needs 5000 nodes"):
        RBFNetwork.from_spec(RBFSpec(layout="per-joint", n_nodes=100), 100, 50)
    net = _net("line")
    with pytest.raises(DimensionError, match=r"x must have shape \(B, input_dim=4\), got \(4,\)"):
        net.features(np.zeros(4))
    with pytest.raises(DimensionError, match=r"out must be a float64 array of shape \(2, 9\)"):
        net.features(np.zeros((2, 4)), out=np.zeros((2, 8)))
    phi = net.features(np.zeros((2, 4)))
    with pytest.raises(
        DimensionError, match=r"theta must have shape \(B=2, output_dim=2, n_features=9\)"
    ):
        net.output(np.zeros((2, 9)), phi)
    with pytest.raises(DimensionError, match=r"phi must have shape \(B, n_features=9\)"):
        net.output(np.zeros((2, 2, 9)), phi[:, :3])
    with pytest.raises(DimensionError, match=r"out must be a float64 array of shape \(2, 2\)"):
        net.output(np.zeros((2, 2, 9)), phi, out=np.zeros((2, 2), dtype=np.float32))
