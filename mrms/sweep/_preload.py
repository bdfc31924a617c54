"""Imported once by the local pool's fork server, so each worker starts warm."""

import mrms.control.neuro  # noqa: F401
import mrms.scenarios.build  # noqa: F401
import mrms.sim.simulator  # noqa: F401
import mrms.sweep.runner  # noqa: F401
