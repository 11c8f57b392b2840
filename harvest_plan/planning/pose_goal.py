"""Joint goals from pose goals, for any robot: closed form where registered, else numerical IK.

:func:`goal_from_pose` turns ``T_world_link`` (the goal pose of a link or frame in the URDF
root frame ``world``) into the joint goal of a group:

* the closed-form UR IK (all 8 branches, 2π-equivalents inside the limits) when the group is
  an arm of a :class:`~harvest_plan.robot.dual_arm.DualArmRobot` and the link is that arm's
  ``tool0`` frame (the registered closed forms);
* otherwise :func:`harvest_plan.robot.numerical_ik.numerical_ik` (Pinocchio damped least
  squares from the start, then seeded restarts; limits respected).

Among the solutions that are collision-free against the exact meshes and the scene, the one
with the least joint motion from the start (L1, rad) is returned. FK of the result
reproduces the pose to 1e-6 m / 1e-6 rad or an error is raised.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan._validation import as_rigid_transform
from harvest_plan.exceptions import InvalidGoalError, InvalidStartError, UnreachablePoseError
from harvest_plan.scene.scene import Scene


class _PlanningContext(Protocol):
    """What :func:`goal_from_pose` reads from a :class:`~harvest_plan.planning.planner.Planner`."""

    robot: Any

    @property
    def q_fixed(self) -> np.ndarray: ...

    def explain(
        self, q: npt.ArrayLike, collision: str = "exact", scene: Scene | None = None
    ) -> str: ...


__all__ = ["goal_from_pose", "pose_error"]

#: Largest FK mismatch of a returned goal (m for position, rad for rotation).
GOAL_POSE_TOL = 1e-6


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(position error m, rotation angle rad) between two poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    dr = float(np.linalg.norm(pin.log3(T_a[:3, :3].T @ T_b[:3, :3])))
    return dp, dr


def _closed_form(robot: Any, grp: Any, link: str, T: np.ndarray, q_start: np.ndarray) -> Any:
    arms: Mapping[str, Any] = getattr(robot, "arms", {})
    arm = arms.get(grp.name)
    if arm is None or link != arm.tool_frame:
        return None
    from harvest_plan.robot.ik import nearest_equivalent, tool_pose_in_base, ur_ik

    T_base_tool = tool_pose_in_base(robot, T, base_frame=arm.base_frame)
    sols = nearest_equivalent(ur_ik(arm.ur_model, T_base_tool), q_start, grp.lower, grp.upper)
    return sols[~np.isnan(sols).any(axis=1)]


def goal_from_pose(
    planner: _PlanningContext,
    joints: str | Sequence[str],
    T_world_link: npt.ArrayLike,
    link: str,
    start: npt.ArrayLike,
    *,
    q_fixed: npt.ArrayLike | None = None,
    scene: Scene | None = None,
    seed: int = 0,
    n_restarts: int = 20,
) -> np.ndarray:
    """The collision-free joint goal nearest to ``start`` that puts ``link`` at the pose.

    Args:
        planner: The planning context (robot, exact collision model, default scene).
        joints: Group name or joint names that move.
        T_world_link: (4, 4) goal pose of ``link`` in ``world``, m.
        link: Link or frame name (e.g. ``tool0``, ``panda_hand``).
        start: (dof,) start configuration, rad (the motion cost's reference and first seed).
        q_fixed: (nq,) values of the other joints (default: the planner's), rad.
        scene: Scene to check against (default: the planner's).
        seed: Seed of the numerical restarts.
        n_restarts: Numerical restarts after the start.

    Returns:
        (dof,) goal, rad.

    Raises:
        InvalidGoalError: no solution reaches the pose, or every solution collides (the
            message says how many were found and the first collision).
    """
    robot = planner.robot
    grp = robot.group(joints)
    T = as_rigid_transform("goal_pose", T_world_link, error=InvalidGoalError)
    try:
        q_start = grp.check(start, "start")
    except Exception as e:
        raise InvalidStartError(str(e)) from e
    qf = planner.q_fixed if q_fixed is None else robot.check_full(q_fixed)
    sols = _closed_form(robot, grp, link, T, q_start)
    method = "closed-form UR IK"
    if sols is None:
        from harvest_plan.robot.numerical_ik import numerical_ik

        method = "numerical IK"
        try:
            sols = numerical_ik(
                robot, grp, link, T, q_seed=q_start, q_fixed=qf, seed=seed, n_restarts=n_restarts
            )
        except UnreachablePoseError as e:
            raise InvalidGoalError(f"goal_pose of {link!r}: {e}") from e
    if len(sols) == 0:
        raise InvalidGoalError(f"goal_pose of {link!r}: {method} finds no solution in limits")
    order = np.argsort(np.abs(sols - q_start).sum(axis=1), kind="stable")
    first_collision = ""
    for i in order:
        full = qf.copy()
        full[grp.q_indices] = sols[i]
        why = planner.explain(full, "exact", scene=scene)
        if why:
            first_collision = first_collision or why
            continue
        dp, dr = pose_error(robot.frame_pose(link, full), T)
        if dp > GOAL_POSE_TOL or dr > GOAL_POSE_TOL:
            continue  # pragma: no cover - both solvers verify their solutions
        return np.asarray(sols[i], dtype=np.float64).copy()
    raise InvalidGoalError(
        f"goal_pose of {link!r}: all {len(sols)} {method} solutions are in collision "
        f"(first: {first_collision})"
    )
