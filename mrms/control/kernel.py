"""The kernel interface: a law bound once to the arrays of a fast simulation loop.

A fast loop (:mod:`mrms.sim._fast`, and any other implementation of
:class:`mrms.sim.loop.Loop`) holds the whole closed-loop state in preallocated
arrays that it refills in place before every evaluation. It asks the law once
per state buffer for a :class:`Kernel`::

    kern = controller.kernel(state, adaptive, tau, d_adaptive,
                             threads=threads, acceleration=None)

and then calls ``kern.evaluate(t)`` at every stage. Both sides rely only on
what is written here.

The arrays (the loop owns them; the kernel keeps references, never copies):

* ``state`` (:class:`~mrms.control.base.TeamState`): views of the loop's state
  buffer. ``q``/``v`` ``(n, nq)``/``(n, m)`` followers, ``q_leader``/``v_leader``,
  the leader's acceleration ``a_leader`` (``(m,)``), the synchronization errors
  ``e_p``/``e_v`` ``(n, m)`` and, when the loop holds both in one array,
  ``e = [E_p, E_v]`` ``(n, 2m)``; ``s``/``s_leader`` joint coordinates. The loop
  refills them before each call; ``state.t`` may be stale (use ``t``).
* ``adaptive`` / ``d_adaptive``: the law's adaptive arrays in the layout of
  :meth:`~mrms.control.base.Controller.kernel_state` and their time derivatives
  (outputs).
* ``tau`` ``(n, m)``: the follower torques [N·m] (output), unless
  ``acceleration`` is given: an ``(n, m)`` array into which a law whose torque is
  one nominal RNEA, ``τ_i = RNEA0(q_i, q̇_i, a_i)``, writes the commanded
  accelerations ``a_i`` instead, leaving the (batched) RNEA to the loop; the
  leader's acceleration is then not known during the call. A law that cannot
  returns ``None`` for such a request.

Where the errors come from is the loop's business: it computes ``E`` from the
neighbours' states (today the live states, eq. (11); a network layer may hand in
delayed or lost ones) and the kernel reads only ``state``. A law that needs
neighbour information beyond ``E`` (the distributed consensus exchanges τ3)
reads it through its :class:`~mrms.control._feedback.ConsensusSolver`.

Every law has a kernel: :class:`ComputeKernel` runs
:meth:`~mrms.control.base.Controller.compute` on the bound arrays; ``pd`` and
``neuro`` have their own (:mod:`mrms.control._kernels`). :attr:`Kernel.path`
says which implementation runs, and the loop reports it (tests assert it, so a
fast kernel that silently falls back is caught).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from mrms.control.base import Controller, TeamState

__all__ = ["ComputeKernel", "Kernel"]

FloatArray = NDArray[np.float64]


@runtime_checkable
class Kernel(Protocol):
    """A law bound to fixed arrays (see the module docstring).

    Attributes:
        path: Which implementation runs, e.g. ``"compute"``, ``"pd"``,
            ``"neuro/closure"`` (the loop's report and the tests read it).
        evaluate: ``evaluate(t)`` has the effect of ``Controller.compute`` on the
            *current contents* of the bound arrays at time ``t`` [s]: it writes
            ``tau`` (or the commanded accelerations) and ``d_adaptive``.
        leader_estimate: An ``(m,)`` array holding the law's estimate of the leader
            acceleration after every call, or None (the loop then asks
            :meth:`~mrms.control.base.Controller.leader_acceleration_estimate`).
    """

    path: str
    evaluate: Callable[[float], None]
    leader_estimate: FloatArray | None

    def project(self) -> None:
        """Bring the bound adaptive arrays back into their admissible set after a
        discrete step (:meth:`~mrms.control.base.Controller.project`)."""

    def clip_on_entry(self) -> bool:
        """Make every later :attr:`evaluate` start with :meth:`project` (for the
        buffer the integrator steps, so the loop need not call it); False when
        this kernel cannot (the loop then calls :meth:`project` after each step)."""


class ComputeKernel:
    """The kernel of any law: :meth:`Controller.compute` on the bound arrays."""

    path = "compute"

    def __init__(self, controller: Controller, state: TeamState,
                 adaptive: dict[str, FloatArray], tau: FloatArray,
                 d_adaptive: dict[str, FloatArray]) -> None:
        self._controller, self._adaptive = controller, adaptive
        self.leader_estimate: FloatArray | None = None
        compute = controller.compute

        def evaluate(t: float) -> None:
            state.t = t
            compute(state, adaptive, tau, d_adaptive)

        self.evaluate: Callable[[float], None] = evaluate

    def __call__(self, t: float) -> None:
        self.evaluate(t)

    def project(self) -> None:
        """:meth:`Controller.project` of the bound adaptive arrays."""
        self._controller.project(self._adaptive)

    def clip_on_entry(self) -> bool:
        """Not offered: the loop calls :meth:`project`."""
        return False
