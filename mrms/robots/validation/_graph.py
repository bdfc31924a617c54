"""Checks of the kinematic graph: one root, no cycle, branches, massless subtrees."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import defaultdict

from mrms.robots.validation._findings import _link, _names, _q, _Report
from mrms.robots.validation._masses import _xml_masses
from mrms.robots.validation._structure import _MOVABLE, _JointInfo


def _check_graph(links: list[str], joints: list[_JointInfo], report: _Report) -> None:
    """Check the kinematic graph: one root, no cycle, one parent per link."""
    parents: dict[str, list[str]] = defaultdict(list)
    children: dict[str, list[str]] = defaultdict(list)
    for joint in joints:
        if joint.parent is not None and joint.child is not None:
            parents[joint.child].append(joint.name)
            children[joint.parent].append(joint.child)
    for link in links:
        if len(parents[link]) > 1:
            report.structure("link-multiple-parents", _link(link),
                             f"the link is the child of {len(parents[link])} joints "
                             f"{_names(parents[link])}; a link has at most one parent joint")
    roots = [link for link in links if not parents[link]]
    if len(roots) > 1:
        report.structure("several-roots", "robot",
                         f"the URDF has {len(roots)} root links (links that are no joint's child) "
                         f"{_names(roots)}; an arm has exactly one base link")
    for cycle in _find_cycles(links, children):
        report.structure("cycle", _link(cycle[0]),
                         f"the joints form a cycle through the links {_names(cycle)}; a URDF "
                         "must be a tree")


def _find_cycles(links: list[str], children: dict[str, list[str]]) -> list[list[str]]:
    """Find cycles by an iterative depth-first search, one per back edge."""
    state = dict.fromkeys(links, 0)  # 0 unvisited, 1 on the current path, 2 done
    cycles: list[list[str]] = []
    seen: set[frozenset[str]] = set()
    for start in links:
        if state[start]:
            continue
        path = [start]
        stack = [iter(children.get(start, ()))]
        state[start] = 1
        while stack:
            child = next(stack[-1], None)
            if child is None:
                stack.pop()
                state[path.pop()] = 2
            elif state.get(child) == 1:
                cycle = path[path.index(child):]
                if frozenset(cycle) not in seen:
                    seen.add(frozenset(cycle))
                    cycles.append(cycle)
            elif state.get(child) == 0:
                state[child] = 1
                path.append(child)
                stack.append(iter(children.get(child, ())))
    return cycles


def _check_subtrees(
    root: ET.Element, links: list[str], joints: list[_JointInfo], report: _Report
) -> None:
    """Warn about branches of movable joints and about joints that move no mass."""
    if report.has("cycle", "link-multiple-parents"):
        return  # not a tree; the structure errors say why
    has_mass = {
        name: value is None or value != 0.0 for name, (value, _) in _xml_masses(root).items()
    }
    below: dict[str, list[tuple[_JointInfo, str]]] = defaultdict(list)
    for joint in joints:
        if joint.parent is not None and joint.child is not None:
            below[joint.parent].append((joint, joint.child))
    massive: dict[str, bool] = {}  # some link at or below has mass
    movable: dict[str, bool] = {}  # some movable joint below
    for start in links:  # iterative post-order, so long chains cannot overflow the stack
        stack = [(start, False)]
        while stack:
            link, expanded = stack.pop()
            if expanded:
                massive[link] = has_mass.get(link, False) or any(massive[c] for _, c in below[link])
                movable[link] = any(j.type in _MOVABLE or movable[c] for j, c in below[link])
            elif link not in massive:
                stack.append((link, True))
                stack.extend((c, False) for _, c in below[link] if c not in massive)
    for link in links:
        branches = [j.name for j, c in below[link] if j.type in _MOVABLE or movable[c]]
        if len(branches) > 1:
            report.warn("tree-branch", _link(link),
                        f"the link has {len(branches)} child joints leading to movable joints "
                        f"{_names(branches)}, so the kinematic tree branches (fine for a gripper; "
                        "lock the extra joints to get a serial chain)")
    for joint in joints:
        if joint.type in _MOVABLE and joint.child is not None and not massive.get(joint.child):
            report.warn("massless-subtree", joint.element,
                        f"the {joint.type} joint moves only massless links (no link with mass at "
                        f"or below link {_q(joint.child)}), so its dynamics are degenerate")
