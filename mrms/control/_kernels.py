"""Fast paths of the synchronization laws, bound once to fixed arrays.

The simulator's default mode evaluates the closed loop on preallocated
buffers that it refills in place. A kernel is a law's ``compute`` bound to
those buffers: the same equations in fewer array operations and no checks,
views or allocations per call.

* Dense RBF hidden layers (23) of the followers and the leader estimator in
  one matmul (:class:`_DenseFeatures`): ``−‖z − c‖² = [z, z², 1] · [2c; −1; −‖c‖²]``,
  then ``exp``; per-joint follower networks with the network's own direct
  differences, their block-diagonal weights held as the ``(n, m, N)`` blocks.
* (37)–(39): the same consensus solve as the law (H⁻¹ formed once, or the
  same warm-started Jacobi sweeps).
* P is used block by block (``S = P21 E_p + P22 E_v``, elementwise); no
  ``(2nm)²`` product is formed.
* (42), (44): the follower and leader weight gradients come from one
  matmul ``[r_f Hᵀ; −r_l bᵀ] S``.
* (29): the nominal RNEA of every follower in one batched Pinocchio call.
* (43), (45): the projection is only evaluated when some weight matrix is
  near its ball (a cheap test on the total norm first).

The results equal the law's ``compute`` up to rounding (``tests/perf``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms.control import adaptive as _ad

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.base import TeamState
    from mrms.control.baselines import PDController
    from mrms.control.neuro import NeuroSyncController
    from mrms.control.rbf import RBFNetwork

FloatArray = NDArray[np.float64]

try:  # einsum without the Python wrapper (about 1 µs less per call)
    from numpy._core._multiarray_umath import c_einsum as _einsum
except ImportError:  # pragma: no cover - other numpy layouts
    _einsum = np.einsum

#: Relative slack of the cheap "near the ball" tests: the exact test runs whenever
#: the total squared norm is within this of the threshold, so rounding differences
#: between the two sums can never skip a projection the exact test would make.
_GATE_RTOL = 1e-9


def _errors_view(state: TeamState, n: int, m: int) -> FloatArray | None:
    """``state.e`` if it is the ``(n, 2m)`` array whose halves are ``e_p``, ``e_v``."""
    e = state.e
    if e is None or e.shape != (n, 2 * m):
        return None
    if not (np.shares_memory(e, state.e_p) and np.shares_memory(e, state.e_v)):
        return None
    return e


class _DenseFeatures:
    """Hidden layers of dense RBF networks (line/grid) for groups of stacked rows.

    Group ``g`` (``rows_g`` rows, input dimension ``d_g``) uses network ``g``: row ``b``
    of ``[z_b, z_b², 1] @ W`` is ``−‖z_b − c_k‖²`` for every centre ``c_k`` of every
    network (``W = [2Cᵀ; −1; −‖c‖²]`` in normalized input units, as
    :meth:`RBFNetwork.features`); a group reads only its own column block.
    """

    def __init__(self, groups: list[tuple[RBFNetwork, int]]) -> None:
        d = max(net.input_dim for net, _ in groups)
        n_rows = sum(rows for _, rows in groups)
        n_cols = sum(net.n_features for net, _ in groups)
        W = np.zeros((2 * d + 1, n_cols))
        self.Z = np.zeros((n_rows, 2 * d + 1))
        self.Z[:, 2 * d] = 1.0
        self.F = np.zeros((n_rows, n_cols))
        self.z, self.z2 = self.Z[:, :d], self.Z[:, d:2 * d]
        self.blocks: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = []
        r = c = 0
        for net, rows in groups:
            dim, nf = net.input_dim, net.n_features
            inv_w = 1.0 / net.widths
            zc = (net.centers - net.input_center) * inv_w  # (N, dim), as RBFNetwork
            W[:dim, c:c + nf] = 2.0 * zc.T
            W[d:d + dim, c:c + nf] = -1.0
            W[2 * d, c:c + nf] = -np.einsum("nd,nd->n", zc, zc)
            # (z rows, inv_w, center, features block)
            self.blocks.append((self.Z[r:r + rows, :dim], inv_w, np.array(net.input_center),
                                self.F[r:r + rows, c:c + nf]))
            r += rows
            c += nf
        self.W = W

    def __call__(self) -> None:
        """Features from the normalized inputs already written into the ``z`` blocks."""
        np.multiply(self.z, self.z, out=self.z2)
        F = self.F
        np.matmul(self.Z, self.W, out=F)
        np.minimum(F, 0.0, out=F)
        np.exp(F, out=F)


class _PerJointFeatures:
    """Per-joint follower networks (``layout="per-joint"``), compact: ``(n, m, N)``.

    Feature ``(i, k, j)`` is node ``j`` of joint ``k``'s network for follower ``i``
    (column ``k*N + j`` of :meth:`RBFNetwork.features`), computed with the same
    direct differences as the network itself.
    """

    def __init__(self, net: RBFNetwork, n: int) -> None:
        m = net.output_dim
        self.m = m
        inv_w = 1.0 / net.widths
        center = np.array(net.input_center)
        self.inv_w, self.center = inv_w, center
        self.zc_a = (net.centers[:, :, 0] - center[:m, None]) * inv_w[:m, None]
        self.zc_b = (net.centers[:, :, 1] - center[m:, None]) * inv_w[m:, None]
        n_joint = net.centers.shape[1]
        self.z = np.zeros((n, 2 * m))
        self.phi = np.zeros((n, m, n_joint))
        self._tmp = np.zeros((n, m, n_joint))
        self._za, self._zb = self.z[:, :m, None], self.z[:, m:, None]

    def __call__(self, x: FloatArray) -> None:
        z, phi, tmp = self.z, self.phi, self._tmp
        np.subtract(x, self.center, out=z)
        np.multiply(z, self.inv_w, out=z)
        np.subtract(self._za, self.zc_a, out=phi)
        np.square(phi, out=phi)
        np.subtract(self._zb, self.zc_b, out=tmp)
        np.square(tmp, out=tmp)
        np.add(phi, tmp, out=phi)
        np.negative(phi, out=phi)
        np.exp(phi, out=phi)


def compact_weights(ctl: NeuroSyncController, adaptive: dict[str, FloatArray]
                    ) -> dict[str, FloatArray] | None:
    """Per-joint follower networks: their weights as the ``(n, m, N)`` diagonal blocks."""
    net = ctl.net_f
    if net.mask is None:
        return None
    theta = adaptive["theta_f"]
    n, m, _ = theta.shape
    n_joint = net.centers.shape[1]
    blocks = theta.reshape(n, m, m, n_joint)[:, np.arange(m), np.arange(m), :]
    return {"theta_f": np.ascontiguousarray(blocks), "theta_l": adaptive["theta_l"]}


class NeuroKernel:
    """:meth:`NeuroSyncController.compute` bound to fixed arrays (see the module docstring).

    With per-joint follower networks ``adaptive["theta_f"]`` holds only the diagonal
    blocks, ``(n, m, N)`` (see :func:`compact_weights`): the off-block weights of
    (42) are identically zero, and the norms of (43) are the same.
    """

    def __init__(self, ctl: NeuroSyncController, state: TeamState,
                 adaptive: dict[str, FloatArray], tau: FloatArray,
                 d_adaptive: dict[str, FloatArray], threads: int = 1) -> None:
        n, m = state.v.shape
        c = ctl.config
        self.ctl, self.state, self.n, self.m = ctl, state, n, m
        self.theta_f, self.theta_l = adaptive["theta_f"], adaptive["theta_l"]
        self.d_theta_f, self.d_theta_l = d_adaptive["theta_f"], d_adaptive["theta_l"]
        self.per_joint = ctl.net_f.mask is not None
        if self.per_joint:
            self.pj = _PerJointFeatures(ctl.net_f, n)
            self.dense = _DenseFeatures([(ctl.net_l, 1)])
            (self._zl, self._wl, self._cl, self.phi_l2), = self.dense.blocks
            self._prod = np.zeros_like(self.pj.phi)
            self._ones = np.ones(self.pj.phi.shape[2])
        else:
            self.dense = _DenseFeatures([(ctl.net_f, n), (ctl.net_l, 1)])
            (self._zf, self._wf, self._cf, self.phi_f), \
                (self._zl, self._wl, self._cl, self.phi_l2) = self.dense.blocks
            self._cf_zero = not np.any(self._cf)
        self.phi_l = self.phi_l2[0]
        self._zl_halves = (self._zl[0, :m], self._zl[0, m:])
        self._cl_halves = (self._cl[:m], self._cl[m:])
        self.mode = c.nn_input
        self.e = _errors_view(state, n, m)
        if self.e is None:
            self._e = np.zeros((n, 2 * m))
        self._x = np.zeros((n, ctl.net_f.input_dim))
        self._h = np.zeros((n, m))
        self._al = np.zeros(m)
        self._rhs = np.zeros((n, m))
        self._tau3 = np.zeros((n, m))
        self._acc = np.zeros((n, m))
        self._S = np.zeros((n, m))
        self._grad = np.zeros((n + 1, m))
        self._b = ctl.b[:, None].copy()
        # [[kp, kv], [p12, p22]] against [E_p, E_v]: one product gives Kp E_p, Kv E_v,
        # P21 E_p and P22 E_v (the diagonal blocks of P used block by block)
        self._gains = np.stack([np.concatenate([ctl.kp, ctl.kv], axis=1),
                                np.concatenate([ctl.blocks.p12, ctl.blocks.p22], axis=1)])
        self._gx = np.zeros((2, n, 2 * m))
        # (42)/(44): θ̇_f = r_f (Hᵀ S) φᵀ, θ̇_l = −r_l (bᵀ S) φ_lᵀ
        assert ctl.team is not None
        H = np.asarray(ctl.team.topology.H, dtype=float)
        self._mix = np.vstack([ctl.rate_f * H.T, -ctl.rate_l * ctl.b[None, :]])
        self._solve = ctl.solver.solve
        self._h_inv = ctl.solver._h_inv
        self._rnea = ctl.nominal.bind(state.q, state.v, self._acc, tau, threads)
        self._radius = (float(c.m_theta_f), float(c.m_theta_l))
        self._gate = tuple(r * r * (1.0 - _ad.BOUNDARY_RTOL) ** 2 * (1.0 - _GATE_RTOL)
                           for r in self._radius)
        self._wrap = ctl._wrap

    def _inputs(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Follower network input ``(n, d_f)`` and the leader's ``(s_l, v_l)``."""
        st, m = self.state, self.m
        e = self.e
        if e is None:
            e = self._e
            e[:, :m], e[:, m:] = st.e_p, st.e_v
        s_l = st.s_leader
        s = st.s
        if self._wrap:
            ctl = self.ctl
            s_l = ctl._s_home + ctl._arm.difference(ctl._q_home, st.q_leader)
            if self.mode != "error":
                s = ctl._s_home + ctl._arm.difference(ctl._q_home, st.q)
        if self.mode == "error":
            return e, s_l, st.v_leader
        x = self._x
        if self.mode == "state":
            x[:, :m], x[:, m:] = s, st.v
        else:
            x[:, :2 * m] = e
            x[:, 2 * m:3 * m], x[:, 3 * m:] = s, st.v
        return x, s_l, st.v_leader

    def __call__(self, t: float) -> None:
        m, n = self.m, self.n
        x_f, s_l, v_l = self._inputs()
        e = self.e if self.e is not None else self._e
        # (23): hidden layers; the leader estimator's input [s_l, q̇_l]
        za, zb = self._zl_halves
        ca, cb = self._cl_halves
        np.subtract(s_l, ca, out=za)
        np.subtract(v_l, cb, out=zb)
        np.multiply(self._zl, self._wl, out=self._zl)
        h, al, rhs = self._h, self._al, self._rhs
        theta_f, theta_l = self.theta_f, self.theta_l
        if self.per_joint:
            self.pj(x_f)
            self.dense()
            phi = self.pj.phi
            np.multiply(theta_f, phi, out=self._prod)              # (25): ĥ_ik = θ̂_ik · φ_ik
            np.matmul(self._prod, self._ones, out=h)
        else:
            if self._cf_zero:
                np.multiply(x_f, self._wf, out=self._zf)
            else:
                np.subtract(x_f, self._cf, out=self._zf)
                np.multiply(self._zf, self._wf, out=self._zf)
            self.dense()
            phi = self.phi_f
            _einsum("bij,bj->bi", theta_f, phi, out=h)              # (25): ĥ_i = θ̂_i φ_i
        phi_l = self.phi_l
        np.matmul(theta_l[0], phi_l, out=al)                        # (32): â_l = θ̂_l φ_l
        gx = self._gx
        np.multiply(self._gains, e, out=gx)
        np.multiply(self._b, al, out=rhs)                           # (37)-(39)
        rhs -= gx[0, :, :m]
        rhs -= gx[0, :, m:]
        if self._h_inv is not None:
            np.matmul(self._h_inv, rhs, out=self._tau3)
        else:
            self._solve(rhs, self._tau3)
        np.subtract(self._tau3, h, out=self._acc)                   # (29) as one RNEA
        self._rnea()
        S, grad = self._S, self._grad
        np.add(gx[1, :, :m], gx[1, :, m:], out=S)                  # S = P21 E_p + P22 E_v
        np.matmul(self._mix, S, out=grad)
        dtf, dtl = self.d_theta_f, self.d_theta_l
        if self.per_joint:
            np.multiply(grad[:n, :, None], phi, out=dtf)            # (42), diagonal blocks
        else:
            _einsum("bi,bj->bij", grad[:n], phi, out=dtf)           # (42)
        np.multiply(grad[n][:, None], phi_l, out=dtl[0])            # (44)
        rf, rl = self._radius
        gf, gl = self._gate
        if np.vdot(theta_f, theta_f) >= gf:                         # (43) near the ball only
            _ad.projected_update(theta_f, dtf, rf, out=dtf)
        if np.vdot(theta_l, theta_l) >= gl:                         # (45)
            _ad.projected_update(theta_l, dtl, rl, out=dtl)


