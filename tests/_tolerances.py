"""Named tolerances and seeds shared by the robots / plant / CLI tests.

One place, so a reader sees every numerical promise the tests make and why.
Relative errors are ``‖actual − expected‖ / max(‖expected‖, floor)``.
"""

from __future__ import annotations

# --- rigid-body dynamics (issue 2 acceptance) -------------------------------
# ABA = M⁻¹(τ − h) and RNEA(ABA(τ)) = τ, relative. Measured worst case over the
# built-in arms is 1.1e-14 (conditioning of M up to ~2e4); 1e-9 is the bar.
DYN_REL_TOL = 1e-9
# Norm floor [N·m or rad/s²] below which the dynamics comparison is absolute.
DYN_ABS_FLOOR = 1e-6
N_RANDOM_STATES = 20

# --- Lie-group helpers against pinocchio.difference / integrate -------------
# atan2 of a product form vs Pinocchio's own formula: a few ulps of pi.
# Also used for angles, placements and positions of order 1 that are equal up
# to rounding (home poses, wrapped angles, forward kinematics).
LIE_ATOL = 1e-12
# (cos, sin) of a continuous joint lies on the unit circle to one ulp or so.
UNIT_CIRCLE_ATOL = 1e-15

# --- plant ---------------------------------------------------------------------
# The paper's closed form (M0, C0, G0) vs Pinocchio, relative: measured 1e-14;
# tests/robots/test_paper_arm.py holds the 1e-10 bar, used here too.
CLOSED_FORM_REL_TOL = 1e-10
# Torques [N·m] of order 1-100 that must agree up to rounding (gravity of the
# payload vs its Jacobian, dynamics with and without torque models).
TORQUE_ATOL = 1e-10
# InertialScaling(c): RNEA on the scaled model vs c · RNEA on the nominal one.
# Both are the same floating-point operations up to one extra multiply.
SCALING_REL_TOL = 1e-12
# Pseudo-inertia positive definiteness: smallest eigenvalue over largest.
PSEUDO_INERTIA_MIN_REL_EIG = 1e-12
# Triangle inequality on principal moments, relative to their sum.
TRIANGLE_RTOL = 1e-12
# Mass bookkeeping [kg] (sums of a dozen doubles); the CLI's JSON rounds
# nothing, but its link list and total are summed in a different order.
MASS_ATOL = 1e-12
MASS_SUM_ATOL = 1e-9
# Friction / disturbance formulas evaluated twice in the same order.
FORMULA_ATOL = 1e-12
# Noise disturbance: fraction of the spectral power above 1.05 x the cutoff
# (Hann window; measured 3e-15).
NOISE_OUT_OF_BAND_FRACTION = 1e-9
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

# --- closed loop: simulator, controllers, results (issue 3) -------------------
# Oracle check (issue 3 acceptance): max_t ‖𝔼(t) − expm(𝔸t)𝔼(0)‖ / ‖𝔼(0)‖ over 5 s at
# dt = 1 ms (RK4). RK4 applied to the linear error dynamics has a global error of
# about (λ dt)⁵ per step for the fast mode (λ ≈ −9.8): measured ~1e-11.
ORACLE_REL_TOL = 1e-6
ORACLE_DURATION = 5.0  # [s]
ORACLE_DT = 1e-3  # [s]
# A conventional law with ĥ = h and the true leader acceleration *is* the oracle:
# the same operations up to the solve of (I + K) τ1 = τ3 − c (a few ulps, amplified
# by the closed loop over 1 s). Measured: 2e-13 N·m on torques, 1e-15 on errors.
SAME_LAW_ATOL = 1e-9
# e_p / e_v recomputed from result.npz by H q_F − b q_l: one matmul of O(1) numbers.
RECOMPUTE_ATOL = 1e-12
# Lyapunov residual ‖P𝔸 + 𝔸ᵀP + Q‖_max of the controller's P (closed form): ~1e-15.
LYAPUNOV_RESIDUAL_TOL = 1e-10
# ‖θ̂‖_F ≤ M_θ along a run: the discrete clip rescales onto the sphere, leaving
# rounding of one multiply; relative to M_θ.
PROJECTION_RTOL = 1e-12
# Distributed (Jacobi, many sweeps) vs centralized (H⁻¹) τ3: the Jacobi iteration
# converges to rounding after ~100 sweeps on paper5/paper9; relative to max |·|.
DISTRIBUTED_REL_TOL = 1e-9
# One Jacobi sweep per evaluation (warm-started): lags one step behind, so torques
# differ by a few percent; errors by well under 1 % over 0.5 s (measured 0.08 %).
ONE_SWEEP_ERROR_RTOL = 0.05
# Computed-torque leader (kp = 400, kd = 40, nominal = true leader) vs its
# trajectory: only RK4 error remains (measured 2e-12 rad).
LEADER_TRACKING_ATOL = 1e-8
# Metrics recomputed directly from the arrays (same sums, different order).
METRIC_RTOL = 1e-12

