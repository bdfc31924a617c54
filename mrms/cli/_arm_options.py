"""The command-line options that say how to load a user's arm (shared by every command
that takes an arm: ``mrms inspect``, ``mrms replay --arm``)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from mrms.errors import ConfigError

__all__ = ["add_arm_options", "arm_kwargs"]


def add_arm_options(parser: argparse.ArgumentParser) -> None:
    """``--package-dir``, ``--lock``, ``--armature``, ``--ee-frame``, ``--xacro-arg``,
    ``--xacro-property``, ``--repair-inertia``, ``--inertia-from`` (with ``--density``,
    ``--total-mass``, ``--link-mass``) and ``--srdf``."""
    parser.add_argument("--package-dir", action="append", metavar="DIR|NAME=DIR",
                        help="folder for package:// meshes and $(find); NAME=DIR maps the "
                             "package NAME to the folder DIR (repeatable)")
    parser.add_argument("--lock", action="append", metavar="JOINT",
                        help="joint to lock, e.g. a gripper finger (repeatable)")
    parser.add_argument("--armature", action="append", metavar="VALUE|JOINT=VALUE",
                        help="rotor inertia [kg m² or kg]: one value for every joint, or "
                             "JOINT=VALUE (repeatable)")
    parser.add_argument("--ee-frame", metavar="FRAME",
                        help="end-effector frame (default: tip of the actuated chain)")
    parser.add_argument("--xacro-arg", action="append", metavar="NAME:=VALUE",
                        help="argument of a xacro file (repeatable)")
    parser.add_argument("--xacro-property", action="append", metavar="NAME:=VALUE",
                        help="property that a xacro file uses without defining it, e.g. a "
                             "file cut from a larger description (repeatable)")
    parser.add_argument("--repair-inertia", action="store_true",
                        help="replace inertias that break the triangle inequality by the "
                             "nearest physical ones")
    parser.add_argument("--inertia-from", choices=("collision", "visual"),
                        help="estimate the <inertial> of links that have none from their "
                             "collision or visual geometry (kinematics-only files); each "
                             "estimate is a warning")
    parser.add_argument("--density", type=float, metavar="KG_PER_M3",
                        help="density of the estimated links (default 1000, water)")
    parser.add_argument("--total-mass", type=float, metavar="KG",
                        help="mass of the whole description, shared out over the estimated "
                             "links by volume (instead of --density)")
    parser.add_argument("--link-mass", action="append", metavar="LINK=KG",
                        help="mass of one estimated link (repeatable)")
    parser.add_argument("--srdf", metavar="FILE", help="SRDF whose group state gives the home")


def _armature(values: list[str] | None) -> Any:
    if not values:
        return None
    named: dict[str, float] = {}
    single: list[float] = []
    for text in values:
        joint, sep, number = text.rpartition("=")
        try:
            value = float(number)
        except ValueError as exc:
            raise ConfigError(f"--armature {text!r}: expected VALUE or JOINT=VALUE with a "
                              "number [kg m² or kg]") from exc
        if not math.isfinite(value):
            raise ConfigError(f"--armature {text!r}: the value must be finite")
        if sep:
            named[joint] = value
        else:
            single.append(value)
    if single and (named or len(single) > 1):
        raise ConfigError("--armature: give one VALUE for every joint, or JOINT=VALUE entries, "
                          f"not both; got {values}")
    return single[0] if single else named


def _link_masses(values: list[str] | None) -> dict[str, float] | None:
    if not values:
        return None
    out: dict[str, float] = {}
    for text in values:
        link, sep, number = text.rpartition("=")
        try:
            value = float(number)
        except ValueError:
            value = math.nan
        if not sep or not link or not math.isfinite(value):
            raise ConfigError(f"--link-mass {text!r}: expected LINK=KG with a finite number")
        out[link] = value
    return out


def arm_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """``load_arm`` keyword arguments from the options of :func:`add_arm_options`."""
    kwargs: dict[str, Any] = {
        "package_dirs": args.package_dir or None,
        "lock_joints": tuple(args.lock or ()),
        "armature": _armature(args.armature),
        "xacro_args": list(args.xacro_arg or ()) or None,
        "xacro_properties": list(args.xacro_property or ()) or None,
        "repair_inertia": bool(args.repair_inertia),
    }
    estimate = {"inertia_from": args.inertia_from, "density": args.density,
                "total_mass": args.total_mass, "link_masses": _link_masses(args.link_mass)}
    kwargs.update({k: v for k, v in estimate.items() if v is not None})
    if args.ee_frame:
        kwargs["ee_frame"] = args.ee_frame
    if args.srdf:
        kwargs["srdf"] = args.srdf
    return kwargs
