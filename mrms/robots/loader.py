"""Loading arms: :func:`load_arm` for registry names, URDF, xacro and MJCF files.

The pipeline, in order (nothing reaches Pinocchio before it is validated):

1. read the file (size cap, binary check) and parse it with a safe XML
   parser that refuses DTDs, entities and XInclude; a ``<mujoco>`` root goes
   to Pinocchio's MJCF parser (:mod:`mrms.robots._mjcf`), xacro content is
   expanded first (:mod:`mrms.robots._xacro`);
2. rewrite mapped ``package://`` names and ``file://`` relative URIs
   (:mod:`mrms.robots._conventions`), then validate structure, physics and
   mesh paths (:mod:`mrms.robots.validation`), raising the first error;
3. apply the vendor conventions (mass-0 links are massless, optional inertia
   repair), build the Pinocchio model and check that Pinocchio did not
   silently zero any mass;
4. make frame names unique and lock the requested joints and every mimic
   group (:mod:`mrms.robots._frames`, ``pinocchio.buildReducedModel``);
5. set the armature, choose a home pose (:mod:`mrms.robots.home`) and check
   the mass matrix there and at seeded poses (:mod:`mrms.robots._dynamics`);
6. choose the end-effector frame.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mrms import _validate as _v
from mrms.errors import (
    ArmNotFoundError,
    ConfigError,
    URDFError,
    URDFStructureError,
    XacroError,
)
from mrms.robots import _native_stderr
from mrms.robots import validation as _val
from mrms.robots._erd import erd_robots_dir, erd_share_dir
from mrms.robots.arm import Arm, JointInfo
from mrms.robots.home import (
    HOME_MARGIN,
    apply_state,
    choose_home,
    coordinates_of_q,
    finding,
    kept_reference,
    q_of_coordinates,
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
    armature: float | Sequence[float] | Mapping[str, float] | None = None,
    ee_frame: str | None = None,
    xacro_args: Mapping[str, Any] | Sequence[str] | None = None,
    xacro_properties: Mapping[str, Any] | Sequence[str] | None = None,
    repair_inertia: bool = False,
    inertia_from: str | None = None,
    density: float | None = None,
    total_mass: float | None = None,
    link_masses: Mapping[str, float] | None = None,
) -> Arm:
    """Load a built-in arm, a URDF or xacro file, or a MuJoCo MJCF file.

    Args:
        name_or_path: A built-in name (see ``mrms robots``), ``chain-N`` /
            ``chain-N-planar`` for N in 1..64, or a path to a URDF, a
            ``.xacro`` file (or a URDF whose content is xacro) or an MJCF
            file (root element ``<mujoco>``).
        package_dirs: Folder(s) in which ``package://`` mesh URIs (and xacro's
            ``$(find PKG)``) are resolved; an entry ``"NAME=DIR"`` maps the
            package ``NAME`` to the folder ``DIR`` (for a package whose
            folder has another name). The description's own folder is always
            allowed.
        lock_joints: Name(s) of joints to fix (e.g. gripper fingers), added to
            the registry's own list for built-ins. Locked joints keep their
            SRDF / registry home value, else their neutral value. Locking a
            joint of a mimic group locks the whole group; mimic groups are
            always locked (Pinocchio's ABA cannot simulate them).
        srdf: SRDF file whose first valid ``group_state`` gives the home pose.
        home: Home pose in joint coordinates (``nv`` values after locking, or
            a mapping joint name -> value). Overrides SRDF and registry.
        gravity: Gravity magnitude [m/s²] along -z (default: the registry's,
            else 9.81).
        name: Name for the arm (default: registry name or file stem).
        geometry: Load and check visual and collision meshes now (otherwise
            they load on first use of :meth:`Arm.geometry`).
        armature: Rotor inertia [kg m² or kg] added to the joint-space mass
            matrix (Pinocchio's ``model.armature``): one value for every
            joint, one per joint (after locking), or a mapping joint ->
            value. Real actuators have it; it is the physical cure for tiny
            wrist inertias. Default: none (an MJCF file's own ``armature``).
        ee_frame: Frame used as the end effector (tip payloads, trails).
            Default: the registry's, else the deepest frame on the last joint
            of the actuated chain (never a finger).
        xacro_args: Arguments of a xacro file, ``{"name": "value"}`` or
            ``["name:=value"]``.
        xacro_properties: Properties a xacro file uses without defining them
            (a fragment cut from a larger description), same forms; one
            the file defines itself or never uses is refused.
        repair_inertia: Replace inertias that are not physical (that break
            the triangle inequality, or are not positive definite) by the
            nearest physical ones (a warning either way).
        inertia_from: ``"collision"`` or ``"visual"``: give every link that
            has no ``<inertial>`` one estimated from its geometry of that
            kind (a solid of uniform density; primitives in closed form,
            meshes with trimesh, a mesh that is not closed by its convex
            hull), each reported as an ``inertia-estimated`` warning. For
            kinematics-only files, which are refused without it. Links with
            an ``<inertial>`` are left as they are. URDF and xacro only.
        density: Density of the estimated links [kg/m³] (default 1000,
            water, as MuJoCo's default). Needs ``inertia_from``.
        total_mass: Mass of the whole description [kg] (every link, links
            with an ``<inertial>`` included); what is left after those and
            ``link_masses`` is shared out over the estimated links by
            volume. Instead of ``density``; needs ``inertia_from``.
        link_masses: Mass [kg] of single estimated links, by link name;
            needs ``inertia_from``.

    Returns:
        The validated :class:`Arm`.

    Raises:
        ArmNotFoundError: Unknown name and no such file.
        URDFError: Any validation failure (subclass says which kind), including
            a mass matrix that is singular at home or at a check pose.
        XacroError: A xacro file that cannot be expanded, or no ``xacro``
            package installed.
        ConfigError: Bad chain size, locked joint, home pose, armature,
            end-effector frame or inertia estimate options.
    """
    from mrms.robots._inertia import InertiaEstimate

    key = str(name_or_path)
    spec: ArmSpec | None = ARM_SPECS.get(key)
    # A single folder or joint name is accepted as well as a list of them.
    if isinstance(package_dirs, (str, Path)):
        package_dirs = [package_dirs]
    if isinstance(lock_joints, str):
        lock_joints = (lock_joints,)
    if ee_frame is not None:
        _v.string(ee_frame, "ee_frame (a frame name)")
    _v.boolean(repair_inertia, "repair_inertia")
    extra_pkg = [p if isinstance(p, Path) else str(p) for p in (package_dirs or ())]
    estimate = InertiaEstimate.from_options(inertia_from, density, total_mass, link_masses)
    options: dict[str, Any] = dict(armature=armature, repair_inertia=repair_inertia,
                                   xacro_args=xacro_args, xacro_properties=xacro_properties,
                                   user_ee=bool(ee_frame),
                                   estimate=estimate)
    if spec is not None:
        base = repo_robots_dir() if spec.source == "mrms" else erd_robots_dir()
        urdf_path = base / spec.urdf
        pkg: list[str | Path] = [erd_share_dir()] if spec.source == "example-robot-data" else []
        srdf_path = Path(srdf) if srdf is not None else (base / spec.srdf if spec.srdf else None)
        return _load(
            urdf_path.read_bytes() if urdf_path.is_file() else _missing_builtin(key, urdf_path),
            source=str(urdf_path), base_dir=urdf_path.parent, package_dirs=pkg + extra_pkg,
            lock=tuple(spec.lock_joints) + tuple(lock_joints), srdf_path=srdf_path,
            home_states=spec.home_states if srdf is None else (),
            registry_home=spec.home, registry_lock=spec.lock_joints, home=home,
            gravity=gravity if gravity is not None else spec.gravity,
            name=name or spec.name, ee_frame=ee_frame or spec.ee_frame, geometry=geometry,
            path=urdf_path, **options,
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
            ee_frame=ee_frame or "tool0", geometry=geometry, path=None, **options,
        )
    path = Path(key).expanduser()
    if not path.is_file():
        if path.exists():
            raise ArmNotFoundError(f"{key}: is not a file (expected a URDF, xacro or MJCF file)")
        raise ArmNotFoundError(
            f"unknown arm {key!r}{_v.suggest(key, builtin_arm_names())}: not a built-in name "
            f"and no such file. Built-in arms: "
            f"{', '.join(builtin_arm_names())}, chain-N and chain-N-planar (N = 1..64)"
        )
    stem = path.name
    for suffix in (".xacro", ".urdf", ".xml"):
        stem = stem[:-len(suffix)] if stem.lower().endswith(suffix) else stem
    if stem == "robot" and path.parent.name:  # robosuite's robots/<name>/robot.xml
        stem = path.parent.name
    return _load(
        _val.read_urdf_bytes(path), source=str(path), base_dir=path.resolve().parent,
        package_dirs=extra_pkg, lock=tuple(lock_joints),
        srdf_path=Path(srdf) if srdf else None, home_states=(), registry_home=None, home=home,
        gravity=gravity, name=name or stem, ee_frame=ee_frame or "", geometry=geometry,
        path=path, **options,
    )


def _missing_builtin(key: str, path: Path) -> bytes:
    raise ArmNotFoundError(f"built-in arm {key!r}: its URDF {path} is missing from the install")


def _describe(
    data: bytes, *, source: str, base_dir: Path | None, path: Path | None,
    plain: list[Path], mapped: dict[str, Path], geometry: bool, repair_inertia: bool,
    xacro_args: Any, estimate: Any, xacro_properties: Any = None,
) -> tuple[Any, Any, str, list[_val.Finding], dict[str, list[str]], dict[str, float], str,
           list[Path]]:
    """Parse, expand, normalize and validate; build the full Pinocchio model.

    Returns ``(full, root, text, findings, mimic groups, effort limits, inertia hint,
    estimate meshes)``; ``text`` is the URDF the model was built from ("" for MJCF);
    the hint completes the refusal of a joint without inertia (:func:`_inertia_hint`);
    the meshes are the files an ``inertia_from`` estimate read.
    """
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    from mrms.robots import _conventions, _mjcf, _xacro

    root = _val.parse_urdf(data, source=source, root_tags=("robot", "mujoco"))
    _val.check_description_bounds(root, source=source)  # before xacro, urdfdom, Pinocchio
    findings: list[_val.Finding] = []
    if _mjcf.is_mjcf(root):
        if path is None:
            raise URDFStructureError(f"{source}: an MJCF model must be loaded from a file")
        if estimate is not None:
            raise ConfigError(f"{source}: inertia_from applies to URDF and xacro files; an MJCF "
                              "file's inertias come from the file itself (MuJoCo computes "
                              "missing ones from the geoms: compiler inertiafromgeom)")
        full = _mjcf.build_mjcf_model(path, source=source)
        findings += _mjcf.check_model_inertias(full, source=source, repair=repair_inertia)
        return (full, root, "", findings, _mjcf.mjcf_mimic_groups(root),
                _mjcf.mjcf_effort_limits(root), "", [])
    expanded = _xacro.uses_xacro(path, root)
    if expanded:
        if path is None:
            raise XacroError(f"{source}: xacro content can only be expanded from a file")
        properties = _xacro.parse_xacro_args(xacro_properties, what="property")
        text = _xacro.expand_xacro(_xacro.XacroJob(
            path, args=_xacro.parse_xacro_args(xacro_args), package_dirs=plain,
            package_map=mapped, max_bytes=_val.max_urdf_bytes(), properties=properties))
        findings.append(finding("info", "xacro-expanded", "file",
                                 f"{source}: expanded with xacro (arguments "
                                 f"{_xacro.parse_xacro_args(xacro_args) or 'none'}"
                                 + (f", properties {properties}" if properties else "") + ")"))
        root = _val.parse_urdf(text.encode("utf-8"), source=source)
        _val.check_description_bounds(root, source=source, expanded=True)
    elif xacro_args or xacro_properties:
        given = "xacro_args" if xacro_args else "xacro_properties"
        raise ConfigError(f"{source}: {given} given, but the file does not use xacro")
    rewrites = _conventions.rewrite_mesh_uris(root, source=source, base_dir=base_dir,
                                              package_map=mapped)
    without = [str(el.get("name")) for el in root.findall("link")
               if el.get("name") and el.find("inertial") is None]
    estimate_meshes: list[Path] = []
    if estimate is not None:
        from mrms.robots._inertia import estimate_inertials

        # Before validation, so the estimated inertials are checked like the file's own.
        estimated, without, estimate_meshes = estimate_inertials(
            root, estimate, source=source, base_dir=base_dir,
            package_dirs=plain + list(mapped.values()))
        rewrites += estimated
    if repair_inertia:
        rewrites += _conventions.repair_inertias(root, source=source)
    checked = _val.validate_urdf_tree(
        root, source=source, base_dir=base_dir, package_dirs=plain + list(mapped.values()),
        check_meshes=geometry,
    )
    try:
        _val.raise_for_errors(checked)
    except URDFStructureError as exc:
        hint = _xacro.duplicates_hint(path, checked) if expanded and path is not None else ""
        if not hint:
            raise
        raise type(exc)(f"{exc}{hint}") from exc
    rewrites += _conventions.apply_inertial_conventions(root, source=source)
    findings = checked + findings + rewrites
    text = ET.tostring(root, encoding="unicode")
    try:
        with _native_stderr.captured() as noise:  # urdfdom's own "Error:" lines
            full = pin.buildModelFromXML(text)
    except Exception as exc:  # Pinocchio's parser errors are RuntimeError/ValueError
        why = _native_stderr.first_error(noise)
        raise URDFStructureError(f"{source}: Pinocchio could not build a model: {exc}"
                                 + (f" (urdfdom: {why})" if why else "")) from exc
    mass_findings = _val.check_model_masses(full, root, source=source)
    _val.raise_for_errors(mass_findings)
    from mrms.robots._frames import mimic_groups

    return (full, root, text, findings + list(mass_findings), mimic_groups(root), {},
            _inertia_hint(root, without, estimate), estimate_meshes)


def _inertia_hint(root: Any, massless: Sequence[str], estimate: Any) -> str:
    """What a refusal for missing inertia adds about links without ``<inertial>``.

    ``massless`` are the links left without one; only those with geometry that an
    estimate could use are worth a hint.
    """
    kinds = ("collision", "visual") if estimate is None else tuple(
        k for k in ("collision", "visual") if k != estimate.geometry)
    shaped = [el.get("name") for el in root.findall("link")
              if el.get("name") in set(massless) and any(el.find(k) is not None for k in kinds)]
    if not shaped:
        return ""
    if estimate is None:
        return ("; or estimate the missing inertials from the geometry: "
                "inertia_from='collision' or 'visual' (--inertia-from collision), "
                "with density=/--density KG_PER_M3 or total_mass=/--total-mass KG")
    shown = ", ".join(repr(n) for n in shaped[:6]) + (" ..." if len(shaped) > 6 else "")
    return (f"; the links {shown} have no {estimate.geometry} geometry, so "
            f"inertia_from={estimate.geometry!r} left them massless; they have {kinds[0]} "
            f"geometry (inertia_from={kinds[0]!r})")


def _load(
    data: bytes,
    *,
    source: str,
    base_dir: Path | None,
    package_dirs: Sequence[str | Path],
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
    path: Path | None = None,
    armature: Any = None,
    repair_inertia: bool = False,
    xacro_args: Any = None,
    xacro_properties: Any = None,
    user_ee: bool = False,
    estimate: Any = None,
) -> Arm:
    import pinocchio as pin

    from mrms.robots import _dynamics, _frames
    from mrms.robots._conventions import split_package_dirs

    plain, mapped = split_package_dirs(package_dirs)
    full, root, text, findings, groups, efforts, inertia_hint, estimate_meshes = _describe(
        data, source=source, base_dir=base_dir, path=path, plain=plain, mapped=mapped,
        geometry=geometry, repair_inertia=repair_inertia, xacro_args=xacro_args,
        estimate=estimate, xacro_properties=xacro_properties,
    )
    is_mjcf = not text
    named = pin.Model(full)
    findings += _frames.unique_frame_names(named, source=source)

    if gravity is not None:
        gravity = _v.real(gravity, "gravity", 0.0, unit="m/s²")
        named.gravity.linear = np.array([0.0, 0.0, -float(gravity)])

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

    for joint in lock:
        if not full.existJointName(joint):
            movable = [full.names[i] for i in range(1, full.njoints)]
            raise ConfigError(
                f"{source}: cannot lock joint {joint!r}: no such joint; joints are {movable}"
                + _v.suggest(joint, movable)
            )
    groups = {d: [f for f in fs if full.existJointName(f)] for d, fs in groups.items()}
    groups = {d: fs for d, fs in groups.items() if fs}
    for driver in list(groups):
        if driver and not full.existJointName(driver):
            groups[""] = groups.pop(driver)  # mimics an unknown joint: lock the followers
    lock, mimic_findings = _frames.lock_with_mimic(lock, groups, source=source)
    findings += mimic_findings
    lock_ids: list[int] = []
    for joint in lock:
        jid = full.getJointId(joint)
        if jid not in lock_ids:  # naming a joint twice (e.g. one the registry locks) is harmless
            lock_ids.append(jid)
    model = pin.buildReducedModel(named, lock_ids, q_ref) if lock_ids else pin.Model(named)
    if gravity is not None:
        model.gravity.linear = named.gravity.linear.copy()
    for jname, effort in efforts.items():
        if model.existJointName(jname):
            model.effortLimit[model.joints[model.getJointId(jname)].idx_v] = effort

    joints = _joint_infos(model, source, findings)
    if not joints:
        raise URDFStructureError(f"{source}: no movable joint left after locking {list(lock)}")
    joint_names = [j.name for j in joints]
    if armature is not None:
        armature_values = _dynamics.parse_armature(armature, joint_names)
        chosen = [j for j in joints if not isinstance(armature, Mapping) or j.name in armature]
        if armature_values is not None:
            _dynamics.apply_armature(
                model, chosen, armature_values[[joint_names.index(j.name) for j in chosen]])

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
    findings += _dynamics.check_mass_matrix(
        model, joints, coordinates_of_q(joints, q_home),
        lambda s: q_of_coordinates(joints, model.nq, s), source=source, hint=inertia_hint,
    )

    if ee_frame and not model.existFrame(ee_frame):
        if user_ee:
            frames = [f.name for f in model.frames]
            raise ConfigError(f"{source}: ee_frame {ee_frame!r} is not a frame of the arm; "
                              f"frames are {frames}" + _v.suggest(ee_frame, frames))
        ee_frame = ""
    if not ee_frame:
        ee_frame = _frames.tip_frame(named, model, lock)

    def build_geometry(kind: str) -> Any:
        gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
        if not is_mjcf:
            _val.raise_for_errors(_val.validate_urdf_tree(
                root, source=source, base_dir=base_dir,
                package_dirs=plain + list(mapped.values()), check_meshes=True,
            ))
        try:
            with _native_stderr.captured():  # assimp/coal print on fd 2 as well
                if is_mjcf:
                    geom = pin.buildGeomFromMJCF(full, str(path), gtype)
                else:
                    dirs = [str(p) for p in plain] + ([str(base_dir)] if base_dir else [])
                    geom = pin.buildGeomFromUrdfString(full, text, gtype, package_dirs=dirs)
        except (ValueError, RuntimeError) as exc:  # coal/assimp: a mesh file it cannot read
            raise URDFError(f"{source}: the {kind} meshes could not be loaded: "
                            f"{_native_stderr.exception_reason(exc)}") from exc
        if lock_ids:
            _, geom = pin.buildReducedModel(named, geom, lock_ids, q_ref)
        _scene_safe_names(geom)
        return geom

    arm = Arm(
        name=name, model=model, data=model.createData(), source=source, joints=joints,
        q_home=q_home, home_source=home_source, urdf_text=text,
        package_dirs=tuple(plain) + tuple(mapped.values()), findings=tuple(findings),
        ee_frame=ee_frame, inertia_meshes=tuple(str(p) for p in estimate_meshes),
        _geometry_builder=build_geometry,
    )
    if geometry:
        arm.geometry("visual")
        arm.geometry("collision")
    return arm


def _scene_safe_names(geom: Any) -> None:
    """Geometry names without ``/``: xacro's default prefix makes links like ``/base_link``,
    and a name is one element of a Meshcat scene path (``.../visuals/<name>``)."""
    taken = {g.name for g in geom.geometryObjects}
    for g in geom.geometryObjects:
        if "/" not in g.name:
            continue
        base = g.name.strip("/").replace("/", "_") or "geometry"
        new, n = base, 2
        while new in taken:
            new, n = f"{base}_{n}", n + 1
        taken.add(new)
        g.name = new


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
