r"""What event-triggered sending costs in accuracy, bounded a priori.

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
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["impulse_l1", "information_bound", "oracle_sync_bound"]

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
