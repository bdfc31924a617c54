r"""What the linear theory predicts for the network layer: trigger bounds, delays.

Event-triggered sending
-----------------------

With an absolute threshold ``δ`` (``network.trigger.threshold``), no delay and no
loss, a sender broadcasts at every step at which its state ``x_j = [q_j, q̇_j]`` has
drifted by ``δ`` or more from its last broadcast, so at the first evaluation of every
step each receiver's copy satisfies ``‖x_j − x̂_j‖ < δ``. The errors (11) the law
computes then differ from the true ones by

.. math:: \lVert e_i^{law} - e_i \rVert = \Big\lVert \sum_j a_{ij} (x_j - \hat x_j) \Big\rVert
          < \delta \sum_{j \ne 0} a_{ij} \qquad (\text{leader not triggered}),

:func:`information_bound`. For a law that cancels the dynamics (``oracle``: exact model
and leader acceleration) the follower deviations ``δ_i = q_i − q_l`` then obey, per
joint, ``δ̈ + k_v δ̇ + k_p δ = −u`` with ``u = H⁻¹ Ā (k_p Δ_p + k_v Δ_v)`` (``H⁻¹ b =
1``), ``|u| < U = ‖H⁻¹ Ā‖_∞ sqrt(k_p² + k_v²) δ``. With ``g`` the impulse response of
``1 / (s² + k_v s + k_p)``, after the transients ``|δ_i| ≤ ‖g‖₁ U`` and ``|δ̇_i| ≤
‖ġ‖₁ U``, and since ``𝔼 = (H ⊗ I)[δ; δ̇]``,

.. math:: \lVert\mathbb{E}\rVert \le \sqrt{n m}\, \lVert H\rVert_\infty\, U
          \sqrt{\lVert g\rVert_1^2 + \lVert \dot g\rVert_1^2},

:func:`oracle_sync_bound` (an input-to-state bound of the linear error system; the
``neuro`` law is not linear, so for it the study measures instead, ``docs/network.md``).
Both are for a sampled network whose law is evaluated at the send instants (Euler);
with RK4 the stages between them add the drift over half a step, ``δ + ½ dt max‖ẋ‖``.

Constant delays
---------------
With the same delay ``τ`` on every edge, the exact model and gains ``k_p``, ``k_v``,
the follower deviations obey (per joint, ``D = diag(H)``; a follower's own state is
live, its neighbours' and the leader's are ``τ`` old)

.. math:: s^2 H δ + c(s) (D - Ā e^{-sτ}) δ = -(1 - e^{-sτ}) (c(s) D 1 + κ s^2 b) x_l,
          \qquad c(s) = k_p + k_v s,

with ``κ = 0`` when the law knows the leader's acceleration now (``oracle``) and
``κ = 1`` when its feed-forward is the delayed one (a perfect leader estimator fed
the delayed leader state: the ``neuro`` law's ideal). :func:`delay_margin` sweeps
``s = iω`` for the smallest delay at which a root of the left side crosses the
imaginary axis (``det(−ω² H + c(iω)(D − z Ā)) = 0`` with ``|z| = 1``); for these
laws ``D − zĀ`` stays diagonally dominant and no crossing is found: the
disagreement dynamics are stable for every delay (as first-order consensus without
self-delay is, Münz, Papachristodoulou & Allgöwer, Automatica 2010). What a delay
costs is the right side: the leader's motion seen ``τ`` late.
:func:`delay_error` is the steady-state ``RMS ‖𝔼‖`` it forces for a sinusoidal
leader (each joint ``a_k sin(ω_k t + φ_k)``); it grows like ``τ`` for small delays.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["delay_error", "delay_margin", "impulse_l1", "information_bound",
           "oracle_sync_bound"]

FloatArray = NDArray[np.float64]


def information_bound(topology: Any, threshold: float, *, leader: bool = False) -> FloatArray:
    """``(n,)``: the bound ``δ Σ_j a_ij`` on ``‖e_i^law − e_i‖`` (plus ``b_i`` when the
    leader is triggered too)."""
    a = np.asarray(topology.adjacency, dtype=float).sum(axis=1)
    if leader:
        a = a + np.asarray(topology.leader_gains, dtype=float)
    return threshold * a


def impulse_l1(kp: float, kv: float) -> tuple[float, float]:
    """``(‖g‖₁, ‖ġ‖₁)`` of the impulse response ``g`` of ``1 / (s² + kv s + kp)``."""
    A = np.array([[0.0, 1.0], [-kp, -kv]])
    lam = np.linalg.eigvals(A)
    decay = float(-np.max(lam.real))
    if not decay > 0:
        return math.inf, math.inf
    T = 40.0 / decay
    n = 200_001
    t = np.linspace(0.0, T, n)
    w, V = np.linalg.eig(A)
    c = np.linalg.solve(V, np.array([0.0, 1.0]))
    x = (V[None, :, :] * (c * np.exp(np.outer(t, w)))[:, None, :]).sum(axis=2).real
    return (float(np.trapezoid(np.abs(x[:, 0]), t)), float(np.trapezoid(np.abs(x[:, 1]), t)))


def oracle_sync_bound(topology: Any, kp: float, kv: float, threshold: float,
                      dof: int) -> dict[str, float]:
    """The a-priori bound on ``‖𝔼‖`` of the oracle law under a threshold (module docstring).

    Returns:
        ``U`` (bound on the disturbance), ``g1``/``dg1`` (the L1 norms), ``sync``
        (the bound on ‖𝔼‖ after the transients).
    """
    H = np.asarray(topology.H, dtype=float)
    A = np.asarray(topology.adjacency, dtype=float)
    n = H.shape[0]
    HiA = np.linalg.solve(H, A)
    U = float(np.max(np.sum(np.abs(HiA), axis=1))) * math.hypot(kp, kv) * threshold
    g1, dg1 = impulse_l1(kp, kv)
    h = float(np.max(np.sum(np.abs(H), axis=1)))
    return {"U": U, "g1": g1, "dg1": dg1,
            "sync": math.sqrt(n * dof) * h * U * math.hypot(g1, dg1)}


def _matrices(topology: Any) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    H = np.asarray(topology.H, dtype=float)
    A = np.asarray(topology.adjacency, dtype=float)
    b = np.asarray(topology.leader_gains, dtype=float)
    return H, A, np.diag(np.diag(H)), b


def delay_margin(topology: Any, kp: float, kv: float, *, omega_max: float = 1e4,
                 points: int = 4000) -> float:
    """The smallest common delay [s] at which the linearized disagreement dynamics lose
    stability (``inf``: none found up to ``omega_max`` rad/s); see the module docstring."""
    import scipy.linalg

    H, A, D, _ = _matrices(topology)
    best = math.inf
    prev: NDArray[np.float64] | None = None
    ws = np.logspace(-4, math.log10(omega_max), points)
    for w in ws:
        c = kp + 1j * kv * w
        z = scipy.linalg.eigvals(-w * w * H + c * D, c * A)
        z = np.sort_complex(z[np.isfinite(z)])
        mod = np.abs(z) - 1.0
        if prev is not None and prev.shape == mod.shape:
            for k in np.flatnonzero(np.sign(prev) != np.sign(mod)):
                tau = float((-np.angle(z[k])) % (2 * math.pi) / w)
                best = min(best, tau)
        prev = mod
    return best


def delay_error(topology: Any, kp: float, kv: float, tau: float, amplitude: Any,
                omega: Any, *, delayed_feedforward: bool) -> float:
    """The steady-state windowed ``RMS ‖𝔼‖`` a common delay ``tau`` [s] forces for a
    leader ``a_k sin(ω_k t + φ_k)`` per joint (module docstring)."""
    H, A, D, b = _matrices(topology)
    one = np.ones(H.shape[0])
    total = 0.0
    for a, w in zip(np.atleast_1d(amplitude).tolist(), np.atleast_1d(omega).tolist(),
                    strict=True):
        s = 1j * w
        c = kp + kv * s
        z = np.exp(-s * tau)
        M = s * s * H + c * (D - A * z)
        rhs = -(1.0 - z) * (c * (D @ one) + (s * s * b if delayed_feedforward else 0.0)) * a
        delta = np.linalg.solve(M, rhs)
        e = H @ delta
        total += 0.5 * float(np.sum(np.abs(e) ** 2) * (1.0 + w * w))
    return math.sqrt(total)
