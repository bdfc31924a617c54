"""What the paper reports, to compare against (see shared/paper-notes.md)."""

from __future__ import annotations

__all__ = ["PAPER_TABLE1", "PAPER_TABLE1_KP"]

#: Table 1 gains Kp = 0.5:0.5:6 (Kv = 10).
PAPER_TABLE1_KP: tuple[float, ...] = tuple(0.5 * k for k in range(1, 13))

#: Table 1: ‖𝔼‖ over 10 ≤ t ≤ 20 s for each Kp (the norm is not defined in the paper).
PAPER_TABLE1: tuple[float, ...] = (
    97.0807, 4.6594, 0.0936, 0.0314, 0.0287, 0.0283, 0.0292, 0.0305, 0.0318, 0.0333, 0.0344,
    0.0354,
)
