"""Size bounds of a parsed description, checked before Pinocchio, urdfdom or xacro see it.

The safe XML parser already bounds the bytes and the elements of a file;
here the joint and link counts are bounded, since Pinocchio's data for an
``n``-joint model grow as ``n³`` (about ``70 n³`` bytes: 1000 joints need
65 GiB to create, 4000 crash ``buildModelFromXML``). The counts come from the
XML as written: URDF ``<link>`` and non-fixed ``<joint>`` children of
``<robot>``; MJCF ``<body>``, ``<joint>`` and ``<freejoint>`` in ``<worldbody>``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from mrms import limits
from mrms.errors import URDFSecurityError, URDFStructureError

__all__ = ["check_description_bounds", "pinocchio_data_bytes"]


def pinocchio_data_bytes(n_joints: int) -> int:
    """Rough size [bytes] of one ``pinocchio.Data`` of a serial ``n_joints`` model.

    Measured with Pinocchio 4.1 by ``python benchmarks/pinocchio_memory.py``
    (growth of the maximum resident size in ``createData``): 72 MB at 100
    joints, 538 MB at 200, i.e. about ``70 n³`` bytes, plus a base.
    """
    return int(70 * n_joints**3 + 1_000_000)


def check_description_bounds(root: ET.Element, *, source: str, expanded: bool = False) -> None:
    """Refuse a description with more links/bodies or movable joints than the limits.

    Args:
        root: The ``<robot>`` (URDF) or ``<mujoco>`` (MJCF) element.
        source: The file, for messages.
        expanded: The tree is a xacro expansion (said in the message).

    Raises:
        URDFSecurityError: Too many movable joints or links (the message has
            the count, the limit and the variable that raises it).
        URDFStructureError: An MJCF ``<include>``: Pinocchio's MJCF parser
            ignores it, so the model would silently miss what it includes.
    """
    what = "the xacro expansion" if expanded else "the description"
    if root.tag == "mujoco":
        include = next(root.iter("include"), None)
        if include is not None:
            raise URDFStructureError(
                f"{source}: <include file={include.get('file')!r}>: Pinocchio's MJCF parser "
                "ignores <include> (the model would silently lack what it includes); merge the "
                "included file into this one")
        worlds = root.findall("worldbody")  # not the <joint> of <default>, <equality>, ...
        n_links = sum(1 for w in worlds for _ in w.iter("body"))
        n_joints = sum(1 for w in worlds for el in w.iter() if el.tag in ("joint", "freejoint"))
        links_word = "bodies"
    else:
        n_links = len(root.findall("link"))
        n_joints = sum(1 for el in root.findall("joint") if el.get("type") != "fixed")
        links_word = "links"
    limits.check("links", n_links, where=source, error=URDFSecurityError,
                 what=f"{what} has {n_links} {links_word}")
    limits.check(
        "joints", n_joints, where=source, error=URDFSecurityError,
        what=f"{what} has {n_joints} movable joints (Pinocchio's data alone would need about "
             f"{limits.format_bytes(pinocchio_data_bytes(n_joints))} per arm)")