# --- inertials estimated from geometry (inertia_from, issue 13) -----------------
# Closed forms vs Pinocchio's Inertia.FromBox/FromCylinder/FromSphere/FromCapsule, a box vs
# its exported 12-triangle mesh, shapes vs one merged mesh: rounding (measured ≤ 3e-16).
INERTIA_CLOSED_FORM_RTOL = 1e-12
# Shapes vs their meshes exported as STL, which stores float32 vertices: each coordinate is
# rounded by up to 2^-24 ≈ 6e-8 relative, a volume by ~3 times that (measured 7e-8).
MESH_STL_RTOL = 1e-6
# A cylinder vs trimesh's 1024-sided prism (inscribed): the area deficit is
# (2π/n)²/6 = 6.3e-6 relative; the inertia's is 7.3e-6 (measured).
MESH_CYLINDER_RTOL = 2e-5
# A sphere vs an icosphere of 5 subdivisions (20 480 faces, inscribed): volume 5.4e-4 and
# inertia 9.0e-4 low (measured; each subdivision divides the error by 4).
MESH_SPHERE_RTOL = 2e-3
# A capsule vs trimesh's capsule with 128 x 128 segments: volume 4.5e-4, inertia 5.6e-4 low
# (4 times the errors measured with 256 x 256).
MESH_CAPSULE_RTOL = 1e-3

# --- network layer (issue 18) -----------------------------------------------------
# One-step delay on every edge vs the hand-written delayed simulation (the bar):
# the same operations in a different order (RK4 on stacked rows vs per arm, the law
# written out); measured: 0.0 (bit-identical) in all four cases (neuro/pd x simple/
# compiled) on this machine, against 1e-3 for the same runs without the delay.
NETWORK_ORACLE_ATOL = 1e-12
# The compiled loop under a network layer vs the simple loop (every leader-estimator
# layout, both consensus modes and integrators, the built-in scenarios with derived
# settings; tests/network/test_network_compiled.py), absolute on arrays of order 1 and
# relative to the largest entry above it: the same operations in another order; measured
# at most 1.2e-14 (kinova5's q̇, 0.04 s) -- the issue's bar.
NETWORK_COMPILED_ATOL = 1e-12
# mrms.network.theory.delay_error (frequency domain) vs RK4 on the delayed linear
# dynamics it solves (tests/network/test_theory.py, dt = 1 ms, 20 s, RMS over the last
# two periods): 2.4e-5 relative for both feed-forwards (what is left of the transient and
# the interpolation of the history at the half steps); 8x that.
DELAY_THEORY_RTOL = 2e-4

# --- linearized stability (mrms.control.stability, issue 15) --------------------
# Gravity-free paper arm with the leader at rest, start offsets 1e-5 rad: the nonlinear
# run against expm(A t) x0 of the linearized loop, max |ΔE_p| / max |E_p| over 2 s.
# Measured 4.8e-5 (plant 0.8, kp 2, decaying) and 4.1e-5 (plant 2.0, kp 0.5, growing);
# the same model with β = 1 instead of 1/factor misses by 0.045 (plant 0.8), > 20x this.
LINEARIZED_REL_TOL = 1e-3
