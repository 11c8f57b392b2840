"""The motion sequence that picks one fruit: insertion from below, twist, retreat.

For a fruit at ``centre`` (``world``, m) the end-effector (a cylinder on ``tool0`` whose tip
frame lies ``ee_length_m`` along tool z) approaches from directly below:

1. **pre-grasp**: the tip ``approach_m`` below the fruit's lowest point, tool z up; the
   arm gets there by a planned collision-free motion (:mod:`harvest_plan.executive.executive`);
2. **insertion**: a Cartesian straight line of ``tool0`` up to the grasp pose, solved with the
   closed-form IK every ``line_step_m`` and kept on one IK branch: the line follows the IK
   branch it started on (2π-equivalents nearest the previous step) and
   no joint may move more than ``max_line_joint_step_rad`` per step — otherwise the line
   crosses a singularity or a joint limit and is rejected. The line is checked for
   collisions with the target fruit allowed to touch the end-effector only;
3. **twist**: ``twist_turns`` full turns of ``wrist_3`` at ``twist_velocity_rad_s`` (default:
   the joint's velocity limit). The UR ``wrist_3`` range in the URDF is ±2π (two turns), so
   the turns are done as sweeps between the joint limits; the grasp is taken with
   ``wrist_3`` at its lower limit (plus ``twist_joint_margin_rad``), which the cylindrical
   end-effector allows (rotating it about its own axis changes nothing it touches), so four
   turns are one sweep up and one sweep back, ending where they started;
4. **retreat**: the insertion line backwards, down to the pre-grasp pose.

The move to the drop pose is planned like the approach (by the executive). Every path here is
validated with the exact collision model through a caller-supplied validator, so this module
does not depend on how the scene is held.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Collection
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harvest_plan.exceptions import InvalidInputError, UnreachablePoseError
from harvest_plan.harvest.grasp import grasp_poses_from_below, select_ik_solution
from harvest_plan.planning.timing import JointLimits, Trajectory, time_parameterize
from harvest_plan.robot.dual_arm import ArmInfo
from harvest_plan.robot.ik import nearest_equivalent, ur_fk, ur_ik

logger = logging.getLogger(__name__)

__all__ = [
    "HarvestMotion",
    "HarvestMotionParams",
    "LineResult",
    "PathValidator",
    "line_ik",
    "plan_harvest_motion",
    "tool0_from_tip",
    "twist_duration_s",
    "twist_limits",
    "twist_waypoints",
    "with_twist_start",
]

PathValidator = Callable[[np.ndarray, bool], tuple[bool, str]]
"""``validate(path, target_allowed) -> (ok, message)``.

