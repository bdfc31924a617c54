r"""Linearized stability of the neuro-agent law: one cubic per mode, and a bound on β.

The paper proves only that 𝔼 reaches a residual set (Theorem 4); it does not say for
which gains the closed loop is stable, and its Table 1 (97 at Kp = 0.5) suggests that
small Kp destabilizes. This module linearizes the closed loop (29), (37)–(39),
(42)–(44) about synchronization and says exactly when it is stable.

Derivation
    Follower i's true plant is :math:`M_i\ddot q_i + C_i\dot q_i + G_i = \tau_i` and the
    law applies :math:`\tau_i = C_0\dot q_i + G_0 + M_0 u_i` with
    :math:`u_i = \tau_{3i} - \hat\theta_i\phi_i` (38). Assume :math:`M_i^{-1}M_0 =
    \beta I` (exact for :class:`~mrms.plant.InertialScaling` with ``factor`` f:
    :math:`\beta = 1/f`; the paper's plant f = 0.8 gives β = 1.25) and drop what is
    of second order near synchronization or does not depend on the errors
    (:math:`C(q,\dot q)\dot q` terms, the gradient of the features times the small
    weights, the mismatch of gravity and of the leader's acceleration: they are
    inputs to the linear system, not part of its poles). Per joint, with
    :math:`E = H(Q - \mathbf 1 q_l)` (11) over the n followers, :math:`H = \bar L +
    \bar B`, :math:`b = \bar B\mathbf 1` (so :math:`H\mathbf 1 = b`) and (37)
    :math:`HT = b\,\hat a_l - K_pE - K_v\dot E`:

    .. math::

        \ddot E = H(\beta u - \mathbf 1\ddot q_l)
                = -\beta K_p E - \beta K_v \dot E - \beta H z + \beta b\,w + d(t),

    with :math:`z_i = \hat\theta_i\phi_i` (the compensators' outputs),
    :math:`w = \hat\theta_l\phi_l` (the leader estimate) and an input :math:`d(t)`.
    With frozen features :math:`\phi_i \approx \phi_i(x_i)` the updates (42), (44) give
    (rates :math:`r_f, r_l`: Γ or 1/Γ, :func:`mrms.control.adaptive.learning_rate`;
    :math:`S = P_{21}E + P_{22}\dot E`, :mod:`mrms.control.lyapunov`)

    .. math::

        \dot z = r_f c_f H^T S, \qquad \dot w = -r_l c_l\, b^T S, \qquad
        c_f = \lVert\phi_i\rVert^2,\; c_l = \lVert\phi_l\rVert^2,

    i.e. integral action. Differentiating once more,

    .. math::

        \dddot E = -\beta K_p\dot E - \beta K_v\ddot E - \beta\,G\,(P_{12}E + P_{22}\dot E),
        \qquad G = r_f c_f\,HH^T + r_l c_l\, bb^T.

    G is symmetric positive definite (H is nonsingular when every follower hears the
    leader through the graph), so with gains equal over the followers the system
    splits along the eigenvectors of G: each eigenvalue :math:`g` of G (called
    :math:`\gamma\mu` in the issue that asked for this) gives one mode

    .. math:: s^3 + \beta k_v s^2 + \beta(k_p + g\,p_{22})\,s + \beta g\,p_{12} = 0.

    (The one direction of weight space with :math:`-Hz + bw = 0`, weights shifted
    between the compensators and the estimator, has the eigenvalue 0 and no effect on
    𝔼.)

The β bound
    Routh–Hurwitz for :math:`s^3 + a_2s^2 + a_1s + a_0`: all :math:`a_k > 0` and
    :math:`a_2a_1 > a_0`, here :math:`\beta k_v(k_p + g\,p_{22}) > g\,p_{12}`, i.e.

    .. math:: \beta > \beta_{min} = \frac{g\,p_{12}}{k_v(k_p + g\,p_{22})}
        < \frac{p_{12}}{k_v\,p_{22}} = \frac{q_p}{q_p + k_p q_v} < 1

    (:math:`p_{12} = q_p/2k_p`, :math:`k_v p_{22} = p_{12} + q_v/2`). So a plant lighter
    than (or equal to) the nominal one (β ≥ 1) is stable for **every** kp, kv > 0 and
    every adaptation rate, and the paper's plant (β = 1.25) cannot blow up at small Kp.
    A heavier plant can: for any rate the mode is stable if β > :math:`q_p/(q_p + k_p
    q_v)`, with Q = 5 I that is 1/(1 + kp): at kp = 0.5 a plant up to 1.5× the nominal
    one, at kp = 2 up to 3×.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError, DimensionError

__all__ = [
    "LinearStability",
    "beta_bound",
    "closed_loop_matrix",
    "feature_energy",
    "linear_stability",
    "linear_stability_of",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LinearStability:
    """The linearized closed loop, mode by mode (see the module docstring).

    Arrays have shape ``(m, n)``: joint j, mode k (eigenvalue ``g[j, k]`` of
    :math:`G_j`, ascending); ``roots`` is ``(m, n, 3)`` and ``coefficients``
    ``(m, n, 4)`` = ``[1, β kv, β (kp + g p22), β g p12]``.

    Attributes:
        beta: :math:`M^{-1}M_0` (true plant lighter than nominal: β > 1).
        g: Mode gains, the eigenvalues of ``r_f c_f H Hᵀ + r_l c_l b bᵀ``.
        coefficients: The characteristic polynomials.
        roots: Their roots [1/s].
        beta_min: Routh–Hurwitz bound: mode stable iff ``beta > beta_min``.
        beta_min_any_rate: ``p12 / (kv p22)`` per joint, shape ``(m,)``: the bound for
            any adaptation rate (the supremum of ``beta_min`` over g).
    """

    beta: float
    g: FloatArray
    coefficients: FloatArray
    roots: NDArray[np.complex128]
    beta_min: FloatArray
    beta_min_any_rate: FloatArray

    @property
    def hurwitz(self) -> bool:
        """True when every mode's cubic has all roots in the open left half-plane."""
        return bool(np.all(self.beta > self.beta_min) and np.all(self.coefficients > 0))

    @property
    def max_real(self) -> float:
        """The largest real part of any root [1/s] (< 0: stable; its size: the slowest decay)."""
        return float(np.max(self.roots.real))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready numbers (roots as [re, im] pairs)."""
        return {"beta": self.beta, "hurwitz": self.hurwitz, "max_real": self.max_real,
                "g": self.g.tolist(), "beta_min": self.beta_min.tolist(),
                "beta_min_any_rate": self.beta_min_any_rate.tolist(),
                "roots": np.stack([self.roots.real, self.roots.imag], -1).tolist()}


def beta_bound(kp: ArrayLike, kv: ArrayLike, g: ArrayLike, p12: ArrayLike,
               p22: ArrayLike) -> FloatArray:
    r"""Routh–Hurwitz bound :math:`\beta_{min} = g p_{12} / (k_v (k_p + g p_{22}))`.

    The mode :math:`s^3 + \beta k_v s^2 + \beta(k_p + g p_{22})s + \beta g p_{12}` is
    Hurwitz iff :math:`\beta > \beta_{min}` (for :math:`k_p, k_v, g, p_{12}, p_{22} > 0`).
    Arguments broadcast.
    """
    kp, kv, g = np.asarray(kp, float), np.asarray(kv, float), np.asarray(g, float)
    p12, p22 = np.asarray(p12, float), np.asarray(p22, float)
    return np.asarray(g * p12 / (kv * (kp + g * p22)), dtype=float)


def _uniform(name: str, a: FloatArray) -> FloatArray:
    """Per-joint values of an ``(n, m)`` gain that must not vary over the followers."""
    if not np.allclose(a, a[:1], rtol=1e-12, atol=0.0):
        raise ConfigError(
            f"{name} differs between followers; the modal analysis needs the same {name} "
            "for every follower on a joint (closed_loop_matrix handles any diagonal gains)")
    return np.asarray(a[0], dtype=float)


def _check_graph(H: ArrayLike, b: ArrayLike) -> tuple[FloatArray, FloatArray]:
    H, b = np.asarray(H, dtype=float), np.asarray(b, dtype=float)
    if H.ndim != 2 or H.shape[0] != H.shape[1] or b.shape != (H.shape[0],):
        raise DimensionError(f"H must be (n, n) and b (n,), got {H.shape} and {b.shape}")
    return H, b


def _mode_matrix(H: FloatArray, b: FloatArray, rate_f: float, c_f: float, rate_l: float,
                 c_l: float) -> FloatArray:
    return rate_f * c_f * (H @ H.T) + rate_l * c_l * np.outer(b, b)


def linear_stability(kp: ArrayLike, kv: ArrayLike, p12: ArrayLike, p22: ArrayLike, *,
                     beta: float, H: ArrayLike, b: ArrayLike, rate_f: float,
                     c_f: ArrayLike, rate_l: float, c_l: ArrayLike) -> LinearStability:
    """The per-mode cubics of the linearized neuro law, their roots and the β bound.

    Args:
        kp, kv: Gains, ``(n, m)`` (equal over the followers on each joint), ``(m,)``
            or scalars.
        p12, p22: Lyapunov blocks of the same shape (:class:`~mrms.control.lyapunov.
            LyapunovBlocks`).
        beta: :math:`M^{-1}M_0` (> 0).
        H, b: ``L̄ + B̄`` (n, n) and the leader gains (n,).
        rate_f, rate_l: Adaptation rates of the compensators and the estimator (>= 0).
        c_f, c_l: ``‖φ‖²`` of a follower's and of the estimator's features (per joint
            ``(m,)`` or a scalar; :func:`feature_energy`).

    Returns:
        The :class:`LinearStability`.

    Raises:
        ConfigError: A non-positive β or gain, negative rates or energies, or gains
            that differ between followers.
        DimensionError: H and b do not fit.
    """
    beta = _v.real(beta, "beta", 0, low_open=True)
    H, b = _check_graph(H, b)
    n = H.shape[0]
    arrays = {}
    for name, value in (("kp", kp), ("kv", kv), ("p12", p12), ("p22", p22)):
        a = np.atleast_1d(_v.reals(value, name, 0, low_open=True, ndim=2))
        arrays[name] = _uniform(name, a) if a.ndim == 2 else a
    m = max(a.shape[0] for a in arrays.values())
    cf = np.broadcast_to(np.atleast_1d(_v.reals(c_f, "c_f", 0, ndim=1)), (m,))
    cl = np.broadcast_to(np.atleast_1d(_v.reals(c_l, "c_l", 0, ndim=1)), (m,))
    for name, value in (("rate_f", rate_f), ("rate_l", rate_l)):
        _v.real(value, name, 0)
    kp_, kv_, p12_, p22_ = (np.broadcast_to(arrays[k], (m,))
                            for k in ("kp", "kv", "p12", "p22"))
    g = np.stack([np.linalg.eigvalsh(_mode_matrix(H, b, rate_f, cf[j], rate_l, cl[j]))
                  for j in range(m)])                                   # (m, n)
    K = lambda a: np.broadcast_to(a[:, None], (m, n))  # noqa: E731 - per joint -> (m, n)
    coeffs = np.stack([np.ones((m, n)), beta * K(kv_), beta * (K(kp_) + g * K(p22_)),
                       beta * g * K(p12_)], axis=-1)
    roots = np.array([[np.roots(coeffs[j, k]) for k in range(n)] for j in range(m)])
    bmin = beta_bound(K(kp_), K(kv_), g, K(p12_), K(p22_))
    return LinearStability(beta=beta, g=g, coefficients=coeffs,
                           roots=roots.astype(np.complex128), beta_min=bmin,
                           beta_min_any_rate=p12_ / (kv_ * p22_))


def closed_loop_matrix(kp: ArrayLike, kv: ArrayLike, p12: ArrayLike, p22: ArrayLike, *,
                       beta: float, H: ArrayLike, b: ArrayLike, rate_f: float, c_f: float,
                       rate_l: float, c_l: float) -> FloatArray:
    r"""The linearized closed loop of one joint as a first-order system.

    State ``x = [E (n), Ė (n), z (n), w]`` (the joint's position synchronization
    errors, their rates, the compensators' outputs and the leader estimate), ``ẋ = A x``
    (plus inputs that do not depend on x):

    .. math::

        \ddot E = -\beta K_pE - \beta K_v\dot E - \beta Hz + \beta b w, \quad
        \dot z = r_f c_f H^T S, \quad \dot w = -r_l c_l b^T S, \quad
        S = P_{12}E + P_{22}\dot E.

    Unlike :func:`linear_stability` the gains may differ between followers. Its
    eigenvalues are the roots of every mode's cubic plus one 0 (module docstring).

    Args:
        kp, kv, p12, p22: This joint's values per follower, ``(n,)`` or scalars.
        beta, H, b, rate_f, c_f, rate_l, c_l: As in :func:`linear_stability` (scalars).

    Returns:
        ``A``, shape ``(3n + 1, 3n + 1)``.
    """
    H, b = _check_graph(H, b)
    n = H.shape[0]
    kp_, kv_, p12_, p22_ = (np.broadcast_to(np.asarray(a, dtype=float), (n,))
                            for a in (kp, kv, p12, p22))
    A = np.zeros((3 * n + 1, 3 * n + 1))
    e, de, z, w = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n), 3 * n
    A[e, de] = np.eye(n)
    A[de, e] = -beta * np.diag(kp_)
    A[de, de] = -beta * np.diag(kv_)
    A[de, z] = -beta * H
    A[de, w] = beta * b
    A[z, e] = rate_f * c_f * H.T * p12_[None, :]
    A[z, de] = rate_f * c_f * H.T * p22_[None, :]
    A[w, e] = -rate_l * c_l * b * p12_
    A[w, de] = -rate_l * c_l * b * p22_
    return A


def feature_energy(net: Any, x: ArrayLike) -> FloatArray:
    """``‖φ(x)‖²`` per output joint, averaged over the rows of ``x``, shape ``(m,)``.

    For a per-joint network only joint j's block of features drives output j
    (:attr:`~mrms.control.rbf.RBFNetwork.mask`).

    Args:
        net: An :class:`~mrms.control.rbf.RBFNetwork`.
        x: Inputs ``(B, input_dim)`` (e.g. zero errors, or samples of the leader's state).
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    phi = np.array(net.features(x), copy=True)                         # (B, N)
    sq = phi**2
    mask = getattr(net, "mask", None)
    m = int(net.output_dim) if hasattr(net, "output_dim") else (
        mask.shape[0] if mask is not None else 1)
    if mask is None:
        return np.full(m, float(np.mean(np.sum(sq, axis=1))))
    return np.mean(sq @ np.asarray(mask, dtype=float).T, axis=0)


def linear_stability_of(controller: Any, *, beta: float,
                        leader_states: ArrayLike | None = None,
                        kp: ArrayLike | None = None) -> LinearStability:
    """:func:`linear_stability` of a bound :class:`~mrms.control.NeuroSyncController`.

    The compensators' feature energy is taken at zero error (the paper's error inputs;
    with state inputs, at the leader's states), the estimator's is averaged over
    ``leader_states`` (rows ``[s_l, q̇_l]``; default: the leader's home at rest).

    Args:
        controller: A neuro law after ``bind(team)``.
        beta: :math:`M^{-1}M_0` of the followers' plants (``1 / factor`` for
            :class:`~mrms.plant.InertialScaling`).
        leader_states: Samples of the estimator's input ``(B, 2m)``.
        kp: Analyse this Kp instead of the controller's (same Kv, Q, networks, rates;
            for a Kp sweep without building one controller per value).

    Raises:
        ConfigError: The controller is not a bound neuro law.
    """
    if getattr(controller, "net_l", None) is None or getattr(controller, "blocks", None) is None:
        raise ConfigError("linear_stability_of needs a NeuroSyncController after bind(team)")
    team = controller.team
    m = team.nv
    if leader_states is None:
        leader_states = np.r_[np.asarray(team.leader.s_home, dtype=float), np.zeros(m)][None]
    xl = np.atleast_2d(np.asarray(leader_states, dtype=float))
    if xl.shape[1] != 2 * m:
        raise DimensionError(f"leader_states must have 2m = {2 * m} columns, got {xl.shape}")
    nn_input = getattr(controller.config, "nn_input", "error")
    zero_err = np.zeros((1, 2 * m))
    x_f = {"error": zero_err, "state": xl,
           "both": np.hstack([np.zeros((xl.shape[0], 2 * m)), xl])}[nn_input]
    blocks, gain = controller.blocks, controller.kp
    if kp is not None:
        from mrms.control.lyapunov import solve_lyapunov_blocks

        gain = np.broadcast_to(np.asarray(kp, dtype=float), controller.kv.shape)
        blocks = solve_lyapunov_blocks(gain, controller.kv, blocks.q_p, blocks.q_v,
                                       q_pv=blocks.q_pv)
    return linear_stability(
        gain, controller.kv, blocks.p12, blocks.p22, beta=beta,
        H=team.topology.H, b=controller.b, rate_f=controller.rate_f,
        c_f=feature_energy(controller.net_f, x_f), rate_l=controller.rate_l,
        c_l=feature_energy(controller.net_l, xl))
