"""Mimic joints: locked where their relation puts them, and their drivers held still.

A URDF ``<mimic joint="x" multiplier="m" offset="o"/>`` makes a joint follow ``x`` (value
``m * q_x + o``); a parallel gripper's second finger is the common case. The planner moves
every joint of a group independently, so a follower cannot be planned. Instead:

- each follower becomes a ``fixed`` joint at the value its relation gives when its driver is
  at the driver's neutral value (0 clamped into the driver's limits), so the model is exactly
  the robot in that configuration;
- a driver must then stay at its neutral value too: :class:`~harvest_plan.robot.robot.Robot`
  leaves it out of the ``"all"`` group and refuses any group that names it.

Units: radians (revolute) or metres (prismatic).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from harvest_plan.exceptions import RobotModelError

__all__ = ["lock_mimic_joints"]

log = logging.getLogger(__name__)


def _floats(text: str | None, n: int, default: float) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    return np.array([float(x) for x in text.split()], dtype=np.float64)


def _neutral(joint: ET.Element) -> float:
    limit = joint.find("limit")
    if limit is None:
        return 0.0
    lo = float(limit.get("lower", "0"))
    hi = float(limit.get("upper", "0"))
    return float(np.clip(0.0, lo, hi))


def lock_mimic_joints(urdf_xml: str) -> tuple[str, dict[str, str]]:
    """Rewrite ``urdf_xml`` with every mimic joint fixed at its value for a neutral driver.

    Returns:
        ``(urdf_xml, followers)``: the rewritten text (unchanged when there is no mimic joint)
        and follower joint name → driver joint name.

    Raises:
        RobotModelError: a mimic names no joint, or a follower drives another mimic.
    """
    if "<mimic" not in urdf_xml:
        return urdf_xml, {}
    root = ET.fromstring(urdf_xml)
    joints = {j.get("name", ""): j for j in root.findall("joint")}
    followers: dict[str, str] = {}
    for name, joint in joints.items():
        mimic = joint.find("mimic")
        if mimic is None:
            continue
        driver = mimic.get("joint", "")
        if driver not in joints:
            raise RobotModelError(f"joint {name!r} <mimic> names no joint of the URDF: {driver!r}")
        if joints[driver].find("mimic") is not None:
            raise RobotModelError(f"joint {name!r} mimics {driver!r}, which is itself a mimic")
        value = float(mimic.get("multiplier", "1")) * _neutral(joints[driver]) + float(
            mimic.get("offset", "0")
        )
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = _floats(origin.get("xyz"), 3, 0.0)
        rpy = _floats(origin.get("rpy"), 3, 0.0)
        axis_el = joint.find("axis")
        axis = _floats(None if axis_el is None else axis_el.get("xyz"), 3, 0.0)
        if axis_el is None:
            axis = np.array([1.0, 0.0, 0.0])  # URDF's default axis
        axis = axis / np.linalg.norm(axis)
        R = pin.rpy.rpyToMatrix(*rpy)
        if joint.get("type") == "prismatic":
            xyz = xyz + R @ (axis * value)
        else:  # revolute / continuous
            R = R @ pin.AngleAxis(value, axis).toRotationMatrix()
        origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
        origin.set("rpy", " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(R)))
        joint.set("type", "fixed")
        for tag in ("mimic", "limit", "axis", "dynamics", "safety_controller"):
            for el in joint.findall(tag):
                joint.remove(el)
        followers[name] = driver
        log.info("mimic joint %r (follows %r) locked at %.6g", name, driver, value)
    return ET.tostring(root, encoding="unicode"), followers
