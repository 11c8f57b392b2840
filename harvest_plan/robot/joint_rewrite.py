"""Rewrite joints the planner models differently from the URDF, before Pinocchio builds it.

The planner moves 1-DoF joints, one value per joint (``nq`` = number of moving joints). The
rewritten text is :attr:`Robot.urdf_xml <harvest_plan.robot.robot.Robot.urdf_xml>`, which both
Pinocchio and the compiled core build from, so they see the same model:

- a ``continuous`` joint becomes a ``revolute`` joint with limits
  [-:data:`CONTINUOUS_LIMIT_RAD`, +:data:`CONTINUOUS_LIMIT_RAD`] = [-2π, 2π] rad. Its value is
  a plain angle in radians on that interval: the wrap-around is not used (a path from 3 rad to
  -3 rad turns the long way, through 0, not across ±π), and two full turns of range let every
  angle be reached from every other without hitting a limit. Its ``velocity`` and ``effort``
  are kept when given (the URDF makes ``<limit>`` optional on continuous joints);
- a missing ``velocity`` on a continuous joint, and ``velocity="0"`` on any moving joint, become
  :data:`DEFAULT_VELOCITY` (logged as a warning). The velocity is used only to time
  parameterise paths; MoveIt likewise reads ``velocity="0"`` as "no velocity limit given" and
  times such joints with a 1.0 rad/s default. A negative velocity stays an error
  (:mod:`harvest_plan.robot.urdf_check`);
- ``floating`` and ``planar`` joints (6 and 3 DoF in one joint) are refused with a
  :class:`~harvest_plan.exceptions.RobotModelError` saying what to do instead.

Units: radians (revolute/continuous), metres (prismatic); velocities per second.
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from harvest_plan.exceptions import RobotModelError

__all__ = ["CONTINUOUS_LIMIT_RAD", "DEFAULT_VELOCITY", "JointRewrites", "rewrite_joints"]

log = logging.getLogger(__name__)

CONTINUOUS_LIMIT_RAD = 2.0 * math.pi
"""Half-range of a continuous joint modelled as revolute, rad: limits [-2π, 2π]."""

DEFAULT_VELOCITY = 1.0
"""Velocity limit, rad/s (m/s for prismatic), of a joint whose URDF gives none or 0: the default
of MoveIt's iterative parabolic time parameterisation (``DEFAULT_VEL_MAX``) for joints without
velocity bounds."""

_MOVING = ("revolute", "prismatic", "continuous")

_UNSUPPORTED = {
    "floating": (
        "is floating (a free 6-DoF body); harvest_plan plans 1-DoF joints only: make it fixed "
        "to plan the rest of the robot with this body held where the joint's origin puts it"
    ),
    "planar": (
        "is planar (x, y and yaw in one joint); harvest_plan plans 1-DoF joints only: replace it "
        "by two prismatic joints and a revolute joint in series (through links without "
        "geometry), or make it fixed"
    ),
}


@dataclass(frozen=True)
class JointRewrites:
    """What :func:`rewrite_joints` changed.

    Attributes:
        continuous: Joints rewritten from continuous to revolute on [-2π, 2π] rad.
        default_velocity: Joints given :data:`DEFAULT_VELOCITY` (none or 0 in the URDF).
        no_effort: Continuous joints without an effort limit (written as 0 because urdfdom
            requires one; harvest_plan uses no effort limits).
    """

    continuous: tuple[str, ...] = ()
    default_velocity: tuple[str, ...] = ()
    no_effort: tuple[str, ...] = ()


def rewrite_joints(urdf_xml: str) -> tuple[str, JointRewrites]:
    """Model continuous joints as revolute and give velocity-less joints a default.

    Args:
        urdf_xml: URDF text already checked by :func:`harvest_plan.robot.urdf_check.check_urdf`.

    Returns:
        ``(urdf_xml, rewrites)``: the text (unchanged when nothing needs rewriting) and what
        changed. Logs the continuous joints once at INFO and the defaulted velocities once as a
        warning.

    Raises:
        RobotModelError: a floating or planar joint (the message says what to use instead).
    """
    root = ET.fromstring(urdf_xml)
    continuous: list[str] = []
    defaulted: list[str] = []
    no_effort: list[str] = []
    for joint in root.findall("joint"):
        name, jtype = joint.get("name", ""), joint.get("type", "")
        if jtype in _UNSUPPORTED:
            raise RobotModelError(f"joint {name!r} {_UNSUPPORTED[jtype]}")
        if jtype not in _MOVING:
            continue
        limit = joint.find("limit")
        if jtype == "continuous":
            continuous.append(name)
            joint.set("type", "revolute")
            if limit is None:
                limit = ET.SubElement(joint, "limit")
            limit.set("lower", repr(-CONTINUOUS_LIMIT_RAD))
            limit.set("upper", repr(CONTINUOUS_LIMIT_RAD))
            if limit.get("effort") is None:
                limit.set("effort", "0")
                no_effort.append(name)
        velocity = None if limit is None else float(limit.get("velocity", "0"))
        if velocity == 0.0 and joint.find("mimic") is None:  # (followers are fixed anyway)
            assert limit is not None
            limit.set("velocity", repr(DEFAULT_VELOCITY))
            defaulted.append(name)
    if continuous:
        log.info(
            "continuous joint(s) %s modelled as revolute on [-2pi, 2pi] rad (no wrap-around)",
            continuous,
        )
    if defaulted:
        log.warning(
            "joint(s) %s have no velocity limit (velocity missing or 0 in the URDF); paths are "
            "timed with the default %g rad/s (m/s for prismatic)",
            defaulted,
            DEFAULT_VELOCITY,
        )
    if not (continuous or defaulted):
        return urdf_xml, JointRewrites()
    rewrites = JointRewrites(tuple(continuous), tuple(defaulted), tuple(no_effort))
    return ET.tostring(root, encoding="unicode"), rewrites
