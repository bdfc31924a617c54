"""Desired leader trajectories in joint coordinates.

Every trajectory gives ``s(t)``, ``s_dot(t)`` and ``s_ddot(t)`` analytically
(shape ``(dof,)``), evaluates in place without allocating
(:meth:`Trajectory.evaluate_into`) or vectorized (:meth:`Trajectory.sample`),
and round-trips through plain data (:meth:`Trajectory.to_dict`,
:func:`trajectory_from_dict`). Every ``kind`` an experiment's ``trajectory``
table accepts is registered (:func:`trajectory_kinds`): each class registers
its own, recipes call :func:`register_kind` (``"paper"``, ``"around-home"``).

- :class:`Sinusoid`: one sine per joint; :meth:`Sinusoid.paper` is the
  paper's leader (Section 5).
- :class:`MultiSine`: a sum of sines per joint.
- :class:`ViaPoints`: C² rest-to-rest path through via points.
- :func:`around_home`: the default leader for any arm, a sinusoid around the
  home coordinates that respects position and velocity limits.
"""

from mrms.trajectories.base import (
    Trajectory,
    TrajectoryKind,
    check_trajectory_dict,
    register_kind,
    trajectory_from_dict,
    trajectory_kinds,
)
from mrms.trajectories.limits import AmplitudeBudget, amplitude_budget, around_home
from mrms.trajectories.multisine import MultiSine
from mrms.trajectories.sinusoid import Sinusoid
from mrms.trajectories.viapoints import ViaPoints

__all__ = [
    "AmplitudeBudget",
    "MultiSine",
    "Sinusoid",
    "Trajectory",
    "TrajectoryKind",
    "ViaPoints",
    "amplitude_budget",
    "around_home",
    "check_trajectory_dict",
    "register_kind",
    "trajectory_from_dict",
    "trajectory_kinds",
]
