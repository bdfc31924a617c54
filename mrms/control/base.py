"""The controller interface shared by every synchronization law.

A controller maps the team's current state (follower configurations and
velocities, the synchronization errors, what the leader broadcasts) to one
torque per follower joint, and, for adaptive laws, to the time derivative
of its adaptive state (network weights). The simulator integrates that
state together with the arms, so a controller is a pure function of
(time, team state, adaptive state) except where a law documents otherwise
(the distributed mode's warm-started Jacobi sweeps).

Shapes (``n`` followers, ``m`` joints per arm, see ``docs/conventions.md``):
``q`` ``(n, nq)``, ``v``/``e_p``/``e_v``/``tau`` ``(n, m)``, leader vectors
``(m,)`` (``(nq,)`` for its configuration).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from mrms.team.team import Team

__all__ = ["Controller", "TeamState"]

FloatArray = NDArray[np.float64]


@dataclass
class TeamState:
    """What a controller sees at one instant (arrays are views; do not keep them).

    Attributes:
        t: Time [s].
        q: Follower configurations, ``(n, nq)``.
        v: Follower velocities, ``(n, m)``.
        s: Follower joint coordinates, ``(n, m)``.
        q_leader: Leader configuration, ``(nq,)``.
        v_leader: Leader velocity, ``(m,)``.
        s_leader: Leader joint coordinates, ``(m,)``.
        a_leader: The leader's true acceleration, ``(m,)`` (only the ``oracle``
            and ``conventional`` laws may use it).
        e_p: Position synchronization errors (11), ``(n, m)``.
        e_v: Velocity synchronization errors (11), ``(n, m)``.
    """

    t: float
    q: FloatArray
    v: FloatArray
    s: FloatArray
    q_leader: FloatArray
    v_leader: FloatArray
    s_leader: FloatArray
    a_leader: FloatArray
    e_p: FloatArray
    e_v: FloatArray


class Controller(ABC):
    """Base class of the follower synchronization laws."""

    #: Registry name used by configs and ``--set controller=NAME``.
    name: ClassVar[str] = ""

    def __init__(self) -> None:
        self.team: Team | None = None

    def bind(self, team: Team) -> None:
        """Attach to a team: check dimensions and allocate workspaces."""
        self.team = team

    def initial_state(self) -> dict[str, FloatArray]:
        """Initial adaptive state (arrays integrated with the arms); empty by default."""
        return {}

    @abstractmethod
    def compute(
        self,
        state: TeamState,
        adaptive: dict[str, FloatArray],
        tau: FloatArray,
        d_adaptive: dict[str, FloatArray],
    ) -> None:
        """Write follower torques [N·m] into ``tau`` (n, m) and state derivatives.

        Args:
            state: The team's state at this instant.
            adaptive: Current adaptive state (same keys as :meth:`initial_state`).
            tau: Output, ``(n, m)``.
            d_adaptive: Output time derivatives, same keys and shapes as ``adaptive``.
        """

    def project(self, adaptive: dict[str, FloatArray]) -> None:  # noqa: B027 - optional hook
        """Bring the adaptive state back into its admissible set after a step (default: none)."""

    def leader_acceleration_estimate(
        self, state: TeamState, adaptive: dict[str, FloatArray]
    ) -> FloatArray:
        """The law's estimate of the leader's acceleration, ``(m,)`` (NaN if none)."""
        return np.full(state.v_leader.shape, np.nan)

    def describe(self) -> dict[str, Any]:
        """Parameters for the result metadata."""
        return {"name": self.name}
