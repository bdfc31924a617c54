r"""Gaussian radial-basis-function networks, batched over followers.

The paper (Sec. 3A) writes one hidden unit as

.. math:: \phi_k(x) = g(\lVert x - c_k \rVert^2 / \sigma_k^2), \qquad g(\alpha) = e^{-\alpha},

and the network output as :math:`y = W \phi(x)` (eqs. (23), (25), (32)). The paper does
not give the centres, widths or number of nodes; :class:`RBFSpec` chooses them.

Input box and widths
    Centres are laid out in the box ``[input_center - input_scale, input_center +
    input_scale]`` (per dimension; use :meth:`RBFSpec.from_box` to give ``lo``/``hi``
    instead). ``width`` is measured in units of that half-width, so the raw per-dimension
    width is ``sigma_d = width_d * input_scale_d`` and

    .. math:: \phi_k(x) = \exp\Big(-\sum_d (x_d - c_{kd})^2 / \sigma_d^2\Big).

    With a scalar ``input_scale`` and ``width`` this is exactly the paper's isotropic
    Gaussian with :math:`\sigma = \text{width} \cdot \text{input\_scale}`; per-dimension
    values give the diagonal-metric generalisation (useful when position and velocity
    errors have different magnitudes).

Layouts
    ``"line"``
        ``n_nodes`` centres on the diagonal of the box, :math:`c_k = lo + t_k (hi - lo)`,
        :math:`t_k = \mathrm{linspace}(0, 1, N)` (the classical layout of Liu Jinkun's RBF
        control books, e.g. ``c = [-1, -0.5, 0, 0.5, 1]`` in every input dimension). The
        node count does not depend on the input dimension.
    ``"grid"``
        The full tensor grid with ``n_nodes`` points per input dimension: ``n_nodes **
        input_dim`` features, so only for small inputs (guarded by ``max_nodes``).
    ``"per-joint"``
        For ``x = [a (m), b (m)]`` (``input_dim = 2 * output_dim = 2m``; for the paper's
        follower input ``a = e_i^p``, ``b = e_i^v``) joint ``k`` has its own network that
        sees only ``(a_k, b_k)``: ``n_nodes`` centres on the diagonal of the 2-D box
        (``joint_layout="line"``) or on a ``sqrt(n_nodes) x sqrt(n_nodes)`` grid
        (``joint_layout="grid"``; ``n_nodes`` must be a perfect square). Features are
        concatenated joint-major (joint ``k`` owns columns ``k*N .. (k+1)*N - 1``), so the
        weight matrix is block diagonal; :attr:`RBFNetwork.mask` marks the blocks and the
        adaptive law multiplies its update by it.

With ``n_nodes == 1`` the single centre is the box centre.

Evaluation
    For the dense layouts :meth:`RBFNetwork.features` uses the expansion
    ``||z||^2 - 2 z.c + ||c||^2`` in normalised, box-centred coordinates
    ``z = (x - input_center) / sigma`` (one BLAS matrix product), clamped at 0, instead
    of the direct ``(B, N, d)`` broadcast. A quick benchmark (B = 4..9 followers,
    N = 5..200 nodes, d = 4..128) gave the expansion 7-20 us against 4-230 us for the
    direct broadcast, which is only faster (by ~2 us) for N = 5. Because the
    coordinates are centred on the box and scaled by the widths, ``||c||^2 <= d /
    width^2``; the rounding error of the expansion is about ``eps * (||z||^2 + ||c||^2)``
    in the exponent, so the relative error of a feature is of order ``eps * d /
    width^2``: measured against the direct broadcast, 2e-15 for d = 4, width = 1;
    3e-13 for d = 128, width = 1; 1e-10 for the extreme d = 128, width = 0.05. The
    clamp guarantees ``0 <= phi <= 1``. The per-joint layout has only 2-D networks and
    uses the exact direct differences.

The networks are batched over followers: ``x`` is ``(B, input_dim)``, features are
``(B, n_features)``, weights ``(B, output_dim, n_features)``. Evaluation writes into
``out=`` arrays and reuses a per-batch-size workspace, so once warmed up the hot path
creates no new arrays, only views (an instance is therefore not safe for concurrent
calls from several threads).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError, DimensionError

__all__ = ["RBFNetwork", "RBFSpec"]

Layout = Literal["line", "grid", "per-joint"]
JointLayout = Literal["line", "grid"]

_LAYOUTS: tuple[str, ...] = ("grid", "line", "per-joint")
_JOINT_LAYOUTS: tuple[str, ...] = ("grid", "line")


def _values(name: str, value: object, positive: bool) -> float | tuple[float, ...]:
    """A finite number (> 0 if ``positive``) or a flat non-empty list of them."""
    arr = _v.reals(value, _v.key("rbf", name), 0.0 if positive else None, low_open=positive,
                   ndim=1)
    return float(arr) if arr.ndim == 0 else tuple(float(v) for v in arr)


def _per_dim(name: str, value: float | tuple[float, ...], dim: int) -> NDArray[np.float64]:
    if isinstance(value, tuple):
        if len(value) != dim:
            raise DimensionError(
                f"{name} has {len(value)} entries but the network input has input_dim={dim}; "
                "give one value per input dimension or a single number"
            )
        return np.array(value, dtype=float)
    return np.full(dim, float(value))


def _batch_rows(name: str, value: ArrayLike, width_name: str, width: int) -> NDArray[np.float64]:
    """``value`` as a ``(B, width)`` float array, else a DimensionError naming both."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise DimensionError(f"{name} must have shape (B, {width_name}={width}), got {arr.shape}")
    return arr


