"""Adjacent link pairs of a URDF tree: the parent and child links of each joint.

MoveIt's Setup Assistant always disables them (their meshes touch at the joint).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

__all__ = ["adjacent_link_pairs_of"]


def adjacent_link_pairs_of(urdf_xml: str, links_with_geometry: set[str]) -> set[tuple[str, str]]:
    """Sorted parent/child link-name pairs of every joint of ``urdf_xml``.

    A link without collision geometry is walked through (up its fixed or moving joints) to the
    nearest ancestor with geometry, as MoveIt's Setup Assistant does; links without geometry are
    never part of a pair.
    """
    root = ET.fromstring(urdf_xml)
    parent_of: dict[str, str] = {}
    for joint in root.iter("joint"):
        p_elem, c_elem = joint.find("parent"), joint.find("child")
        if p_elem is not None and c_elem is not None:
            parent_of[c_elem.get("link", "")] = p_elem.get("link", "")
    pairs = set()
    for child, parent in parent_of.items():
        if child not in links_with_geometry:
            continue
        p = parent
        while p not in links_with_geometry and p in parent_of:
            p = parent_of[p]
        if p in links_with_geometry and p != child:
            pairs.add((min(p, child), max(p, child)))
    return pairs
