"""Free motion of an unperturbed arm conserves energy (issue 2 acceptance).

With τ = 0 and no friction, ``E = T + V`` (``pin.computeKineticEnergy`` +
``pin.computePotentialEnergy``) is a first integral of ``q̈ = ABA(q, q̇, 0)``.
A tiny RK4 written here (stages on the configuration manifold through
``Arm.integrate``) integrates it for 5 s; the drift must stay below 1e-6 of
the energy scale. This ties ABA to two other Pinocchio algorithms (kinetic
energy from the velocity sweep, potential from the COM placements) and
exercises ``Arm.integrate`` the way the simulator uses it.

The energy scale is ``min(|E(0)|, max_t T(t))``: the smaller (stricter) of
the total energy with Pinocchio's datum (world origin at the base) and the
kinetic energy actually exchanged during the motion, so neither a large
potential offset nor a near-zero ``E(0)`` can flatter the result.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mrms.robots import load_arm
from tests._tolerances import ENERGY_DURATION, ENERGY_REL_TOL, SEED

INITIAL_SPEED = 1.0  # [rad/s] standard deviation of the initial joint velocities

# Step per arm [s]. 1e-3 is the default; measured relative drift at 1e-3:
#   paper-2link 5.6e-8, ur5 1.5e-8, chain-4-planar 9.2e-3.
# chain-4-planar starts horizontal and falls: its light 0.25 m links whip to
# tens of rad/s, and RK4's O(dt^4) error at 1e-3 is far above the bar (and its
# E(0) is only the initial kinetic energy, as V = 0 when horizontal). The
# tolerance stays; the step shrinks 10x (drift 3.4e-7 measured; 8.5e-7 at
# 1.25e-4 left too little margin), about 2 s of test time.
STEP = {"paper-2link": 1e-3, "ur5": 1e-3, "chain-4-planar": 1e-4}


def _rk4_free_motion(arm, q0: np.ndarray, v0: np.ndarray, dt: float, duration: float):
    """Classical RK4 on (q, v) with τ = 0; yields the state after every step."""
    model, data = arm.model, arm.model.createData()
    zero = np.zeros(arm.nv)

    def acc(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return pin.aba(model, data, q, v, zero)  # a new array (returned by value)

    q, v = q0.copy(), v0.copy()
    for _ in range(int(round(duration / dt))):
        a1 = acc(q, v)
        v2 = v + 0.5 * dt * a1
        a2 = acc(arm.integrate(q, 0.5 * dt * v), v2)
        v3 = v + 0.5 * dt * a2
        a3 = acc(arm.integrate(q, 0.5 * dt * v2), v3)
        v4 = v + dt * a3
        a4 = acc(arm.integrate(q, dt * v3), v4)
        q = arm.integrate(q, dt / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        yield q, v


def _energy_drift(name: str, dt: float) -> tuple[float, float]:
    """(max |E(t) - E(0)| / energy scale, max kinetic energy) over the run."""
    arm = load_arm(name)
    model, data = arm.model, arm.model.createData()
    rng = np.random.default_rng([SEED, *name.encode()])
    q0, v0 = arm.q_home, rng.normal(0.0, INITIAL_SPEED, arm.nv)

    def energies(q: np.ndarray, v: np.ndarray) -> tuple[float, float]:
        kinetic = pin.computeKineticEnergy(model, data, q, v)
        return kinetic, kinetic + pin.computePotentialEnergy(model, data, q)

    k_max, e0 = energies(q0, v0)
    drift = 0.0
    for q, v in _rk4_free_motion(arm, q0, v0, dt, ENERGY_DURATION):
        kinetic, energy = energies(q, v)
        k_max = max(k_max, kinetic)
        drift = max(drift, abs(energy - e0))
    return drift / min(abs(e0), k_max), k_max


@pytest.mark.parametrize("name", list(STEP))
def test_free_motion_conserves_energy(name: str) -> None:
    rel, k_max = _energy_drift(name, STEP[name])
    assert k_max > 0.1, "the arm must actually move for the test to mean anything"
    assert rel <= ENERGY_REL_TOL, f"{name}: relative energy drift {rel:.3e} at dt={STEP[name]}"


def test_energy_check_detects_a_wrong_integrator() -> None:
    """The same measurement flags a first-order error: the test can fail."""
    arm = load_arm("paper-2link")
    model, data = arm.model, arm.model.createData()
    q, v = arm.q_home.copy(), np.array([0.5, -0.5])
    e0 = pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)
    dt = 1e-3
    for _ in range(1000):  # explicit Euler, 1 s
        a = pin.aba(model, data, q, v, np.zeros(2))
        q, v = arm.integrate(q, dt * v), v + dt * a
    e1 = pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)
    assert abs(e1 - e0) / abs(e0) > ENERGY_REL_TOL
