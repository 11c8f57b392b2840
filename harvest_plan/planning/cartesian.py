"""Straight-line (Cartesian) moves of one link, for any robot.

:func:`plan_cartesian` moves ``link`` from its pose at ``start`` to ``T_goal`` along the
straight line (position interpolated linearly, orientation along the shortest rotation,
both at the same fraction) and returns the joint path that follows it:

1. the line is cut so that consecutive poses are at most ``step_m`` apart in position and
   ``step_rad`` in rotation;
2. each pose is solved by damped-least-squares IK (:mod:`harvest_plan.robot.numerical_ik`)
   seeded with the previous solution only (no restarts: a restart could jump to another
   branch), joint limits respected; a pose that does not converge ends the move with
   ``UNREACHABLE``;
3. a step in which a joint moves more than ``max_joint_step_rad`` ends it with ``JOINT_JUMP``
   (a singularity or a branch change: the link would leave the line between the poses);
4. the whole joint path is re-validated densely (every joint step ≤ ``validation_step_rad``)
   against the exact meshes and the scene: ``COLLISION`` when it touches anything, and then
   the path returned is its longest collision-free prefix (``fraction`` says how far).

Between two solved poses the joints move linearly, so the link leaves the line by a
second-order amount; with the defaults (5 mm, ~0.57°) it stays within a fraction of a mm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan._validation import as_float, as_rigid_transform, short
from harvest_plan.exceptions import (
    InvalidInputError,
    InvalidStartError,
    JointLimitError,
    RobotModelError,
    UnreachablePoseError,
)
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.scene import Scene

__all__ = ["MAX_CARTESIAN_POSES", "CartesianResult", "CartesianStatus", "plan_cartesian"]

MAX_CARTESIAN_POSES = 100_000
"""Most poses one straight-line move solves (each an IK solve of ~0.1-1 ms)."""


class CartesianStatus(Enum):
    """Outcome of a straight-line move."""

    SOLVED = "solved"
    UNREACHABLE = "unreachable"
    JOINT_JUMP = "joint_jump"
    COLLISION = "collision"


@dataclass(frozen=True)
class CartesianResult:
    """A straight-line move.

    Attributes:
        status: :class:`CartesianStatus`; only ``SOLVED`` with ``validated`` is a solution.
        path: (n, dof) read-only joint path, rad (first row: the start): up to the last
            solved pose when the move stopped early, and only its collision-free part when it
            collides (``COLLISION``), as MoveIt's ``computeCartesianPath`` returns it.
        fraction: Fraction of the line covered by ``path`` (1.0 when solved).
        validated: The returned path passed the dense exact re-validation; always True, since
            a colliding tail is cut off (kept for callers that check it).
        message: What stopped the move, if anything.
        joint_names: Columns of ``path``.
    """

    status: CartesianStatus
    path: np.ndarray
    fraction: float
    validated: bool
    message: str
    joint_names: tuple[str, ...]

    @property
    def success(self) -> bool:
        """True for a complete, validated move."""
        return self.status == CartesianStatus.SOLVED and self.validated


def _interpolate(T0: np.ndarray, T1: np.ndarray, s: float) -> pin.SE3:
    R = T0[:3, :3] @ pin.exp3(s * pin.log3(T0[:3, :3].T @ T1[:3, :3]))
    p = (1.0 - s) * T0[:3, 3] + s * T1[:3, 3]
    return pin.SE3(np.ascontiguousarray(R), np.ascontiguousarray(p))


def plan_cartesian(
    robot: Robot,
    joints: str | Sequence[str],
    scene: Scene | None,
    start: npt.ArrayLike,
    T_goal: npt.ArrayLike,
    link: str,
    step_m: float = 0.005,
    *,
    step_rad: float = 0.01,
    max_joint_step_rad: float = 0.1,
    q_fixed: npt.ArrayLike | None = None,
    validation_step_rad: float = 0.01,
    planner: Any = None,
) -> CartesianResult:
    """Move ``link`` along the straight line from its pose at ``start`` to ``T_goal``.

    Args:
        robot: Any URDF robot.
        joints: Group name or joint names that move.
        scene: Obstacles in ``world`` (None: none).
        start: (dof,) start configuration, rad.
        T_goal: (4, 4) goal pose of ``link`` in ``world``, m.
        link: Link or frame that moves along the line.
        step_m: Largest position step between solved poses, m.
        step_rad: Largest rotation step between solved poses, rad.
        max_joint_step_rad: Largest joint change between two solved poses, rad.
        q_fixed: (nq,) values of the other joints (default: the neutral configuration clamped
            into the limits), rad.
        validation_step_rad: Joint step of the exact re-validation, rad (≤ 0.01).
        planner: A :class:`~harvest_plan.planning.planner.Planner` of ``robot`` to check with
            (default: the shared exact context of :func:`harvest_plan.planning.planner.plan`).

    Returns:
        The :class:`CartesianResult`; an unreachable or colliding line is a status, not an
        error.

    Raises:
        InvalidInputError: bad pose or settings.
        InvalidStartError: start out of limits or in collision.
        RobotModelError: unknown link or joints.
    """
    from harvest_plan.planning.contexts import shared_context
    from harvest_plan.planning.planner import Planner
    from harvest_plan.robot.numerical_ik import numerical_ik

    if not isinstance(robot, Robot):
        raise InvalidInputError(f"robot must be a harvest_plan Robot, got {type(robot).__name__}")
    if planner is not None and not isinstance(planner, Planner):
        raise InvalidInputError(
            f"planner must be a Planner of this robot or None, got {type(planner).__name__}"
        )
    if planner is not None and planner.robot is not robot:
        raise InvalidInputError("planner was built for another robot; give that robot's Planner")
    if scene is not None and not isinstance(scene, Scene):
        raise InvalidInputError(f"scene must be a Scene or None, got {type(scene).__name__}")
    if not isinstance(link, str):
        raise InvalidInputError(f"link must be a link or frame name, got {short(link)}")
    grp = robot.group(joints)
    if not robot.model.existFrame(link):
        raise RobotModelError(f"no frame {link!r} in the robot model")
    T1 = as_rigid_transform("T_goal", T_goal)
    step_m = as_float("step_m", step_m, low=0.0, low_open=True, high=1.0)
    step_rad = as_float("step_rad", step_rad, low=0.0, low_open=True, high=1.0)
    max_jump = as_float("max_joint_step_rad", max_joint_step_rad, low=0.0, low_open=True)
    vstep = as_float("validation_step_rad", validation_step_rad, low=0.0, low_open=True, high=0.01)
    try:
        q0 = grp.check(start, "start")
    except JointLimitError as e:  # shape and NaN errors stay InvalidInputError
        raise InvalidStartError(str(e)) from e
    ctx = planner or shared_context(robot, False, lambda r, f: Planner(r, fast=f))
    qf = robot.rest_configuration() if q_fixed is None else robot.check_full(q_fixed)
    scene = scene if scene is not None else Scene(())
    full = qf.copy()
    full[grp.q_indices] = q0
    why = ctx.explain(full, "exact", scene=scene)
    if why:
        raise InvalidStartError(f"start configuration is in collision (exact meshes): {why}")
    T0 = robot.frame_pose(link, full)
    dist = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    angle = float(np.linalg.norm(pin.log3(T0[:3, :3].T @ T1[:3, :3])))
    n = max(1, math.ceil(max(dist / step_m, angle / step_rad)))
    if n > MAX_CARTESIAN_POSES:
        raise InvalidInputError(
            f"the line of {dist:.4g} m and {angle:.4g} rad needs {n} poses at step_m = "
            f"{step_m:g} and step_rad = {step_rad:g}; at most {MAX_CARTESIAN_POSES} are solved: "
            "use larger steps"
        )
    path = [q0]
    status, message = CartesianStatus.SOLVED, ""
    done = 0
    for k in range(1, n + 1):
        T = _interpolate(T0, T1, k / n).homogeneous
        try:
            sol = numerical_ik(
                robot, grp, link, T, q_seed=path[-1], q_fixed=qf, n_restarts=0, max_iter=200
            )[0]
        except UnreachablePoseError:  # the line leaves the reachable set here
            status = CartesianStatus.UNREACHABLE
            message = f"pose {k}/{n} of the line ({k / n:.0%}) has no IK solution near the last"
            break
        jump = float(np.max(np.abs(sol - path[-1])))
        if jump > max_jump:
            status = CartesianStatus.JOINT_JUMP
            message = (
                f"pose {k}/{n}: a joint moves {jump:.3f} rad in one step (> {max_jump} rad; "
                "singularity or branch change)"
            )
            break
        path.append(sol)
        done = k
    P = np.array(path)
    validated = True  # the start alone was checked above

    def free(m: int) -> tuple[bool, str]:
        """Whether the first ``m`` + 1 poses' path passes the dense exact check."""
        ok, msg, _ = ctx.validate_path(
            list(grp.joint_names), P[: m + 1], q_fixed=qf, step_rad=vstep, scene=scene
        )
        return bool(ok), msg

    if len(P) > 1:
        ok, msg = free(len(P) - 1)
        if not ok:  # keep the longest collision-free prefix, as MoveIt's fraction does
            lo, hi = 0, len(P) - 1  # free(lo) holds, free(hi) does not
            while hi - lo > 1:
                mid = (lo + hi) // 2
                lo, hi = (mid, hi) if free(mid)[0] else (lo, mid)
            P, done = P[: lo + 1], lo
            if status == CartesianStatus.SOLVED:
                status, message = CartesianStatus.COLLISION, msg
            else:
                message = f"{message}; before it the path collides: {msg}"
    P.setflags(write=False)
    return CartesianResult(status, P, done / n, validated, message, tuple(grp.joint_names))
