"""Built-in arms: names, where their URDFs come from, and how to load them.

The registry is data: each :class:`ArmSpec` says which URDF and SRDF to
read, which joints to lock (grippers), which SRDF group states may give the
home pose, and the fallback home. ``chain-N`` and ``chain-N-planar`` are
generated on the fly by :mod:`mrms.robots.chain`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ARM_SPECS", "ArmSpec", "builtin_arm_names", "repo_robots_dir"]


def repo_robots_dir() -> Path:
    """The ``robots/`` folder of URDFs that mrms itself ships.

    A source checkout (or editable install) uses ``<repo>/robots``; a wheel
    install has them in ``<prefix>/share/mrms/robots``.
    """
    import sys

    repo = Path(__file__).resolve().parents[2] / "robots"
    if (repo / "paper_2link.urdf").is_file():
        return repo
    return Path(sys.prefix) / "share" / "mrms" / "robots"


@dataclass(frozen=True)
class ArmSpec:
    """How to build one built-in arm.

    Attributes:
        name: Registry name.
        source: ``"mrms"`` (``robots/`` of this project) or
            ``"example-robot-data"``.
        urdf: URDF path relative to the source's robots folder.
        description: One line for ``mrms robots``.
        srdf: Optional SRDF path (same base) holding home poses.
        home_states: SRDF group states to try, in order.
        home: Fallback home in joint coordinates (after locking), or None for
            the middle of the limits.
        lock_joints: Joints fixed at their home (SRDF) or neutral value.
        gravity: Gravity magnitude [m/s²] if not Pinocchio's 9.81.
        ee_frame: End-effector frame name ('' picks the last frame).
    """

    name: str
    source: str
    urdf: str
    description: str
    srdf: str | None = None
    home_states: tuple[str, ...] = ()
    home: tuple[float, ...] | None = None
    lock_joints: tuple[str, ...] = ()
    gravity: float | None = None
    ee_frame: str = ""


_UR_HOME = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)

ARM_SPECS: dict[str, ArmSpec] = {
    spec.name: spec
    for spec in (
        ArmSpec(
            "paper-2link", "mrms", "paper_2link.urdf",
            "The paper's planar 2-link arm (closed form M0, C0, G0; g = 9.8)",
            home=(1.0, 1.0), gravity=9.8, ee_frame="tool0",
        ),
        ArmSpec(
            "panda", "example-robot-data", "panda_description/urdf/panda.urdf",
            "Franka Emika Panda, 7-DOF (finger joints locked)",
            srdf="panda_description/srdf/panda.srdf", home_states=("default",),
            lock_joints=("panda_finger_joint1", "panda_finger_joint2"), ee_frame="panda_hand",
        ),
        ArmSpec(
            "ur3", "example-robot-data", "ur_description/urdf/ur3_robot.urdf",
            "Universal Robots UR3, 6-DOF", home=_UR_HOME, ee_frame="tool0",
        ),
        ArmSpec(
            "ur5", "example-robot-data", "ur_description/urdf/ur5_robot.urdf",
            "Universal Robots UR5, 6-DOF", home=_UR_HOME, ee_frame="tool0",
        ),
        ArmSpec(
            "ur10", "example-robot-data", "ur_description/urdf/ur10_robot.urdf",
            "Universal Robots UR10, 6-DOF", home=_UR_HOME, ee_frame="tool0",
        ),
        ArmSpec(
            "kinova", "example-robot-data", "kinova_description/robots/kinova.urdf",
            "Kinova Jaco2 j2s6s200, 6-DOF with 3 continuous joints (nq = 9, nv = 6)",
            srdf="kinova_description/srdf/kinova.srdf", home_states=("arm_up",),
            ee_frame="j2s6s200_end_effector",
        ),
        ArmSpec(
            "xarm7", "example-robot-data", "xarm_description/urdf/xarm7.urdf",
            "UFACTORY xArm7, 7-DOF",
            srdf="xarm_description/srdf/xarm7.srdf", home_states=("home",),
        ),
        ArmSpec(
            "z1", "example-robot-data", "z1_description/urdf/z1.urdf",
            "Unitree Z1, 6-DOF (gripper joint locked)",
            srdf="z1_description/srdf/z1.srdf", home_states=("arm_up", "home"),
            lock_joints=("jointGripper",),
        ),
        ArmSpec(
            "so100", "example-robot-data", "so_arm_description/urdf/so100.urdf",
            "SO-ARM100, 5-DOF (gripper joint locked)", lock_joints=("gripper",),
        ),
        ArmSpec(
            "talos-arm", "example-robot-data", "talos_data/robots/talos_left_arm.urdf",
            "PAL TALOS left arm, 6-DOF (gripper joint locked)",
            srdf="talos_data/srdf/talos.srdf", home_states=("half_sitting",),
            lock_joints=("gripper_left_joint",),
        ),
        ArmSpec(
            "double-pendulum", "example-robot-data",
            "double_pendulum_description/urdf/double_pendulum.urdf",
            "Double pendulum, 2-DOF (no position limits)", home=(0.3, 0.3),
        ),
    )
}


def builtin_arm_names() -> tuple[str, ...]:
    """Names accepted by :func:`mrms.load_arm` besides ``chain-N[-planar]``."""
    return tuple(ARM_SPECS)
