r"""The Lyapunov equation of the synchronization error, solved block by block.

The closed loop (41) is :math:`\dot{\mathbb{E}} = \mathbb{A}\mathbb{E} + \dots` with
:math:`\mathbb{E} = [E_p; E_v]` and :math:`\mathbb{A} = [[0, I], [-K_p, -K_v]]`; P solves

.. math:: P\mathbb{A} + \mathbb{A}^T P = -Q \qquad \text{(Theorem 4, Remark 7)}.

With diagonal :math:`K_p = \mathrm{diag}(k_p)`, :math:`K_v = \mathrm{diag}(k_v)` (arrays
over followers × joints, ``(n, m)``) and Q made of per-(follower, joint) 2×2 blocks
:math:`[[q_p, q_{pv}], [q_{pv}, q_v]]`, the 2nm-dimensional system decouples into nm
independent systems :math:`A = [[0, 1], [-k, -c]]` (:math:`k = k_p`, :math:`c = k_v`).
Writing :math:`P = [[p_{11}, p_{12}], [p_{12}, p_{22}]]` for one block, the entries of
:math:`PA + A^TP + Q = 0` read

.. math::

    (1,1):&\quad -2k\,p_{12} + q_p = 0 \\
    (2,2):&\quad 2(p_{12} - c\,p_{22}) + q_v = 0 \\
    (1,2):&\quad p_{11} - c\,p_{12} - k\,p_{22} + q_{pv} = 0

so, in closed form,

.. math::

    p_{12} = \frac{q_p}{2k}, \qquad
    p_{22} = \frac{q_p + k\,q_v}{2kc}, \qquad
    p_{11} = \frac{q_p (c^2 + k) + k^2 q_v}{2kc} - q_{pv}.

The dense P is ``[[diag(p11), diag(p12)], [diag(p12), diag(p22)]]`` in the ordering
:math:`\mathbb{E} = [E_p; E_v]`, each stacked follower-major (follower 1's m joints
first). Nothing of size :math:`(2nm)^2` is needed by the controller: the adaptive laws
only use :math:`S = P_{21}E_p + P_{22}E_v` (:meth:`LyapunovBlocks.weighted_error`).

MATLAB's ``lyap(A, Q)`` solves :math:`AX + XA^T + Q = 0`, the *transposed* problem; the
paper's Example 1 says it used ``P = lyap(A, Q)``. :mod:`mrms.reproduce.example1` has
both readings (``lyap_matlab``, ``lyap_paper``, via SciPy) and reproduces Figure 1.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError, DimensionError

__all__ = [
    "LyapunovBlocks",
    "b1t_p_e",
    "b2t_p_e",
    "residual_set_radius",
    "solve_lyapunov_blocks",
]

def _readonly(a: ArrayLike) -> NDArray[np.float64]:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


def _block_eig(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eigenvalues (lo, hi) of the symmetric 2×2 blocks [[a, b], [b, c]]; lo = det / hi."""
    mean = 0.5 * (a + c)
    hi = mean + np.hypot(0.5 * (a - c), b)
    lo = (a * c - b * b) / hi
    return lo, hi


