"""RBF hidden layers (23) for the kernels: several networks' features in one matmul.

:class:`FusedFeatures` evaluates ``exp(−‖z − c‖²)`` of several networks for
stacked rows as ``exp([x, x², 1] @ W)``; :class:`PerJointFeatures` computes
per-joint follower networks by direct differences when the fused matmul
(cost ``m² N``) would be the larger. Both agree with
:meth:`mrms.control.rbf.RBFNetwork.features` to rounding (``tests/perf``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mrms.control import _serial

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.rbf import RBFNetwork

__all__ = ["FUSED_PER_JOINT_MAX_DOF", "FusedFeatures", "PerJointFeatures"]

FloatArray = NDArray[np.float64]


class FusedFeatures:
    """Hidden layers (23) of several RBF networks for stacked rows in one matmul.

    Group ``g`` (``rows_g`` rows) uses network ``g``. The caller writes each group's
    centred input ``x − input_center`` into :attr:`x_blocks` ``[g]``; then with
    ``Z = [x, x², 1]`` row ``b`` of ``Z @ W`` is ``−Σ_d (x_d − c_kd)² / σ_d²`` for every
    centre ``c_k`` (``W = [2 (c/σ²)ᵀ; −1/σ²; −Σ c²/σ²]`` in centred coordinates; a
    per-joint network's node ``(k, j)`` only weighs the inputs ``k`` and ``m + k``),
    and the features are ``exp(Z @ W)`` (:attr:`F`). Same expansion as
    :meth:`RBFNetwork.features` for the dense layouts; the per-joint layout there
    uses direct differences (the two agree to rounding).

    ``shared=False``: every group has its own column block (:attr:`f_blocks`).
    ``shared=True``: every group has its own *input* slots and all groups write the
    same columns, so that row ``b`` of :attr:`F` is that row's own network. It needs
    as many columns in every group; a dense network then fills the columns of a
    per-joint one by repeating its nodes for every joint (column ``k*N + j`` is its
    node ``j``).
    """

    def __init__(self, groups: list[tuple[RBFNetwork, int]], shared: bool = False) -> None:
        d = max(net.input_dim for net, _ in groups)
        G = len(groups)
        n_rows = sum(rows for _, rows in groups)
        width = max(_columns(net) for net, _ in groups) if shared else \
            sum(net.n_features for net, _ in groups)
        slots = G * d if shared else d            # input columns of x (and of x²)
        n_const = G if shared else 1
        W = np.zeros((2 * slots + n_const, width))
        # Z is held transposed (inputs x rows), so that x and x² are contiguous blocks
        self.Zt = np.zeros((2 * slots + n_const, n_rows))
        self.Z = self.Zt.T
        self.F = np.zeros((n_rows, width))
        self.x, self.x2 = self.Zt[:slots], self.Zt[slots:2 * slots]
        self.x_blocks: list[FloatArray] = []
        self.centers: list[FloatArray] = []
        self.f_blocks: list[FloatArray] = []
        r = c = 0
        for g, (net, rows) in enumerate(groups):
            off = g * d if shared else 0
            const = 2 * slots + (g if shared else 0)
            self.Zt[const, r:r + rows] = 1.0
            cols = slice(0, width) if shared else slice(c, c + net.n_features)
            _fill(W, net, off, slots + off, const, cols)
            self.x_blocks.append(self.Zt[off:off + net.input_dim, r:r + rows].T)
            self.centers.append(np.array(net.input_center))
            self.f_blocks.append(self.F[r:r + rows, cols])
            r += rows
            c += net.n_features
        self.W = W
        #: ``F = Z @ W`` on the calling thread (mrms.control._serial: a large team's
        #: product is more than OpenBLAS runs on one thread)
        self.product = _serial.bound_matmul(self.Z, W, self.F)

    def finish(self) -> None:
        """Features from the centred inputs written into :attr:`x_blocks`."""
        np.multiply(self.x, self.x, out=self.x2)
        F = self.F
        self.product()
        # no clamp at 0 as in RBFNetwork.features: −‖z − c‖² rounds to at most ~1e-15 > 0,
        # so a feature exceeds 1 by at most that
        np.exp(F, out=F)


def _columns(net: RBFNetwork) -> int:
    return int(net.n_features)


def _fill(W: FloatArray, net: RBFNetwork, x_row: int, x2_row: int, const: int,
          cols: slice) -> None:
    """Write ``net``'s part of the features matrix (see :class:`FusedFeatures`)."""
    dim = net.input_dim
    center = np.array(net.input_center)
    w2 = 1.0 / net.widths**2
    width = cols.stop - cols.start
    if net.mask is None:
        cc = net.centers - center                                   # (N, dim), centred
        block = np.zeros((2 * dim + 1, net.n_features))
        block[:dim] = 2.0 * (cc * w2).T
        block[dim:2 * dim] = -w2[:, None]
        block[2 * dim] = -np.sum(cc * cc * w2, axis=1)
        reps = width // net.n_features                              # repeated per joint
        block = np.tile(block, (1, reps))
        W[x_row:x_row + dim, cols] = block[:dim]
        W[x2_row:x2_row + dim, cols] = block[dim:2 * dim]
        W[const, cols] = block[2 * dim]
        return
    # per joint: node (k, j) at column k*N + j sees inputs k and m + k
    m = net.output_dim
    n_joint = net.centers.shape[1]
    ca = net.centers[:, :, 0] - center[:m, None]                    # (m, N)
    cb = net.centers[:, :, 1] - center[m:, None]
    wa, wb = w2[:m, None], w2[m:, None]
    for k in range(m):
        ks = slice(cols.start + k * n_joint, cols.start + (k + 1) * n_joint)
        W[x_row + k, ks] = 2.0 * ca[k] * wa[k]
        W[x_row + m + k, ks] = 2.0 * cb[k] * wb[k]
        W[x2_row + k, ks] = -wa[k]
        W[x2_row + m + k, ks] = -wb[k]
        W[const, ks] = -(ca[k] ** 2 * wa[k] + cb[k] ** 2 * wb[k])


class PerJointFeatures:
    """Per-joint follower networks by direct differences (many joints), ``(n, m, N)``.

    Feature ``(i, k, j)`` is node ``j`` of joint ``k``'s network for follower ``i``
    (column ``k*N + j`` of :meth:`RBFNetwork.features`), computed with the same
    direct differences as the network itself: ``O(m N)`` per follower where the
    fused matmul of :class:`FusedFeatures` would cost ``O(m² N)``.
    """

    def __init__(self, net: RBFNetwork, n: int, out: FloatArray | None = None) -> None:
        m = net.output_dim
        inv_w = 1.0 / net.widths
        center = np.array(net.input_center)
        self.inv_w, self.center = inv_w, center
        self.zc_a = (net.centers[:, :, 0] - center[:m, None]) * inv_w[:m, None]
        self.zc_b = (net.centers[:, :, 1] - center[m:, None]) * inv_w[m:, None]
        n_joint = net.centers.shape[1]
        self.z = np.zeros((n, 2 * m))
        self.phi = out if out is not None else np.zeros((n, m, n_joint))
        self._tmp = np.zeros((n, m, n_joint))
        self._za, self._zb = self.z[:, :m, None], self.z[:, m:, None]
        # the centres tiled over followers: every product below is between contiguous
        # arrays (NumPy 2 buffers broadcast ufunc operands in temporaries)
        self._ca = np.ascontiguousarray(np.broadcast_to(self.zc_a, (n, m, n_joint)))
        self._cb = np.ascontiguousarray(np.broadcast_to(self.zc_b, (n, m, n_joint)))
        self._inv_w = np.ascontiguousarray(np.broadcast_to(inv_w, (n, 2 * m)))
        self._center = np.ascontiguousarray(np.broadcast_to(center, (n, 2 * m)))
        self._center_zero = not np.any(center)

    def __call__(self, x: FloatArray) -> None:
        z, phi, tmp = self.z, self.phi, self._tmp
        if self._center_zero:  # x − 0 = x exactly
            np.multiply(x, self._inv_w, out=z)
        else:
            np.subtract(x, self._center, out=z)
            np.multiply(z, self._inv_w, out=z)
        np.copyto(phi, self._za)
        np.subtract(phi, self._ca, out=phi)
        np.square(phi, out=phi)
        np.copyto(tmp, self._zb)
        np.subtract(tmp, self._cb, out=tmp)
        np.square(tmp, out=tmp)
        np.add(phi, tmp, out=phi)
        np.negative(phi, out=phi)
        np.exp(phi, out=phi)


#: Per-joint follower networks with at most this many joints share the fused matmul
#: of :class:`FusedFeatures` (its cost grows like m² N); more joints use direct differences.
FUSED_PER_JOINT_MAX_DOF = 12
