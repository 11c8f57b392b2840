"""Read a MoveIt ``MotionPlanRequest`` YAML (as MoveIt and robowflex/MotionBenchMaker write it).

Read parts::

    group_name: manipulator              # optional
    planner_id: RRTConnect               # optional, kept as a hint
    allowed_planning_time: 5             # optional, s
    start_state:
      joint_state:
        name: [shoulder_pan_joint, ...]  # every joint the file knows (fingers included)
        position: [0.0, ...]             # rad (m for prismatic joints)
    goal_constraints:                    # exactly one goal (MoveIt: "any of"; we need one)
      - joint_constraints:               # a joint goal ...
          - {joint_name: shoulder_pan_joint, position: 1.2}
      # ... or a pose goal of one link: a position constraint (the centre of its first
      # constraint_region primitive, in world) plus an orientation constraint
      - position_constraints:
          - link_name: tool0
            target_point_offset: [0, 0, 0]            # point on the link, link frame
            constraint_region:
              primitives: [{type: sphere, dimensions: [0.01]}]
              primitive_poses: [{position: [0.5, 0.1, 0.4]}]
        orientation_constraints:
          - {link_name: tool0, orientation: [0, 0, 0, 1], absolute_x_axis_tolerance: 0.01, ...}

Everything else that would change the problem is refused with a clear error: path,
trajectory and visibility constraints, more than one goal, a position goal without an
orientation (or the reverse), constraints of two links, keys a constraint message does not
have, and constraint frames other than ``world`` and the frames the caller gives (the robot
links fixed to its root, for :func:`harvest_plan.planning.moveit_query.query_from_moveit`).
Joint-constraint tolerances are not used: the goal is the constraint's position. As in MoveIt,
``start_state`` is applied over the planning scene's ``robot_state`` when the caller gives it.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from harvest_plan._validation import as_array, as_rigid_transform, short
from harvest_plan.exceptions import InvalidInputError, SceneError
from harvest_plan.scene.moveit_fields import (
    as_list,
    as_mapping,
    frame_id,
    joint_positions,
    message_number,
    message_string,
    quaternion,
    vector3,
)
from harvest_plan.scene.yaml_input import load_yaml

__all__ = ["PlanRequest", "load_moveit_request", "request_from_moveit_dict"]

logger = logging.getLogger(__name__)

_REQUEST_KEYS = {
    "workspace_parameters",
    "start_state",
    "goal_constraints",
    "path_constraints",
    "trajectory_constraints",
    "reference_trajectories",
    "pipeline_id",
    "planner_id",
    "group_name",
    "num_planning_attempts",
    "allowed_planning_time",
    "max_velocity_scaling_factor",
    "max_acceleration_scaling_factor",
    "cartesian_speed_end_effector_link",
    "cartesian_speed_limited_link",
    "max_cartesian_speed",
}
# The fields of each constraint message; any other key is refused (a misspelt
# target_point_offset would silently move the goal).
_FIELDS = {
    "joint": {"joint_name", "position", "tolerance_above", "tolerance_below", "weight"},
    "position": {"header", "link_name", "target_point_offset", "constraint_region", "weight"},
    "orientation": {
        "header",
        "orientation",
        "link_name",
        "absolute_x_axis_tolerance",
        "absolute_y_axis_tolerance",
        "absolute_z_axis_tolerance",
        "parameterization",
        "weight",
    },
    "region": {"primitives", "primitive_poses", "meshes", "mesh_poses"},
}


def _fields(where: str, msg: Mapping[str, Any], kind: str) -> Mapping[str, Any]:
    unknown = sorted(str(k) for k in msg if k not in _FIELDS[kind])
    if unknown:
        raise SceneError(
            f"{where}: unknown keys {short(unknown)} in {'an' if kind[0] in 'aeiou' else 'a'} "
            f"{kind} constraint message; its fields are {sorted(_FIELDS[kind])}"
        )
    return msg


_CONSTRAINT_KINDS = (
    "joint_constraints",
    "position_constraints",
    "orientation_constraints",
    "visibility_constraints",
)


@dataclass(frozen=True)
class PlanRequest:
    """A planning query read from a ``MotionPlanRequest``.

    Attributes:
        joint_names: The planned joints: those of the joint goal (file order), or, for a pose
            goal, every joint of ``start_state`` (the caller narrows them to a group).
        start: (len(joint_names),) read-only start values of ``joint_names``, rad.
        group: ``group_name`` or None.
        goal: (len(joint_names),) read-only joint goal in ``joint_names`` order, rad; None
            for a pose goal.
        goal_pose: (4, 4) read-only ``T_world_link`` of ``goal_link``; None for a joint goal.
        goal_link: Link of the pose goal, or None.
        start_state: Every joint value of ``start_state`` by name, rad (for the joints
            outside the planned group), over the scene's when the reader was given them.
        scene_joints: The joints of ``start_state`` whose value came from the scene's
            ``robot_state``, not from the request.
        planner_id: ``planner_id`` or None (a hint; the caller chooses the planner).
        time_limit_s: ``allowed_planning_time`` in s, or None when absent or 0.
    """

    joint_names: tuple[str, ...]
    start: np.ndarray
    group: str | None = None
    goal: np.ndarray | None = None
    goal_pose: np.ndarray | None = None
    goal_link: str | None = None
    start_state: Mapping[str, float] = field(default_factory=dict)
    scene_joints: tuple[str, ...] = ()
    planner_id: str | None = None
    time_limit_s: float | None = None

    def __post_init__(self) -> None:
        names = self.joint_names
        if isinstance(names, str) or not isinstance(names, tuple | list):
            raise InvalidInputError(f"joint_names must be a tuple of names, got {short(names)}")
        if not all(isinstance(n, str) and n for n in names):
            raise InvalidInputError(f"joint_names must be non-empty strings, got {short(names)}")
        n = len(names)
        object.__setattr__(self, "joint_names", tuple(names))
        object.__setattr__(self, "start", _readonly(as_array("start", self.start, (n,))))
        if self.goal is not None:
            object.__setattr__(self, "goal", _readonly(as_array("goal", self.goal, (n,))))
        if self.goal_pose is not None:
            T = as_rigid_transform("goal_pose", self.goal_pose)
            object.__setattr__(self, "goal_pose", _readonly(T))
        if (self.goal_pose is None) != (self.goal_link is None):
            raise InvalidInputError("a pose goal needs both goal_pose and goal_link")
        if (self.goal is None) == (self.goal_pose is None):
            raise InvalidInputError("give exactly one of goal (joint values) and goal_pose")


def _readonly(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def _start_state(data: Mapping[str, Any]) -> dict[str, float]:
    base = "start_state"
    state = as_mapping(base, data.get(base))
    if as_list(f"{base}.attached_collision_objects", state.get("attached_collision_objects")):
        raise SceneError(f"{base}.attached_collision_objects are not supported")
    mdof = as_mapping(f"{base}.multi_dof_joint_state", state.get("multi_dof_joint_state"))
    if as_list(f"{base}.multi_dof_joint_state.joint_names", mdof.get("joint_names")):
        raise SceneError(f"{base}.multi_dof_joint_state is not supported (1-DoF joints only)")
    return joint_positions(f"{base}.joint_state", state.get("joint_state"))


def _joint_goal(where: str, items: list[Any]) -> tuple[tuple[str, ...], np.ndarray]:
    names: list[str] = []
    values: list[float] = []
    for i, raw in enumerate(items):
        w = f"{where}[{i}]"
        jc = _fields(w, as_mapping(w, raw), "joint")
        name = message_string(f"{w}.joint_name", jc.get("joint_name"))
        if not name:
            raise SceneError(f"{w}.joint_name is missing or empty")
        if name in names:
            raise SceneError(f"{w}: joint {short(name)} constrained twice")
        if "position" not in jc:
            raise SceneError(f"{w}.position is missing")
        names.append(name)
        values.append(message_number(f"{w}.position", jc.get("position")))
    return tuple(names), np.array(values)


def _pose_goal(
    where: str, goal: Mapping[str, Any], frames: Mapping[str, np.ndarray]
) -> tuple[str, np.ndarray]:
    pcs = as_list(f"{where}.position_constraints", goal.get("position_constraints"))
    ocs = as_list(f"{where}.orientation_constraints", goal.get("orientation_constraints"))
    if len(pcs) != 1 or len(ocs) != 1:
        raise SceneError(
            f"{where}: a pose goal needs exactly one position and one orientation constraint "
            f"of the same link, got {len(pcs)} and {len(ocs)} (position-only or "
            "orientation-only goals are not supported)"
        )
    pw, ow = f"{where}.position_constraints[0]", f"{where}.orientation_constraints[0]"
    pc = _fields(pw, as_mapping(pw, pcs[0]), "position")
    oc = _fields(ow, as_mapping(ow, ocs[0]), "orientation")
    link = message_string(f"{pw}.link_name", pc.get("link_name"))
    olink = message_string(f"{ow}.link_name", oc.get("link_name"))
    if not link or link != olink:
        raise SceneError(
            f"{where}: position and orientation constraints must name the same link, got "
            f"{short(link)} and {short(olink)}"
        )
    T_frames = []
    for w, c in ((pw, pc), (ow, oc)):
        frame = frame_id(f"{w}.header", c.get("header"))
        if frame != "world" and frame not in frames:
            raise SceneError(
                f"{w}.header.frame_id: unknown frame {short(frame)}; give the goal in world or "
                f"in a frame fixed to it (known: {short(sorted(frames))})"
            )
        T_frames.append(np.eye(4) if frame == "world" else frames[frame])
    region = _fields(
        f"{pw}.constraint_region",
        as_mapping(f"{pw}.constraint_region", pc.get("constraint_region")),
        "region",
    )
    prim_poses = as_list(f"{pw}.constraint_region.primitive_poses", region.get("primitive_poses"))
    if not prim_poses:
        raise SceneError(
            f"{pw}.constraint_region.primitive_poses: the goal position is the centre of the "
            "first constraint-region primitive; none is given"
        )
    centre_where = f"{pw}.constraint_region.primitive_poses[0]"
    centre = vector3(
        f"{centre_where}.position", as_mapping(centre_where, prim_poses[0]).get("position")
    )
    offset = vector3(f"{pw}.target_point_offset", pc.get("target_point_offset"))
    quat = quaternion(f"{ow}.orientation", oc.get("orientation"))
    T = np.asarray(
        pin.XYZQUATToSE3(np.concatenate([np.zeros(3), quat])).homogeneous, dtype=np.float64
    )
    T_pos, T_rot = T_frames
    T[:3, :3] = T_rot[:3, :3] @ T[:3, :3]
    # The constrained point is link origin + R @ offset; place the link origin accordingly.
    T[:3, 3] = T_pos[:3, :3] @ centre + T_pos[:3, 3] - T[:3, :3] @ offset
    return link, T


def request_from_moveit_dict(
    data: Mapping[str, Any],
    *,
    scene_state: Mapping[str, float] | None = None,
    frames: Mapping[str, np.ndarray] | None = None,
) -> PlanRequest:
    """A :class:`PlanRequest` from a parsed ``MotionPlanRequest`` (layout: module docstring).

    Args:
        data: The parsed request.
        scene_state: The planning scene's ``robot_state`` joints
            (:func:`harvest_plan.scene.moveit_io.scene_joint_state`): as in MoveIt, the
            request's ``start_state`` is applied over them, so a joint the request leaves out
            starts where the scene has it.
        frames: ``{name: T_world_frame}`` (4x4, m) that constraint headers may name besides
            ``world``, e.g. the robot links fixed to its root.

    Raises:
        SceneError: malformed or unsupported content; the message names the key path.
    """
    data = as_mapping("motion plan request", data)
    unknown = sorted(str(k) for k in data if k not in _REQUEST_KEYS)
    if unknown:
        logger.warning("motion plan request: unknown keys %s ignored", short(unknown))
    for key in ("path_constraints",):
        pc = as_mapping(key, data.get(key))
        if any(as_list(f"{key}.{k}", pc.get(k)) for k in _CONSTRAINT_KINDS):
            raise SceneError(f"{key} are not supported (planning is unconstrained)")
    tc = as_mapping("trajectory_constraints", data.get("trajectory_constraints"))
    if as_list("trajectory_constraints.constraints", tc.get("constraints")):
        raise SceneError("trajectory_constraints are not supported")
    own = _start_state(data)
    start_state = {**(scene_state or {}), **own}
    goals = as_list("goal_constraints", data.get("goal_constraints"))
    if len(goals) != 1:
        raise SceneError(
            f"goal_constraints: exactly one goal is supported, got {len(goals)} (MoveIt "
            "reads several as alternatives; give the one to plan to)"
        )
    where = "goal_constraints[0]"
    goal = as_mapping(where, goals[0])
    unknown_goal = sorted(str(k) for k in goal if k not in (*_CONSTRAINT_KINDS, "name"))
    if unknown_goal:
        raise SceneError(
            f"{where}: unknown constraint kinds {short(unknown_goal)}; supported: "
            "joint_constraints, or position_constraints + orientation_constraints"
        )
    if as_list(f"{where}.visibility_constraints", goal.get("visibility_constraints")):
        raise SceneError(f"{where}.visibility_constraints are not supported")
    joints = as_list(f"{where}.joint_constraints", goal.get("joint_constraints"))
    has_pose = bool(goal.get("position_constraints") or goal.get("orientation_constraints"))
    if joints and has_pose:
        raise SceneError(
            f"{where}: give either joint_constraints or a pose (position + orientation "
            "constraints), not both"
        )
    group = message_string("group_name", data.get("group_name")) or None
    planner_id = message_string("planner_id", data.get("planner_id")) or None
    t = data.get("allowed_planning_time")
    time_limit = None if t is None else message_number("allowed_planning_time", t)
    if time_limit is not None and time_limit < 0:
        raise SceneError(f"allowed_planning_time must be >= 0 s, got {time_limit}")
    common: dict[str, Any] = {
        "group": group,
        "start_state": dict(start_state),
        "scene_joints": tuple(n for n in start_state if n not in own),
        "planner_id": planner_id,
        "time_limit_s": time_limit or None,
    }
    if joints:
        names, q_goal = _joint_goal(f"{where}.joint_constraints", joints)
        missing = [n for n in names if n not in start_state]
        if missing:
            where = (
                "neither start_state.joint_state nor the scene's robot_state gives a"
                if scene_state is not None
                else "start_state.joint_state gives no"
            )
            raise SceneError(f"{where} position for the goal's joints {short(missing)}")
        start = np.array([start_state[n] for n in names])
        return PlanRequest(names, _readonly(start), goal=_readonly(q_goal), **common)
    if not has_pose:
        raise SceneError(f"{where}: the goal has no constraints")
    link, T = _pose_goal(where, goal, frames or {})
    names = tuple(start_state)
    start = np.array([start_state[n] for n in names])
    return PlanRequest(names, _readonly(start), goal_pose=_readonly(T), goal_link=link, **common)


def load_moveit_request(
    path: str | Path,
    *,
    scene_state: Mapping[str, float] | None = None,
    frames: Mapping[str, np.ndarray] | None = None,
) -> PlanRequest:
    """Read a ``MotionPlanRequest`` YAML file (first document; layout: module docstring).

    The file is read with :func:`harvest_plan.scene.yaml_input.load_yaml` (bounded);
    ``scene_state`` and ``frames`` as in :func:`request_from_moveit_dict`.

    Raises:
        SceneError: unreadable, malformed or unsupported request; the message names the file
            and the key path.
    """
    data = load_yaml(path, what="motion plan request")
    try:
        return request_from_moveit_dict(data, scene_state=scene_state, frames=frames)
    except SceneError as e:
        raise SceneError(f"{path}: {e}") from e
