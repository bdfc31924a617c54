"""DOF mismatches between arms, gains and trajectories; bad topologies (issue 9)."""

from __future__ import annotations

import numpy as np
import pytest

from mrms.control.neuro import NeuroSyncController
from mrms.errors import ConfigError, DimensionError, TopologyError
from mrms.robots import load_arm
from mrms.sim import SimConfig, Simulator
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid


@pytest.fixture(scope="module")
def paper_arm():
    return load_arm("paper-2link")


def test_arms_with_different_dof_cannot_form_a_team(paper_arm) -> None:
    with pytest.raises(DimensionError, match=r"follower 2 \(chain-3-planar\) has nq=3, nv=3"):
        Team.build([paper_arm, load_arm("chain-3-planar")], Topology.chain(2))


def test_arms_with_different_joint_kinds_cannot_form_a_team() -> None:
    kinova, ur5 = load_arm("kinova"), load_arm("ur5")
    with pytest.raises(DimensionError, match=r"nq=6, nv=6 but the leader \(kinova\) has nq=9"):
        Team.build([kinova, ur5], Topology.chain(2))


def test_gain_shape_mismatch(paper_arm) -> None:
    team = Team.build(paper_arm, Topology.preset("paper5"))
    ctrl = NeuroSyncController(kp=[1.0, 2.0, 3.0])
    with pytest.raises(DimensionError, match=r"controller.kp must be a number, 2 values"):
        Simulator(team, ctrl, Sinusoid.paper(), sim=SimConfig(duration=0.1, progress=False))


def test_negative_gain_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"controller.kp must be a finite number > 0"):
        NeuroSyncController(kp=-1.0)
    with pytest.raises(ConfigError, match=r"controller.kv must be a finite number > 0"):
        NeuroSyncController(kv=np.nan)


def test_trajectory_dof_mismatch(paper_arm) -> None:
    team = Team.build(paper_arm, Topology.preset("paper5"))
    traj = Sinusoid(center=np.zeros(3), amplitude=0.1, omega=1.0)
    with pytest.raises(DimensionError, match=r"trajectory has 3 joints but the arms have 2"):
        Simulator(team, NeuroSyncController(), traj, sim=SimConfig(duration=0.1, progress=False))


def test_topology_size_must_match_the_team(paper_arm) -> None:
    from mrms.plant import Plant

    with pytest.raises(DimensionError, match=r"the topology has 4 followers but the team has 2"):
        Team(leader=paper_arm, leader_plant=Plant(paper_arm), followers=(paper_arm,) * 2,
             plants=(Plant(paper_arm),) * 2, topology=Topology.preset("paper5"))


def test_topology_without_spanning_tree_names_the_followers() -> None:
    with pytest.raises(TopologyError, match=r"followers \[2, 3\] cannot be reached"):
        Topology.from_edges([(0, 1), (3, 2), (2, 3)], n_followers=3)
