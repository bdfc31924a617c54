"""Validation of a parsed URDF tree: structure, then physics, then meshes."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from mrms.errors import URDFSyntaxError
from mrms.robots.validation._findings import Finding, _Report
from mrms.robots.validation._graph import _check_graph, _check_subtrees
from mrms.robots.validation._meshes import _check_meshes
from mrms.robots.validation._physics import _check_inertial
from mrms.robots.validation._structure import _check_joints, _check_links, _check_shapes

__all__ = ["validate_urdf_tree"]


def validate_urdf_tree(
    root: ET.Element,
    *,
    source: str,
    base_dir: Path | None,
    package_dirs: Sequence[Path],
    check_meshes: bool,
) -> list[Finding]:
    """Check a parsed URDF for structural, physical and mesh problems.

    Args:
        root: The ``<robot>`` element returned by :func:`parse_urdf`.
        source: The name of the file, used in messages.
        base_dir: Directory that relative mesh paths are relative to (the
            URDF's directory); ``None`` if the URDF did not come from a file.
        package_dirs: Directories holding ROS packages: ``package://pkg/x``
            is looked up as ``<dir>/pkg/x``.
        check_meshes: Whether every mesh file must exist. Mesh paths that
            leave the allowed roots are errors either way.

    Returns:
        One finding per problem: structure first, then physics, then meshes.
        A list without errors means the URDF may be given to Pinocchio.
    """
    report = _Report(source)
    with report.guarded("validator"):
        if root.tag != "robot":
            report.error(URDFSyntaxError, "root-not-robot", "file",
                         f"the root element is <{str(root.tag)[:80]}>, expected <robot>")
            return report.findings
        if not root.get("name"):
            report.structure("robot-name-missing", "robot",
                             "the <robot> element has no name attribute (Pinocchio needs one)")
        links = _check_links(root, report)
        joints = _check_joints(root, links, report)
        _check_graph(links, joints, report)
        parent_type: dict[str, str] = {}
        for joint in joints:
            if joint.child is not None:
                parent_type.setdefault(joint.child, joint.type)
        for link_el in root.findall("link"):
            _check_shapes(link_el, report)
            _check_inertial(link_el, report, parent_type.get(link_el.get("name") or "", None))
        _check_subtrees(root, links, joints, report)
        _check_meshes(root, base_dir, package_dirs, check_meshes, report)
    return report.findings
