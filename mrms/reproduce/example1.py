"""Example 1 of the paper: λmax(P) over Kp × Kv with Q = 5 I (its Figure 1).

P solves ``P 𝔸 + 𝔸ᵀ P = −Q`` exactly (:func:`mrms.control.lyapunov.lyap_paper`).
The paper says it used MATLAB's ``P = lyap(A, Q)``, which solves the
transposed equation ``A X + X Aᵀ + Q = 0``; for this 2×2 companion matrix and
``Q = q I`` both have the same eigenvalues, so Figure 1 is the same under
either reading (checked numerically in :func:`example1_table`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mrms.control.lyapunov import example1_grid
from mrms.results._atomic import atomic_write_text

__all__ = ["EXAMPLE1_KP", "EXAMPLE1_KV", "example1_table", "plot_example1", "write_example1_csv"]

EXAMPLE1_KP = np.round(np.arange(1, 101) * 0.1, 10)  # 0.1:0.1:10
EXAMPLE1_KV = np.round(np.arange(1, 11) * 0.1, 10)   # 0.1:0.1:1
EXAMPLE1_Q = 5.0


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