def _unit_points(n: int) -> NDArray[np.float64]:
    """``n`` points in [-1, 1] (``linspace``), or the centre 0 when ``n == 1``."""
    if n == 1:
        return np.zeros(1)
    return np.linspace(-1.0, 1.0, n)


@dataclass(frozen=True)
class RBFSpec:
    """Layout, size and widths of a Gaussian RBF network (paper Sec. 3A; not given there).

    Attributes:
        layout: ``"line"``, ``"grid"`` or ``"per-joint"`` (see the module docstring).
        n_nodes: ``"line"``: total number of centres; ``"grid"``: centres per input
            dimension (``n_nodes ** input_dim`` in total); ``"per-joint"``: centres per
            joint network (``output_dim * n_nodes`` features in total).
        width: Gaussian width sigma in units of the input half-width ``input_scale``;
            a number or one value per input dimension.
        input_scale: Half-width of the input box in input units; a number or one value
            per input dimension. Centres lie in ``[input_center - input_scale,
            input_center + input_scale]``. None (the default): chosen by the network's
            user from the range of its input (:class:`~mrms.control.neuro.NeuroSyncController`
            takes the leader trajectory's range or the initial error box,
            ``docs/tuning.md``); :meth:`RBFNetwork.from_spec` alone reads None as 1.
        input_center: Centre of the input box; a number or one value per dimension.
            None (the default): as ``input_scale``; :meth:`RBFNetwork.from_spec` alone
            reads None as 0.
        joint_layout: Layout of each 2-D joint network of the ``"per-joint"`` layout:
            ``"line"`` (diagonal of the ``(a_k, b_k)`` box) or ``"grid"`` (``n_nodes``
            must be a perfect square). Ignored by the other layouts.
        max_nodes: Upper bound on the total number of features, a guard against the
            exponential growth of ``"grid"``.

    Raises:
        ConfigError: On any invalid value; the message names the key (``rbf.<field>``).
    """

    layout: Layout = "line"
    n_nodes: int = 7
    width: float | tuple[float, ...] = 1.0
    input_scale: float | tuple[float, ...] | None = None
    input_center: float | tuple[float, ...] | None = None
    joint_layout: JointLayout = "line"
    max_nodes: int = 4096

    def __post_init__(self) -> None:
        _v.choice(self.layout, _v.key("rbf", "layout"), _LAYOUTS)
        _v.choice(self.joint_layout, _v.key("rbf", "joint_layout"), _JOINT_LAYOUTS)
        n_nodes = _v.integer(self.n_nodes, _v.key("rbf", "n_nodes"), 1)
        max_nodes = _v.integer(self.max_nodes, _v.key("rbf", "max_nodes"), 1)
        object.__setattr__(self, "n_nodes", n_nodes)
        object.__setattr__(self, "max_nodes", max_nodes)
        object.__setattr__(self, "width", _values("width", self.width, positive=True))
        if self.input_scale is not None:
            object.__setattr__(self, "input_scale",
                               _values("input_scale", self.input_scale, positive=True))
        if self.input_center is not None:
            object.__setattr__(self, "input_center",
                               _values("input_center", self.input_center, positive=False))
        if n_nodes > max_nodes:
            raise ConfigError(
                f"{_v.key('rbf', 'n_nodes')}={n_nodes} exceeds "
                f"{_v.key('rbf', 'max_nodes')}={max_nodes}; lower n_nodes or raise max_nodes"
            )
        if self.layout == "per-joint" and self.joint_layout == "grid":
            k = math.isqrt(n_nodes)
            if k * k != n_nodes:
                raise ConfigError(
                    f"{_v.key('rbf', 'n_nodes')} must be a perfect square (k*k nodes on a "
                    f"k x k grid) with layout='per-joint' and joint_layout='grid', got "
                    f"{n_nodes}; nearest: {k * k} or {(k + 1) ** 2}"
                )

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, key: str = "rbf") -> RBFSpec:
        """The spec from a table of its fields (lists for per-dimension values).

        Raises:
            ConfigError: An unknown key (with the closest valid one) or a bad value,
                named ``key.field``.
        """
        return _v.from_table(cls, d, key)

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain data (tuples as lists; unset boxes left out)."""
        return _v.to_table(self, lambda _name, v: list(v) if isinstance(v, tuple) else v)

    def with_box(self, scale: Sequence[float], center: Sequence[float]) -> RBFSpec:
        """This spec with the box fields that are None set to ``scale`` / ``center``."""
        return replace(
            self,
            input_scale=self.input_scale if self.input_scale is not None
            else tuple(float(x) for x in scale),
            input_center=self.input_center if self.input_center is not None
            else tuple(float(x) for x in center),
        )

    @classmethod
    def from_box(
        cls,
        lo: float | Sequence[float],
        hi: float | Sequence[float],
        *,
        layout: Layout = "line",
        n_nodes: int = 7,
        width: float | Sequence[float] = 1.0,
        joint_layout: JointLayout = "line",
        max_nodes: int = 4096,
    ) -> RBFSpec:
        """Build a spec from the input box ``[lo, hi]`` instead of centre and half-width.

        Args:
            lo: Lower corner of the box (number or one value per input dimension).
            hi: Upper corner of the box, ``hi > lo`` everywhere.
            layout: See :class:`RBFSpec`.
            n_nodes: See :class:`RBFSpec`.
            width: See :class:`RBFSpec` (in units of the half-width ``(hi - lo) / 2``).
            joint_layout: See :class:`RBFSpec`.
            max_nodes: See :class:`RBFSpec`.

        Returns:
            The spec with ``input_center = (lo + hi) / 2`` and ``input_scale = (hi - lo) / 2``.

        Raises:
            ConfigError: If ``lo``/``hi`` are not finite, have different lengths, or
                ``hi <= lo`` somewhere.
        """
        lo_v = _values("lo", lo, positive=False)
        hi_v = _values("hi", hi, positive=False)
        lo_a = np.atleast_1d(np.asarray(lo_v, dtype=float))
        hi_a = np.atleast_1d(np.asarray(hi_v, dtype=float))
        if lo_a.size != hi_a.size and 1 not in (lo_a.size, hi_a.size):
            raise ConfigError(
                f"rbf.lo and rbf.hi must have the same length, got {lo_a.size} and {hi_a.size}"
            )
        if np.any(hi_a <= lo_a):
            raise ConfigError(
                f"rbf.hi must be > rbf.lo in every dimension, got lo={lo_v}, hi={hi_v}"
            )
        center = (lo_a + hi_a) / 2.0
        scale = (hi_a - lo_a) / 2.0
        scalar = not isinstance(lo_v, tuple) and not isinstance(hi_v, tuple)
        return cls(
            layout=layout,
            n_nodes=n_nodes,
            width=_values("width", width, positive=True),
            input_scale=float(scale[0]) if scalar else tuple(scale.tolist()),
            input_center=float(center[0]) if scalar else tuple(center.tolist()),
            joint_layout=joint_layout,
            max_nodes=max_nodes,
        )


class RBFNetwork:
    r"""A batch of Gaussian RBF networks sharing centres and widths (eqs. (23), (25), (32)).

    Build it with :meth:`from_spec`. Every follower ``b`` has its own weights
    ``theta[b]`` (``(output_dim, n_features)``) but the same hidden layer.

    Attributes:
        layout: The layout it was built with.
        input_dim: Length of one input vector.
        output_dim: Length of one output vector.
        n_features: Number of hidden units (``output_dim * n_nodes`` for per-joint).
        centers: Dense layouts: ``(n_features, input_dim)`` centres in input units.
            Per-joint: ``(output_dim, n_nodes, 2)``, the centres of joint ``k``'s
            network in its ``(a_k, b_k)`` input plane.
        widths: ``(input_dim,)`` raw Gaussian widths ``sigma_d`` in input units.
        input_center: ``(input_dim,)`` centre of the input box.
        mask: Per-joint: boolean ``(output_dim, n_features)``, True on the diagonal
            blocks where the weight matrix may be non-zero. ``None`` for the dense
            layouts (all weights free).
    """

    layout: Layout
    input_dim: int
    output_dim: int
    n_features: int
    centers: NDArray[np.float64]
    widths: NDArray[np.float64]
    input_center: NDArray[np.float64]
    mask: NDArray[np.bool_] | None

    def __init__(
        self,
        *,
        layout: Layout,
        centers: NDArray[np.float64],
        widths: NDArray[np.float64],
        input_center: NDArray[np.float64],
        output_dim: int,
    ) -> None:
        """Store a network; use :meth:`from_spec` rather than calling this directly.

        Args:
            layout: ``"line"``, ``"grid"`` or ``"per-joint"``.
            centers: See the class attributes.
            widths: ``(input_dim,)`` raw widths, all > 0.
            input_center: ``(input_dim,)`` centre of the input box.
            output_dim: Number of outputs.
        """
        self.layout = layout
        self.widths = np.array(widths, dtype=float)
        self.input_center = np.array(input_center, dtype=float)
        self.input_dim = int(self.widths.shape[0])
        self.output_dim = int(output_dim)
        self.centers = np.array(centers, dtype=float)
        inv_w = 1.0 / self.widths
        self._inv_w = inv_w
        if layout == "per-joint":
            m = self.output_dim
            n_joint = int(self.centers.shape[1])
            self._n_joint = n_joint
            self.n_features = m * n_joint
            # Normalised centres of joint k's network: (m, N) for the a- and b-axis.
            self._zc_a = (self.centers[:, :, 0] - self.input_center[:m, None]) * inv_w[:m, None]
            self._zc_b = (self.centers[:, :, 1] - self.input_center[m:, None]) * inv_w[m:, None]
            mask = np.zeros((m, self.n_features), dtype=bool)
            for k in range(m):
                mask[k, k * n_joint : (k + 1) * n_joint] = True
            self.mask = mask
        else:
            self._n_joint = 0
            self.n_features = int(self.centers.shape[0])
            zc = (self.centers - self.input_center) * inv_w  # (N, d)
            self._zc_t = np.ascontiguousarray(zc.T)  # (d, N)
            self._zc_sq = np.einsum("nd,nd->n", zc, zc)  # (N,)
            self.mask = None
        for arr in (self.centers, self.widths, self.input_center, self.mask):
            if arr is not None:
                arr.setflags(write=False)
        self._ws: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    @classmethod
    def from_spec(cls, spec: RBFSpec, input_dim: int, output_dim: int) -> RBFNetwork:
        """Lay out the centres described by ``spec`` for the given input and output sizes.

        Args:
            spec: Layout, node count, widths and input box.
            input_dim: Length of one input vector (``2m`` for the paper's networks).
            output_dim: Length of one output vector (``m``).

        Returns:
            The network.

        Raises:
            DimensionError: If the sizes are not integers >= 1, a per-dimension spec
                value has the wrong length, or ``layout="per-joint"`` and
                ``input_dim != 2 * output_dim``.
            ConfigError: If the layout needs more than ``spec.max_nodes`` features.
        """
        for name, value in (("input_dim", input_dim), ("output_dim", output_dim)):
            _v.integer(value, name, 1, error=DimensionError)
        d, m, n = int(input_dim), int(output_dim), spec.n_nodes
        scale = _per_dim("rbf.input_scale", 1.0 if spec.input_scale is None
                         else spec.input_scale, d)
        center = _per_dim("rbf.input_center", 0.0 if spec.input_center is None
                          else spec.input_center, d)
        widths = _per_dim("rbf.width", spec.width, d) * scale
        if spec.layout == "line":
            unit = np.outer(_unit_points(n), np.ones(d))  # (N, d)
        elif spec.layout == "grid":
            total = n**d
            if total > spec.max_nodes:
                raise ConfigError(
                    f"rbf.layout='grid' with rbf.n_nodes={n} per dimension over input_dim={d} "
                    f"needs {n}**{d} = {total} nodes, more than rbf.max_nodes={spec.max_nodes}. "
                    "A full grid grows exponentially with the input dimension: use "
                    "layout='line' (n_nodes centres in total) or layout='per-joint' (one small "
                    "network per joint), or raise rbf.max_nodes"
                )
            axes = np.meshgrid(*([_unit_points(n)] * d), indexing="ij")
            unit = np.stack([a.ravel() for a in axes], axis=1)  # (N**d, d), last dim fastest
        else:
            if d != 2 * m:
                raise DimensionError(
                    "rbf.layout='per-joint' needs input_dim == 2 * output_dim "
                    f"(x = [a (m), b (m)], joint k sees (a_k, b_k)), got input_dim={d}, "
                    f"output_dim={m}"
                )
            total = m * n
            if total > spec.max_nodes:
                raise ConfigError(
                    f"rbf.layout='per-joint' with rbf.n_nodes={n} per joint over "
                    f"output_dim={m} joints needs {total} nodes, more than "
                    f"rbf.max_nodes={spec.max_nodes}; lower n_nodes or raise max_nodes"
                )
            if spec.joint_layout == "line":
                u2 = np.outer(_unit_points(n), np.ones(2))  # (N, 2)
            else:
                k = math.isqrt(n)
                ga, gb = np.meshgrid(_unit_points(k), _unit_points(k), indexing="ij")
                u2 = np.stack([ga.ravel(), gb.ravel()], axis=1)
            # Joint k's plane is input dims (k, m + k).
            sc = np.stack([scale[:m], scale[m:]], axis=1)  # (m, 2)
            ce = np.stack([center[:m], center[m:]], axis=1)
            centers = ce[:, None, :] + u2[None, :, :] * sc[:, None, :]  # (m, N, 2)
            return cls(
                layout="per-joint",
                centers=centers,
                widths=widths,
                input_center=center,
                output_dim=m,
            )
        return cls(
            layout=spec.layout,
            centers=center + unit * scale,
            widths=widths,
            input_center=center,
            output_dim=m,
        )

    def __repr__(self) -> str:
        return (
            f"RBFNetwork(layout={self.layout!r}, input_dim={self.input_dim}, "
            f"output_dim={self.output_dim}, n_features={self.n_features})"
        )

    def _workspace(self, batch: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        ws = self._ws.get(batch)
        if ws is None:
            if self.layout == "per-joint":
                ws = (
                    np.empty((batch, self.input_dim)),
                    np.empty((batch, self.output_dim, self._n_joint)),
                )
            else:
                ws = (np.empty((batch, self.input_dim)), np.empty(batch))
            self._ws[batch] = ws
        return ws

    def features(self, x: ArrayLike, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        r"""Hidden-layer outputs phi(x) for a batch of inputs (paper Sec. 3A, eq. (23)).

        .. math:: \phi_k(x_b) = \exp\Big(-\sum_d (x_{bd} - c_{kd})^2 / \sigma_d^2\Big)

        For the per-joint layout, feature ``k*N + j`` is node ``j`` of joint ``k``'s
        network and depends on ``(x[:, k], x[:, m + k])`` only.

        Args:
            x: ``(B, input_dim)`` inputs, one row per follower.
            out: Optional ``(B, n_features)`` float64 array to write into.

        Returns:
            ``(B, n_features)`` features in ``[0, 1]`` (``out`` if given).

        Raises:
            DimensionError: If ``x`` or ``out`` has the wrong shape.
        """
        x = _batch_rows("x", x, "input_dim", self.input_dim)
        batch = x.shape[0]
        out = _v.output(out, (batch, self.n_features))
        z, tmp = self._workspace(batch)
        np.subtract(x, self.input_center, out=z)
        np.multiply(z, self._inv_w, out=z)
        if self.layout == "per-joint":
            m = self.output_dim
            d2 = out.reshape(batch, m, self._n_joint)  # a view: out is C-contiguous
            if not np.shares_memory(d2, out):  # pragma: no cover - non-contiguous out
                raise DimensionError("out must be C-contiguous for the per-joint layout")
            np.subtract(z[:, :m, None], self._zc_a, out=d2)
            np.square(d2, out=d2)
            np.subtract(z[:, m:, None], self._zc_b, out=tmp)
            np.square(tmp, out=tmp)
            np.add(d2, tmp, out=d2)
        else:
            # ||z - c||^2 = ||z||^2 - 2 z.c + ||c||^2, clamped at 0 against rounding.
            np.matmul(z, self._zc_t, out=out)
            np.multiply(out, -2.0, out=out)
            np.einsum("bd,bd->b", z, z, out=tmp)
            np.add(out, tmp[:, None], out=out)
            np.add(out, self._zc_sq, out=out)
            np.maximum(out, 0.0, out=out)
        np.negative(out, out=out)
        np.exp(out, out=out)
        return out

    def output(
        self,
        theta: ArrayLike,
        phi: ArrayLike,
        out: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Batched network output ``y_b = theta_b phi_b`` (eqs. (23), (25), (32)).

        Args:
            theta: ``(B, output_dim, n_features)`` weights, one matrix per follower.
            phi: ``(B, n_features)`` features from :meth:`features`.
            out: Optional ``(B, output_dim)`` float64 array to write into.

        Returns:
            ``(B, output_dim)`` outputs (``out`` if given).

        Raises:
            DimensionError: If the shapes do not fit.
        """
        theta = np.asarray(theta, dtype=float)
        phi = _batch_rows("phi", phi, "n_features", self.n_features)
        batch = phi.shape[0]
        if theta.shape != (batch, self.output_dim, self.n_features):
            raise DimensionError(
                f"theta must have shape (B={batch}, output_dim={self.output_dim}, "
                f"n_features={self.n_features}), got {theta.shape}"
            )
        out = _v.output(out, (batch, self.output_dim))
        np.matmul(theta, phi[:, :, None], out=out[:, :, None])
        return out
