"""A planning query from a MoveIt scene file and a motion-plan request file, for any robot.

:func:`query_from_moveit` reads both files
(:func:`harvest_plan.scene.moveit_io.load_moveit_scene_and_state` and
:func:`harvest_plan.scene.moveit_request.load_moveit_request`) and maps them onto the robot:

* ``group_name``, when given, must be a group of the robot (:attr:`Robot.groups
  <harvest_plan.robot.robot.Robot.groups>`) or a ``<group>`` of the SRDF passed as
  ``srdf_path``; any other name is an error naming the known groups;
* planned joints: the joint goal's joints, or for a pose goal the request's ``group_name``
  when the robot has that group, else every joint that moves the goal link (its kinematic
  chain from the root; a robot loaded with its SRDF has the SRDF's groups too);
* ``q_fixed``: the robot's neutral configuration clamped into the joint limits, overwritten
  by the scene's ``robot_state`` and then by the request's ``start_state`` (MoveIt applies
  the request's start over the scene's current state), each value checked against its
  limits (joints the robot lacks are logged and ignored; joints neither file gives are
  logged and keep the clamped neutral value);
* the scene's ``frame_id`` may name robot links (fixed links always; moving links at the
  scene's ``robot_state``), and a pose goal's constraint headers the links fixed to the root;
* errors about names the robot lacks (a goal joint, a goal link) name the request file;
* a mimic driver (a gripper finger) must be held where the files put it: the robot is built
  with :func:`moveit_driver_values` (the command line and the benchmark do), and a robot that
  holds it elsewhere is refused, since its locked fingers would not be the files' fingers.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harvest_plan.exceptions import JointLimitError, RobotModelError
from harvest_plan.robot.mimic import driver_limits
from harvest_plan.robot.robot import Robot, frame_index
from harvest_plan.robot.srdf import srdf_group_names
from harvest_plan.robot.urdf_check import decode_urdf
from harvest_plan.scene.moveit_fields import as_mapping, joint_positions
from harvest_plan.scene.moveit_io import (
    load_moveit_scene_and_state,
    robot_frames,
    scene_joint_state,
)
from harvest_plan.scene.moveit_request import PlanRequest, load_moveit_request
from harvest_plan.scene.moveit_text import SCENE_SUFFIX
from harvest_plan.scene.scene import Scene
from harvest_plan.scene.yaml_input import load_yaml

__all__ = ["MoveItQuery", "chain_joints", "moveit_driver_values", "query_from_moveit"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class MoveItQuery:
    """One query, ready for :func:`harvest_plan.planning.planner.plan`.

    Attributes:
        joints: Planned joint names.
        start: (dof,) start, rad.
        goal: (dof,) joint goal, rad, or None for a pose goal.
        goal_pose: (4, 4) ``T_world_link`` or None.
        goal_link: Link of the pose goal or None.
        q_fixed: (nq,) configuration of the other joints, rad.
        scene: The obstacles.
        request: The request as read.
    """

    joints: tuple[str, ...]
    start: np.ndarray
    goal: np.ndarray | None
    goal_pose: np.ndarray | None
    goal_link: str | None
    q_fixed: np.ndarray
    scene: Scene
    request: PlanRequest


def chain_joints(robot: Robot, link: str) -> tuple[str, ...]:
    """Names of the joints that move ``link`` (root to link order).

    Raises:
        RobotModelError: no such frame, or nothing moves it.
    """
    model = robot.model
    joint = model.frames[frame_index(model, link)].parentJoint  # raises for no such frame
    names = tuple(str(model.names[j]) for j in model.supports[joint] if j != 0)
    if not names:
        raise RobotModelError(f"frame {link!r} is fixed to the root; no joint moves it")
    return names


def _check_group(
    robot: Robot, group: str, srdf_path: str | Path | None, request_path: str | Path
) -> None:
    if group in robot.srdf_unloaded and group not in robot.groups:
        raise RobotModelError(
            f"{request_path}: group_name {group!r} is an SRDF group that was not loaded: "
            f"{robot.srdf_unloaded[group]}"
        )
    known = list(
        dict.fromkeys((*robot.groups, *(srdf_group_names(srdf_path) if srdf_path else ())))
    )
    if group in known:
        return
    hint = (
        f" (from the robot and {srdf_path})"
        if srdf_path
        else " (no SRDF given, so the robot's own only; pass the SRDF that declares it)"
    )
    raise RobotModelError(
        f"{request_path}: group_name {group!r} is not a group of the robot; known groups: "
        f"{', '.join(known)}{hint}"
    )


def moveit_driver_values(
    urdf_path: str | Path, scene_path: str | Path, request_path: str | Path
) -> dict[str, float]:
    """The mimic drivers' values a scene and request put the robot at (a gripper's opening).

    The request's ``start_state`` over the scene's ``robot_state``, as :func:`query_from_moveit`
    reads them, for the URDF's mimic driver joints only: pass the result as
    ``Robot.from_urdf(..., mimic_driver_values=...)`` so the locked mimic joints sit where
    the files put them (:mod:`harvest_plan.robot.mimic`).

    Raises:
        RobotModelError: an unreadable URDF.
        SceneError: unreadable files.
    """
    try:
        text = decode_urdf(Path(urdf_path).read_bytes(), str(urdf_path))
    except OSError as e:
        raise RobotModelError(f"cannot read URDF {urdf_path}: {e}") from e
    drivers = driver_limits(text)
    if not drivers:
        return {}
    # the request's start state only (its goal may name frames only a robot knows); the
    # scene's robot_state, under it, is read only when the request leaves a driver out (a
    # large scene is slow to parse, and the query parses it again)
    own = load_yaml(request_path, what="motion plan request")
    start = as_mapping("start_state", as_mapping("request", own).get("start_state"))
    requested = joint_positions("start_state.joint_state", start.get("joint_state"))
    state: dict[str, float] = {}
    if set(drivers) - set(requested) and Path(scene_path).suffix.lower() != SCENE_SUFFIX:
        state = scene_joint_state(load_yaml(scene_path, what="planning scene"))
    state.update(requested)
    out: dict[str, float] = {}
    for d, v in state.items():
        if d in drivers:
            lo, hi = drivers[d]
            out[d] = float(np.clip(v, lo, hi))
            if out[d] != v:  # a reading just outside the limits, as MoveIt's FixStartStateBounds
                logger.warning(
                    "mimic driver %s = %g is outside its limits [%g, %g]; held at %g",
                    d,
                    v,
                    lo,
                    hi,
                    out[d],
                )
    return out


def query_from_moveit(
    robot: Robot,
    scene_path: str | Path,
    request_path: str | Path,
    srdf_path: str | Path | None = None,
) -> MoveItQuery:
    """Read a scene and a request file into a query for ``robot`` (rules: module docstring).

    Args:
        robot: The robot.
        scene_path: MoveIt planning-scene YAML.
        request_path: MoveIt ``MotionPlanRequest`` YAML.
        srdf_path: The robot's SRDF, whose ``<group>`` names a request's ``group_name`` may
            use (default: None, only the robot's own groups).

    Raises:
        SceneError: malformed or unsupported files (the message names file and key path).
        RobotModelError: the request names joints, links or a ``group_name`` the robot
            lacks (the message lists the known groups).
        JointLimitError: a ``start_state`` joint outside its limits (the message names the
            file, ``start_state`` and the joint).
    """
    scene, scene_state = load_moveit_scene_and_state(
        scene_path, robot=robot, package_dirs=robot.package_dirs
    )
    req = load_moveit_request(request_path, scene_state=scene_state, frames=robot_frames(robot))
    if req.group is not None:
        _check_group(robot, req.group, srdf_path, request_path)
    all_grp = robot.groups["all"]
    q_fixed = robot.rest_configuration()
    known = set(all_grp.joint_names)
    held = robot.rest_configuration()
    for driver in sorted(set(robot.mimic_followers.values()) & set(req.start_state)):
        iq = robot.model.idx_qs[robot.model.getJointId(driver)]
        q_held = float(held[iq])
        lo, hi = robot.model.lowerPositionLimit[iq], robot.model.upperPositionLimit[iq]
        if abs(float(np.clip(req.start_state[driver], lo, hi)) - q_held) > 1e-9:
            raise RobotModelError(
                f"{request_path}: the start state puts mimic driver {driver!r} at "
                f"{req.start_state[driver]:g}, but this robot holds it at {q_held:g} (its mimic "
                "joints are locked there); build the robot with Robot.from_urdf(..., "
                f"mimic_driver_values={{{driver!r}: {req.start_state[driver]:g}}}) "
                "(moveit_driver_values reads them from the files)"
            )
    drivers = set(robot.mimic_followers.values())
    ignored = sorted(n for n in req.start_state if n not in known and n not in drivers)
    if ignored:
        logger.info("%s: start_state joints not in the robot ignored: %s", request_path, ignored)
    unset = [n for n in all_grp.joint_names if n not in req.start_state]
    if unset:
        logger.info(
            "%s: joints %s are in neither start_state nor the scene's robot_state; they keep "
            "the robot's neutral value (clamped into their limits)",
            request_path,
            unset,
        )
    missing_goal = [n for n in req.joint_names if n not in known]
    if req.goal is not None and missing_goal:
        raise RobotModelError(
            f"{request_path}: goal_constraints name joints the robot does not have: {missing_goal}"
        )
    if req.goal_link is not None and not robot.model.existFrame(req.goal_link):
        raise RobotModelError(
            f"{request_path}: the pose goal's link {req.goal_link!r} is not a link of the robot"
        )
    for name, value in req.start_state.items():
        if name in known:
            one = robot.group([name])
            try:
                one.check([value], "start_state")
            except JointLimitError as e:
                if name in req.scene_joints:  # the scene's value: clamped, as MoveIt's
                    # FixStartStateBounds adapter does for a start just outside its bounds
                    clamped = float(np.clip(value, one.lower[0], one.upper[0]))
                    logger.warning(
                        "%s: robot_state joint %s = %g is outside its limits; it starts at "
                        "%g (the request gives no value for it)",
                        scene_path,
                        name,
                        value,
                        clamped,
                    )
                    q_fixed[one.q_indices[0]] = clamped
                    continue
                raise JointLimitError(
                    f"{request_path}: {e}", joint=name, value=e.value, lower=e.lower,
                    upper=e.upper,
                ) from e  # fmt: skip
            q_fixed[one.q_indices[0]] = value
    if req.goal is not None:
        joints = req.joint_names
        grp = robot.group(list(joints))
        return MoveItQuery(
            joints, q_fixed[grp.q_indices].copy(), np.array(req.goal), None, None, q_fixed,
            scene, req,
        )  # fmt: skip
    assert req.goal_link is not None and req.goal_pose is not None
    if req.group is not None and req.group in robot.groups:
        joints = tuple(robot.groups[req.group].joint_names)
    else:
        joints = chain_joints(robot, req.goal_link)
    grp = robot.group(list(joints))
    return MoveItQuery(
        joints, q_fixed[grp.q_indices].copy(), None, np.array(req.goal_pose), req.goal_link,
        q_fixed, scene, req,
    )  # fmt: skip
