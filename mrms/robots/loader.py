"""Loading arms: :func:`load_arm` for registry names and custom URDF files.

The pipeline, in order (nothing reaches Pinocchio before it is validated):

1. read the file (size cap, binary check) and parse it with a safe XML
   parser that refuses DTDs, entities and XInclude;
2. validate structure, physics and mesh paths
   (:mod:`mrms.robots.validation`), raising the first error;
3. build the Pinocchio model from the validated text and check that
   Pinocchio did not silently zero any mass;
4. lock the requested joints (``pinocchio.buildReducedModel``);
5. choose a home pose (:mod:`mrms.robots.home`): an SRDF group state if
   valid, else the registry's default, else the middle of the limits.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mrms.errors import ArmNotFoundError, ConfigError, URDFStructureError
from mrms.robots import validation as _val
from mrms.robots._erd import erd_robots_dir, erd_share_dir
from mrms.robots.arm import Arm, JointInfo
from mrms.robots.home import (
    HOME_MARGIN,
    apply_state,
    choose_home,
    finding,
    kept_reference,
    read_srdf_states,
)
from mrms.robots.origin import record_origin
from mrms.robots.registry import ARM_SPECS, ArmSpec, builtin_arm_names, repo_robots_dir

__all__ = ["HOME_MARGIN", "load_arm"]

log = logging.getLogger(__name__)

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
               "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@record_origin  # arm.origin: the name/path, file hash and these keywords (mrms.robots.origin)
def load_arm(
    name_or_path: str | Path,
    *,
    package_dirs: Sequence[str | Path] | None = None,
    lock_joints: Sequence[str] = (),
    srdf: str | Path | None = None,
    home: Sequence[float] | Mapping[str, float] | None = None,
    gravity: float | None = None,
    name: str | None = None,
    geometry: bool = False,
) -> Arm:
    """Load a built-in arm or a URDF file.

    Args:
        name_or_path: A built-in name (see ``mrms robots``), ``chain-N`` /
            ``chain-N-planar`` for N in 1..64, or a path to a URDF file.
        package_dirs: Folder(s) in which ``package://`` mesh URIs are resolved
            (custom URDFs; built-ins know theirs). The URDF's own folder is
            always allowed.
        lock_joints: Name(s) of joints to fix (e.g. gripper fingers), added to
            the registry's own list for built-ins. Locked joints keep their
            SRDF / registry home value, else their neutral value.
        srdf: SRDF file whose first valid ``group_state`` gives the home pose.
        home: Home pose in joint coordinates (``nv`` values after locking, or
            a mapping joint name -> value). Overrides SRDF and registry.
        gravity: Gravity magnitude [m/s²] along -z (default: the registry's,
            else 9.81).
        name: Name for the arm (default: registry name or file stem).
        geometry: Load and check visual and collision meshes now (otherwise
            they load on first use of :meth:`Arm.geometry`).

    Returns:
        The validated :class:`Arm`.

    Raises:
        ArmNotFoundError: Unknown name and no such file.
        URDFError: Any validation failure (subclass says which kind).
        ConfigError: Bad chain size, locked joint or home pose.
    """
    key = str(name_or_path)
    spec: ArmSpec | None = ARM_SPECS.get(key)
    # A single folder or joint name is accepted as well as a list of them.
    if isinstance(package_dirs, (str, Path)):
        package_dirs = [package_dirs]
    if isinstance(lock_joints, str):
        lock_joints = (lock_joints,)
    extra_pkg = [Path(p).expanduser() for p in (package_dirs or ())]
    if spec is not None:
        base = repo_robots_dir() if spec.source == "mrms" else erd_robots_dir()
        urdf_path = base / spec.urdf
        pkg = [erd_share_dir()] if spec.source == "example-robot-data" else []
        srdf_path = Path(srdf) if srdf is not None else (base / spec.srdf if spec.srdf else None)
        return _load(
            urdf_path.read_bytes() if urdf_path.is_file() else _missing_builtin(key, urdf_path),
            source=str(urdf_path), base_dir=urdf_path.parent, package_dirs=pkg + extra_pkg,
            lock=tuple(spec.lock_joints) + tuple(lock_joints), srdf_path=srdf_path,
            home_states=spec.home_states if srdf is None else (),
            registry_home=spec.home, registry_lock=spec.lock_joints, home=home,
            gravity=gravity if gravity is not None else spec.gravity,
            name=name or spec.name, ee_frame=spec.ee_frame, geometry=geometry,
        )
    from mrms.robots.chain import chain_urdf, parse_chain_name

    try:
        chain = parse_chain_name(key)
    except ConfigError:
        if not Path(key).expanduser().is_file():
            raise
        chain = None  # a file that merely starts with "chain-", e.g. chain-arm.urdf
    if chain is not None:
        n_links, planar = chain
        text = chain_urdf(n_links, planar=planar, name=key)
        return _load(
            text.encode(), source=f"generated:{key}", base_dir=None, package_dirs=extra_pkg,
            lock=tuple(lock_joints), srdf_path=Path(srdf) if srdf else None, home_states=(),
            registry_home=None, home=home, gravity=gravity, name=name or key,
            ee_frame="tool0", geometry=geometry,
        )
    path = Path(key).expanduser()
    if not path.is_file():
        if path.exists():
            raise ArmNotFoundError(f"{key}: is not a file (expected a URDF file)")
        raise ArmNotFoundError(
            f"unknown arm {key!r}: not a built-in name and no such file. Built-in arms: "
            f"{', '.join(builtin_arm_names())}, chain-N and chain-N-planar (N = 1..64)"
        )
    return _load(
        _val.read_urdf_bytes(path), source=str(path), base_dir=path.resolve().parent,
        package_dirs=extra_pkg, lock=tuple(lock_joints),
        srdf_path=Path(srdf) if srdf else None, home_states=(), registry_home=None, home=home,
        gravity=gravity, name=name or path.stem, ee_frame="", geometry=geometry,
    )


def _missing_builtin(key: str, path: Path) -> bytes:
    raise ArmNotFoundError(f"built-in arm {key!r}: its URDF {path} is missing from the install")


def _load(
    data: bytes,
    *,
    source: str,
    base_dir: Path | None,
    package_dirs: list[Path],
    lock: tuple[str, ...],
    srdf_path: Path | None,
    home_states: tuple[str, ...],
    registry_home: tuple[float, ...] | None,
    home: Sequence[float] | Mapping[str, float] | None,
    gravity: float | None,
    name: str,
    ee_frame: str,
    geometry: bool,
    registry_lock: tuple[str, ...] = (),
) -> Arm:
    import pinocchio as pin

    root = _val.parse_urdf(data, source=source)
    findings = _val.validate_urdf_tree(
        root, source=source, base_dir=base_dir, package_dirs=package_dirs, check_meshes=geometry
    )
    _val.raise_for_errors(findings)
    text = data.decode("utf-8")
    try:
        full = pin.buildModelFromXML(text)
    except Exception as exc:  # Pinocchio's parser errors are RuntimeError/ValueError
        raise URDFStructureError(f"{source}: Pinocchio could not build a model: {exc}") from exc
    mass_findings = _val.check_model_masses(full, root, source=source)
    _val.raise_for_errors(mass_findings)
    findings = list(findings) + list(mass_findings)

    if gravity is not None:
        if not (math.isfinite(gravity) and gravity >= 0):
            raise ConfigError(f"gravity must be a finite magnitude >= 0 [m/s²], got {gravity}")
        full.gravity.linear = np.array([0.0, 0.0, -float(gravity)])

    srdf_states = read_srdf_states(srdf_path) if srdf_path is not None else {}
    q_ref = pin.neutral(full)
    srdf_used = ""
    for state in home_states or tuple(srdf_states):
        # A state is usable when it sets at least one joint of this model (an SRDF
        # may also hold states of a gripper or of another arm).
        if state in srdf_states and any(full.existJointName(j) for j in srdf_states[state]):
            apply_state(full, q_ref, srdf_states[state])
            srdf_used = state
            break
    if not srdf_used and registry_home is not None:
        # The registry's home lists the joints left after the registry's own locks;
        # applied by name, so joints the caller locks on top stay at their home value.
        movable = [full.names[i] for i in range(1, full.njoints)
                   if full.names[i] not in registry_lock]
        if len(movable) != len(registry_home):
            raise ConfigError(f"{source}: the registry home has {len(registry_home)} values for "
                              f"the {len(movable)} joints {movable}")
        values = {n: [float(x)] for n, x in zip(movable, registry_home, strict=True)}
        apply_state(full, q_ref, values)

    lock_ids: list[int] = []
    for joint in lock:
        if not full.existJointName(joint):
            movable = [full.names[i] for i in range(1, full.njoints)]
            raise ConfigError(
                f"{source}: cannot lock joint {joint!r}: no such joint; joints are {movable}"
            )
        jid = full.getJointId(joint)
        if jid not in lock_ids:  # naming a joint twice (e.g. one the registry locks) is harmless
            lock_ids.append(jid)
    model = _reduce(full, lock_ids, q_ref) if lock_ids else full
    if gravity is not None:
        model.gravity.linear = full.gravity.linear.copy()

    joints = _joint_infos(model, source, findings)
    if not joints:
        raise URDFStructureError(f"{source}: no movable joint left after locking {list(lock)}")

    kept_q = kept_reference(full, model, q_ref)
    if srdf_used:
        default_origin: str | None = f"SRDF state {srdf_used!r}"
    elif registry_home is not None:
        default_origin = "registry"
    else:
        default_origin = None
    q_home, home_source = choose_home(
        joints, model.nq, source=source, home=home,
        default_q=kept_q if default_origin else None, default_origin=default_origin or "",
        findings=findings,
    )

    if not ee_frame or not model.existFrame(ee_frame):
        ee_frame = _tip_frame(model)

    def build_geometry(kind: str) -> Any:
        gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
        _val.raise_for_errors(_val.validate_urdf_tree(
            root, source=source, base_dir=base_dir, package_dirs=package_dirs, check_meshes=True
        ))
        dirs = [str(p) for p in package_dirs] + ([str(base_dir)] if base_dir else [])
        geom = pin.buildGeomFromUrdfString(full, text, gtype, package_dirs=dirs)
        if lock_ids:
            _, geom = _reduce(full, lock_ids, q_ref, geom)
        return geom

    arm = Arm(
        name=name, model=model, data=model.createData(), source=source, joints=joints,
        q_home=q_home, home_source=home_source, urdf_text=text,
        package_dirs=tuple(package_dirs), findings=tuple(findings), ee_frame=ee_frame,
        _geometry_builder=build_geometry,
    )
    if geometry:
        arm.geometry("visual")
        arm.geometry("collision")
    return arm


def _reduce(full: Any, lock_ids: list[int], q_ref: np.ndarray, geom: Any = None) -> Any:
    """``pinocchio.buildReducedModel`` on a copy whose frame names are unambiguous.

    Pinocchio refuses to lock a joint whose name is also a link's name (the
    SO-ARM100's ``gripper``); the copy renames such link frames
    ``<name>_link`` (geometry refers to frames by index, so it is unaffected).
    """
    import pinocchio as pin

    model = pin.Model(full)
    locked = {full.names[j] for j in lock_ids}
    for k, frame in enumerate(model.frames):
        if frame.name in locked and frame.type != pin.FrameType.JOINT:
            model.frames[k].name = f"{frame.name}_link"
    if geom is None:
        return pin.buildReducedModel(model, lock_ids, q_ref)
    return pin.buildReducedModel(model, geom, lock_ids, q_ref)


def _joint_infos(model: Any, source: str, findings: list[Any]) -> tuple[JointInfo, ...]:
    out = []
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        short = joint.shortname()
        jname = model.names[jid]
        iq, iv = joint.idx_q, joint.idx_v
        if short in _CONTINUOUS:
            kind, lo, hi = "continuous", -math.inf, math.inf
        elif short in _REVOLUTE or short in _PRISMATIC:
            kind = "revolute" if short in _REVOLUTE else "prismatic"
            lo = float(model.lowerPositionLimit[iq])
            hi = float(model.upperPositionLimit[iq])
            if lo == hi:
                findings.append(finding(
                    "warning", "limits-missing", f"joint {jname!r}",
                    f"{source}: joint {jname!r}: no position limits given (lower = upper = {lo}); "
                    "treated as unbounded",
                ))
                lo, hi = -math.inf, math.inf
        else:
            raise URDFStructureError(
                f"{source}: joint {jname!r} is of type {short}; an arm may only have revolute, "
                "continuous or prismatic joints (lock or remove the others)"
            )
        vel = float(model.velocityLimit[iv])
        eff = float(model.effortLimit[iv])
        if not vel > 0:
            findings.append(finding("warning", "velocity-limit-missing", f"joint {jname!r}",
                                     f"{source}: joint {jname!r}: no velocity limit; unbounded"))
            vel = math.inf
        if not eff > 0:
            findings.append(finding("warning", "effort-limit-missing", f"joint {jname!r}",
                                     f"{source}: joint {jname!r}: no effort limit; unbounded"))
            eff = math.inf
        out.append(JointInfo(jname, kind, iq, iv, lo, hi, vel, eff))
    return tuple(out)


def _tip_frame(model: Any) -> str:
    """The last frame attached to the last joint (the chain's tip)."""
    last = model.njoints - 1
    for frame in reversed(list(model.frames)):
        if frame.parentJoint == last:
            return str(frame.name)
    return str(model.frames[len(model.frames) - 1].name)
