"""mrms: synchronized control of multiple robotic manipulators.

The dozen names most users need; everything else lives in the subpackages
(``mrms.robots`` → ``mrms.plant`` → ``mrms.team`` → ``mrms.control`` →
``mrms.sim`` → ``mrms.results``).
"""

from mrms.control.baselines import ConventionalController, OracleController, PDController
from mrms.control.neuro import NeuroSyncConfig, NeuroSyncController
from mrms.errors import (
    ConfigError,
    MrmsError,
    SimulationDiverged,
    TopologyError,
    URDFError,
)
from mrms.plant import InertialScaling, JointFriction, Plant, RandomInertial, TipPayload
from mrms.results import Result
from mrms.robots import Arm, load_arm
from mrms.sim import SimConfig, simulate
from mrms.team import Team, Topology

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ConfigError",
    "ConventionalController",
    "InertialScaling",
    "JointFriction",
    "MrmsError",
    "NeuroSyncConfig",
    "NeuroSyncController",
    "OracleController",
    "PDController",
    "Plant",
    "RandomInertial",
    "Result",
    "SimConfig",
    "SimulationDiverged",
    "Team",
    "TipPayload",
    "Topology",
    "TopologyError",
    "URDFError",
    "__version__",
    "load_arm",
    "simulate",
]
