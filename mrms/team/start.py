"""Where the followers start: the seeded offsets from the leader's initial state.

One function for the simulator (:meth:`mrms.sim.Simulator.initial_state`) and for the
arm-aware defaults (:mod:`mrms.control.tuning`, which sizes the start transient from
the very offsets a run will have).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["start_offsets"]

FloatArray = NDArray[np.float64]


def start_offsets(n: int, s_leader: FloatArray, lower: FloatArray, upper: FloatArray, *,
                  offset: float, seed: int, velocity: float = 0.0
                  ) -> tuple[FloatArray, FloatArray]:
    """Followers' initial joint coordinates and velocity offsets, shapes ``(n, m)``.

    Follower i, joint k starts at ``s_leader_k + offset · σ_ik · μ_ik`` with seeded signs
    ``σ`` and magnitudes ``μ`` in ``[0.5, 1]`` (``numpy.random.default_rng(seed)``: signs
    drawn first, then magnitudes), clipped 2 % of the range inside finite limits, and
    moves at the leader's velocity plus ``velocity · σ_ik · μ_ik``.

    Returns:
        ``(s0, dv)``: the coordinates ``(n, m)`` and the velocity offsets ``(n, m)``.
    """
    m = int(np.asarray(s_leader).shape[0])
    rng = np.random.default_rng(seed)
    signs = rng.choice([-1.0, 1.0], size=(n, m))
    mags = rng.uniform(0.5, 1.0, size=(n, m))
    s0 = np.asarray(s_leader, dtype=float)[None, :] + offset * signs * mags
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    pad = 0.02 * np.where(np.isfinite(hi - lo), hi - lo, 0.0)
    s0 = np.clip(s0, lo + pad, hi - pad)
    return s0, velocity * signs * mags
