"""Is the step stable against the plants' joint friction? Checked before a run.

Smooth joint friction ``τ_f = −b v − c tanh(v / s)`` is, near ``v = 0``, a
damping ``D = diag(b + c / s)``; on an arm of true inertia ``M(q)`` it makes
the velocities decay at the rates of ``M⁻¹ D`` (the eigenvalues of the symmetric
``D^½ M⁻¹ D^½``). A fixed step is stable on a decay rate λ only for
``dt · λ`` up to the integrator's real-axis bound: 2 for semi-implicit Euler
(``v ← v (1 − dt λ)``), 2.785 for classical RK4. Beyond it the run does not blow
up (the tanh saturates), it chatters: it finishes, looks fine and means nothing.
URDF wrists with tiny inertias and friction in N·m reach rates of 1e4 1/s
(kinova, 0.5 N·m Coulomb: 1.7e4 1/s, unstable at dt = 5e-4 with RK4).

:func:`check_step` evaluates the rate of every plant with friction (the leader's
when it is simulated, every follower's) at the start poses and at eight poses
of the leader's trajectory (the followers' friction times what their law leaves of
it, :meth:`~mrms.control.Controller.friction_cancelled`: the oracle cancels it exactly,
``conventional`` by κ_h), and refuses a step beyond the bound with the arm,
the joint, the friction and the largest stable ``dt``. ``sim.check_dt = false``
runs anyway (to study the instability itself).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mrms.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from mrms.sim.simulator import Simulator

__all__ = ["STABLE_STEP", "check_step", "friction_damping", "stiffest_friction"]

#: Largest ``dt · λ`` each integrator keeps stable on a real decay rate λ: semi-implicit
#: Euler ``|1 − x| ≤ 1``; RK4 ``|1 − x + x²/2 − x³/6 + x⁴/24| ≤ 1`` (root at 2.7853).
STABLE_STEP: dict[str, float] = {"euler": 2.0, "rk4": 2.785293563405282}
#: Poses of the leader's trajectory the rate is also evaluated at (besides the start).
_TRAJECTORY_POSES = 8


def friction_damping(plant: Any) -> tuple[np.ndarray, list[Any]]:
    """The linearized friction damping ``b + c / s`` per joint [N·m·s/rad] of ``plant``
    (zeros without friction) and its friction models (in SI units)."""
    from mrms.plant.uncertainty import JointFriction

    damping = np.zeros(plant.nv)
    models = []
    for u, state in plant.torque_models:
        if isinstance(u, JointFriction):
            damping += state["b"] + state["c"] / u.smoothing
            models.append(u)
    return damping, models


def _rate(plant: Any, q: np.ndarray, damping: np.ndarray) -> tuple[float, int]:
    """Largest friction decay rate [1/s] at ``q`` and the joint it moves most."""
    M = plant.mass_matrix(q)
    try:
        minv = np.linalg.inv(M)
    except np.linalg.LinAlgError:  # pragma: no cover - a validated arm has M > 0
        return float("inf"), 0
    s = np.sqrt(np.maximum(damping, 0.0))
    sym = s[:, None] * minv * s[None, :]
    values, vectors = np.linalg.eigh(0.5 * (sym + sym.T))
    return float(values[-1]), int(np.argmax(np.abs(vectors[:, -1])))


def stiffest_friction(sim: Simulator) -> dict[str, Any] | None:
    """The largest friction decay rate over the simulated plants and poses (None: no
    friction): ``rate`` [1/s], ``arm`` (0 = leader), ``joint`` (index), ``models``."""
    team = sim.team
    ql, _vl, Q, _V = sim.initial_state()
    leader = team.leader
    ts = np.linspace(0.0, sim.sim.duration, _TRAJECTORY_POSES)
    coords, _, _ = sim.trajectory.sample(ts)
    poses = [leader.from_coordinates(np.asarray(c)) for c in coords]
    # the law may cancel (part of) the followers' friction: what remains is the stiffness
    left = abs(1.0 - float(sim.controller.friction_cancelled()))
    plants = [(i + 1, p, Q[i], left) for i, p in enumerate(team.plants)]
    if sim.leader_cfg.mode != "kinematic":  # computed torque on the nominal model: no friction
        plants.insert(0, (0, team.leader_plant, ql, 1.0))
    worst: dict[str, Any] | None = None
    for arm, plant, start, scale in plants:
        damping, models = friction_damping(plant)
        damping = damping * scale
        if not models or not np.any(damping > 0):
            continue
        for q in (start, *poses):
            rate, joint = _rate(plant, q, damping)
            if worst is None or rate > worst["rate"]:
                worst = {"rate": rate, "arm": arm, "joint": joint, "models": models}
    return worst


def _describe(models: list[Any]) -> str:
    def values(v: Any, unit: str) -> str:
        arr = np.atleast_1d(np.asarray(v, dtype=float))
        text = f"{arr[0]:.3g}" if np.all(arr == arr[0]) else \
            "[" + ", ".join(f"{x:.3g}" for x in arr) + "]"
        return f"{text} {unit}"

    return "; ".join(f"joint-friction viscous {values(u.viscous, 'N·m·s/rad')}, coulomb "
                     f"{values(u.coulomb, 'N·m')}, smoothing {u.smoothing:g} rad/s"
                     for u in models)


def check_step(sim: Simulator) -> dict[str, Any] | None:
    """Refuse ``sim.sim.dt`` when the stiffest friction makes the integrator unstable.

    Returns:
        :func:`stiffest_friction` (None: no friction).

    Raises:
        ConfigError: ``dt · rate`` beyond :data:`STABLE_STEP` of the integrator,
            naming the arm, joint, friction, rate and the largest stable ``dt``.
    """
    worst = stiffest_friction(sim)
    cfg = sim.sim
    if worst is None or not cfg.check_dt:
        return worst
    bound = STABLE_STEP[cfg.integrator]
    product = cfg.dt * worst["rate"]
    if product <= bound:
        return worst
    team = sim.team
    i = worst["arm"]
    arm = team.leader if i == 0 else team.followers[i - 1]
    who = "the leader" if i == 0 else f"follower {i}"
    joint = arm.joint_names[worst["joint"]]
    raise ConfigError(
        f"sim.dt = {cfg.dt:g} s is unstable with the joint friction of {who} ({arm.name}: "
        f"{_describe(worst['models'])}): near zero velocity it damps joint {joint!r} at "
        f"{worst['rate']:.3g} 1/s, and {cfg.integrator} is stable only for dt x rate <= "
        f"{bound:.3g} (here {product:.3g}); use sim.dt <= {bound / worst['rate']:.3g} s, or "
        "less friction or a larger smoothing (sim.check_dt = false runs it anyway, "
        "numerically unstable)")
