"""Numbers and 3-vectors parsed the way urdfdom parses them."""

from __future__ import annotations

import math
import re

# Magnitudes no real arm has; beyond them a number is a typo or an attack, and the
# floating-point arithmetic downstream (normalizing an axis, composing placements, the
# mass matrix) loses all precision. Refused up front with the value and the bound.
ABSURD_LENGTH = 1e4  # [m] |origin xyz| component (an arm 10 km long)
ABSURD_ANGLE = 1e4  # [rad] |origin rpy| component (1e300 rad has no meaningful sine)
ABSURD_MASS = 1e6  # [kg] link mass (industrial arms weigh < 5e3 kg in all)
ABSURD_INERTIA = 1e6  # [kg m^2] inertia tensor entry
AXIS_NORM_RANGE = (1e-6, 1e6)  # largest |component| of a joint axis before normalization

_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NONFINITE_RE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


def _parse_float(text: str | None) -> tuple[float | None, str]:
    """Parse a number the way urdfdom accepts it (no ``1_0``, no ``0x1``).

    Returns:
        ``(value, status)`` with status ``"ok"``, ``"missing"``, ``"nonfinite"``
        (NaN, inf or overflow; the value is that float) or ``"malformed"``
        (the value is ``None``).
    """
    if text is None:
        return None, "missing"
    text = text.lstrip()  # urdfdom skips leading whitespace but refuses trailing text
    if _NONFINITE_RE.fullmatch(text):
        return float(text), "nonfinite"
    if not _FLOAT_RE.fullmatch(text):
        return None, "malformed"
    value = float(text)
    return value, "ok" if math.isfinite(value) else "nonfinite"


def _parse_vector(text: str) -> tuple[list[float] | None, str]:
    """Parse a whitespace-separated 3-vector; statuses as :func:`_parse_float`."""
    parts = text.split()
    if len(parts) != 3:
        return None, "malformed"
    parsed = [_parse_float(p) for p in parts]
    if any(v is None for v, _ in parsed):
        return None, "malformed"
    values = [v for v, _ in parsed if v is not None]
    return values, "nonfinite" if any(s == "nonfinite" for _, s in parsed) else "ok"