``path`` is an ``(n, 6)`` array of arm configurations (rad) checked densely (≤ 0.01 rad per
joint step) with the exact collision model, the other arm where the caller parks it;
``target_allowed`` says whether the target fruit may touch the end-effector (insertion and
twist) or is an obstacle like every other fruit."""

_WRIST_3 = 5
_MOTION_WEIGHTS = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.0])
"""Joint weights of the least-motion choice; wrist_3 is free (set to the twist start)."""


@dataclass(frozen=True)
class HarvestMotionParams:
    """Parameters of the pick sequence (lengths in m, angles in rad, times in s).

    Attributes:
        approach_m: Gap between the end-effector tip and the fruit's lowest point at the
            pre-grasp, m (the insertion is ``radius + approach_m + grasp_tip_offset_m`` long).
        approach_fallbacks_m: Shorter gaps tried, in order, when the pre-grasp at
            ``approach_m`` is in collision (a branch or fruit just below the target).
        grasp_tip_offset_m: Height of the tip above the fruit centre at the grasp, m (0: the
            lower half of the fruit sits in the cup).
        line_step_m: Cartesian step of the straight insertion/retreat line.
        max_line_joint_step_rad: Largest joint change allowed between two line steps.
        twist_turns: Full wrist turns that detach the fruit (the paper uses 4).
        twist_velocity_rad_s: Twist speed; ``None`` = the wrist_3 velocity limit.
        twist_acceleration_rad_s2: wrist_3 acceleration during the twist, rad/s²; ``None`` =
            the joint limits used for everything else (the model's default).
        twist_joint_margin_rad: Distance kept from the wrist_3 limits while twisting.
    """

    approach_m: float = 0.10
    approach_fallbacks_m: tuple[float, ...] = (0.06, 0.03, 0.015)
    grasp_tip_offset_m: float = 0.0
    line_step_m: float = 0.005
    max_line_joint_step_rad: float = 0.1
    twist_turns: float = 4.0
    twist_velocity_rad_s: float | None = None
    twist_acceleration_rad_s2: float | None = None
    twist_joint_margin_rad: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("approach_m", "line_step_m", "max_line_joint_step_rad"):
            if not getattr(self, name) > 0:
                raise InvalidInputError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.twist_turns < 0:
            raise InvalidInputError(f"twist_turns must be >= 0, got {self.twist_turns}")
        for name in ("twist_velocity_rad_s", "twist_acceleration_rad_s2"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise InvalidInputError(f"{name} must be > 0 or None, got {value}")


@dataclass(frozen=True)
class LineResult:
    """A Cartesian straight line solved with IK on one branch.

    Attributes:
        ok: Whether every step was solved on the same branch within the step limit.
        q: ``(n, 6)`` joint waypoints (rad) up to the last good step.
        reason: Empty when ``ok``, else why the line stopped.
    """

    ok: bool
    q: np.ndarray
    reason: str = ""


@dataclass(frozen=True)
class HarvestMotion:
    """The pick of one fruit by one arm, from pre-grasp back to pre-grasp.

    Attributes:
        arm: ``"upper"`` or ``"lower"``.
        q_pregrasp: ``(6,)`` pre-grasp configuration, rad.
        q_grasp: ``(6,)`` grasp configuration (end of insertion), rad.
        q_retreat: ``(6,)`` configuration at the end of the retreat, rad (the pre-grasp,
            wrist_3 where the twist ended).
        ik_branch: Index (0-7) of the closed-form IK branch used.
        insertion: Timed insertion (pre-grasp → grasp).
        twist: Timed twist (wrist_3 sweeps at the grasp).
        retreat: Timed retreat (grasp → pre-grasp).
        twist_rad: Total wrist rotation of the twist, rad.
    """

    arm: str
    q_pregrasp: np.ndarray
    q_grasp: np.ndarray
    q_retreat: np.ndarray
    ik_branch: int
    insertion: Trajectory
    twist: Trajectory
    retreat: Trajectory
    twist_rad: float


def tool0_from_tip(arm: ArmInfo, T_world_tip: npt.ArrayLike) -> np.ndarray:
    """``tool0`` pose that puts the end-effector tip at ``T_world_tip``.

    Args:
        arm: Arm metadata (the tip lies ``ee_length_m`` along tool0's z axis).
        T_world_tip: (4, 4) desired tip pose in ``world``.

    Returns:
        (4, 4) ``T_world_tool0``.
    """
    T = np.asarray(T_world_tip, dtype=float)
    T_tool0_tip = np.eye(4)
    T_tool0_tip[2, 3] = arm.ee_length_m
    return T @ np.linalg.inv(T_tool0_tip)


def _ik_world(arm: ArmInfo, T_world_tool0: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """(8, 6) IK solutions of a world tool0 pose, each 2π-shifted nearest ``q_ref``."""
    T_base_tool0 = np.linalg.solve(arm.T_world_base, T_world_tool0)
    sols = ur_ik(arm.ur_model, T_base_tool0)
    return nearest_equivalent(sols, q_ref, arm.group.lower, arm.group.upper)


def _branch_of(arm: ArmInfo, q: np.ndarray) -> int:
    """Index of the closed-form IK branch that ``q`` lies on."""
    sols = ur_ik(arm.ur_model, ur_fk(arm.ur_model, q))
    diff = np.abs((sols - q[None] + math.pi) % (2.0 * math.pi) - math.pi).max(axis=1)
    return int(np.argmin(np.nan_to_num(diff, nan=np.inf)))


def _world_fk(arm: ArmInfo, q: np.ndarray) -> np.ndarray:
    return arm.T_world_base @ ur_fk(arm.ur_model, q)


def line_ik(
    arm: ArmInfo,
    q_start: npt.ArrayLike,
    T_world_tool0_end: npt.ArrayLike,
    step_m: float = 0.005,
    max_joint_step_rad: float = 0.1,
) -> LineResult:
    """Solve a straight tool0 line from ``FK(q_start)`` to a pose, on ``q_start``'s IK branch.

    Positions are interpolated linearly, orientations by the shortest rotation (the harvest
    lines keep the orientation constant).

    Args:
        arm: Arm metadata.
        q_start: ``(6,)`` start configuration, rad (must be an IK solution of its FK pose).
        T_world_tool0_end: (4, 4) end pose of ``tool0`` in ``world``.
        step_m: Largest Cartesian step, m.
        max_joint_step_rad: Largest joint change per step, rad.

    Returns:
        The line; ``ok`` is False (with a reason) if a step has no solution on the branch or
        a joint jumps (a singularity or a limit on the way).
    """
    q0 = np.asarray(q_start, dtype=float).reshape(6)
    T0 = _world_fk(arm, q0)
    T1 = np.asarray(T_world_tool0_end, dtype=float)
    sols0 = _ik_world(arm, T0, q0)
    dist0 = np.where(np.isnan(sols0).any(axis=1), np.inf, np.max(np.abs(sols0 - q0), axis=1))
    branch = int(np.argmin(dist0))
    if not dist0[branch] < 1e-6:
        return LineResult(False, q0[None], "start configuration is not an IK solution of its pose")
    # Relative rotation as an axis-angle, applied proportionally.
    R_rel = T0[:3, :3].T @ T1[:3, :3]
    angle = math.acos(float(np.clip((np.trace(R_rel) - 1.0) / 2.0, -1.0, 1.0)))
    dist = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    n = max(1, int(math.ceil(max(dist / step_m, angle / 0.05))))
    axis = np.array(
        [R_rel[2, 1] - R_rel[1, 2], R_rel[0, 2] - R_rel[2, 0], R_rel[1, 0] - R_rel[0, 1]]
    )
    axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-12 else np.array([0, 0, 1.0])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    out = [q0]
    q_prev = q0
    for k in range(1, n + 1):
        s = k / n
        R = np.eye(3) + math.sin(s * angle) * K + (1 - math.cos(s * angle)) * K @ K
        T = np.eye(4)
        T[:3, :3] = T0[:3, :3] @ R
        T[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
        sols = _ik_world(arm, T, q_prev)
        d = np.where(np.isnan(sols).any(axis=1), np.inf, np.max(np.abs(sols - q_prev), axis=1))
        if not np.isfinite(d[branch]):
            return LineResult(
                False, np.array(out), f"no IK solution on branch {branch} at step {k}/{n}"
            )
        if d[branch] > max_joint_step_rad:
            return LineResult(
                False,
                np.array(out),
                f"joint jump of {d[branch]:.3f} rad at step {k}/{n} (limit {max_joint_step_rad})",
            )
        q_prev = sols[branch]
        out.append(q_prev)
    return LineResult(True, np.array(out))


def with_twist_start(q: npt.ArrayLike, arm: ArmInfo, margin_rad: float = 1e-3) -> np.ndarray:
    """``q`` with wrist_3 at its lower limit plus ``margin_rad`` (the twist start).

    Rotating wrist_3 spins the cylindrical end-effector about its own axis, so the tip and
    the cylinder stay where they are.
    """
    out = np.array(q, dtype=float).reshape(-1).copy()
    out[_WRIST_3] = arm.group.lower[_WRIST_3] + margin_rad
    return out


def twist_waypoints(
    q_grasp: npt.ArrayLike, arm: ArmInfo, turns: float, margin_rad: float = 1e-3
) -> tuple[np.ndarray, float]:
    """Waypoints of a twist of ``turns`` full wrist_3 turns, sweeping between the limits.

    The first sweep goes towards the farther limit; each sweep stops ``margin_rad`` short of
    a limit and reverses, until the total rotation is reached.

    Args:
        q_grasp: ``(6,)`` configuration at the grasp, rad.
        arm: Arm metadata (wrist_3 limits).
        turns: Full turns (2π each).
        margin_rad: Distance kept from each wrist_3 limit, rad.

    Returns:
        ``(waypoints (k, 6), total_rotation_rad)``.

    Raises:
        InvalidInputError: If wrist_3 has no room to move within the margins.
    """
    q = np.asarray(q_grasp, dtype=float).reshape(6)
    lo = float(arm.group.lower[_WRIST_3]) + margin_rad
    hi = float(arm.group.upper[_WRIST_3]) - margin_rad
    if hi - lo <= 1e-6 or not lo - 1e-9 <= q[_WRIST_3] <= hi + 1e-9:
        raise InvalidInputError(
            f"wrist_3 = {q[_WRIST_3]:.4f} rad leaves no twist room in [{lo:.4f}, {hi:.4f}]"
        )
    remaining = 2.0 * math.pi * turns
    # Each reversal stops 2 margins short of a full range; accept that shortfall.
    tol = 4.0 * margin_rad * max(1.0, math.ceil(turns)) + 1e-9
    cur = float(np.clip(q[_WRIST_3], lo, hi))
    direction = 1.0 if hi - cur >= cur - lo else -1.0
    points = [q.copy()]
    total = 0.0
    while remaining > tol:
        room = hi - cur if direction > 0 else cur - lo
        move = min(room, remaining)
        if move <= 1e-9:
            direction = -direction
            continue
        cur += direction * move
        remaining -= move
        total += move
        p = q.copy()
        p[_WRIST_3] = cur
        points.append(p)
        direction = -direction
    return np.array(points), total


def twist_limits(limits: JointLimits, params: HarvestMotionParams) -> JointLimits:
    """The joint limits of a twist: ``limits`` with the twist's wrist_3 velocity/acceleration."""
    p = params
    if p.twist_velocity_rad_s is None and p.twist_acceleration_rad_s2 is None:
        return limits
    vel = limits.velocity_rad_s.copy()
    acc = limits.acceleration_rad_s2.copy()
    if p.twist_velocity_rad_s is not None:
        vel[_WRIST_3] = min(p.twist_velocity_rad_s, float(vel[_WRIST_3]))
    if p.twist_acceleration_rad_s2 is not None:
        acc[_WRIST_3] = p.twist_acceleration_rad_s2
    return JointLimits(vel, acc)


def twist_duration_s(
    arm: ArmInfo, limits: JointLimits, params: HarvestMotionParams | None = None
) -> float:
    """Duration, s, of the arm's twist (the same for every grasp: it starts at a wrist_3 limit)."""
    p = params or HarvestMotionParams()
    q = with_twist_start(np.zeros(6), arm, p.twist_joint_margin_rad)
    path, _ = twist_waypoints(q, arm, p.twist_turns, p.twist_joint_margin_rad)
    if len(path) < 2:
        return 0.0
    return time_parameterize(path, twist_limits(limits, p), "linear").duration_s


def plan_harvest_motion(
    arm: ArmInfo,
    centre_world: npt.ArrayLike,
    radius_m: float,
    q_reference: npt.ArrayLike,
    validate: PathValidator,
    params: HarvestMotionParams | None = None,
    limits: JointLimits | None = None,
    exclude_branches: Collection[int] = (),
) -> tuple[HarvestMotion | None, str]:
    """Pick motion of one fruit: choose the IK solution, solve and check the straight lines.

    The grasp pose comes from :func:`harvest_plan.harvest.grasp.grasp_poses_from_below` (tool z
    straight up, tip ``grasp_tip_offset_m`` above the fruit centre). Its IK solutions are
    tried by :func:`harvest_plan.harvest.grasp.select_ik_solution` in order of least weighted joint
    motion from ``q_reference`` (the paper's selector); the first whose insertion line is
    continuous and whose pre-grasp, insertion, twist and retreat are collision-free wins.

    Args:
        arm: Arm metadata.
        centre_world: (3,) fruit centre in ``world``, m.
        radius_m: Fruit radius, m.
        q_reference: ``(6,)`` configuration the least-motion choice is measured from, rad.
        validate: Exact path validator (see :data:`PathValidator`).
        params: Sequence parameters.
        limits: Joint limits for timing (default: the arm group's).
        exclude_branches: IK branches (0-7) not to use (e.g. ones whose pre-grasp the
            planner could not reach).

    Returns:
        ``(motion, "")`` on success, ``(None, reason)`` when no candidate works.

    Raises:
        InvalidInputError: On a non-finite centre or a non-positive radius.
    """
    p = params or HarvestMotionParams()
    lim = limits or JointLimits.from_group(arm.group)
    centre = np.asarray(centre_world, dtype=float).reshape(3)
    q_ref = np.asarray(q_reference, dtype=float).reshape(6)
    if not np.all(np.isfinite(centre)) or not radius_m > 0:
        raise InvalidInputError(
            f"fruit centre must be finite and radius > 0, got {centre}, {radius_m}"
        )
    # Yaw is free: wrist_3 is set to the twist start below, which fixes the yaw anyway.
    T_grasp = grasp_poses_from_below(centre, radius_m, arm.ee_length_m, [0.0], p.grasp_tip_offset_m)
    T_base_grasp = np.linalg.solve(arm.T_world_base, T_grasp[0])[None]
    twist_lim = twist_limits(lim, p)
    reasons: list[str] = []
    found: list[HarvestMotion] = []

    excluded = set(exclude_branches)

    def accept(q_candidate: np.ndarray) -> bool:
        if _branch_of(arm, q_candidate) in excluded:
            reasons.append(f"branch {_branch_of(arm, q_candidate)} excluded")
            return False
        motion, why = _try_candidate(arm, q_candidate, radius_m, p, lim, twist_lim, validate)
        if motion is None:
            reasons.append(why)
            return False
        found.append(motion)
        return True

    try:
        select_ik_solution(
            arm.ur_model,
            T_base_grasp,
            q_ref,
            arm.group.lower,
            arm.group.upper,
            is_valid=accept,
            weights=_MOTION_WEIGHTS,
        )
    except UnreachablePoseError as e:
        detail = "; ".join(reasons[:4]) + (" …" if len(reasons) > 4 else "")
        return None, f"{e.reason}: {detail}" if detail else f"{e.reason}: {e}"
    return found[0], ""


def _try_candidate(
    arm: ArmInfo,
    q_candidate: np.ndarray,
    radius_m: float,
    p: HarvestMotionParams,
    lim: JointLimits,
    twist_lim: JointLimits,
    validate: PathValidator,
) -> tuple[HarvestMotion | None, str]:
    q_grasp = with_twist_start(q_candidate, arm, p.twist_joint_margin_rad)
    branch = _branch_of(arm, q_grasp)
    why = ""
    for gap in (p.approach_m, *p.approach_fallbacks_m):
        T_pre = _world_fk(arm, q_grasp)  # the grasp with wrist_3 at the twist start
        T_pre[2, 3] -= radius_m + gap + p.grasp_tip_offset_m
        line = line_ik(arm, q_grasp, T_pre, p.line_step_m, p.max_line_joint_step_rad)
        if not line.ok:
            why = f"line: {line.reason}"
            continue
        down = line.q  # grasp → pre-grasp
        if not (np.all(down >= arm.group.lower - 1e-9) and np.all(down <= arm.group.upper + 1e-9)):
            why = "line leaves the joint limits"
            continue
        ok, msg = validate(down[-1][None], False)
        if ok:
            break
        why = f"pre-grasp in collision ({msg})"
    else:
        return None, why
    q_pre = down[-1]
    ok, msg = validate(down[::-1], True)
    if not ok:
        return None, f"insertion in collision ({msg})"
    twist_path, twist_rad = twist_waypoints(q_grasp, arm, p.twist_turns, p.twist_joint_margin_rad)
    ok, msg = validate(_one_turn(q_grasp), True)
    if not ok:
        return None, f"twist in collision ({msg})"
    up = down.copy()
    up[:, _WRIST_3] += twist_path[-1, _WRIST_3] - q_grasp[_WRIST_3]
    if np.any(up[:, _WRIST_3] < arm.group.lower[_WRIST_3] - 1e-9) or np.any(
        up[:, _WRIST_3] > arm.group.upper[_WRIST_3] + 1e-9
    ):
        return None, "retreat leaves the wrist_3 limits"
    # The lines are dense (line_step_m): one spline through them stays within a fraction of
    # a millimetre of the solved points; its own samples are what gets validated.
    insertion = time_parameterize(down[::-1], lim, "spline")
    retreat = time_parameterize(up, lim, "spline")
    ok, msg = validate(insertion.dense_samples()[1], True)
    if ok:
        ok, msg = validate(retreat.dense_samples()[1], True)
    if not ok:
        return None, f"timed insertion/retreat in collision ({msg})"
    twist = time_parameterize(twist_path, twist_lim, "linear")
    return (
        HarvestMotion(
            arm=arm.name,
            q_pregrasp=q_pre.copy(),
            q_grasp=q_grasp.copy(),
            q_retreat=up[-1].copy(),
            ik_branch=branch,
            insertion=insertion,
            twist=twist,
            retreat=retreat,
            twist_rad=twist_rad,
        ),
        "",
    )


def _one_turn(q_grasp: np.ndarray) -> np.ndarray:
    """One full wrist_3 turn from ``q_grasp`` (the twist's geometry repeats every turn).

    Checking one turn covers every configuration of a twist of any length: the arm is the
    same at wrist_3 angles 2π apart. ``q_grasp`` has wrist_3 at its lower limit, so the
    turn stays inside the ±2π range.
    """
    path = np.repeat(q_grasp[None], 2, axis=0).astype(float)
    path[1, _WRIST_3] += 2.0 * math.pi
    return path
