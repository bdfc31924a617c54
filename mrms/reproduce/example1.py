"""Example 1 of the paper: λmax(P) over Kp × Kv with Q = 5 I (its Figure 1).

P solves ``P 𝔸 + 𝔸ᵀ P = −Q`` exactly (:func:`lyap_paper`; the controller uses the
closed form :func:`mrms.control.lyapunov.solve_lyapunov_blocks`).
The paper says it used MATLAB's ``P = lyap(A, Q)``, which solves the
transposed equation ``A X + X Aᵀ + Q = 0``; for this 2×2 companion matrix and
``Q = q I`` both have the same eigenvalues, so Figure 1 is the same under
either reading (checked numerically in :func:`example1_table`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mrms import _validate as _v
from mrms.control.lyapunov import solve_lyapunov_blocks
from mrms.errors import DimensionError
from mrms.results._atomic import atomic_write_text

__all__ = [
    "EXAMPLE1_KP",
    "EXAMPLE1_KV",
    "example1_gains",
    "example1_grid",
    "example1_table",
    "lyap_matlab",
    "lyap_paper",
    "plot_example1",
    "write_example1_csv",
]

Example1Convention = Literal["exact", "matlab"]
_EXAMPLE1_CONVENTIONS: tuple[str, ...] = ("exact", "matlab")

EXAMPLE1_KP = np.round(np.arange(1, 101) * 0.1, 10)  # 0.1:0.1:10
EXAMPLE1_KV = np.round(np.arange(1, 11) * 0.1, 10)   # 0.1:0.1:1
EXAMPLE1_Q = 5.0


def _square_pair(A: ArrayLike, Q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    a = np.asarray(A, dtype=float)
    q = np.asarray(Q, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or q.shape != a.shape:
        raise DimensionError(
            f"A must be square and Q of the same shape, got A{a.shape} and Q{q.shape}"
        )
    return a, q


def lyap_matlab(A: ArrayLike, Q: ArrayLike) -> NDArray[np.float64]:
    r"""MATLAB's ``lyap(A, Q)``: X with :math:`AX + XA^T + Q = 0`.

    This is what the paper's Example 1 literally calls; it is the P of the paper only if
    :math:`\mathbb{A}` is replaced by its transpose (or is symmetric).

    Args:
        A: ``(N, N)`` matrix.
        Q: ``(N, N)`` matrix.

    Returns:
        ``(N, N)`` X.

    Raises:
        DimensionError: If the shapes do not fit.
    """
    a, q = _square_pair(A, Q)
    import scipy.linalg

    return scipy.linalg.solve_continuous_lyapunov(a, -q)


def lyap_paper(A: ArrayLike, Q: ArrayLike) -> NDArray[np.float64]:
    r"""The paper's P: :math:`PA + A^TP = -Q` (Theorem 4), via SciPy.

    ``scipy.linalg.solve_continuous_lyapunov(a, q)`` solves :math:`aX + Xa^H = q`, so
    this is ``solve_continuous_lyapunov(A.T, -Q)``.

    Args:
        A: ``(N, N)`` matrix.
        Q: ``(N, N)`` matrix.

    Returns:
        ``(N, N)`` P.

    Raises:
        DimensionError: If the shapes do not fit.
    """
    a, q = _square_pair(A, Q)
    import scipy.linalg

    return scipy.linalg.solve_continuous_lyapunov(a.T, -q)


def example1_gains() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The gains of Example 1: ``Kp = 0.1:0.1:10`` (100 values), ``Kv = 0.1:0.1:1`` (10)."""
    return np.arange(1, 101) / 10.0, np.arange(1, 11) / 10.0


def _positive_vector(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise DimensionError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    return _v.reals(arr, name, 0.0, low_open=True)


def example1_grid(
    kp_values: ArrayLike,
    kv_values: ArrayLike,
    q: float = 5.0,
    convention: Example1Convention = "exact",
) -> NDArray[np.float64]:
    r""":math:`\lambda_{max}(P)` over a grid of scalar gains (Example 1, Figure 1).

    :math:`A = [[0, 1], [-k_p, -k_v]]`, :math:`Q = qI_2`.

    Args:
        kp_values: 1-D array of :math:`k_p` values (Example 1: 0.1:0.1:10).
        kv_values: 1-D array of :math:`k_v` values (Example 1: 0.1:0.1:1).
        q: Q = q I (Example 1: 5).
        convention: ``"exact"``: P of :math:`PA + A^TP = -Q` (closed form of
            :func:`solve_lyapunov_blocks`); ``"matlab"``: the literal ``lyap(A, Q)`` of
            the paper, i.e. :math:`AX + XA^T + Q = 0` (:func:`lyap_matlab` per point).

    Returns:
        ``(len(kp_values), len(kv_values))`` array of :math:`\lambda_{max}`.

    Raises:
        DimensionError: If a value list is not 1-D and non-empty.
        ConfigError: If a value is not a finite number > 0, or ``convention`` is unknown.
    """
    kp = _positive_vector("kp_values", kp_values)
    kv = _positive_vector("kv_values", kv_values)
    q = _v.real(q, "q", 0.0, low_open=True)
    _v.choice(convention, "convention", _EXAMPLE1_CONVENTIONS)
    if convention == "exact":
        blocks = solve_lyapunov_blocks(kp[:, None], kv[None, :], q, q)
        return np.array(blocks.block_eigenvalues()[1])
    out = np.empty((kp.size, kv.size))
    qm = q * np.eye(2)
    for i, k in enumerate(kp):
        for j, c in enumerate(kv):
            x = lyap_matlab(np.array([[0.0, 1.0], [-k, -c]]), qm)
            out[i, j] = np.linalg.eigvalsh(0.5 * (x + x.T))[-1]
    return out


def example1_table() -> tuple[np.ndarray, float]:
    """λmax(P) on the grid, shape (100, 10), and max |exact − MATLAB-lyap| of λmax."""
    exact = example1_grid(EXAMPLE1_KP, EXAMPLE1_KV, q=EXAMPLE1_Q, convention="exact")
    matlab = example1_grid(EXAMPLE1_KP, EXAMPLE1_KV, q=EXAMPLE1_Q, convention="matlab")
    return exact, float(np.max(np.abs(exact - matlab)))


def write_example1_csv(path: Path) -> np.ndarray:
    """Write ``kp,kv,lambda_max_p`` rows (the exact P) and return the grid."""
    lam, _ = example1_table()
    lines = ["kp,kv,lambda_max_p"]
    for i, kp in enumerate(EXAMPLE1_KP):
        for j, kv in enumerate(EXAMPLE1_KV):
            lines.append(f"{kp:.1f},{kv:.1f},{lam[i, j]:.12g}")
    atomic_write_text(path, "\n".join(lines) + "\n")
    return lam


def plot_example1(lam: np.ndarray, path: Path) -> None:
    """Figure 1 counterpart: λmax(P) against Kp, one curve per Kv (log scale)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    cmap = __import__("matplotlib").colormaps["viridis"]
    for j, kv in enumerate(EXAMPLE1_KV):
        ax.plot(EXAMPLE1_KP, lam[:, j], color=cmap(j / (len(EXAMPLE1_KV) - 1)),
                label=f"Kv={kv:.1f}")
    ax.set_yscale("log")
    ax.set_xlabel("Kp")
    ax.set_ylabel("λmax(P)")
    ax.set_title("Example 1: λmax(P) with Q = 5I (P A + Aᵀ P = −Q)")
    ax.legend(ncol=2, fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