class PDKernel:
    """:meth:`PDController.compute` bound to fixed arrays.

    τ = RNEA0(q, q̇, H⁻¹(−Kp E_p − Kv E_v)) with one batched RNEA.
    """

    def __init__(self, ctl: PDController, state: TeamState, tau: FloatArray,
                 threads: int = 1) -> None:
        n, m = state.v.shape
        self.state, self.m = state, m
        self.e = _errors_view(state, n, m)
        self._gains = np.concatenate([ctl.kp, ctl.kv], axis=1)
        self._gx = np.zeros((n, 2 * m))
        self._rhs = np.zeros((n, m))
        self._tau3 = np.zeros((n, m))
        self._solve = ctl.solver.solve
        self._h_inv = ctl.solver._h_inv
        self._rnea = ctl.nominal.bind(state.q, state.v, self._tau3, tau, threads)

    def __call__(self, t: float) -> None:
        m, gx, rhs = self.m, self._gx, self._rhs
        if self.e is not None:
            np.multiply(self._gains, self.e, out=gx)
        else:
            np.multiply(self._gains[:, :m], self.state.e_p, out=gx[:, :m])
            np.multiply(self._gains[:, m:], self.state.e_v, out=gx[:, m:])
        np.negative(gx[:, :m], out=rhs)                             # 0 − Kp E_p
        rhs -= gx[:, m:]
        if self._h_inv is not None:
            np.matmul(self._h_inv, rhs, out=self._tau3)
        else:
            self._solve(rhs, self._tau3)
        self._rnea()


def kernel_supported(ctl: Any) -> bool:
    """True unless the leader estimator has per-joint networks (no kernel for those)."""
    return ctl.net_l.mask is None
