"""Robots: URDF -> validated :class:`Arm` (built-ins and custom files)."""

from mrms.robots.arm import Arm, JointInfo
from mrms.robots.chain import chain_urdf, parse_chain_name
from mrms.robots.loader import load_arm
from mrms.robots.registry import ARM_SPECS, ArmSpec, builtin_arm_names

__all__ = [
    "ARM_SPECS",
    "Arm",
    "ArmSpec",
    "JointInfo",
    "builtin_arm_names",
    "chain_urdf",
    "load_arm",
    "parse_chain_name",
]
