"""mrms: synchronized control of multiple robotic manipulators.

The names most users need; everything else lives in the subpackages
(``mrms.robots`` → ``mrms.plant`` → ``mrms.team`` → ``mrms.control`` →
``mrms.sim`` → ``mrms.results``; ``docs/architecture.md``).

Example:
    >>> import mrms
    >>> arm = mrms.load_arm("paper-2link")
    >>> team = mrms.Team.build(arm, mrms.Topology.preset("paper5"),
    ...                        uncertainty=[mrms.InertialScaling(0.8)])
    >>> result = mrms.simulate(team, mrms.NeuroSyncController(kp=2.0, kv=10.0),
    ...                        mrms.Sinusoid.paper(), sim=mrms.SimConfig(duration=0.05))
    >>> result.e_p.shape                # 6 samples, 4 followers, 2 joints
    (6, 4, 2)
    >>> exp = mrms.get_scenario("paper-case1").with_overrides(["sim.duration=0.05"])
    >>> mrms.run_experiment(exp).metadata["scenario"]
    'paper-case1'
"""

from mrms.control.base import Controller, TeamState
from mrms.control.baselines import (
    ConsensusConfig,
    ConventionalConfig,
    ConventionalController,
    OracleController,
    PDController,
)
from mrms.control.neuro import NeuroSyncConfig, NeuroSyncController
from mrms.control.rbf import RBFSpec
from mrms.control.tuning import TuningTargets, suggest_settings
from mrms.errors import (
    ConfigError,
    MrmsError,
    SimulationDiverged,
    TopologyError,
    URDFError,
)
from mrms.plant import (
    Disturbance,
    InertialScaling,
    JointFriction,
    Plant,
    RandomInertial,
    TipPayload,
)
from mrms.results import Result
from mrms.robots import Arm, load_arm
from mrms.scenarios import Experiment, get_scenario, load_experiment_file, run_experiment
from mrms.sim import InitialConditions, LeaderConfig, SimConfig, Simulator, simulate
from mrms.team import Team, Topology
from mrms.trajectories import MultiSine, Sinusoid, Trajectory, ViaPoints, around_home

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ConfigError",
    "ConsensusConfig",
    "Controller",
    "ConventionalConfig",
    "ConventionalController",
    "Disturbance",
    "Experiment",
    "InertialScaling",
    "InitialConditions",
    "JointFriction",
    "LeaderConfig",
    "MrmsError",
    "MultiSine",
    "NeuroSyncConfig",
    "NeuroSyncController",
    "OracleController",
    "PDController",
    "Plant",
    "RBFSpec",
    "RandomInertial",
    "Result",
    "SimConfig",
    "SimulationDiverged",
    "Simulator",
    "Sinusoid",
    "Team",
    "TeamState",
    "TipPayload",
    "Topology",
    "TopologyError",
    "Trajectory",
    "TuningTargets",
    "URDFError",
    "ViaPoints",
    "__version__",
    "around_home",
    "get_scenario",
    "load_arm",
    "load_experiment_file",
    "run_experiment",
    "simulate",
    "suggest_settings",
]
