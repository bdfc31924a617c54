"""Batched dynamics and controller kernels against their per-arm definitions.

* :class:`RowDynamics` (``rneaInParallel``/``abaInParallel`` on model pools) against
  ``pinocchio.rnea``/``aba`` row by row, for identical, distinct (perturbed) and
  interleaved heterogeneous models, one and two threads. A pool applies the model
  of the *thread's* slot to every element the thread processes, so distinct models
  must never share a thread: the interleaved UR3/UR10 case would catch that.
* :class:`PlantBatch` against :meth:`Plant.forward_dynamics` with friction,
  disturbances and a torque model it cannot stack.
* The neuro and PD kernels against the laws' ``compute`` at random states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pinocchio as pin
import pytest

from mrms.control._kernels import compact_weights
from mrms.control.base import TeamState
from mrms.control.baselines import PDController
from mrms.control.neuro import NeuroSyncController
from mrms.control.rbf import RBFSpec
from mrms.errors import DimensionError
from mrms.plant import Disturbance, JointFriction, Plant, RandomInertial, TipPayload, Uncertainty
from mrms.plant.batch import PlantBatch, RowDynamics
from mrms.robots import load_arm
from mrms.team import Team, Topology
from tests._tolerances import SEED

#: Batched (world-frame ABA, pools) vs per-arm (local-frame ABA) Pinocchio results,
#: relative to the largest entry: the two ABA conventions differ by rounding, measured
#: 1e-15 on these arms.
BATCH_RTOL = 1e-12
#: Kernel vs ``compute`` torques and weight derivatives, relative to the largest entry:
#: another summation order of the same sums (measured 1e-15).
KERNEL_RTOL = 1e-12


def _close(actual: np.ndarray, expected: np.ndarray, rtol: float) -> None:
    scale = max(float(np.abs(expected).max()), 1.0)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=rtol * scale)


def _states(models, rng):  # type: ignore[no-untyped-def]
    n = len(models)
    q = np.stack([pin.randomConfiguration(m) for m in models])
    nv = models[0].nv
    return q, rng.normal(0, 1.0, (n, nv)), rng.normal(0, 5.0, (n, nv))


def _perturbed(arm_name: str, n: int) -> list:
    arm = load_arm(arm_name)
    seeds = np.random.SeedSequence(SEED).spawn(n)
    return [Plant(arm, [RandomInertial(0.1), TipPayload(0.5)], seed=s).model for s in seeds]


@pytest.fixture(scope="module")
def model_sets() -> dict[str, list]:
    panda = load_arm("panda").model
    ur3, ur5, ur10 = (load_arm(a).model for a in ("ur3", "ur5", "ur10"))
    return {
        "identical": [panda] * 6,
        "perturbed": _perturbed("panda", 7),
        # equal models not next to each other: gathered groups, and singles in between
        "interleaved": [ur3, ur10, ur3, ur5, ur10, ur3, ur10],
        "continuous": _perturbed("kinova", 5),
    }


@pytest.mark.parametrize("threads", [1, 2, 3])
@pytest.mark.parametrize("algorithm", ["aba", "rnea"])
@pytest.mark.parametrize("case", ["identical", "perturbed", "interleaved", "continuous"])
def test_row_dynamics_equals_per_row_calls(model_sets, case: str, algorithm: str,
                                           threads: int) -> None:
    models = model_sets[case]
    rng = np.random.default_rng(SEED)
    q, v, x = _states(models, rng)
    # strided views, as the simulator passes them (rows [q, v] of one state buffer)
    nq, nv = q.shape[1], v.shape[1]
    buf = np.zeros((len(models), nq + nv))
    buf[:, :nq], buf[:, nq:] = q, v
    out = np.zeros((len(models), 2 * nv))[:, nv:]
    RowDynamics(models, algorithm, threads).bind(buf[:, :nq], buf[:, nq:], x, out)()
    fn = pin.aba if algorithm == "aba" else pin.rnea
    ref = np.stack([fn(m, m.createData(), q[i], v[i], x[i]) for i, m in enumerate(models)])
    _close(out, ref, BATCH_RTOL)


def test_row_dynamics_groups(model_sets) -> None:
    rd = RowDynamics(model_sets["interleaved"], "aba")
    assert rd.groups == [[0, 2, 5], [1, 4, 6], [3]]
    assert RowDynamics(model_sets["identical"], "rnea").groups == [list(range(6))]
    assert len(RowDynamics(model_sets["perturbed"], "aba").groups) == 7


def test_row_dynamics_refuses_bad_arguments(model_sets) -> None:
    models = model_sets["identical"]
    with pytest.raises(ValueError, match=r"algorithm must be one of \['aba', 'rnea'\]"):
        RowDynamics(models, "crba")
    with pytest.raises(ValueError, match="threads must be an integer >= 1"):
        RowDynamics(models, "aba", threads=0)
    rd = RowDynamics(models, "aba")
    z = np.zeros((6, 7))
    with pytest.raises(DimensionError, match=r"q must have 6 rows, got shape \(5, 7\)"):
        rd.bind(z[:5], z, z, z)
    with pytest.raises(DimensionError, match="out must have contiguous rows"):
        rd.bind(z, z, z, np.zeros((6, 14))[:, ::2])


@dataclass(frozen=True)
class _Spring(Uncertainty, register=False):
    """A torque model PlantBatch cannot stack: a joint spring (per-plant fallback)."""

    stiffness: float = 2.0
    kind: ClassVar[str] = "test-spring"
    has_torque: ClassVar[bool] = True

    def torque(self, state, t, q, v, out) -> None:  # type: ignore[no-untyped-def]
        out -= self.stiffness * q[: out.size]


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("models", [
    [JointFriction(viscous=0.3, coulomb=0.2, spread=0.5)],
    [JointFriction(relative_to="inertia", spread=0.3), Disturbance("noise", 0.4, 3.0),
     Disturbance("sinusoid", 0.2, 1.0)],
    [JointFriction(spread=0.2), _Spring()],
    [],
], ids=["friction", "friction+disturbances", "unstackable", "none"])
def test_plant_batch_equals_forward_dynamics(models, threads: int) -> None:
    arms = [load_arm(a) for a in ("ur3", "ur10", "ur5", "ur3", "ur10")]
    seeds = np.random.SeedSequence(SEED).spawn(len(arms))
    plants = [Plant(a, [RandomInertial(0.05), *models], seed=s)
              for a, s in zip(arms, seeds, strict=True)]
    batch = PlantBatch(plants, threads)
    stackable = not any(isinstance(u, _Spring) for u in models)
    assert batch.batched_torques == stackable
    rng = np.random.default_rng(SEED)
    q, v, tau = _states([p.model for p in plants], rng)
    out = np.zeros_like(v)
    f = batch.bind(q, v, tau, out)
    for t in (0.0, 0.37):
        f(t)
        ref = np.stack([p.forward_dynamics(t, q[i], v[i], tau[i]) for i, p in enumerate(plants)])
        _close(out, ref, BATCH_RTOL)


def _team_state(team: Team, rng: np.random.Generator, scale: float = 0.1) -> TeamState:
    n, m = team.n_followers, team.nv
    arm = team.leader
    s = arm.s_home + rng.normal(0, scale, (n, m))
    q = arm.from_coordinates(s)
    v = rng.normal(0, 0.5, (n, m))
    e = rng.normal(0, scale, (n, 2 * m))
    ql = arm.from_coordinates(arm.s_home + rng.normal(0, scale, m))
    return TeamState(t=0.3, q=q, v=v, s=arm.to_coordinates(q), q_leader=ql,
                     v_leader=rng.normal(0, 0.5, m), s_leader=arm.to_coordinates(ql),
                     a_leader=rng.normal(0, 1, m), e_p=e[:, :m], e_v=e[:, m:], e=e)


def _random_weights(ctl, rng, scale: float):  # type: ignore[no-untyped-def]
    ad = ctl.initial_state()
    for key, arr in ad.items():
        arr[...] = rng.normal(0, scale, arr.shape)
        if key == "theta_f" and ctl.net_f.mask is not None:
            arr *= ctl.net_f.mask
        if key == "theta_l" and ctl.net_l.mask is not None:
            arr *= ctl.net_l.mask
    return ad


LINE = {"rbf_f": RBFSpec(layout="line"), "rbf_l": RBFSpec(layout="line")}


@pytest.mark.parametrize("near_ball", [False, True])
@pytest.mark.parametrize("config", [
    LINE,
    {**LINE, "rbf_f": RBFSpec(layout="per-joint", n_nodes=7, input_scale=0.5)},
    {**LINE, "nn_input": "state", "mode": "distributed", "sweeps": 4},
    {**LINE, "nn_input": "both", "kp": 3.0},
    {},  # derived: per-joint compensator, per-joint grid leader estimator (not stacked)
    {"rbf_f": RBFSpec(layout="per-joint", n_nodes=25, joint_layout="grid")},  # stacked grids
    {"rbf_f": RBFSpec(layout="line")},  # dense compensator, per-joint leader estimator
], ids=["line", "per-joint", "state-distributed", "both", "derived", "grids-stacked",
        "line-grid"])
@pytest.mark.parametrize("arm_name", ["ur5", "kinova", "chain-16"])
def test_neuro_kernel_equals_compute(arm_name: str, config: dict, near_ball: bool) -> None:
    arm = load_arm(arm_name)
    team = Team.build(arm, Topology.preset("paper9"))
    rng = np.random.default_rng(SEED)
    radius = 2.0 if near_ball else 1e3
    ctl = NeuroSyncController(gamma_f=50.0, gamma_l=50.0, m_theta_f=radius,
                              m_theta_l=radius, **config)
    ctl.bind(team)
    state = _team_state(team, rng)
    ad = _random_weights(ctl, rng, 0.3)
    if near_ball:  # put every weight matrix on its sphere: the projection switches on
        for arr in ad.values():
            arr *= radius / np.sqrt(np.sum(arr**2, axis=(1, 2)))[:, None, None]
    n, m = team.n_followers, team.nv
    tau_ref = np.zeros((n, m))
    d_ref = {k: np.zeros_like(v) for k, v in ad.items()}
    ctl.compute(state, ad, tau_ref, d_ref)

    ad_k = {k: v.copy() for k, v in ctl.kernel_state(ad).items()}
    d_k = {k: np.zeros_like(v) for k, v in ad_k.items()}
    tau = np.zeros((n, m))
    ctl.bind(team)  # fresh warm start for the distributed sweeps
    kern = ctl.kernel(state, ad_k, tau, d_k)
    assert kern is not None
    kern(state.t)
    _close(tau, tau_ref, KERNEL_RTOL)
    d_full = compact_weights(ctl, d_ref) or d_ref
    for key in d_k:
        _close(d_k[key], d_full[key], KERNEL_RTOL)


def test_compact_weights_keep_the_norms() -> None:
    team = Team.build(load_arm("panda"), Topology.preset("paper5"))
    ctl = NeuroSyncController(rbf_f=RBFSpec(layout="per-joint", n_nodes=5))
    ctl.bind(team)
    ad = _random_weights(ctl, np.random.default_rng(SEED), 1.0)
    small = ctl.kernel_state(ad)
    assert small["theta_f"].shape == (4, 7, 5)
    np.testing.assert_allclose(np.sqrt(np.sum(small["theta_f"] ** 2, axis=(1, 2))),
                               np.sqrt(np.sum(ad["theta_f"] ** 2, axis=(1, 2))), rtol=1e-14)
    dense = NeuroSyncController(**LINE)
    dense.bind(team)
    ad_dense = dense.initial_state()
    assert dense.kernel_state(ad_dense) is ad_dense


def test_per_joint_leader_estimator_has_compact_weights() -> None:
    team = Team.build(load_arm("ur5"), Topology.preset("paper5"))
    ctl = NeuroSyncController(rbf_l=RBFSpec(layout="per-joint", n_nodes=9, joint_layout="grid"))
    ctl.bind(team)
    ad = _random_weights(ctl, np.random.default_rng(SEED), 1.0)
    small = ctl.kernel_state(ad)
    assert small["theta_l"].shape == (1, 6, 9)
    np.testing.assert_allclose(np.sqrt(np.sum(small["theta_l"] ** 2)),
                               np.sqrt(np.sum(ad["theta_l"] ** 2)), rtol=1e-14)


@pytest.mark.parametrize("mode", ["centralized", "distributed"])
def test_pd_kernel_equals_compute(mode: str) -> None:
    team = Team.build([load_arm("ur3"), load_arm("ur10")], Topology.preset("paper9"))
    ctl = PDController(kp=[1.0, 2, 3, 4, 5, 6], kv=10.0, mode=mode, sweeps=5)
    ctl.bind(team)
    state = _team_state(team, np.random.default_rng(SEED))
    tau_ref, tau = np.zeros((8, 6)), np.zeros((8, 6))
    ctl.compute(state, {}, tau_ref, {})
    ctl.bind(team)
    kern = ctl.kernel(state, {}, tau, {})
    assert kern is not None
    kern(0.0)
    _close(tau, tau_ref, KERNEL_RTOL)
    # without the stacked errors the kernel reads e_p and e_v
    state.e = None
    tau[:] = 0.0
    ctl.bind(team)
    ctl.kernel(state, {}, tau, {})(0.0)
    _close(tau, tau_ref, KERNEL_RTOL)
