"""Named tolerances and seeds shared by the robots / plant / CLI tests.

One place, so a reader sees every numerical promise the tests make and why.
Relative errors are ``‖actual − expected‖ / max(‖expected‖, floor)``.
"""

from __future__ import annotations

# --- rigid-body dynamics (issue 2 acceptance) -------------------------------
# ABA = M⁻¹(τ − h) and RNEA(ABA(τ)) = τ, relative. Measured worst case over the
# built-in arms is ~1e-13 (conditioning of M up to ~2e4); 1e-9 is the bar.
DYN_REL_TOL = 1e-9
# Norm floor [N·m or rad/s²] below which the dynamics comparison is absolute.
DYN_ABS_FLOOR = 1e-6
N_RANDOM_STATES = 20

# --- Lie-group helpers against pinocchio.difference / integrate -------------
# atan2 of a product form vs Pinocchio's own formula: a few ulps of pi.
LIE_ATOL = 1e-12

# --- plant ---------------------------------------------------------------------
# InertialScaling(c): RNEA on the scaled model vs c · RNEA on the nominal one.
# Both are the same floating-point operations up to one extra multiply.
SCALING_REL_TOL = 1e-12
# Pseudo-inertia positive definiteness: smallest eigenvalue over largest.
PSEUDO_INERTIA_MIN_REL_EIG = 1e-12
# Triangle inequality on principal moments, relative to their sum.
TRIANGLE_RTOL = 1e-12
# Mass bookkeeping [kg] (sums of a dozen doubles).
MASS_ATOL = 1e-12
# Friction / disturbance formulas evaluated twice in the same order.
FORMULA_ATOL = 1e-12
# Noise disturbance: RMS over a long window vs the requested amplitude, relative.
# A random-phase multisine of 16 distinct tones has RMS → amplitude as T → ∞;
# over 2,000 s the cross terms leave a few percent at most.
NOISE_RMS_RTOL = 0.1

# --- energy conservation (issue 2 acceptance) -------------------------------
# Free motion, RK4, 5 s: max |E(t) − E(0)| relative to the energy scale.
ENERGY_REL_TOL = 1e-6
ENERGY_DURATION = 5.0  # [s]

# --- seeds -----------------------------------------------------------------------
SEED = 20240601
