"""Frames and joint groups of a loaded model: unique frame names, mimic groups, the tip.

* :func:`unique_frame_names`: a link and a joint may share a name (Kinova's
  ``gen3lite.urdf``: ``END_EFFECTOR``), which makes ``model.getFrameId(name)``
  ambiguous. The copy used by mrms keeps the link's name for the link and
  renames the other frame (``<name>_joint``; a movable joint keeps its name,
  which Pinocchio's algorithms look up, and the link becomes ``<name>_link``).
* :func:`mimic_groups` and :func:`lock_with_mimic`: Pinocchio 4.1 builds mimic
  joints (``buildModelFromXML(..., mimic=True)``) and its RNEA and CRBA handle
  them, but ABA, which the plant integrates, refuses them ("This algorithm
  does not support Joint Mimic type"). Without ``mimic=True`` they would be
  independent actuated joints, which is wrong. So every mimic group (a driver
  and the joints that mimic it) is locked as one, with a finding.
* :func:`tip_frame`: the end effector chosen automatically: the deepest frame
  on the last joint of the actuated chain (where the kinematic tree first
  branches, e.g. into fingers, or its leaf), never a frame under a finger.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

from mrms.robots.validation import Finding

__all__ = ["lock_with_mimic", "mimic_groups", "tip_frame", "unique_frame_names"]

_FINGERISH = re.compile(r"finger|knuckle|jaw|pad|tip_link|claw|gripper_link", re.IGNORECASE)


def unique_frame_names(model: Any, *, source: str) -> list[Finding]:
    """Rename clashing frames of ``model`` in place (see the module docstring)."""
    import pinocchio as pin

    by_name: dict[str, list[int]] = {}
    for k, frame in enumerate(model.frames):
        by_name.setdefault(frame.name, []).append(k)
    taken = set(by_name)
    findings = []
    for name, ids in by_name.items():
        if len(ids) < 2:
            continue
        types = {k: model.frames[k].type for k in ids}
        movable = [k for k in ids if types[k] == pin.FrameType.JOINT]
        body = [k for k in ids if types[k] == pin.FrameType.BODY]
        keep = movable[0] if movable else (body[0] if body else ids[0])
        for k in ids:
            if k == keep:
                continue
            suffix = "_link" if types[k] == pin.FrameType.BODY else "_joint"
            new = name + suffix
            n = 2
            while new in taken:
                new, n = f"{name}{suffix}{n}", n + 1
            taken.add(new)
            model.frames[k].name = new
            findings.append(Finding(
                "info", "frame-renamed", f"frame {name!r}",
                f"{source}: {name!r} names both a link and a joint; the "
                f"{str(types[k]).rsplit('.', 1)[-1].lower()} frame is called {new!r} in mrms "
                f"(the {str(types[keep]).rsplit('.', 1)[-1].lower()} keeps {name!r})", None,
            ))
    return findings


def mimic_groups(root: ET.Element | None) -> dict[str, list[str]]:
    """Driver joint -> the joints that mimic it (``<mimic joint=...>``), from a URDF tree."""
    groups: dict[str, list[str]] = {}
    if root is None:
        return groups
    for joint in root.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name"):
            groups.setdefault(mimic.get("joint") or "", []).append(joint.get("name") or "")
    return groups


def lock_with_mimic(
    lock: Sequence[str], groups: dict[str, list[str]], *, source: str,
) -> tuple[tuple[str, ...], list[Finding]]:
    """The joints to lock: ``lock`` plus every mimic group, whole; one finding per group."""
    out = list(dict.fromkeys(lock))
    findings = []
    for driver, followers in groups.items():
        members = ([driver] if driver else []) + followers
        asked = [m for m in members if m in lock]
        out.extend(m for m in members if m not in out)
        if asked:
            what = (f"locking {asked} locks its mimic group {members} (joints {followers} "
                    f"mimic {driver!r})")
            severity = "info"
        else:
            what = (f"joints {followers} mimic {driver!r}; Pinocchio's forward dynamics (ABA) "
                    f"cannot simulate mimic joints, so the group {members} is locked at its "
                    "home value (lock it yourself to silence this)")
            severity = "warning"
        findings.append(Finding(severity, "mimic-locked", f"joint {driver!r}",  # type: ignore[arg-type]
                                f"{source}: joint {driver!r}: {what}", None))
    return tuple(out), findings


def tip_frame(full: Any, model: Any, locked: Sequence[str]) -> str:
    """The automatic end-effector frame of ``model`` (reduced from ``full``).

    The actuated chain is followed in ``full`` from the root while each joint
    has exactly one child joint; it ends at a leaf or where the tree branches
    (fingers, two arms). The frame is the deepest one on that last joint (in
    ``full``), skipping finger-like frames while any other remains.
    """
    children: dict[int, list[int]] = {j: [] for j in range(full.njoints)}
    for j in range(1, full.njoints):
        children[int(full.parents[j])].append(j)
    size: dict[int, int] = {}
    for j in reversed(range(full.njoints)):
        size[j] = 1 + sum(size[c] for c in children[j])
    current = 0
    while children[current]:
        kids = children[current]
        if current != 0 and len(kids) != 1:
            break
        current = max(kids, key=lambda c: size[c])  # at the root: the largest subtree
    tip = current
    if full.names[tip] in locked and _FINGERISH.search(full.names[tip]) and tip != 0:
        tip = int(full.parents[tip])
    depth: dict[int, int] = {}
    candidates = []
    for k, frame in enumerate(full.frames):
        parent = int(frame.parentFrame)
        depth[k] = depth.get(parent, 0) + 1 if k else 0
        if int(frame.parentJoint) == tip and model.existFrame(frame.name):
            candidates.append(k)
    if not candidates:
        return str(model.frames[len(model.frames) - 1].name)
    plain = [k for k in candidates if not _FINGERISH.search(full.frames[k].name)]
    pool = plain or candidates
    best = max(pool, key=lambda k: (depth[k], k))
    return str(full.frames[best].name)
