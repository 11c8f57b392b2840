"""What an SRDF says: the link pairs it disables and its planning groups (MoveIt's srdfdom).

A ``<group>`` lists ``<joint name=…/>``, ``<link name=…/>`` (the joint that carries the link),
``<chain base_link=… tip_link=…/>`` (the joints from base to tip; the tip must be below the
base) and ``<group name=…/>`` (another group's joints), in any mix; a ``<joint>`` that is the
SRDF's ``<virtual_joint>`` (world to root, not in the URDF) is skipped. A group's joints come
out in the URDF's order; which of them a planner can move is the robot's business
(:meth:`harvest_plan.robot.robot.Robot.from_urdf` keeps the moving ones).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from pathlib import Path

from harvest_plan.exceptions import RobotModelError

__all__ = ["read_srdf_disabled_pairs", "read_srdf_groups", "srdf_group_names"]

log = logging.getLogger(__name__)

#: Elements of an SRDF (MoveIt's srdfdom); a file with ``<link>``/``<joint>`` and none of these
#: is a URDF passed as the SRDF.
_SRDF_TAGS = frozenset({
    "disable_collisions", "enable_collisions", "disable_default_collisions", "group",
    "group_state", "end_effector", "virtual_joint", "passive_joint", "link_sphere_approximation",
    "joint_property",
})  # fmt: skip


def read_srdf_disabled_pairs(srdf_path: str | Path) -> frozenset[tuple[str, str]]:
    """Read ``<disable_collisions link1= link2=/>`` entries of an SRDF.

    Returns:
        Sorted (link_a, link_b) name pairs.

    Raises:
        RobotModelError: the file is missing, is not valid SRDF XML (root ``<robot>``), or is a
            URDF (``<link>``/``<joint>`` elements and no SRDF element).
    """
    path = Path(srdf_path)
    root = _srdf_root(path)
    if root.tag != "robot":
        raise RobotModelError(f"SRDF {path}: the root element must be <robot>, got <{root.tag}>")
    tags = {child.tag for child in root}
    if tags & {"link", "joint"} and not tags & _SRDF_TAGS:
        raise RobotModelError(
            f"SRDF {path} is a URDF (it has <link>/<joint> elements and no SRDF element such "
            "as <disable_collisions> or <group>); pass the robot's .srdf file, or no SRDF"
        )
    pairs = set()
    for elem in root.iter("disable_collisions"):
        a, b = elem.get("link1"), elem.get("link2")
        if not a or not b:
            raise RobotModelError(f"{path}: <disable_collisions> needs link1 and link2")
        pairs.add((min(a, b), max(a, b)))
    return frozenset(pairs)


def _srdf_root(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise RobotModelError(f"cannot read SRDF {path}: {e}") from e


def srdf_group_names(srdf_path: str | Path) -> tuple[str, ...]:
    """Names of the ``<group>`` elements of an SRDF, in file order.

    Raises:
        RobotModelError: the file is missing or is not XML.
    """
    root = _srdf_root(Path(srdf_path))
    return tuple(dict.fromkeys(str(g.get("name")) for g in root.findall("group") if g.get("name")))


def _tree(urdf_xml: str) -> tuple[list[str], dict[str, str], dict[str, tuple[str, str]]]:
    """URDF joint names in file order, child link → joint, joint → (parent, child)."""
    names: list[str] = []
    joint_of_child: dict[str, str] = {}
    ends: dict[str, tuple[str, str]] = {}
    for joint in ET.fromstring(urdf_xml).iter("joint"):
        name, parent, child = joint.get("name", ""), joint.find("parent"), joint.find("child")
        if not name or parent is None or child is None:
            continue
        names.append(name)
        ends[name] = (parent.get("link", ""), child.get("link", ""))
        joint_of_child[ends[name][1]] = name
    return names, joint_of_child, ends


def read_srdf_groups(
    srdf_path: str | Path, urdf_xml: str, unloaded: dict[str, str] | None = None
) -> dict[str, list[str]]:
    """Group name → the URDF joints of that SRDF group, in the URDF's order.

    Args:
        srdf_path: SRDF file.
        urdf_xml: The URDF the SRDF describes.
        unloaded: If given, a group that names a joint, link or group that does not exist
            (or a chain that is not one) is left out and its reason stored here (group name →
            message), instead of refusing the file; a group containing such a group too.

    Raises:
        RobotModelError: the SRDF cannot be read, or (without ``unloaded``) a group names a
            joint, link or group that does not exist (a chain: its base or tip link).
    """
    path = Path(srdf_path)
    root = _srdf_root(path)
    order, joint_of_child, ends = _tree(urdf_xml)
    elements = {g.get("name", ""): g for g in root.findall("group") if g.get("name")}
    virtual = {v.get("name", ""): v.get("type", "") for v in root.findall("virtual_joint")}
    links = set(joint_of_child) | {p for p, _ in ends.values()}

    def joints_of(name: str, seen: tuple[str, ...]) -> set[str]:
        if name in seen:
            raise RobotModelError(f"SRDF {path}: group {name!r} contains itself")
        if name not in elements:
            raise RobotModelError(f"SRDF {path}: group {seen[-1]!r} names no group {name!r}")
        out: set[str] = set()
        for item in elements[name]:
            what = f"SRDF {path}: group {name!r}"
            if item.tag == "joint":
                jname = item.get("name", "")
                if jname in virtual and jname not in ends:
                    # the SRDF's joint from the world to the root: not part of the URDF
                    if virtual[jname] != "fixed":
                        log.warning(
                            "%s names %s virtual joint %r, which is not planned (the base "
                            "stays where the URDF puts it)",
                            what,
                            virtual[jname] or "a",
                            jname,
                        )
                    continue
                if jname not in ends:
                    raise RobotModelError(f"{what} names no joint {jname!r}")
                out.add(jname)
            elif item.tag == "link":
                link = item.get("name", "")
                if link not in joint_of_child and link not in {p for p, _ in ends.values()}:
                    raise RobotModelError(f"{what} names no link {link!r}")
                if link in joint_of_child:
                    out.add(joint_of_child[link])
            elif item.tag == "chain":
                base, link = item.get("base_link", ""), item.get("tip_link", "")
                for end, attr in ((base, "base_link"), (link, "tip_link")):
                    if end not in links:
                        raise RobotModelError(
                            f"{what}: chain {attr} {end!r} is not a link of the URDF"
                        )
                chain = []
                while link != base:
                    if link not in joint_of_child:
                        raise RobotModelError(
                            f"{what}: chain tip {item.get('tip_link')!r} is not below its base "
                            f"{base!r}"
                        )
                    chain.append(joint_of_child[link])
                    link = ends[chain[-1]][0]
                out.update(chain)
            elif item.tag == "group":
                out |= joints_of(item.get("name", ""), (*seen, name))
        return out

    groups: dict[str, list[str]] = {}
    for name in elements:
        try:
            joints = joints_of(name, ())
        except RobotModelError as e:
            if unloaded is None:
                raise
            unloaded[name] = str(e)
            continue
        groups[name] = [j for j in order if j in joints]
    return groups
