"""High-DOF scenarios on URDF arms (issue 5): the simulation the paper left out.

Five teams, one default uncertainty recipe, one default controller for all of
them (``docs/high-dof.md`` explains every number):

========== ========================= ================================ =========
name       arms (followers)          topology                         payload
========== ========================= ================================ =========
panda9     8 × Panda (7 DOF)         ``paper9``                       0.35 kg
ur5x5      4 × UR5 (6 DOF)           ``paper5``                       0.40 kg
kinova5    4 × Kinova j2s6s200       ``paper5``                       0.10 kg
           (6 DOF, 3 continuous)
xarm7-ring 6 × xArm7 (7 DOF)         ring 1→2→…→6→1, leader → 1       0.25 kg
mixed6     UR3, UR10, UR5, UR3, UR10 balanced tree (branching 2):     0.30 kg
           (leader UR5, 6 DOF)       1, 2 hear the leader, 3, 4 hear
                                     1, 5 hears 2
========== ========================= ================================ =========

Uncertainty of every follower (:func:`high_dof_uncertainty`; followers differ,
drawn from the team seed):

* ``random-inertial`` scale 0.05 with ``link_relative=True``: every link's
  mass changes by about ±10 % and its COM moves by about 5 % of the link's
  own extent, different per link and follower. The metric default
  (``link_relative=False``) would move every COM by about 0.05 *m*, a large
  fraction of the small wrist links; scale 0.1 doubles the Kinova team's
  error (``docs/high-dof.md``).
* ``tip-payload`` at the end-effector frame: a 3 cm sphere 5 cm out along the
  tool axis, about 2 % of the arm's own mass (one shared 0.3 kg tool in mixed6).
* ``joint-friction`` relative to the joint inertia: Coulomb 0.5 rad/s² and
  viscous 0.5 1/s times each joint's effective nominal inertia 1/(M0⁻¹)_kk
  at home, ±30 %
  per follower and joint. The URDFs carry no motor armature, so a fixed
  N·m (e.g. 0.3 N·m) would be 45 rad/s² on the Panda's last joint and
  about 2000 rad/s² on the xArm7's; acceleration-level friction means the
  same on every arm, as the M0-normalized law sees it.

Controller (:data:`HIGH_DOF_CONTROLLER`): the neuro-agent law with nothing set, so that
every setting is derived from the arm, the trajectory and the run (issue 14,
``docs/tuning.md``): per-joint bandwidths as high as the 1 ms step, the effort limits
and the velocity limits allow for the 0.1 rad start offsets, the gains, Q and
learning rates that place the poles of each joint's adaptive loop there, a
compensator of a 5 × 5 grid per joint over the initial error box, and a leader
estimator of a 5 × 5 grid per joint over the trajectory's range. The first round's hand-tuned
set (issue 5: kp = 400, kv = 40, Γ = 5e5, Q = diag(5, 0.1), line leader estimator) is
kept as :data:`FIRST_ROUND_CONTROLLER` for comparison; ``docs/high-dof.md`` has both.

Leader path: ``around-home`` (every joint ``0.2 sin(π/2 t + phase)`` rad
around home, clipped to 80 % of the position and velocity limits). Initial
offsets: each follower starts 0.05–0.1 rad per joint (seeded signs and
sizes) away from the leader, with the leader's initial velocity. 20 s at
dt = 1 ms (RK4), like the paper cases.
"""

from __future__ import annotations

from typing import Any

from mrms.scenarios.experiment import Experiment

__all__ = [
    "FIRST_ROUND_CONTROLLER",
    "HIGH_DOF_CONTROLLER",
    "HIGH_DOF_INITIAL",
    "HIGH_DOF_SIM",
    "HIGH_DOF_TRAJECTORY",
    "SCENARIOS",
    "high_dof_uncertainty",
]

