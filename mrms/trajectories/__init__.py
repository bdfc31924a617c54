"""Desired leader trajectories in joint coordinates.

Every trajectory gives ``s(t)``, ``s_dot(t)`` and ``s_ddot(t)`` analytically
(shape ``(dof,)``), evaluates in place without allocating
(:meth:`Trajectory.evaluate_into`) or vectorized (:meth:`Trajectory.sample`),
and round-trips through plain data (:meth:`Trajectory.to_dict`,
:func:`trajectory_from_dict`).

- :class:`Sinusoid`: one sine per joint; :meth:`Sinusoid.paper` is the
  paper's leader (Section 5).
- :class:`MultiSine`: a sum of sines per joint.
- :class:`ViaPoints`: C² rest-to-rest path through via points.
- :func:`around_home`: the default leader for any arm, a sinusoid around the
  home coordinates that respects position and velocity limits.
"""

from mrms.trajectories.base import Trajectory, trajectory_from_dict
from mrms.trajectories.limits import AmplitudeBudget, amplitude_budget, around_home
from mrms.trajectories.multisine import MultiSine
from mrms.trajectories.sinusoid import Sinusoid
from mrms.trajectories.viapoints import ViaPoints

__all__ = [
    "AmplitudeBudget",
    "MultiSine",
    "Sinusoid",
    "Trajectory",
    "ViaPoints",
    "amplitude_budget",
    "around_home",
    "trajectory_from_dict",
]
