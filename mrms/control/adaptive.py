r"""Adaptive weight laws with projection onto a Frobenius ball (paper eqs. (42)-(45)).

The paper's laws for the follower weights :math:`\hat\Xi = \mathrm{diag}(\hat\theta_i)`
and the leader estimator :math:`\hat\theta_l` are

.. math::

    \dot{\hat\Xi} = -\tfrac{1}{\Gamma_f} \mathbb{B}_1^T P \mathbb{E}\,
        [\phi_1^T, \dots, \phi_n^T]
        - \tfrac{c_f}{\Gamma_f} \tfrac{\hat H^T \mathbb{B}_1^T P \mathbb{E}}{M^2} \hat\Xi
        \qquad (42)

    c_f = 1 \text{ if } \lVert\hat\Xi\rVert_F = M \text{ and }
        \hat H^T \mathbb{B}_1^T P \mathbb{E} > 0, \text{ else } 0 \qquad (43)

and (44)/(45) likewise for :math:`\hat\theta_l` with :math:`\mathbb{B}_2`
(:math:`\hat H = [\hat\theta_1\phi_1; \dots; \hat\theta_n\phi_n]`; (45) tests
:math:`\lVert\hat\Xi\rVert` where it means :math:`\lVert\hat\theta_l\rVert`).

Write the first term (the unprojected derivative, here ``grad``) as
:math:`G = -r\, g\, \phi^T` with the rate :math:`r > 0` and :math:`g = \mathbb{B}_1^T P
\mathbb{E}`. Then :math:`\langle \hat\Xi, G\rangle_F = -r\, \phi^T \hat\Xi^T g = -r\,
\hat H^T g`, so the printed condition :math:`\hat H^T g > 0` is
:math:`\langle\hat\Xi, G\rangle_F < 0`: the update already points *into* the ball, and
(42) adds :math:`\langle\hat\Xi, G\rangle_F \hat\Xi / M^2`, i.e. pushes further in. When
the update points outward, :math:`c_f = 0` and nothing stops
:math:`\lVert\hat\Xi\rVert_F` from exceeding M, so the printed law does not keep the bound
of Assumption 4. (It is exactly the standard projection for the opposite sign of
:math:`G`: a sign slip.) :func:`projected_update` therefore implements the standard
projection (Ioannou & Sun, *Robust Adaptive Control*, Sec. 4.11.3):

.. math::

    \dot\theta = G - \frac{\langle\theta, G\rangle_F}{\lVert\theta\rVert_F^2}\,\theta
    \quad\text{if } \lVert\theta\rVert_F \ge M \text{ and } \langle\theta, G\rangle_F > 0,
    \qquad \dot\theta = G \text{ otherwise,}

which removes the outward radial component so that
:math:`\tfrac{d}{dt}\lVert\theta\rVert_F^2 \le 0` on the boundary; with
:math:`\lVert\theta^*\rVert_F \le M` it also keeps the term
:math:`\mathrm{tr}(\text{correction}\cdot\tilde\theta^T)` of (56)-(58) of the right sign.
:func:`paper_literal_projection` keeps the printed law for comparison. In discrete time
an explicit step can still overshoot the ball by :math:`O(\Delta t^2)`;
:func:`clip_to_ball` rescales back onto it.

Everything is batched over a leading axis ``B`` (followers): each ``theta[b]`` is
projected onto its own ball of radius ``radius`` (a scalar or one radius per follower,
Assumption 4's :math:`M_{\theta_i}`). The paper projects the block-diagonal
:math:`\hat\Xi` jointly with :math:`M_{\theta_I} = \max_i M_{\theta_i}`; to reproduce that,
pass the C-contiguous ``(n, m, q)`` weights reshaped (a view) to ``(1, n*m, q)``, whose
Frobenius norm is that of :math:`\hat\Xi`.

Learning rate: :math:`V` (51) contains :math:`\tfrac12\Gamma\lVert\tilde\theta\rVert^2`,
so (42)/(44) update with rate :math:`1/\Gamma`; :func:`learning_rate` also offers reading
:math:`\Gamma` as the rate itself (see ``paper-notes.md``, "The adaptive laws").
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mrms import _validate as _v
from mrms.control import _serial
from mrms.errors import DimensionError

__all__ = [
    "BOUNDARY_RTOL",
    "CLIP_GATE",
    "clip_to_ball",
    "learning_rate",
    "paper_literal_projection",
    "projected_update",
    "squared_norm",
    "weight_derivative",
]

RateConvention = Literal["inverse", "direct"]
_CONVENTIONS: tuple[str, ...] = ("direct", "inverse")

#: Relative tolerance below the radius at which a weight counts as "on the boundary".
BOUNDARY_RTOL: float = 1e-9
#: A weight set with ``‖θ‖² <= CLIP_GATE · M²`` is certainly inside its ball, so
#: :func:`clip_to_ball` (which rescales when ``‖θ‖² > M²``) can be skipped without
#: computing its norms again; the margin covers the rounding of the two sums.
CLIP_GATE: float = 1.0 - 1e-9


def squared_norm(x: NDArray[np.float64]) -> float:
    """``‖x‖²`` (sum of squares of every entry) on the calling thread.

    ``np.vdot``/``np.dot`` call OpenBLAS, which runs a dot product of more than 10,000
    entries on all its threads: on a loaded 2-core machine that took 4 ms against 4 µs
    at 10,000 entries (the full-layout weights of panda9's team have 11,025). This is
    :func:`mrms.control._serial.square_sum`: ``np.vdot`` up to 10,000 entries, pieces
    below that above. For contiguous ``x`` (views of the simulator's state) no array is
    allocated.
    """
    return _serial.square_sum(x)


def learning_rate(gamma: float, convention: RateConvention) -> float:
    r"""The adaptation rate r multiplying the first term of (42)/(44).

    Args:
        gamma: The paper's :math:`\Gamma_f` or :math:`\Gamma_l` (> 0, finite).
        convention: ``"inverse"``: :math:`r = 1/\Gamma`, the paper's literal reading,
            since :math:`V` (51) contains :math:`\tfrac12\Gamma\lVert\tilde\theta\rVert_F^2`
            (Γ = 20 gives 0.05). ``"direct"``: :math:`r = \Gamma` (Γ read as the rate).

    Returns:
        The rate r > 0.

    Raises:
        ConfigError: If ``gamma`` is not a finite number > 0 or ``convention`` is unknown.
    """
    g = _v.real(gamma, "gamma (the adaptation gain Γ)", 0, low_open=True)
    _v.choice(convention, "convention", _CONVENTIONS)
    return 1.0 / g if convention == "inverse" else g


def _radius_sq(radius: ArrayLike, batch: int) -> NDArray[np.float64]:
    r = np.asarray(radius, dtype=float)
    if r.ndim == 0:
        r = np.full(batch, float(r))
    elif r.shape != (batch,):
        raise DimensionError(
            f"radius must be a number or have shape (B={batch},) (one M_theta per follower), "
            f"got shape {r.shape}"
        )
    if not np.all(np.isfinite(r)) or np.any(r <= 0.0):
        _v.reals(radius, "radius", 0, low_open=True)  # raises, naming the bad M_theta
    return r * r


def _check_pair(
    theta: ArrayLike, grad: ArrayLike, out: NDArray[np.float64] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    theta = np.asarray(theta, dtype=float)
    grad = np.asarray(grad, dtype=float)
    if theta.ndim != 3:
        raise DimensionError(f"theta must have shape (B, p, q), got {theta.shape}")
    if grad.shape != theta.shape:
        raise DimensionError(f"grad must have the shape of theta {theta.shape}, got {grad.shape}")
    if out is None:
        out = grad.copy()
    else:
        _v.output(out, theta.shape)
        if np.shares_memory(out, theta):
            raise DimensionError("out must not share memory with theta (it may be grad)")
        if out is not grad:
            np.copyto(out, grad)
    return theta, grad, out


def weight_derivative(
    pe: ArrayLike,
    phi: ArrayLike,
    rate: float,
    mask: NDArray[np.bool_] | None = None,
    out: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    r"""Unprojected weight derivative, the first term of (42) (or (44)), per follower.

    .. math:: G_b = -r\, g_b\, \phi_b^T

    For the followers, :math:`g_b` is follower b's block of :math:`\mathbb{B}_1^T P
    \mathbb{E} = -H^T S` (:func:`mrms.control.lyapunov.b1t_p_e`); note the transpose:
    it mixes the errors of the followers that listen to b. For the leader estimator
    (44) use ``B = 1`` and :math:`g = \mathbb{B}_2^T P \mathbb{E}`
    (:func:`mrms.control.lyapunov.b2t_p_e`).

    Args:
        pe: ``(B, p)`` the vectors :math:`g_b`.
        phi: ``(B, q)`` the regressors :math:`\phi_b` (network features).
        rate: Adaptation rate r from :func:`learning_rate`.
        mask: Optional boolean ``(p, q)`` block mask of a per-joint network
            (:attr:`mrms.control.rbf.RBFNetwork.mask`); the derivative is zeroed off
            the blocks so block-diagonal weights stay block diagonal.
        out: Optional ``(B, p, q)`` float64 array to write into.

    Returns:
        ``(B, p, q)`` derivative G (``out`` if given), to pass to :func:`projected_update`.

    Raises:
        DimensionError: If the shapes do not fit.
    """
    pe = np.asarray(pe, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if pe.ndim != 2 or phi.ndim != 2 or pe.shape[0] != phi.shape[0]:
        raise DimensionError(
            f"pe must have shape (B, p) and phi (B, q) with the same B, got {pe.shape} "
            f"and {phi.shape}"
        )
    shape = (pe.shape[0], pe.shape[1], phi.shape[1])
    if mask is not None and mask.shape != shape[1:]:
        raise DimensionError(f"mask must have shape {shape[1:]}, got {mask.shape}")
    out = _v.output(out, shape)
    np.multiply(pe[:, :, None], phi[:, None, :], out=out)
    np.multiply(out, -float(rate), out=out)
    if mask is not None:
        np.multiply(out, mask, out=out)
    return out


def projected_update(
    theta: ArrayLike,
    grad: ArrayLike,
    radius: ArrayLike,
    out: NDArray[np.float64] | None = None,
    *,
    boundary_rtol: float = BOUNDARY_RTOL,
) -> NDArray[np.float64]:
    r"""Standard projection of a weight derivative onto the Frobenius ball (fixes (42)-(45)).

    For each ``b``: if :math:`\lVert\theta_b\rVert_F \ge M_b (1 - \text{rtol})` and
    :math:`\langle\theta_b, G_b\rangle_F > 0`, return
    :math:`G_b - \langle\theta_b, G_b\rangle_F\, \theta_b / \lVert\theta_b\rVert_F^2`
    (tangential, so :math:`\tfrac{d}{dt}\lVert\theta_b\rVert^2 = 0`); otherwise
    :math:`G_b`. The correction is proportional to :math:`\theta_b`, so a block-diagonal
    (masked) :math:`\theta_b` and :math:`G_b` give a block-diagonal result.

    Args:
        theta: ``(B, p, q)`` current weights.
        grad: ``(B, p, q)`` unprojected derivative G (already times the rate), e.g.
            from :func:`weight_derivative`.
        radius: The bound M of Assumptions 4/5, a number or ``(B,)``.
        out: Optional ``(B, p, q)`` float64 output; may be ``grad`` (in place), not ``theta``.
        boundary_rtol: Relative tolerance below M at which the projection switches on.

    Returns:
        ``(B, p, q)`` projected derivative (``out`` if given).

    Raises:
        DimensionError: If the shapes do not fit.
        ConfigError: If a radius is not a finite number > 0.
    """
    theta, grad, out = _check_pair(theta, grad, out)
    r2 = _radius_sq(radius, theta.shape[0])
    sq = np.einsum("bpq,bpq->b", theta, theta)
    ip = np.einsum("bpq,bpq->b", theta, out)
    active = (sq >= r2 * (1.0 - boundary_rtol) ** 2) & (ip > 0.0)
    for b in np.flatnonzero(active):
        out[b] -= (ip[b] / sq[b]) * theta[b]
    return out


def paper_literal_projection(
    theta: ArrayLike,
    grad: ArrayLike,
    radius: ArrayLike,
    out: NDArray[np.float64] | None = None,
    *,
    boundary_rtol: float = BOUNDARY_RTOL,
) -> NDArray[np.float64]:
    r"""The projection exactly as printed in (42)/(43) (and (44)/(45)), for comparison.

    With :math:`G = -r g \phi^T` the first term of (42), :math:`\hat H^T g =
    -\langle\theta, G\rangle_F / r`, so (43)'s :math:`c_f = 1` iff
    :math:`\lVert\theta\rVert_F = M` and :math:`\langle\theta, G\rangle_F < 0`, and the
    second term of (42) equals :math:`c_f \langle\theta, G\rangle_F\, \theta / M^2`:

    .. math:: \dot\theta = G + c_f \frac{\langle\theta, G\rangle_F}{M^2}\, \theta.

    "= M" is read as :math:`\lVert\theta\rVert_F \ge M (1 - \text{rtol})`. This law does
    **not** keep :math:`\lVert\theta\rVert_F \le M`: an outward G at the boundary passes
    unchanged. Use :func:`projected_update`.

    Args:
        theta: ``(B, p, q)`` current weights.
        grad: ``(B, p, q)`` unprojected derivative G (already times the rate).
        radius: M, a number or ``(B,)``.
        out: Optional ``(B, p, q)`` float64 output; may be ``grad``, not ``theta``.
        boundary_rtol: Relative tolerance below M at which :math:`c_f` may switch on.

    Returns:
        ``(B, p, q)`` derivative of the printed law (``out`` if given).

    Raises:
        DimensionError: If the shapes do not fit.
        ConfigError: If a radius is not a finite number > 0.
    """
    theta, grad, out = _check_pair(theta, grad, out)
    r2 = _radius_sq(radius, theta.shape[0])
    sq = np.einsum("bpq,bpq->b", theta, theta)
    ip = np.einsum("bpq,bpq->b", theta, out)
    active = (sq >= r2 * (1.0 - boundary_rtol) ** 2) & (ip < 0.0)  # (43): H^T B1^T P E > 0
    for b in np.flatnonzero(active):
        out[b] += (ip[b] / r2[b]) * theta[b]
    return out


def clip_to_ball(theta: NDArray[np.float64], radius: ArrayLike) -> NDArray[np.float64]:
    r"""Rescale, in place, every weight matrix outside the ball of radius M onto its sphere.

    The discrete-time companion of :func:`projected_update`: after an explicit step,
    :math:`\theta_b \leftarrow \theta_b\, M_b / \lVert\theta_b\rVert_F` where the bound is
    exceeded (the result has norm M up to rounding).

    Args:
        theta: ``(B, p, q)`` float64 weights, modified in place.
        radius: M, a number or ``(B,)``.

    Returns:
        ``theta`` itself.

    Raises:
        TypeError: If ``theta`` is not a writeable float64 ndarray.
        DimensionError: If ``theta`` is not 3-D or ``radius`` has the wrong shape.
        ConfigError: If a radius is not a finite number > 0.
    """
    if not isinstance(theta, np.ndarray) or theta.dtype != np.float64 or not theta.flags.writeable:
        raise TypeError("theta must be a writeable float64 numpy array (it is clipped in place)")
    if theta.ndim != 3:
        raise DimensionError(f"theta must have shape (B, p, q), got {theta.shape}")
    r2 = _radius_sq(radius, theta.shape[0])
    sq = np.einsum("bpq,bpq->b", theta, theta)
    for b in np.flatnonzero(sq > r2):
        theta[b] *= math.sqrt(r2[b] / sq[b])
    return theta