#: One controller for every high-DOF team: everything derived (see the module docstring).
HIGH_DOF_CONTROLLER: dict[str, Any] = {"name": "neuro"}
#: The first round's hand-tuned controller (issue 5), for comparison.
FIRST_ROUND_CONTROLLER: dict[str, Any] = {
    "name": "neuro", "kp": 400.0, "kv": 40.0, "q_p": 5.0, "q_v": 0.1,
    "gamma_f": 5e5, "gamma_l": 5e5, "rate": "direct",
    "m_theta_f": 1000.0, "m_theta_l": 1000.0, "nn_input": "error", "error_scale": 0.5,
    # one 2-D network per joint over (e_p_k, e_v_k): its reach does not shrink with the DOF
    "rbf_f": {"layout": "per-joint", "n_nodes": 7, "width": 1.0, "input_scale": 0.5,
              "input_center": 0.0},
    # (leader estimator: the first round's default, 7 nodes on a line over the leader's
    # home ± 0.5 rad and ± 1 rad/s; give it as rbf_l with that arm's home to reproduce)
}
#: 20 s at 1 ms with RK4, one sample every 10 ms, like the paper cases.
HIGH_DOF_SIM: dict[str, Any] = {"duration": 20.0, "dt": 1e-3, "integrator": "rk4",
                                "record_every": 10}
#: Followers start 0.05-0.1 rad per joint from the leader (seeded), at its velocity.
HIGH_DOF_INITIAL: dict[str, Any] = {"offset": 0.1, "seed": 1}
#: The leader's default path: 0.2 rad around home at 0.25 Hz inside the limits.
HIGH_DOF_TRAJECTORY: dict[str, Any] = {"kind": "around-home", "amplitude": 0.2,
                                       "margin": 0.8}

#: Inertial perturbation scale (link-relative) of the default recipe.
INERTIAL_SCALE = 0.05
#: Friction at the acceleration level: Coulomb [rad/s²], viscous [1/s].
FRICTION_COULOMB = 0.5
FRICTION_VISCOUS = 0.5
FRICTION_SPREAD = 0.3


def high_dof_uncertainty(payload_kg: float) -> tuple[dict[str, Any], ...]:
    """The default follower uncertainty with a tip payload of ``payload_kg`` [kg]."""
    return (
        {"kind": "random-inertial", "scale": INERTIAL_SCALE, "link_relative": True},
        {"kind": "tip-payload", "mass": float(payload_kg), "offset": [0.0, 0.0, 0.05],
         "radius": 0.03},
        {"kind": "joint-friction", "viscous": FRICTION_VISCOUS, "coulomb": FRICTION_COULOMB,
         "smoothing": 0.05, "spread": FRICTION_SPREAD, "relative_to": "inertia"},
    )


def _team(name: str, description: str, arms: tuple[str, ...], topology: dict[str, Any],
          payload_kg: float, leader_arm: str = "",
          controller: dict[str, Any] | None = None) -> Experiment:
    return Experiment(
        name=name, description=description, arms=arms, leader_arm=leader_arm,
        topology=topology, controller=dict(controller or HIGH_DOF_CONTROLLER),
        trajectory=dict(HIGH_DOF_TRAJECTORY), uncertainty=high_dof_uncertainty(payload_kg),
        sim=dict(HIGH_DOF_SIM), initial=dict(HIGH_DOF_INITIAL), seed=0,
    )


SCENARIOS: dict[str, Experiment] = {
    e.name: e
    for e in (
        _team("panda9", "High DOF: leader + 8 Panda (7 DOF), paper9 topology", ("panda",),
              {"preset": "paper9"}, 0.35),
        _team("ur5x5", "High DOF: leader + 4 UR5 (6 DOF), paper5 topology", ("ur5",),
              {"preset": "paper5"}, 0.40),
        _team("kinova5", "High DOF: leader + 4 Kinova j2s6s200 (continuous joints), paper5",
              ("kinova",), {"preset": "paper5"}, 0.10,
              # the Kinova's speed limits (0.63-0.84 rad/s) would cap the derived bandwidths
              # at 8-33 rad/s (RMS 0.063); the scenario keeps the first round's disregard
              # of them, explicitly, and its verdict says they are exceeded
              controller={"name": "neuro", "tuning": {"velocity_limits": False}}),
        _team("xarm7-ring", "High DOF: leader + 6 xArm7 on a ring, one leader link",
              ("xarm7",), {"generator": "ring", "n": 6}, 0.25),
        _team("mixed6", "High DOF: UR5 leader, followers UR3/UR10/UR5/UR3/UR10, tree",
              ("ur3", "ur10", "ur5", "ur3", "ur10"),
              {"generator": "balanced-tree", "n": 5, "branching": 2}, 0.30, leader_arm="ur5"),
    )
}
