"""Refuse a URDF that the robot model cannot represent, before Pinocchio builds it.

Pinocchio and urdfdom accept much that they cannot model: a ``<box size="nan 0.1 0.1"/>``,
``<sphere radius="abc"/>`` or ``<mesh scale="nan nan nan"/>`` loads as a link *without* collision
geometry (so planned paths go through it), a link with two parent joints silently loses one of
them, and very long chains exhaust memory or crash inside model building. :func:`check_urdf`
reads the XML first and raises :class:`~harvest_plan.exceptions.RobotModelError` naming the
link or joint and the attribute for:

- text: not UTF-8, larger than :data:`MAX_URDF_BYTES`, not XML, root element not ``<robot>``;
- names: a link or joint without a name, or a name used twice;
- structure: a joint whose parent or child link does not exist, a link with more than one
  parent joint, a joint from a link to itself, a loop, more than one root link;
- size: more than :data:`MAX_URDF_LINKS` links (or :data:`MAX_URDF_JOINTS` joints), or more
  than :data:`MAX_URDF_COLLISIONS` collision elements;
- joints: a type URDF knows (``<mimic>`` followers are locked, see :mod:`harvest_plan.robot.mimic`);
  revolute/prismatic joints need a ``<limit>`` with ``velocity`` and ``effort``;
- numbers: every ``origin`` ``xyz``/``rpy``, joint ``axis`` (finite, not zero), ``limit``
  (finite; ``lower <= upper``; ``velocity >= 0`` and ``effort >= 0`` on moving joints, a
  velocity of 0 meaning "none given", see :mod:`harvest_plan.robot.joint_rewrite`),
  inertial ``mass`` (finite, >= 0) and ``inertia`` (finite);
- geometry of every ``<collision>`` and ``<visual>``: exactly one shape; box ``size`` (3 values
  > 0), sphere ``radius`` > 0, cylinder/capsule ``radius`` and ``length`` > 0, mesh ``filename``
  given and ``scale`` (3 values, not 0; a negative one mirrors the mesh). All finite.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections import Counter
from typing import Any

from harvest_plan._validation import DECIMAL_NUMBER, as_float, short
from harvest_plan.exceptions import RobotModelError

__all__ = [
    "MAX_JOINT_LIMIT",
    "MAX_URDF_BYTES",
    "MAX_URDF_COLLISIONS",
    "MAX_URDF_DEPTH",
    "MAX_URDF_JOINTS",
    "MAX_URDF_LINKS",
    "check_built_collision_model",
    "check_urdf",
    "decode_urdf",
]

MAX_URDF_LINKS = 256
"""Most links a URDF may have. Model building grows faster than linearly with the chain length
(collision pairs are quadratic): measured on this project's 2-core machines, a 400-link chain
took 14 s and 4.1 GB, 1000 links tried to allocate about 64 GB and 5000 crashed (SIGSEGV); a
chain of 256 box links at the limit loads in 1.7 s (``Robot``) + 0.8 s (``Planner``, exact),
1.1 GB peak. 256 links is several times any manipulator (the dual-arm robot has 29)."""

MAX_URDF_JOINTS = MAX_URDF_LINKS
"""Most joints a URDF may have (a tree of n links has n - 1)."""

MAX_URDF_COLLISIONS = 512
"""Most ``<collision>`` elements of a URDF: every pair on different joints is checked, so the
pairs (and memory) grow with the square. Measured on a 255-joint chain of boxes: 512 collision
objects (130k pairs) load in 2.5 s with 1.4 GB peak, 1024 (522k pairs) take 27.5 s and 3.6 GB;
two links holding 1000 boxes each (1M pairs) took 50 s and 5.8 GB."""

MAX_URDF_BYTES = 16 * 1024 * 1024
"""Largest URDF text accepted, bytes (the dual-arm URDF is about 30 kB)."""

MAX_URDF_DEPTH = 64
"""Deepest element nesting of a URDF (a URDF nests about 5 levels)."""

MAX_JOINT_LIMIT = 1.0e6
"""Largest magnitude of a joint limit, rad or m (a sampler cannot draw from a wider range)."""

_NON_FINITE = re.compile(r"[-+]?(?:nan|inf)", re.I)  # read, then refused as not finite
_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_MOVING = ("revolute", "prismatic")
_SHAPES = ("box", "sphere", "cylinder", "capsule", "mesh")


def decode_urdf(data: bytes, where: str) -> str:
    """URDF bytes as text: UTF-8 (a BOM allowed), at most :data:`MAX_URDF_BYTES`.

    Raises:
        RobotModelError: too large or not UTF-8 (the message gives the byte offset).
    """
    if len(data) > MAX_URDF_BYTES:
        raise RobotModelError(
            f"URDF {where} is {len(data)} bytes; at most {MAX_URDF_BYTES} are accepted"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise RobotModelError(
            f"URDF {where} is not UTF-8 text (byte {e.start}: {e.reason})"
        ) from None


def _numbers(text: str | None, n: int, what: str) -> list[float]:
    """``n`` whitespace-separated finite numbers from an attribute's text.

    As urdfdom reads them: plain ASCII decimals (Python's ``float`` also takes ``1_0`` and
    other scripts' digits, which urdfdom does not, dropping the element).
    """
    parts = (text or "").split()
    if len(parts) != n:
        raise RobotModelError(f"{what} must hold {n} numbers, got {short(text)}")
    out = []
    for p in parts:
        if not (DECIMAL_NUMBER.fullmatch(p) or _NON_FINITE.fullmatch(p)):
            raise RobotModelError(
                f"{what} must hold plain decimal numbers (ASCII digits, '.', 'e'), got "
                f"{short(text)}"
            )
        x = float(p)
        if not math.isfinite(x):
            raise RobotModelError(f"{what} must be finite, got {short(text)}")
        out.append(x)
    return out


def _positive(elem: ET.Element, attr: str, what: str, n: int = 1) -> None:
    for x in _numbers(elem.get(attr), n, f"{what} {attr}"):
        as_float(f"{what} {attr}", x, low=0.0, low_open=True, error=RobotModelError)


def _check_origin(parent: ET.Element, what: str) -> None:
    origin = parent.find("origin")
    if origin is None:
        return
    for attr in ("xyz", "rpy"):
        if origin.get(attr) is not None:
            _numbers(origin.get(attr), 3, f"{what} <origin> {attr}")


def _check_geometry(elem: ET.Element, what: str) -> None:
    _check_origin(elem, what)
    geom = elem.find("geometry")
    if geom is None:
        raise RobotModelError(f"{what} has no <geometry>")
    shapes = [c for c in geom if c.tag in _SHAPES]
    others = [c.tag for c in geom if c.tag not in _SHAPES]
    if len(shapes) != 1 or others:
        raise RobotModelError(
            f"{what} <geometry> must hold exactly one of {list(_SHAPES)}, got "
            f"{[c.tag for c in geom]}"
        )
    s = shapes[0]
    w = f"{what} <{s.tag}>"
    if s.tag == "box":
        _positive(s, "size", w, 3)
    elif s.tag == "sphere":
        _positive(s, "radius", w)
    elif s.tag in ("cylinder", "capsule"):
        _positive(s, "radius", w)
        _positive(s, "length", w)
    else:
        if not (s.get("filename") or "").strip():
            raise RobotModelError(f"{w} needs a filename")
        if s.get("scale") is not None:  # a negative factor mirrors the mesh (talos_reduced)
            if 0.0 in _numbers(s.get("scale"), 3, f"{w} scale"):
                raise RobotModelError(f"{w} scale must not be 0, got {short(s.get('scale'))}")


def _check_link(link: ET.Element, name: str) -> None:
    inertial = link.find("inertial")
    if inertial is not None:
        _check_origin(inertial, f"link {name!r} <inertial>")
        mass = inertial.find("mass")
        if mass is not None:
            (m,) = _numbers(mass.get("value"), 1, f"link {name!r} <mass> value")
            as_float(f"link {name!r} <mass> value", m, low=0.0, error=RobotModelError)
        inertia = inertial.find("inertia")
        if inertia is not None:
            for attr in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                if inertia.get(attr) is not None:
                    _numbers(inertia.get(attr), 1, f"link {name!r} <inertia> {attr}")
    for tag in ("collision", "visual"):
        for k, elem in enumerate(link.findall(tag)):
            label = elem.get("name")
            what = f"link {name!r} <{tag}>" + (f" {label!r}" if label else f" #{k}")
            _check_geometry(elem, what)
            if tag == "collision" and elem.find("geometry/capsule") is not None:
                raise RobotModelError(
                    f"{what}: urdfdom, the URDF reader Pinocchio uses, does not read <capsule> "
                    "(the link would have no collision geometry); give a cylinder and two "
                    "spheres, or a mesh"
                )


def _check_joint(joint: ET.Element, name: str, links: set[str]) -> tuple[str, str]:
    jtype = joint.get("type")
    if jtype not in _JOINT_TYPES:
        raise RobotModelError(
            f"joint {name!r} type must be one of {list(_JOINT_TYPES)}, got {short(jtype)}"
        )
    ends = []
    for tag in ("parent", "child"):
        ref = joint.find(tag)
        link = None if ref is None else ref.get("link")
        if not link:
            raise RobotModelError(f"joint {name!r} needs <{tag} link=...>")
        if link not in links:
            raise RobotModelError(f"joint {name!r} <{tag}> names no link of the URDF: {link!r}")
        ends.append(link)
    if ends[0] == ends[1]:
        raise RobotModelError(f"joint {name!r} joins link {ends[0]!r} to itself")
    _check_origin(joint, f"joint {name!r}")
    axis = joint.find("axis")
    if axis is not None and axis.get("xyz") is not None:
        xyz = _numbers(axis.get("xyz"), 3, f"joint {name!r} <axis> xyz")
        norm = math.hypot(*xyz)
        if jtype != "fixed" and not 1e-9 <= norm <= 1e9:
            raise RobotModelError(
                f"joint {name!r} <axis> xyz has length {norm:.3g}; give a direction of length "
                "between 1e-9 and 1e9 (it is normalised), not zero"
            )
    mimic = joint.find("mimic")
    if mimic is not None:
        for attr in ("multiplier", "offset"):
            if mimic.get(attr) is not None:
                _numbers(mimic.get(attr), 1, f"joint {name!r} <mimic> {attr}")
    limit = joint.find("limit")
    if limit is not None:
        vals = {}
        for attr in ("lower", "upper", "velocity", "effort"):
            if limit.get(attr) is not None:
                (vals[attr],) = _numbers(limit.get(attr), 1, f"joint {name!r} <limit> {attr}")
        for attr in ("velocity", "effort"):
            if jtype in _MOVING and attr not in vals:
                raise RobotModelError(f"joint {name!r} <limit> needs {attr} (URDF requires it)")
        lo, hi = vals.get("lower", 0.0), vals.get("upper", 0.0)
        for attr in ("lower", "upper"):
            if abs(vals.get(attr, 0.0)) > MAX_JOINT_LIMIT:
                raise RobotModelError(
                    f"joint {name!r} <limit> {attr} = {vals[attr]:g} is beyond "
                    f"±{MAX_JOINT_LIMIT:g} (harvest_plan.robot.urdf_check.MAX_JOINT_LIMIT)"
                )
        if jtype in _MOVING and lo > hi:
            raise RobotModelError(f"joint {name!r} <limit> lower ({lo}) must be <= upper ({hi})")
        if jtype in (*_MOVING, "continuous") and "velocity" in vals:
            # 0 is read as "no velocity limit given" (harvest_plan.robot.joint_rewrite)
            as_float(
                f"joint {name!r} <limit> velocity", vals["velocity"], low=0.0, error=RobotModelError
            )
        if "effort" in vals:
            as_float(
                f"joint {name!r} <limit> effort", vals["effort"], low=0.0, error=RobotModelError
            )
    elif jtype in _MOVING:
        raise RobotModelError(f"{jtype} joint {name!r} needs a <limit>")
    return ends[0], ends[1]


def check_urdf(xml: str, where: str = "URDF string") -> ET.Element:
    """Check a URDF's text, structure, size and numbers (module docstring); return its root.

    Args:
        xml: The URDF text.
        where: How messages name the source (``"URDF <path>"`` or ``"URDF string"``).

    Raises:
        RobotModelError: the first problem found, naming the link or joint and the attribute.
    """
    if len(xml) > MAX_URDF_BYTES:
        raise RobotModelError(
            f"{where} has {len(xml)} characters; at most {MAX_URDF_BYTES} are accepted"
        )
    if "<!ENTITY" in xml:
        raise RobotModelError(
            f"{where} declares XML entities (<!ENTITY ...>), which urdfdom, the URDF reader "
            "Pinocchio uses, does not expand; write the values out"
        )
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as e:
        raise RobotModelError(f"{where} is not valid XML: {e}") from None
    depth = _depth(root)
    if depth > MAX_URDF_DEPTH:
        raise RobotModelError(
            f"{where} nests elements {depth} deep; at most {MAX_URDF_DEPTH} levels are accepted"
        )
    if root.tag != "robot":
        raise RobotModelError(f"{where}: the root element must be <robot>, got <{root.tag}>")
    links = root.findall("link")
    joints = root.findall("joint")
    if len(links) > MAX_URDF_LINKS or len(joints) > MAX_URDF_JOINTS:
        raise RobotModelError(
            f"{where} has {len(links)} links and {len(joints)} joints; at most "
            f"{MAX_URDF_LINKS} links and {MAX_URDF_JOINTS} joints are accepted "
            "(harvest_plan.robot.urdf_check.MAX_URDF_LINKS)"
        )
    if not links:
        raise RobotModelError(f"{where} has no <link>")
    n_collisions = sum(len(link.findall("collision")) for link in links)
    if n_collisions > MAX_URDF_COLLISIONS:
        raise RobotModelError(
            f"{where} has {n_collisions} <collision> elements; at most {MAX_URDF_COLLISIONS} "
            "are accepted (harvest_plan.robot.urdf_check.MAX_URDF_COLLISIONS; collision pairs "
            "grow with the square)"
        )
    try:
        return _check_tree(root, links, joints)
    except RobotModelError as e:
        raise RobotModelError(f"{where}: {e}") from None


def _check_tree(root: ET.Element, links: list[ET.Element], joints: list[ET.Element]) -> ET.Element:
    link_names: set[str] = set()
    for link in links:
        name = link.get("name")
        if not name:
            raise RobotModelError("a <link> has no name")
        if name in link_names:
            raise RobotModelError(f"link name {name!r} is used twice")
        link_names.add(name)
        _check_link(link, name)
    joint_names: set[str] = set()
    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (parent link, joint)
    children: dict[str, list[str]] = {}
    for joint in joints:
        name = joint.get("name")
        if not name:
            raise RobotModelError("a <joint> has no name")
        if name in joint_names:
            raise RobotModelError(f"joint name {name!r} is used twice")
        joint_names.add(name)
        parent, child = _check_joint(joint, name, link_names)
        if child in parent_of:
            raise RobotModelError(
                f"link {child!r} has two parent joints ({parent_of[child][1]!r} and {name!r}); "
                "a URDF is a tree: each link has at most one parent"
            )
        parent_of[child] = (parent, name)
        children.setdefault(parent, []).append(child)
    roots = sorted(link_names - set(parent_of))
    if not roots:
        raise RobotModelError("the joints form a loop: every link has a parent")
    if len(roots) > 1:
        raise RobotModelError(
            f"links {roots[:10]} have no parent joint; a URDF has exactly one root link"
        )
    seen = {roots[0]}
    stack = [roots[0]]
    while stack:
        for c in children.get(stack.pop(), ()):
            seen.add(c)
            stack.append(c)
    if len(seen) != len(link_names):
        loop = sorted(link_names - seen)
        raise RobotModelError(f"the joints form a loop through links {loop[:10]}")
    return root


def _depth(root: ET.Element) -> int:
    """Deepest nesting below ``root`` (1: no children), without recursion."""
    deepest = 0
    stack = [(root, 1)]
    while stack:
        elem, d = stack.pop()
        deepest = max(deepest, d)
        stack.extend((c, d + 1) for c in elem)
    return deepest


def check_built_collision_model(
    root: ET.Element, model: Any, collision_model: Any, where: str
) -> None:
    """Refuse a built model that lost a ``<collision>`` element or holds a non-finite mesh.

    urdfdom drops a collision element it cannot parse with only a message on stderr, so a
    URDF can pass :func:`check_urdf` and still build a link without geometry (planned paths
    would go through it): each link must have one geometry object per ``<collision>``.

    Args:
        root: The URDF's root element as :func:`check_urdf` returns it (the rewrites of
            continuous and mimic joints leave links and collisions as they are).
        model: The built ``pinocchio.Model``.
        collision_model: Its ``pinocchio.GeometryModel`` of collision geometry.
        where: How messages name the URDF.

    Raises:
        RobotModelError: naming the link (and, for a mesh, the geometry object).
    """
    import numpy as np

    want = Counter(
        {str(link.get("name")): len(link.findall("collision")) for link in root.findall("link")}
    )
    got: Counter[str] = Counter()
    for go in collision_model.geometryObjects:
        frame = model.frames[go.parentFrame]
        got[str(frame.name)] += 1
        verts = getattr(go.geometry, "vertices", None)
        if callable(verts) and not np.isfinite(np.asarray(verts())).all():
            raise RobotModelError(
                f"{where}: link {str(frame.name)!r}: the mesh of collision object "
                f"{go.name!r} ({go.meshPath}) has vertices that are NaN or infinite"
            )
    lost = {link: (n, got[link]) for link, n in want.items() if got[link] < n}
    if lost:
        link, (n, m) = next(iter(lost.items()))
        raise RobotModelError(
            f"{where}: link {link!r} has {n} <collision> element(s) but the model built {m}: "
            "urdfdom could not read the rest (a value it does not parse, e.g. a space after a "
            "number); the link would have no collision geometry there"
        )
