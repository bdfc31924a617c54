"""Issue 3 acceptance: under the oracle law the synchronization error is linear.

With the true plant and the leader's true acceleration, q̈_i = τ3_i and
𝔼 = [E_p; E_v] obeys 𝔼̇ = 𝔸𝔼 exactly, for any arm and any uncertainty. The
reference is computed independently of the library: scipy's matrix
exponential of each (follower, joint) 2×2 block [[0, 1], [−kp, −kv]],
applied to the recorded 𝔼(0).

Durations: paper-2link over the full 5 s is in the default set (~2 s wall);
the heavy 6-DOF case (ur5, four uncertainty models) runs 1 s by default and
the full 5 s under ``-m slow``; the continuous-joint arm (kinova) runs 1 s.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from mrms.control.baselines import OracleController
from mrms.plant import Disturbance, InertialScaling, JointFriction, RandomInertial, TipPayload
from mrms.robots import load_arm
from mrms.sim import InitialConditions, SimConfig, simulate
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid, around_home
from tests._tolerances import ORACLE_DT, ORACLE_DURATION, ORACLE_REL_TOL, SEED


def expm_reference(t: np.ndarray, e_p0: np.ndarray, e_v0: np.ndarray, kp: np.ndarray,
                   kv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """expm(𝔸 t) 𝔼(0), block by block; kp, kv, e_p0, e_v0 are (n, m)."""
    n, m = e_p0.shape
    ref_p = np.empty((t.size, n, m))
    ref_v = np.empty((t.size, n, m))
    for i in range(n):
        for j in range(m):
            A = np.array([[0.0, 1.0], [-kp[i, j], -kv[i, j]]])
            x0 = np.array([e_p0[i, j], e_v0[i, j]])
            for k, tk in enumerate(t):
                ref_p[k, i, j], ref_v[k, i, j] = scipy.linalg.expm(A * tk) @ x0
    return ref_p, ref_v


def oracle_relative_error(result, kp: np.ndarray, kv: np.ndarray) -> tuple[float, float]:
    """(max_t ‖𝔼(t) − expm(𝔸t)𝔼(0)‖ / ‖𝔼(0)‖, ‖𝔼(0)‖)."""
    ref_p, ref_v = expm_reference(result.t, result.e_p[0], result.e_v[0], kp, kv)
    diff = np.sqrt(np.sum((result.e_p - ref_p) ** 2 + (result.e_v - ref_v) ** 2, axis=(1, 2)))
    e0 = float(np.sqrt(np.sum(result.e_p[0] ** 2 + result.e_v[0] ** 2)))
    return float(diff.max()) / e0, e0


def _run(arm_name, uncertainty, kp, kv, duration, *, trajectory=None, topology="paper5"):
    arm = load_arm(arm_name)
    team = Team.build(arm, Topology.preset(topology), uncertainty=uncertainty, seed=SEED)
    traj = trajectory or around_home(arm.s_home, arm.lower_limits, arm.upper_limits,
                                     arm.velocity_limits)
    result = simulate(
        team, OracleController(kp=kp, kv=kv), traj,
        sim=SimConfig(duration=duration, dt=ORACLE_DT, integrator="rk4", progress=False),
        # a velocity offset too, so that E_v(0) != 0 and both columns of expm matter
        initial=InitialConditions(offset=0.2, velocity=0.3, seed=SEED % 1000),
    )
    n, m = team.n_followers, team.nv
    return result, np.broadcast_to(kp, (n, m)), np.broadcast_to(kv, (n, m))


HEAVY = (RandomInertial(scale=0.2), JointFriction(viscous=0.8, coulomb=0.4, spread=0.5),
         TipPayload(mass=2.0), Disturbance(amplitude=2.0, frequency=1.5))


def test_oracle_paper_arm_matches_expm_over_5s():
    result, kp, kv = _run("paper-2link", [InertialScaling(0.8)], 2.0, 10.0, ORACLE_DURATION,
                          trajectory=Sinusoid.paper())
    assert result.t[-1] == pytest.approx(ORACLE_DURATION)
    rel, e0 = oracle_relative_error(result, kp, kv)
    assert e0 > 0.1  # a non-trivial start
    assert rel < ORACLE_REL_TOL
    # and the error really evolved (not a trivially constant signal)
    assert np.linalg.norm(result.e_p[-1]) < 0.6 * np.linalg.norm(result.e_p[0])


def _heavy_gains(m: int) -> tuple[np.ndarray, np.ndarray]:
    # per (follower, joint) gains, so that every block has its own 𝔸
    rng = np.random.default_rng(SEED)
    return rng.uniform(1.0, 6.0, (4, m)), rng.uniform(4.0, 12.0, (4, m))


def test_oracle_heavy_uncertainty_6dof_1s():
    kp, kv = _heavy_gains(6)
    result, kp, kv = _run("ur5", list(HEAVY), kp, kv, 1.0)
    rel, e0 = oracle_relative_error(result, kp, kv)
    assert e0 > 0.1
    assert rel < ORACLE_REL_TOL


@pytest.mark.slow
def test_oracle_heavy_uncertainty_6dof_5s():
    kp, kv = _heavy_gains(6)
    result, kp, kv = _run("ur5", list(HEAVY), kp, kv, ORACLE_DURATION)
    rel, _ = oracle_relative_error(result, kp, kv)
    assert rel < ORACLE_REL_TOL


def test_oracle_continuous_joints_kinova_1s():
    arm = load_arm("kinova")
    assert arm.nq != arm.nv  # continuous joints: errors are taken on the manifold
    result, kp, kv = _run("kinova", [InertialScaling(1.1), JointFriction()], 2.0, 10.0, 1.0)
    rel, e0 = oracle_relative_error(result, kp, kv)
    assert e0 > 0.1
    assert rel < ORACLE_REL_TOL
    # configurations stayed on the unit circle for the continuous joints
    cont = [j.idx_q for j in arm.joints if j.kind == "continuous"]
    radius = np.hypot(result.q[..., cont], result.q[..., [c + 1 for c in cont]])
    np.testing.assert_allclose(radius, 1.0, atol=1e-12)


def test_oracle_check_detects_a_wrong_law():
    """The reference is sharp: an oracle computing with a 2 % wrong plant fails it."""
    from mrms.plant.plant import Plant

    arm = load_arm("paper-2link")
    team = Team.build(arm, Topology.preset("paper5"), uncertainty=[InertialScaling(0.8)])
    wrong = tuple(Plant(a, [InertialScaling(0.8 * 1.02)]) for a in team.followers)

    class WrongOracle(OracleController):
        def bind(self, team_):
            super().bind(team_)
            self.team = Team(team_.leader, team_.leader_plant, team_.followers, wrong,
                             team_.topology)

    result = simulate(team, WrongOracle(), Sinusoid.paper(),
                      sim=SimConfig(duration=0.5, dt=ORACLE_DT, progress=False),
                      initial=InitialConditions(offset=0.2, velocity=0.3))
    n, m = team.n_followers, team.nv
    rel, _ = oracle_relative_error(result, np.full((n, m), 2.0), np.full((n, m), 10.0))
    assert rel > 100 * ORACLE_REL_TOL
