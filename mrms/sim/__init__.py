"""Fixed-step closed-loop simulation of leader-follower teams."""

from mrms.sim.config import INTEGRATORS, LEADER_MODES, InitialConditions, LeaderConfig, SimConfig
from mrms.sim.loop import Loop, LoopSetup
from mrms.sim.simulator import Simulator, simulate

__all__ = [
    "INTEGRATORS",
    "LEADER_MODES",
    "InitialConditions",
    "LeaderConfig",
    "Loop",
    "LoopSetup",
    "SimConfig",
    "Simulator",
    "simulate",
]
