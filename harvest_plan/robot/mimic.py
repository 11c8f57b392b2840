"""Mimic joints: locked where their relation puts them, and their drivers held still.

A URDF ``<mimic joint="x" multiplier="m" offset="o"/>`` makes a joint follow ``x`` (value
``m * q_x + o``); a parallel gripper's second finger is the common case. The planner moves
every joint of a group independently, so a follower cannot be planned. Instead:

- each follower becomes a ``fixed`` joint at the value its relation gives when its driver is
  at its held value: the driver's neutral value (0 clamped into the driver's limits), or the
  value given in ``Robot(mimic_driver_values=...)`` (a gripper held open), so the model is
  exactly the robot in that configuration;
- a driver must then stay at that value too: :class:`~harvest_plan.robot.robot.Robot`
  leaves it out of the ``"all"`` group, holds it there in every configuration it completes,
  and refuses any group that names it.

Units: radians (revolute) or metres (prismatic).
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from harvest_plan._validation import as_float
from harvest_plan.exceptions import RobotModelError

__all__ = ["driver_limits", "lock_mimic_joints"]

log = logging.getLogger(__name__)


def _floats(text: str | None, n: int, default: float) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    return np.array([float(x) for x in text.split()], dtype=np.float64)


def _limits(joint: ET.Element) -> tuple[float, float]:
    """A joint's ``(lower, upper)`` limits (``(0, 0)`` without a ``<limit>``)."""
    limit = joint.find("limit")
    if limit is None:
        return 0.0, 0.0
    return float(limit.get("lower", "0")), float(limit.get("upper", "0"))


def _driver_limits(joints: Mapping[str, ET.Element]) -> dict[str, tuple[float, float]]:
    """Mimic driver joint → its limits, from the URDF's joints by name."""
    out: dict[str, tuple[float, float]] = {}
    for joint in joints.values():
        mimic = joint.find("mimic")
        driver = joints.get(mimic.get("joint", "")) if mimic is not None else None
        if driver is not None:
            out[str(driver.get("name"))] = _limits(driver)
    return out


def driver_limits(urdf_xml: str) -> dict[str, tuple[float, float]]:
    """Mimic driver joint → its ``(lower, upper)`` limits (``(0, 0)`` without a ``<limit>``)."""
    if "<mimic" not in urdf_xml:
        return {}
    return _driver_limits({j.get("name", ""): j for j in ET.fromstring(urdf_xml).findall("joint")})


def lock_mimic_joints(
    urdf_xml: str, driver_values: Mapping[str, float] | None = None
) -> tuple[str, dict[str, str]]:
    """Rewrite ``urdf_xml`` with every mimic joint fixed where its driver's value puts it.

    Args:
        urdf_xml: The URDF text.
        driver_values: Driver joint → the value it is held at (rad or m; e.g. a gripper held
            open); a driver not named is held at its neutral value (0 clamped into its limits).

    Returns:
        ``(urdf_xml, followers)``: the rewritten text (unchanged when there is no mimic joint)
        and follower joint name → driver joint name.

    Raises:
        RobotModelError: a mimic names no joint, a follower drives another mimic, or a
            ``driver_values`` entry that is no mimic driver or lies outside its limits.
    """
    values = {
        str(k): as_float(f"mimic_driver_values[{k!r}]", v, error=RobotModelError)
        for k, v in dict(driver_values or {}).items()
    }
    root = ET.fromstring(urdf_xml) if "<mimic" in urdf_xml else None
    joints = {j.get("name", ""): j for j in root.findall("joint")} if root is not None else {}
    limits = _driver_limits(joints)
    for name, v in values.items():
        if name not in limits:
            raise RobotModelError(
                f"mimic_driver_values names {name!r}, which drives no mimic joint (drivers: "
                f"{sorted(limits)})"
            )
        lo, hi = limits[name]
        if not (math.isfinite(v) and lo - 1e-9 <= v <= hi + 1e-9):
            raise RobotModelError(
                f"mimic driver {name!r} held at {v!r}, outside its limits [{lo:g}, {hi:g}]"
            )
    if root is None:
        return urdf_xml, {}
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
        held = values[driver] if driver in values else float(np.clip(0.0, *_limits(joints[driver])))
        value = float(mimic.get("multiplier", "1")) * held + float(mimic.get("offset", "0"))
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
