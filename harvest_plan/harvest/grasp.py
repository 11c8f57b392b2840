"""Grasp-from-below poses for a fruit and the least-joint-motion IK solution among them.

The harvesting end-effector is a cylinder on ``tool0`` whose axis is tool z. To harvest,
the tool points straight up (tool z = world +z), comes to a *pre-grasp* pose below the
fruit, and is inserted upward until the cup holds the fruit (the *grasp* pose). The cup is
axially symmetric, so the yaw about the vertical is free: we try ``n_yaw`` yaws and keep
the solution with the least joint motion (the paper's rule), optionally filtered by a
validity callback (e.g. collision-free).

Frames: fruit centres and returned poses in ``world`` unless a name says otherwise; joint
values in rad; lengths in m.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harvest_plan.exceptions import InvalidInputError, UnreachablePoseError
from harvest_plan.robot.ik import nearest_equivalent, ur_ik_with_reasons
from harvest_plan.robot.ik_selection import main_failure, select_ik_solution

__all__ = ["GraspPlan", "grasp_poses_from_below", "select_ik_solution", "solve_grasp"]


def _yaw_rotations(yaws: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaws), np.sin(yaws)
    R = np.zeros((len(yaws), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def grasp_poses_from_below(
    centre_m: npt.ArrayLike,
    radius_m: float,
    ee_length_m: float,
    yaws_rad: npt.ArrayLike,
    tip_offset_m: float,
) -> np.ndarray:
    """tool0 poses whose end-effector tip sits below a fruit, pointing straight up.

    Args:
        centre_m: (3,) fruit centre in ``world``, m.
        radius_m: Fruit radius, m.
        ee_length_m: tool0 → end-effector tip distance along tool z, m.
        yaws_rad: (k,) yaw angles about world z, rad.
        tip_offset_m: Height of the tip above the fruit centre, m (negative: below; the
            pre-grasp uses ``-(radius_m + approach_m)``, the grasp e.g. 0).

    Returns:
        (k, 4, 4) tool0 poses in ``world``.
    """
    c = np.asarray(centre_m, dtype=np.float64)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InvalidInputError(f"fruit centre must be 3 finite numbers, got {c!r}")
    if not (np.isfinite(radius_m) and radius_m > 0.0):
        raise InvalidInputError(f"fruit radius must be positive, got {radius_m}")
    yaws = np.atleast_1d(np.asarray(yaws_rad, dtype=np.float64))
    T = np.tile(np.eye(4), (len(yaws), 1, 1))
    T[:, :3, :3] = _yaw_rotations(yaws)
    T[:, :3, 3] = c + np.array([0.0, 0.0, tip_offset_m - ee_length_m])
    return T


@dataclass(frozen=True)
class GraspPlan:
    """The chosen pre-grasp and grasp configurations for one fruit.

    Attributes:
        q_pregrasp: (6,) arm configuration at the pre-grasp pose, rad.
        q_grasp: (6,) configuration at the grasp (inserted) pose, same IK branch, rad.
        yaw_rad: Tool yaw about world z, rad.
        T_world_pregrasp: (4, 4) tool0 pre-grasp pose in ``world``.
        T_world_grasp: (4, 4) tool0 grasp pose in ``world``.
        branch: IK branch index (0-7) shared by both configurations.
        motion_cost_rad: Weighted L1 joint motion from the current configuration, rad.
    """

    q_pregrasp: np.ndarray
    q_grasp: np.ndarray
    yaw_rad: float
    T_world_pregrasp: np.ndarray
    T_world_grasp: np.ndarray
    branch: int
    motion_cost_rad: float


def solve_grasp(
    ur_model: str,
    T_world_base: npt.ArrayLike,
    ee_length_m: float,
    centre_m: npt.ArrayLike,
    radius_m: float,
    q_current: npt.ArrayLike,
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    approach_m: float = 0.10,
    grasp_tip_offset_m: float = 0.0,
    n_yaw: int = 12,
    is_valid: Callable[[np.ndarray], bool] | None = None,
) -> GraspPlan:
    """Pre-grasp and grasp configurations for a fruit, least joint motion first.

    The pre-grasp puts the end-effector tip ``approach_m`` below the fruit's lowest point;
    the grasp raises it straight up to ``grasp_tip_offset_m`` above the fruit centre. Both
    come from the same IK branch and yaw, so the insertion is a short, continuous motion.

    Args:
        ur_model: ``"ur3"``/``"ur5"``.
        T_world_base: (4, 4) pose of the arm's DH base frame in ``world``.
        ee_length_m: tool0 → tip distance, m.
        centre_m: (3,) fruit centre in ``world``, m.
        radius_m: Fruit radius, m.
        q_current: (6,) current arm configuration, rad.
        lower: (6,) lower joint limits, rad.
        upper: (6,) upper joint limits, rad.
        approach_m: Gap between tip and fruit bottom at the pre-grasp, m.
        grasp_tip_offset_m: Tip height above the fruit centre when inserted, m.
        n_yaw: Number of yaw candidates evenly spread over 2π.
        is_valid: Optional filter applied to the pre-grasp and grasp configurations.

    Raises:
        UnreachablePoseError: no branch reaches both poses within limits (and is valid).
    """
    if n_yaw < 1:
        raise InvalidInputError(f"n_yaw must be ≥ 1, got {n_yaw}")
    yaws = np.linspace(-np.pi, np.pi, n_yaw, endpoint=False)
    T_base_world = np.linalg.inv(np.asarray(T_world_base, dtype=np.float64))
    pre_w = grasp_poses_from_below(centre_m, radius_m, ee_length_m, yaws, -(radius_m + approach_m))
    grasp_w = grasp_poses_from_below(centre_m, radius_m, ee_length_m, yaws, grasp_tip_offset_m)
    q0 = np.asarray(q_current, dtype=np.float64)
    pre_res = ur_ik_with_reasons(ur_model, T_base_world @ pre_w)
    q_pre = nearest_equivalent(pre_res.q, q0, lower, upper)  # (k, 8, 6)
    q_grasp = nearest_equivalent(
        ur_ik_with_reasons(ur_model, T_base_world @ grasp_w).q, q_pre, lower, upper
    )
    # The same branch must reach both poses, close together (a short continuous insertion).
    paired = ~np.isnan(q_pre).any(-1) & ~np.isnan(q_grasp).any(-1)
    paired &= np.nan_to_num(np.abs(q_grasp - q_pre), nan=np.inf).max(-1) < np.pi / 2
    cost = np.where(paired, np.abs(q_pre - q0).sum(-1), np.inf).reshape(-1)
    order = np.argsort(cost, kind="stable")[: int(np.isfinite(cost).sum())]
    for idx in order:
        k, b = divmod(int(idx), 8)
        if is_valid is not None and not (is_valid(q_pre[k, b]) and is_valid(q_grasp[k, b])):
            continue
        return GraspPlan(
            q_pregrasp=q_pre[k, b].copy(),
            q_grasp=q_grasp[k, b].copy(),
            yaw_rad=float(yaws[k]),
            T_world_pregrasp=pre_w[k],
            T_world_grasp=grasp_w[k],
            branch=b,
            motion_cost_rad=float(cost[idx]),
        )
    if order.size == 0:
        why = main_failure(pre_res.reason)
        raise UnreachablePoseError(
            f"{ur_model}: no IK branch reaches both the pre-grasp and the grasp of the fruit at "
            f"{np.round(np.asarray(centre_m), 3).tolist()} ({why})",
            reason=why,
        )
    raise UnreachablePoseError(
        f"{ur_model}: {order.size} IK solutions reach the fruit at "
        f"{np.round(np.asarray(centre_m), 3).tolist()} but none passes the validity check "
        "(e.g. all in collision)",
        reason="invalid",
    )
