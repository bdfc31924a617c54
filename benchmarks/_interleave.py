"""Interleaved timing of two runs, shared by the benchmark scripts.

A ratio of two timings is only as good as the load they ran under: both runs of a
pair are timed back to back, the pair repeated, and the ratio taken within each pair
before the median (a load change between repetitions cancels out). Used by
``bench_network.py``, ``bench_network_python.py`` and ``bench_blas_trap.py``.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
from collections.abc import Callable
from typing import Any

#: A run: simulated duration [s] -> (seconds it took, whatever the caller keeps).
Run = Callable[[float], tuple[float, Any]]


@dataclasses.dataclass
class Pairs:
    """The timings of the interleaved repetitions of runs ``a`` and ``b``."""

    a: list[float] = dataclasses.field(default_factory=list)
    b: list[float] = dataclasses.field(default_factory=list)
    #: what the last repetition's runs returned besides their time
    last_a: Any = None
    last_b: Any = None

    def ratios(self) -> list[float]:
        """``b / a`` within each repetition."""
        return [tb / ta for ta, tb in zip(self.a, self.b, strict=True)]

    def speedups(self) -> list[float]:
        """``a / b`` within each repetition."""
        return [ta / tb for ta, tb in zip(self.a, self.b, strict=True)]


def interleave(run_a: Run, run_b: Run, duration: float, reps: int,
               warm_up: float = 0.05) -> Pairs:
    """``reps`` repetitions of ``run_a(duration)`` then ``run_b(duration)``, after one
    short warm-up run of each (imports, caches)."""
    run_a(min(duration, warm_up))
    run_b(min(duration, warm_up))
    pairs = Pairs()
    for _ in range(reps):
        ta, pairs.last_a = run_a(duration)
        tb, pairs.last_b = run_b(duration)
        pairs.a.append(ta)
        pairs.b.append(tb)
    return pairs


def spread(values: list[float]) -> str:
    """``median (min-max)`` to 2 decimals."""
    return f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"


def load_average() -> str:
    """The 1, 5 and 15 minute load averages, or ``?`` where there are none."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not on every platform
        return "?"
