"""Fast paths of the synchronization laws, bound once to fixed arrays.

The simulator's default mode evaluates the closed loop on preallocated
buffers that it refills in place. A kernel is a law's ``compute`` bound to
those buffers: the same equations in fewer array operations and no checks,
views or allocations per call.

* The RBF hidden layers (23) of the followers and of the leader estimator in
  one matmul (:mod:`mrms.control._features`): ``−‖z − c‖² = [x, x², 1] · [2c; −1; −‖c‖²]``
  (widths folded in), then ``exp``; per-joint follower networks are a
  block-sparse part of the same matrix (or direct differences for many
  joints) and their block-diagonal weights are held as the ``(n, m, N)`` blocks.
* (37)–(39): the same consensus solve as the law (H⁻¹ formed once, or the
  same warm-started Jacobi sweeps); with one set of gains for all followers
  ``H⁻¹ b = 1`` and the product with ``H⁻¹`` is merged with the gradients' ``Hᵀ``.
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

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from mrms.control import _serial
from mrms.control import adaptive as _ad
from mrms.control._features import FUSED_PER_JOINT_MAX_DOF, FusedFeatures, PerJointFeatures
from mrms.control._memory import joined

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.base import TeamState
    from mrms.control.baselines import PDController
    from mrms.control.neuro import NeuroSyncController
    from mrms.control.rbf import RBFNetwork

__all__ = ["FUSED_PER_JOINT_MAX_DOF", "NeuroKernel", "PDKernel", "compact_weights",
           "kernel_supported"]

FloatArray = NDArray[np.float64]

try:  # einsum without the Python wrapper (about 1 µs less per call)
    from numpy._core._multiarray_umath import c_einsum as _einsum
except ImportError:  # pragma: no cover - other numpy layouts
    _einsum = np.einsum

#: Relative slack of the cheap "near the ball" tests: the exact test runs whenever
#: the total squared norm is within this of the threshold, so rounding differences
#: between the two sums can never skip a projection the exact test would make.
_GATE_RTOL = 1e-9


def _nothing() -> None:
    """Stands in for the RNEA when the caller runs it."""


def _errors_view(state: TeamState, n: int, m: int) -> FloatArray | None:
    """``state.e`` if it is the ``(n, 2m)`` array whose halves are ``e_p``, ``e_v``."""
    e = state.e
    if e is None or e.shape != (n, 2 * m):
        return None
    if not (np.shares_memory(e, state.e_p) and np.shares_memory(e, state.e_v)):
        return None
    return e


def _diagonal_blocks(theta: FloatArray, net: RBFNetwork) -> FloatArray:
    """The ``(B, m, N)`` diagonal blocks of per-joint weights ``(B, m, m N)``."""
    b, m, _ = theta.shape
    n_joint = net.centers.shape[1]
    blocks = theta.reshape(b, m, m, n_joint)[:, np.arange(m), np.arange(m), :]
    return np.ascontiguousarray(blocks)


def compact_weights(ctl: NeuroSyncController, adaptive: dict[str, FloatArray]
                    ) -> dict[str, FloatArray] | None:
    """Per-joint networks (follower or leader): their weights as the ``(·, m, N)``
    diagonal blocks (the other weights of (42), (44) stay zero); None if both are dense."""
    if ctl.net_f.mask is None and ctl.net_l.mask is None:
        return None
    out = dict(adaptive)
    if ctl.net_f.mask is not None:
        out["theta_f"] = _diagonal_blocks(adaptive["theta_f"], ctl.net_f)
    if ctl.net_l.mask is not None:
        out["theta_l"] = _diagonal_blocks(adaptive["theta_l"], ctl.net_l)
    return out


class _Projection:
    """:func:`mrms.control.adaptive.projected_update` of fixed ``(B, p, q)`` arrays, in place,
    on preallocated buffers: the same test (``‖θ_b‖² >= M² (1 − rtol)²`` and
    ``⟨θ_b, G_b⟩ > 0``) and correction (``G_b −= ⟨θ_b, G_b⟩ / ‖θ_b‖² θ_b``); the sums are
    a product and a matrix-vector product (allocation-free), not einsum.
    """

    def __init__(self, theta: FloatArray, grad: FloatArray, radius: float) -> None:
        b = theta.shape[0]
        self.theta, self.grad, self.radius = theta, grad, radius
        self.t = theta.reshape(b, -1)               # views when the arrays are contiguous
        self.g = grad.reshape(b, -1)
        #: False: reshape copied, so the library function works on the arrays themselves
        self.views = bool(np.shares_memory(self.t, theta) and np.shares_memory(self.g, grad))
        self.prod = np.zeros_like(self.t)
        self.ones = np.ones(self.t.shape[1])
        self.row = np.zeros(self.t.shape[1])
        self.sq, self.ip = np.zeros(b), np.zeros(b)
        self.on, self.out = np.zeros(b, dtype=bool), np.zeros(b, dtype=bool)
        self.threshold = radius * radius * (1.0 - _ad.BOUNDARY_RTOL) ** 2
        # the row sums of prod into sq / ip, on the calling thread (mrms.control._serial)
        self.sum_sq = _serial.bound_matvec(self.prod, self.ones, self.sq)
        self.sum_ip = _serial.bound_matvec(self.prod, self.ones, self.ip)

    def clip(self) -> None:
        """:func:`mrms.control.adaptive.clip_to_ball` of the weights, in place, allocation-free."""
        if not self.views:  # pragma: no cover - the simulator's arrays are contiguous
            _ad.clip_to_ball(self.theta, self.radius)
            return
        t, prod = self.t, self.prod
        np.multiply(t, t, out=prod)
        self.sum_sq()
        r2 = self.radius * self.radius
        np.greater(self.sq, r2, out=self.on)
        if not self.on.any():
            return
        for b in np.flatnonzero(self.on):
            np.multiply(t[b], math.sqrt(r2 / self.sq[b]), out=t[b])

    def __call__(self) -> None:
        if not self.views:  # pragma: no cover - the simulator's arrays are contiguous
            _ad.projected_update(self.theta, self.grad, self.radius, out=self.grad)
            return
        t, g, prod = self.t, self.g, self.prod
        np.multiply(t, t, out=prod)
        self.sum_sq()
        np.greater_equal(self.sq, self.threshold, out=self.on)
        if not self.on.any():
            return
        np.multiply(t, g, out=prod)
        self.sum_ip()
        np.greater(self.ip, 0.0, out=self.out)
        np.logical_and(self.on, self.out, out=self.on)
        if not self.on.any():
            return
        row = self.row
        for b in np.flatnonzero(self.on):
            np.multiply(t[b], self.ip[b] / self.sq[b], out=row)
            np.subtract(g[b], row, out=g[b])


def _uniform(*arrays: FloatArray) -> bool:
    """True when every row of every ``(n, m)`` array is the same."""
    return all(bool(np.all(a == a[0])) for a in arrays)


class NeuroKernel:
    """:meth:`NeuroSyncController.compute` bound to fixed arrays (see the module docstring).

    With per-joint follower networks ``adaptive["theta_f"]`` holds only the diagonal
    blocks, ``(n, m, N)`` (see :func:`compact_weights`): the off-block weights of
    (42) are identically zero, and the norms of (43) are the same.

    Centralized consensus with the same gains for every follower (every built-in
    scenario) takes the shortest path: ``H⁻¹ b = 1`` (``H 1 = L̄ 1 + b = b``), so
    ``τ3 = 1 ⊗ â_l − H⁻¹ E K`` with ``E = [E_p, E_v]`` and ``K = [Kp; Kv]``, and the
    weight gradients are ``[r_f Hᵀ; −r_l bᵀ] E [P21; P22]``; both from one product
    ``[H⁻¹; r_f Hᵀ; −r_l bᵀ] E``.
    """

    path: str
    evaluate: Callable[[float], None]
    leader_estimate: FloatArray | None

    def __init__(self, ctl: NeuroSyncController, state: TeamState,
                 adaptive: dict[str, FloatArray], tau: FloatArray,
                 d_adaptive: dict[str, FloatArray], threads: int = 1,
                 acceleration: FloatArray | None = None) -> None:
        n, m = state.v.shape
        c = ctl.config
        self.ctl, self.state, self.n, self.m = ctl, state, n, m
        net_f, net_l = ctl.net_f, ctl.net_l
        self.per_joint = net_f.mask is not None
        #: per-joint leader estimator: its weights are the compact (1, m, N_l) blocks
        self.leader_per_joint = net_l.mask is not None
        self.direct = self.per_joint and m > FUSED_PER_JOINT_MAX_DOF
        theta_f, theta_l = adaptive["theta_f"], adaptive["theta_l"]
        n_joint = net_f.centers.shape[1] if self.per_joint else net_f.n_features
        n_joint_l = net_l.centers.shape[1] if self.leader_per_joint else net_l.n_features
        # the leader estimator as row n of the followers' arrays: same node count and
        # weight sets adjacent in memory (as in the simulator's state vector); a
        # per-joint leader estimator stacks only under per-joint follower networks
        th_all = joined(theta_f, theta_l)
        d_all = joined(d_adaptive["theta_f"], d_adaptive["theta_l"])
        self.stacked = (n_joint == n_joint_l and th_all is not None and d_all is not None
                        and (self.per_joint or not self.leader_per_joint))
        if self.direct:
            # followers by direct differences into rows 0..n-1 of the stacked features,
            # the leader's nodes (its own small matmul) repeated for every joint in row n
            phi_rows: Any = np.zeros((n + 1, m, n_joint)) if self.stacked else None
            self.pj: PerJointFeatures | None = PerJointFeatures(
                net_f, n, out=None if phi_rows is None else phi_rows[:n])
            self.feats = FusedFeatures([(net_l, 1)])
            self._xf_block: Any = None
            self._xl_block = self.feats.x_blocks[0][0]
            self._cl = self.feats.centers[0]
            phi_f = self.pj.phi
            self._phi_l = self.feats.f_blocks[0][0]
            if self.leader_per_joint:
                self._phi_l = self._phi_l.reshape(m, n_joint_l)
            self._phi_rows: Any = phi_rows
        else:
            self.pj = None
            self.feats = FusedFeatures([(net_f, n), (net_l, 1)], shared=self.stacked)
            self._xf_block = self.feats.x_blocks[0]
            self._cf = self.feats.centers[0]
            self._xl_block = self.feats.x_blocks[1][0]
            self._cl = self.feats.centers[1]
            phi_f = self.feats.f_blocks[0]
            phi_l = self.feats.f_blocks[1][0]
            if self.per_joint:
                phi_f = phi_f.reshape(n, m, -1)
                if self.stacked and not self.leader_per_joint:
                    phi_l = phi_l[:n_joint]   # the leader's nodes repeated for every joint
            if self.leader_per_joint:
                phi_l = phi_l.reshape(m, n_joint_l)
            self._phi_l = phi_l
        if self.stacked:
            assert th_all is not None and d_all is not None
            shape = (n + 1, m, n_joint)
            self._theta_all = th_all.reshape(shape)
            self._d_all = d_all.reshape(shape)
            F = self.feats.F
            self._phi_all = (self._phi_rows if self.direct
                             else F.reshape(shape) if self.per_joint else F)
        self._phi_f = phi_f
        self._cf_zero = not np.any(np.array(net_f.input_center))
        self._cl_halves = (self._cl[:m], self._cl[m:])
        self._xl_halves = (self._xl_block[:m], self._xl_block[m:])
        self._leader_x = (joined(state.q_leader, state.v_leader) if not ctl.unwraps_angles
                          else None)
        self.mode = c.nn_input
        self.e = _errors_view(state, n, m)
        if self.e is None:
            self._e = np.zeros((n, 2 * m))
        self._x = np.zeros((n, net_f.input_dim))
        rows = n + 1 if self.stacked else n
        self._prod: Any = np.zeros((rows, m, phi_f.shape[-1])) if self.per_joint else None
        self._ones = np.ones(phi_f.shape[-1])
        self._h_all = np.zeros((n + 1, m))       # [ĥ_1 .. ĥ_n; â_l]
        self._h, self._al = self._h_all[:n], self._h_all[n]
        #: â_l of the last call (32), what :meth:`leader_acceleration_estimate` returns
        self.leader_estimate = self._al
        self._rhs = np.zeros((n, m))
        self._tau3 = np.zeros((n, m))
        # commanded accelerations: the caller's array when it runs the RNEA itself
        self._acc = acceleration if acceleration is not None else np.zeros((n, m))
        self._S = np.zeros((n, m))
        self._grad = np.zeros((n + 1, m))
        self._b = ctl.b[:, None].copy()
        assert ctl.team is not None
        H = np.asarray(ctl.team.topology.H, dtype=float)
        mix = np.vstack([ctl.rate_f * H.T, -ctl.rate_l * ctl.b[None, :]])
        blocks = ctl.blocks
        self.short = (ctl.solver.h_inv is not None
                      and _uniform(ctl.kp, ctl.kv, blocks.p12, blocks.p22))
        if self.short:
            eye = np.eye(m)
            assert ctl.solver.h_inv is not None
            self._stack = np.vstack([ctl.solver.h_inv, mix])      # (2n+1, n)
            self._he = np.zeros((2 * n + 1, 2 * m))
            self._kmat = np.vstack([eye * ctl.kp[0], eye * ctl.kv[0]])          # (2m, m)
            self._pmat = np.vstack([eye * blocks.p12[0], eye * blocks.p22[0]])  # (2m, m)
        else:
            self._mix = mix
            # [[kp, kv], [p12, p22]] against [E_p, E_v]: one product gives Kp E_p, Kv E_v,
            # P21 E_p and P22 E_v (the diagonal blocks of P used block by block)
            self._gains = np.stack([np.concatenate([ctl.kp, ctl.kv], axis=1),
                                    np.concatenate([blocks.p12, blocks.p22], axis=1)])
            self._gx = np.zeros((2, n, 2 * m))
        self._solve = ctl.solver.solve
        self._h_inv = ctl.solver.h_inv
        self._rnea = (ctl.nominal.bind(state.q, state.v, self._acc, tau, threads)
                      if acceleration is None else _nothing)
        self.theta_f, self.theta_l = theta_f, theta_l
        self.d_theta_f, self.d_theta_l = d_adaptive["theta_f"], d_adaptive["theta_l"]
        self._radius = ctl.radius
        self._project_f = _Projection(self.theta_f, self.d_theta_f, self._radius[0])
        self._project_l = _Projection(self.theta_l, self.d_theta_l, self._radius[1])
        self._gate = tuple(r * r * (1.0 - _ad.BOUNDARY_RTOL) ** 2 * (1.0 - _GATE_RTOL)
                           for r in self._radius)
        # one norm for both weight sets when they are adjacent and share the radius
        self._both: Any = (joined(self.theta_f, self.theta_l)
                      if self._radius[0] == self._radius[1] else None)
        # ‖θ‖² of the weight sets on the calling thread (mrms.control._serial: np.vdot
        # of more than 10,000 entries runs on every BLAS thread)
        self._sq_f = _serial.bound_square_sum(self.theta_f)
        self._sq_l = _serial.bound_square_sum(self.theta_l)
        self._sq_both: Callable[[], float] | None = (
            None if self._both is None else _serial.bound_square_sum(self._both))
        if self.per_joint:   # (25) as row sums of θ̂ ∘ φ, on the calling thread
            prod_f = cast(FloatArray, self._prod)[:n]
            self._h_rows = _serial.bound_matvec(prod_f.reshape(-1, prod_f.shape[-1]),
                                                self._ones, self._h.reshape(-1))
        self._wrap = ctl.unwraps_angles
        self._weights = {"theta_f": theta_f, "theta_l": theta_l}
        closure = self._closure()
        #: :attr:`mrms.control.kernel.Kernel.evaluate`: the closure of the common case or
        #: the general method
        self.evaluate = closure or self._general
        #: :attr:`mrms.control.kernel.Kernel.path`
        self.path = ("neuro/closure" if closure is not None else "neuro/general") + (
            "+direct-features" if self.direct else "")

    def project(self) -> None:
        """:meth:`NeuroSyncController.project` of this kernel's weights (one norm first
        when both weight sets are adjacent and share the radius)."""
        sq_both = self._sq_both
        if sq_both is None or sq_both() > self._radius[0] ** 2 * _ad.CLIP_GATE:
            self.ctl.project(self._weights)

    def __call__(self, t: float) -> None:
        self.evaluate(t)

    def _closure(self, clip_on_entry: bool = False) -> Any:
        """The common case (error inputs, one gain set, centralized, no continuous
        joints, the leader estimator stacked as row n) as a closure over its arrays:
        the same operations as :meth:`_general`, merged over the n + 1 rows, without
        attribute look-ups and branches.

        ``clip_on_entry``: first do :meth:`NeuroSyncController.project` (the clip of
        the weights back onto their balls that follows every discrete step), sharing
        the one norm this evaluation needs anyway.
        """
        if (self.mode != "error" or self._wrap or not self.short or self.e is None
                or not self.stacked or self._leader_x is None or not self._cf_zero):
            return None
        both = self._both
        if clip_on_entry and both is None:
            return None
        direct = self.direct
        pj: Any = self.pj
        if direct:
            phi_row, phi_l_src = self._phi_rows[self.n], self._phi_l
            leader_feats = self.feats.finish
        else:
            features, F = self.feats.product, self.feats.F          # F = Z @ W (23)
            x, x2, xf = self.feats.x, self.feats.x2, self._xf_block
        n = self.n
        e, xl, cl, xl_block = self.e, self._leader_x, self._cl, self._xl_block
        phi = self._phi_all
        h_all, h, al, acc, grad, tau3 = (self._h_all, self._h, self._al, self._acc, self._grad,
                                         self._tau3)
        theta, d_theta = self._theta_all, self._d_all
        stack, he, kmat, pmat = self._stack, self._he, self._kmat, self._pmat
        he_f, he_g = he[:n], he[n:]
        grad3 = grad[:, :, None]
        rnea = self._rnea if self._rnea is not _nothing else None
        per_joint = self.per_joint
        if per_joint:
            prod = self._prod
            h_rows = _serial.bound_matvec(prod.reshape(-1, prod.shape[-1]), self._ones,
                                          h_all.reshape(-1))
        rf, rl = self._radius
        gf, gl = self._gate
        clip_gate = rf * rf * _ad.CLIP_GATE
        # np.dot: the same BLAS products as np.matmul with less per-call overhead
        dot, multiply, subtract, copyto, exp = (np.dot, np.multiply, np.subtract,
                                                np.copyto, np.exp)
        sq_f, sq_l, sq_both = self._sq_f, self._sq_l, self._sq_both
        project_f, project_l = self._project_f, self._project_l
        clip_f, clip_l = project_f.clip, project_l.clip

        def call(t: float) -> None:
            norm2 = sq_both() if sq_both is not None else 0.0
            if clip_on_entry and norm2 > clip_gate:                 # after the last step
                clip_f()                                            # = ctl.project(weights)
                clip_l()
                norm2 = sq_both() if sq_both is not None else 0.0
            subtract(xl, cl, out=xl_block)                          # (23)
            if direct:
                leader_feats()
                pj(e)
                copyto(phi_row, phi_l_src)                          # row n: the leader's
            else:
                copyto(xf, e)
                multiply(x, x, out=x2)
                features()
                exp(F, out=F)
            if per_joint:                                           # (25), (32)
                # row-wise dot products as a product and matrix-vector products
                # (einsum's reduction buffers ~1 kB per call at this size)
                multiply(theta, phi, out=prod)
                h_rows()
            else:
                _einsum("bij,bj->bi", theta, phi, out=h_all)
            dot(stack, e, out=he)                                # (37)-(39), (42), (44)
            dot(he_f, kmat, out=tau3)
            dot(he_g, pmat, out=grad)
            copyto(acc, al)                                         # τ3 = 1 ⊗ â_l − ...
            subtract(acc, tau3, out=acc)
            subtract(acc, h, out=acc)                               # (29)
            if rnea is not None:
                rnea()
            if per_joint:
                # (broadcast by copyto then a contiguous product: NumPy 2 buffers
                # broadcast ufunc operands in temporaries)
                copyto(d_theta, grad3)
                multiply(d_theta, phi, out=d_theta)
            else:
                _einsum("bi,bj->bij", grad, phi, out=d_theta)
            if sq_both is not None and norm2 < gf:                  # (43), (45)
                return
            if sq_f() >= gf:
                project_f()
            if sq_l() >= gl:
                project_l()

        return call

    def clip_on_entry(self) -> bool:
        """Make every call start with the clip of :meth:`NeuroSyncController.project`
        (for the kernel of the state the integrator steps); False if not possible."""
        fn = self._closure(clip_on_entry=True)
        if fn is None:
            return False
        self.evaluate = fn
        return True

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
            s_l = self.ctl.network_coordinates(st.q_leader)
            if self.mode != "error":
                s = self.ctl.network_coordinates(st.q)
        if self.mode == "error":
            return e, s_l, st.v_leader
        x = self._x
        if self.mode == "state":
            x[:, :m], x[:, m:] = s, st.v
        else:
            x[:, :2 * m] = e
            x[:, 2 * m:3 * m], x[:, 3 * m:] = s, st.v
        return x, s_l, st.v_leader

    def _general(self, t: float) -> None:
        m, n = self.m, self.n
        x_f, s_l, v_l = self._inputs()
        e = self.e if self.e is not None else self._e
        # (23): hidden layers; the leader estimator's input is [s_l, q̇_l]
        if self._leader_x is not None:
            np.subtract(self._leader_x, self._cl, out=self._xl_block)
        else:
            np.subtract(s_l, self._cl_halves[0], out=self._xl_halves[0])
            np.subtract(v_l, self._cl_halves[1], out=self._xl_halves[1])
        if self.pj is not None:
            self.pj(x_f)
        elif self._cf_zero:
            np.copyto(self._xf_block, x_f)
        else:
            np.subtract(x_f, self._cf, out=self._xf_block)
        self.feats.finish()
        phi, phi_l = self._phi_f, self._phi_l
        h, al = self._h, self._al
        theta_f, theta_l = self.theta_f, self.theta_l
        if self.per_joint:                                          # (25): ĥ_ik = θ̂_ik · φ_ik
            np.multiply(theta_f, phi, out=self._prod[:self.n])
            self._h_rows()
        else:                                                       # (25): ĥ_i = θ̂_i φ_i
            _einsum("bij,bj->bi", theta_f, phi, out=h)
        if self.leader_per_joint:                                   # (32), per joint
            _einsum("kj,kj->k", theta_l[0], phi_l, out=al)
        else:                                                       # (32): â_l = θ̂_l φ_l
            np.matmul(theta_l[0], phi_l, out=al)
        acc, grad = self._acc, self._grad
        if self.short:                                              # (37)-(39), (42), (44)
            he = self._he
            np.matmul(self._stack, e, out=he)
            np.matmul(he[:n], self._kmat, out=self._tau3)           # H⁻¹ (Kp E_p + Kv E_v)
            np.matmul(he[n:], self._pmat, out=grad)                 # [r_f Hᵀ; −r_l bᵀ] S
            np.subtract(al, self._tau3, out=acc)                    # τ3 = â_l − ... (H⁻¹b = 1)
        else:
            gx, rhs = self._gx, self._rhs
            np.multiply(self._gains, e, out=gx)
            np.multiply(self._b, al, out=rhs)
            rhs -= gx[0, :, :m]
            rhs -= gx[0, :, m:]
            if self._h_inv is not None:
                np.matmul(self._h_inv, rhs, out=acc)
            else:
                self._solve(rhs, acc)
            np.add(gx[1, :, :m], gx[1, :, m:], out=self._S)       # S = P21 E_p + P22 E_v
            np.matmul(self._mix, self._S, out=grad)
        acc -= h                                                    # (29) as one RNEA
        self._rnea()
        dtf, dtl = self.d_theta_f, self.d_theta_l
        if self.per_joint:                                          # (42), diagonal blocks
            np.copyto(dtf, grad[:n, :, None])                       # (no broadcast operand)
            np.multiply(dtf, phi, out=dtf)
        else:
            _einsum("bi,bj->bij", grad[:n], phi, out=dtf)           # (42)
        if self.leader_per_joint:                                   # (44), diagonal blocks
            np.copyto(dtl[0], grad[n][:, None])
            np.multiply(dtl[0], phi_l, out=dtl[0])
        else:
            np.multiply(grad[n][:, None], phi_l, out=dtl[0])        # (44)
        rf, rl = self._radius
        gf, gl = self._gate
        sq_both = self._sq_both
        if sq_both is not None and sq_both() < gf:
            return                                                  # far inside both balls
        if self._sq_f() >= gf:                                      # (43) near the ball only
            self._project_f()
        if self._sq_l() >= gl:                                      # (45)
            self._project_l()


class PDKernel:
    """:meth:`PDController.compute` bound to fixed arrays.

    τ = RNEA0(q, q̇, H⁻¹(−Kp E_p − Kv E_v)) with one batched RNEA.
    """

    #: :attr:`mrms.control.kernel.Kernel.path`
    path: str = "pd"
    evaluate: Callable[[float], None]
    leader_estimate: FloatArray | None

    def __init__(self, ctl: PDController, state: TeamState, tau: FloatArray,
                 threads: int = 1, acceleration: FloatArray | None = None) -> None:
        n, m = state.v.shape
        self.state, self.m = state, m
        #: the law keeps no estimate of the leader's acceleration
        self.leader_estimate = None
        self.evaluate = self.__call__
        self.e = _errors_view(state, n, m)
        self._gains = np.concatenate([ctl.kp, ctl.kv], axis=1)
        self._gx = np.zeros((n, 2 * m))
        self._rhs = np.zeros((n, m))
        self._tau3 = acceleration if acceleration is not None else np.zeros((n, m))
        self._solve = ctl.solver.solve
        self._h_inv = ctl.solver.h_inv
        self._rnea = (ctl.nominal.bind(state.q, state.v, self._tau3, tau, threads)
                      if acceleration is None else _nothing)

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
            np.dot(self._h_inv, rhs, out=self._tau3)
        else:
            self._solve(rhs, self._tau3)
        self._rnea()

    def project(self) -> None:
        """Nothing to project (no adaptive state)."""

    def clip_on_entry(self) -> bool:
        """Not needed (no adaptive state): False."""
        return False


def kernel_supported(ctl: Any) -> bool:
    """True: every layout of both networks has a kernel (kept for callers)."""
    return True
