"""The loop interface: what a simulation loop is given, what it returns, what it reports.

:class:`~mrms.sim.simulator.Simulator` validates a run, computes the initial
state, allocates the :class:`~mrms.sim._recorder.Recorder` and hands the
integration to a *loop*; the loops are interchangeable and compute the same
trajectories (to rounding, ``tests/perf``):

* ``"simple"``: :class:`mrms.sim._simple.SimpleLoop`, the reference transcription,
  arm by arm and stage by stage;
* ``"python"``: :class:`mrms.sim._fast.FastLoop`, flat buffers, batched Pinocchio
  calls and the law's :class:`~mrms.control.kernel.Kernel`;
* ``"compiled"``: :class:`mrms.sim._native.NativeLoop`, the whole closed loop in
  C++ (issue 20).

A loop is built from a :class:`LoopSetup` (the team, the law, the trajectory
and the settings of one run; never the simulator itself) and implements
:class:`Loop`. A new loop (another compiled back end, a network layer that
feeds delayed neighbour states, issue 18) is one more class with this
interface; the simulator picks it in ``Simulator._fast_loop``. Every loop runs the
network layer of :attr:`LoopSetup.network` (the same :mod:`mrms.network.runtime`
steps in the same order).

The errors (11) a loop hands the law are computed by the loop from the
neighbours' states; the law reads them through its
:class:`~mrms.control.base.TeamState` (see :mod:`mrms.control.kernel`), so a
loop may compute them from other states (delayed, lost) without the law
knowing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.base import Controller
    from mrms.errors import SimulationDiverged
    from mrms.sim._recorder import Recorder
    from mrms.sim.config import InitialConditions, LeaderConfig, SimConfig
    from mrms.team.team import Team
    from mrms.trajectories.base import Trajectory

__all__ = ["Loop", "LoopSetup"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LoopSetup:
    """Everything a loop needs for one run (the attribute names are the
    :class:`~mrms.sim.simulator.Simulator`'s, so a loop also accepts a simulator).

    Attributes:
        team: Leader, followers, plants and topology.
        controller: The follower law, already bound to ``team``.
        trajectory: The leader's desired trajectory.
        sim: Integrator settings (:class:`~mrms.sim.config.SimConfig`).
        leader_cfg: Leader tracking settings (:class:`~mrms.sim.config.LeaderConfig`).
        initial: Follower initial conditions (the simulator computes the state).
        observer: ``observer(t, q)`` at every recorded sample, or None.
        threads: OpenMP threads of batched calls (never change results).
        network: The run's network layer (:class:`mrms.network.runtime.NetworkRuntime`,
            fresh for each run), or None: the law sees the live states.
        torque_max: ``(n, m)`` effort limits [N·m] the followers' torques are
            saturated at (``sim.torque_limits`` "urdf" or a list; inf where none),
            or None (no saturation). Every loop applies it the same way: the
            followers' torques only, after the law (and the batched nominal RNEA)
            and before the plants' torque models, at every evaluation (every RK4
            stage); the recorded torque is the saturated one.
    """

    team: Team
    controller: Controller
    trajectory: Trajectory
    sim: SimConfig
    leader_cfg: LeaderConfig
    initial: InitialConditions | None = None
    observer: Callable[[float, FloatArray], None] | None = None
    threads: int = 1
    network: Any = None
    torque_max: FloatArray | None = None

    @classmethod
    def of(cls, source: Any, threads: int | None = None) -> LoopSetup:
        """``source`` itself if it is a setup, else the setup of a simulator."""
        if isinstance(source, LoopSetup):
            return source if threads is None else _replace(source, threads)
        return cls(team=source.team, controller=source.controller, trajectory=source.trajectory,
                   sim=source.sim, leader_cfg=source.leader_cfg,
                   initial=getattr(source, "initial", None),
                   observer=getattr(source, "observer", None),
                   threads=int(threads if threads is not None
                               else getattr(source, "threads", 1)),
                   torque_max=getattr(source, "torque_max", None))


def _replace(setup: LoopSetup, threads: int) -> LoopSetup:
    import dataclasses

    return dataclasses.replace(setup, threads=int(threads))


class Loop(Protocol):
    """A simulation loop (see the module docstring).

    Attributes:
        path: What the last :meth:`run` did, for the result's metadata
            (``metadata["engine"]["path"]``) and the tests: at least ``"engine"``
            (``"simple"``, ``"python"``, ``"compiled"``); the Python fast loop adds
            ``"kernel"`` (the law's :attr:`~mrms.control.kernel.Kernel.path`),
            ``"leader"`` (``"merged"``: the leader's RNEA/ABA batched with the
            followers', or ``"separate"``), ``"integrator"`` (``"rk4-stacked"``,
            ``"rk4-manifold"``, ``"euler-stacked"``, ``"euler-manifold"``) and
            ``"projection"`` (``"clip-on-entry"`` or ``"kernel"``), and
            ``"network": "layer"`` when it ran a network layer.
    """

    path: dict[str, str]

    def run(self, ql: FloatArray, vl: FloatArray, Q: FloatArray, V: FloatArray,
            ad: dict[str, FloatArray], rec: Recorder, bar: Any
            ) -> tuple[float, SimulationDiverged | None]:
        """Integrate from the initial state to ``sim.duration``.

        Args:
            ql: Leader configuration ``(nq,)`` at t = 0.
            vl: Leader velocity ``(m,)``.
            Q: Follower configurations ``(n, nq)``.
            V: Follower velocities ``(n, m)``.
            ad: The law's initial adaptive state (:meth:`Controller.initial_state`).
            rec: The recorder to fill (one sample every ``sim.record_every`` steps
                and the last step).
            bar: A progress bar with ``update(k)`` or None.

        Returns:
            (the time of the last evaluated step [s], the divergence or None); a
            divergence is built with :func:`mrms.sim._divergence.diverged_error`.
        """
        ...