@dataclass(frozen=True, eq=False)
class LyapunovBlocks:
    r"""Block-diagonal solution P of :math:`P\mathbb{A} + \mathbb{A}^TP = -Q`.

    All arrays have shape ``(n, m)`` (followers × joints) and are read-only. Build it
    with :func:`solve_lyapunov_blocks`.

    Attributes:
        p11: Diagonal of :math:`P_{11}` (the :math:`E_p`-:math:`E_p` block).
        p12: Diagonal of :math:`P_{12} = P_{21}`.
        p22: Diagonal of :math:`P_{22}` (the :math:`E_v`-:math:`E_v` block).
        kp: Diagonal of :math:`K_p`.
        kv: Diagonal of :math:`K_v`.
        q_p: Diagonal of :math:`Q_{11}`.
        q_v: Diagonal of :math:`Q_{22}`.
        q_pv: Diagonal of :math:`Q_{12} = Q_{21}` (0 for the default
            :math:`Q = \mathrm{diag}(q_p I, q_v I)`).
    """

    p11: NDArray[np.float64]
    p12: NDArray[np.float64]
    p22: NDArray[np.float64]
    kp: NDArray[np.float64]
    kv: NDArray[np.float64]
    q_p: NDArray[np.float64]
    q_v: NDArray[np.float64]
    q_pv: NDArray[np.float64]
    _ratio: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        names = ("p11", "p12", "p22", "kp", "kv", "q_p", "q_v", "q_pv")
        arrays = [_readonly(getattr(self, n)) for n in names]
        shape = arrays[0].shape
        if len(shape) != 2 or any(a.shape != shape for a in arrays):
            raise DimensionError(
                "LyapunovBlocks arrays must all have the same shape (n, m), got "
                + ", ".join(f"{n}={a.shape}" for n, a in zip(names, arrays, strict=True))
            )
        for n, a in zip(names, arrays, strict=True):
            object.__setattr__(self, n, a)
        # S = p12 e_p + p22 e_v = p22 (ratio e_p + e_v): three in-place passes, no temporary.
        object.__setattr__(self, "_ratio", _readonly(arrays[1] / arrays[2]))

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, m)``: followers × joints."""
        n, m = self.p11.shape
        return int(n), int(m)

    @property
    def n_followers(self) -> int:
        """Number of followers n."""
        return self.shape[0]

    @property
    def n_joints(self) -> int:
        """Number of joints m per arm."""
        return self.shape[1]

    def _dense(
        self,
        d11: NDArray[np.float64],
        d12: NDArray[np.float64],
        d21: NDArray[np.float64],
        d22: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        nm = d11.size
        out = np.zeros((2 * nm, 2 * nm))
        idx = np.arange(nm)
        out[idx, idx] = d11.ravel()
        out[idx, nm + idx] = d12.ravel()
        out[nm + idx, idx] = d21.ravel()
        out[nm + idx, nm + idx] = d22.ravel()
        return out

    def dense_P(self) -> NDArray[np.float64]:
        """Dense ``(2nm, 2nm)`` P ordered as :math:`\\mathbb{E} = [E_p; E_v]` (follower-major)."""
        return self._dense(self.p11, self.p12, self.p12, self.p22)

    def dense_A(self) -> NDArray[np.float64]:
        """Dense ``(2nm, 2nm)`` :math:`\\mathbb{A} = [[0, I], [-K_p, -K_v]]` (same ordering)."""
        return self._dense(np.zeros(self.shape), np.ones(self.shape), -self.kp, -self.kv)

    def dense_Q(self) -> NDArray[np.float64]:
        """Dense ``(2nm, 2nm)`` Q (same ordering)."""
        return self._dense(self.q_p, self.q_pv, self.q_pv, self.q_v)

    def block_eigenvalues(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Eigenvalues ``(lo, hi)`` of each 2×2 block of P, two ``(n, m)`` arrays.

        The spectrum of the dense P is the union of these (it is a permuted direct sum).
        """
        return _block_eig(self.p11, self.p12, self.p22)

    def lambda_max(self) -> float:
        """:math:`\\lambda_{max}(P)`, from the 2×2 blocks analytically (Remark 7)."""
        return float(np.max(self.block_eigenvalues()[1]))

    def lambda_min(self) -> float:
        """:math:`\\lambda_{min}(P)`, from the 2×2 blocks analytically."""
        return float(np.min(self.block_eigenvalues()[0]))

    def lambda_min_q(self) -> float:
        """:math:`\\lambda_{min}(Q)` (Remark 7), from the 2×2 blocks of Q."""
        return float(np.min(_block_eig(self.q_p, self.q_pv, self.q_v)[0]))

    def residual(self, method: Literal["blockwise", "dense"] = "blockwise") -> float:
        """Max-abs entry of :math:`P\\mathbb{A} + \\mathbb{A}^TP + Q`.

        Args:
            method: ``"blockwise"`` evaluates the three distinct entries of every 2×2
                block; ``"dense"`` forms the ``(2nm, 2nm)`` matrices (tests, small sizes).

        Returns:
            The residual (0 up to rounding).

        Raises:
            ConfigError: If ``method`` is unknown.
        """
        _v.choice(method, "method", ("blockwise", "dense"))
        if method == "blockwise":
            k, c = self.kp, self.kv
            r11 = -2.0 * k * self.p12 + self.q_p
            r12 = self.p11 - c * self.p12 - k * self.p22 + self.q_pv
            r22 = 2.0 * (self.p12 - c * self.p22) + self.q_v
            return float(max(np.max(np.abs(r11)), np.max(np.abs(r12)), np.max(np.abs(r22))))
        p, a = self.dense_P(), self.dense_A()
        return float(np.max(np.abs(p @ a + a.T @ p + self.dense_Q())))

    def weighted_error(
        self,
        e_p: ArrayLike,
        e_v: ArrayLike,
        out: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        r"""The lower block row of :math:`P\mathbb{E}`: :math:`S = P_{21}E_p + P_{22}E_v`.

        It is all the adaptive laws (42)/(44) need (notes, "The adaptive laws"):

        .. math::

            \mathbb{B}_1^T P \mathbb{E} = -(\bar L + \bar B)^T S, \qquad
            \mathbb{B}_2^T P \mathbb{E} = \mathbf{I}^T \bar B S = \textstyle\sum_i b_i S_i,

        since :math:`\mathbb{B}_1 = [0; -(\bar L + \bar B)]` and
        :math:`\mathbb{B}_2 = [0; \bar B \mathbf{I}]` only see the :math:`E_v` rows. See
        :func:`b1t_p_e` and :func:`b2t_p_e`.

        Args:
            e_p: ``(n, m)`` position synchronization errors :math:`e_i^p` (eq. (11)).
            e_v: ``(n, m)`` velocity synchronization errors :math:`e_i^v`.
            out: Optional ``(n, m)`` float64 array to write into (may be ``e_p``).

        Returns:
            ``(n, m)`` S (``out`` if given).

        Raises:
            DimensionError: If a shape is not ``(n, m)``.
        """
        e_p = np.asarray(e_p, dtype=float)
        e_v = np.asarray(e_v, dtype=float)
        shape = self.shape
        for name, arr in (("e_p", e_p), ("e_v", e_v)):
            if arr.shape != shape:
                raise DimensionError(
                    f"{name} must have shape (n, m) = {shape} (followers × joints), got {arr.shape}"
                )
        out = _v.output(out, shape)
        np.multiply(e_p, self._ratio, out=out)
        np.add(out, e_v, out=out)
        np.multiply(out, self.p22, out=out)
        return out


def _gain_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = _v.array(value, name, what="a number or an (n, m) array of numbers")
    if arr.ndim > 2:
        raise DimensionError(
            f"{name} must be a number or an array of shape (n, m) (followers × joints), "
            f"got shape {arr.shape}"
        )
    return arr


def _follower_joint(idx: tuple[int, ...]) -> str:
    return f"follower {idx[0] + 1}, joint index {idx[1]}"


def _check_entries(name: str, arr: NDArray[np.float64], positive: bool) -> None:
    _v.reals(arr, name, 0.0 if positive else None, low_open=positive, empty=True,
             index_note=_follower_joint)


def solve_lyapunov_blocks(
    kp: ArrayLike,
    kv: ArrayLike,
    q_p: ArrayLike = 1.0,
    q_v: ArrayLike = 1.0,
    *,
    q_pv: ArrayLike = 0.0,
    shape: tuple[int, int] | None = None,
) -> LyapunovBlocks:
    r"""Closed-form P of :math:`P\mathbb{A} + \mathbb{A}^TP = -Q` for diagonal gains.

    Per (follower i, joint k), with :math:`k = k_{p,ik}`, :math:`c = k_{v,ik}`:

    .. math::

        p_{12} = \frac{q_p}{2k}, \quad p_{22} = \frac{q_p + k q_v}{2kc}, \quad
        p_{11} = \frac{q_p (c^2 + k) + k^2 q_v}{2kc} - q_{pv}

    (derivation in the module docstring; no iterative solver).

    Args:
        kp: Diagonal of :math:`K_p`, a number or an ``(n, m)`` array (numpy broadcasting).
        kv: Diagonal of :math:`K_v`, likewise.
        q_p: :math:`Q_{11}` diagonal (position weight), > 0.
        q_v: :math:`Q_{22}` diagonal (velocity weight), > 0.
        q_pv: Off-diagonal of each 2×2 Q block; Q must stay positive definite
            (:math:`q_p q_v > q_{pv}^2`).
        shape: ``(n, m)`` to broadcast to. Without it the inputs' broadcast shape is
            used, with leading 1s added up to 2-D (a scalar gives ``(1, 1)``).

    Returns:
        The blocks, all of shape ``(n, m)``.

    Raises:
        DimensionError: If the inputs do not broadcast to a common 2-D shape.
        ConfigError: If a gain or weight is not a finite number > 0, or a Q block is not
            positive definite.
    """
    names = ("kp", "kv", "q_p", "q_v", "q_pv")
    arrays = [_gain_array(n, v) for n, v in zip(names, (kp, kv, q_p, q_v, q_pv), strict=True)]
    if shape is not None and (
        len(shape) != 2
        or any(isinstance(s, bool) or not isinstance(s, numbers.Integral) for s in shape)
        or min(shape) < 1
    ):
        raise DimensionError(f"shape must be (n, m) with n, m >= 1, got {shape!r}")
    try:
        target = np.broadcast_shapes(*(a.shape for a in arrays))
        if shape is not None:
            target = np.broadcast_shapes(target, tuple(shape))
            if target != tuple(shape):
                raise ValueError(f"broadcast shape {target} is not {tuple(shape)}")
    except ValueError as exc:
        raise DimensionError(
            "kp, kv, q_p, q_v, q_pv do not broadcast to a common (n, m) shape"
            + (f" {tuple(shape)}" if shape is not None else "")
            + ": got "
            + ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        ) from exc
    target = (1,) * (2 - len(target)) + tuple(target)
    if len(target) != 2 or min(target) < 1:
        raise DimensionError(f"the gains must broadcast to (n, m) with n, m >= 1, got {target}")
    k, c, qp, qv, qpv = (np.broadcast_to(a, target) for a in arrays)
    for n_, a in (("kp", k), ("kv", c), ("q_p", qp), ("q_v", qv)):
        _check_entries(n_, a, positive=True)
    _check_entries("q_pv", qpv, positive=False)
    if np.any(qp * qv <= qpv * qpv):
        i, j = (int(v) for v in np.argwhere(qp * qv <= qpv * qpv)[0])
        raise ConfigError(
            "each 2×2 Q block [[q_p, q_pv], [q_pv, q_v]] must be positive definite "
            f"(q_p * q_v > q_pv**2), got q_p={float(qp[i, j])!r}, q_v={float(qv[i, j])!r}, "
            f"q_pv={float(qpv[i, j])!r} at follower {i + 1}, joint index {j}"
        )
    kc2 = 2.0 * k * c
    p12 = qp / (2.0 * k)
    p22 = (qp + k * qv) / kc2
    p11 = (qp * (c * c + k) + k * k * qv) / kc2 - qpv
    return LyapunovBlocks(p11=p11, p12=p12, p22=p22, kp=k, kv=c, q_p=qp, q_v=qv, q_pv=qpv)


def b1t_p_e(
    S: ArrayLike,
    H: ArrayLike,
    out: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    r""":math:`\mathbb{B}_1^T P \mathbb{E} = -H^T S` with :math:`H = \bar L + \bar B` (eq. (42)).

    :math:`\mathbb{B}_1 = [0; -(H \otimes I_m)]` acts on the :math:`E_v` rows of
    :math:`P\mathbb{E}`, which are S. Row i of the result (follower i's vector in (42))
    is :math:`-\sum_j H_{ji} S_j`: it uses the errors of the followers j that listen to
    i (:math:`H_{ji} \ne 0`), not those i listens to.

    Args:
        S: ``(n, m)`` from :meth:`LyapunovBlocks.weighted_error`.
        H: ``(n, n)`` follower-level :math:`\bar L + \bar B` (receiver = row; the full
            matrix of the paper is :math:`H \otimes I_m`).
        out: Optional ``(n, m)`` float64 array to write into (not ``S``).

    Returns:
        ``(n, m)`` :math:`\mathbb{B}_1^T P \mathbb{E}` reshaped follower × joint.

    Raises:
        DimensionError: If the shapes do not fit.
    """
    S = np.asarray(S, dtype=float)
    H = np.asarray(H, dtype=float)
    if S.ndim != 2 or H.shape != (S.shape[0], S.shape[0]):
        raise DimensionError(
            f"S must have shape (n, m) and H shape (n, n), got S{S.shape} and H{H.shape}"
        )
    out = _v.output(out, S.shape)
    np.matmul(H.T, S, out=out)
    np.negative(out, out=out)
    return out


def b2t_p_e(
    S: ArrayLike,
    b: ArrayLike,
    out: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    r""":math:`\mathbb{B}_2^T P \mathbb{E} = \mathbf{I}^T \bar B S = \sum_i b_i S_i` (eq. (44)).

    Args:
        S: ``(n, m)`` from :meth:`LyapunovBlocks.weighted_error`.
        b: ``(n,)`` leader weights :math:`b_i` (diagonal of :math:`\bar B`, 1 if follower
            i hears the leader, else 0).
        out: Optional ``(m,)`` float64 array to write into.

    Returns:
        ``(m,)`` :math:`\mathbb{B}_2^T P \mathbb{E}`.

    Raises:
        DimensionError: If the shapes do not fit.
    """
    S = np.asarray(S, dtype=float)
    b = np.asarray(b, dtype=float)
    if S.ndim != 2 or b.shape != (S.shape[0],):
        raise DimensionError(
            f"S must have shape (n, m) and b shape (n,), got S{S.shape} and b{b.shape}"
        )
    out = _v.output(out, (S.shape[1],))
    np.matmul(b, S, out=out)
    return out


def residual_set_radius(blocks: LyapunovBlocks, chi0: float) -> float:
    r"""Radius of the residual set of Theorem 4 (eq. (62), Remark 7).

    .. math:: \lVert\mathbb{E}\rVert \le 2\,\frac{\lambda_{max}(P)}{\lambda_{min}(Q)}\,\chi_0

    Args:
        blocks: P and Q from :func:`solve_lyapunov_blocks`.
        chi0: :math:`\chi_0 = \sup_t \lVert\chi\rVert` (61), >= 0.

    Returns:
        The radius.

    Raises:
        ConfigError: If ``chi0`` is not a finite number >= 0.
    """
    chi0 = _v.real(chi0, "chi0", 0)
    return 2.0 * blocks.lambda_max() * chi0 / blocks.lambda_min_q()
