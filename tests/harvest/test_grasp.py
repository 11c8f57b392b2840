"""Grasp-from-below poses and the least-joint-motion solution choice."""

from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError, UnreachablePoseError
from harvest_plan.harvest.grasp import grasp_poses_from_below, select_ik_solution, solve_grasp
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.ik import ur_ik


def test_grasp_pose_points_up_below_the_fruit() -> None:
    T = grasp_poses_from_below([0.1, 0.6, 1.5], 0.04, 0.1, [0.0, 1.0], tip_offset_m=-0.14)
    assert T.shape == (2, 4, 4)
    np.testing.assert_allclose(T[:, :3, 2], [[0, 0, 1]] * 2, atol=1e-12)
    np.testing.assert_allclose(T[:, :3, 3], [[0.1, 0.6, 1.26]] * 2, atol=1e-12)
    with pytest.raises(InvalidInputError):
        grasp_poses_from_below([0, np.nan, 1], 0.04, 0.1, [0.0], 0.0)
    with pytest.raises(InvalidInputError):
        grasp_poses_from_below([0, 0, 1], -0.04, 0.1, [0.0], 0.0)


def test_solve_grasp_tip_positions_and_least_motion(dual_arm: DualArmRobot) -> None:
    arm = dual_arm.arm("upper")
    g = arm.group
    centre, r = np.array([0.05, 0.6, 1.55]), 0.045
    q0 = np.array([1.2, -0.7, 1.3, 0.9, -1.57, 0.0])
    plan = solve_grasp(
        arm.ur_model, arm.T_world_base, arm.ee_length_m, centre, r, q0, g.lower, g.upper
    )
    tip_pre = dual_arm.frame_pose(arm.tip_frame, dual_arm.full_configuration(g, plan.q_pregrasp))
    tip_in = dual_arm.frame_pose(arm.tip_frame, dual_arm.full_configuration(g, plan.q_grasp))
    np.testing.assert_allclose(tip_pre[:3, 3], centre - [0, 0, r + 0.10], atol=1e-9)
    np.testing.assert_allclose(tip_in[:3, 3], centre, atol=1e-9)
    np.testing.assert_allclose(tip_in[:3, 2], [0, 0, 1], atol=1e-9)
    # No other branch/yaw of the pre-grasp is closer to q0 (L1) while also reaching the grasp.
    assert plan.motion_cost_rad == pytest.approx(np.abs(plan.q_pregrasp - q0).sum())
    assert np.abs(plan.q_grasp - plan.q_pregrasp).max() < np.pi / 2


def test_solve_grasp_respects_validity_filter(dual_arm: DualArmRobot) -> None:
    arm = dual_arm.arm("upper")
    g = arm.group
    args = (
        arm.ur_model,
        arm.T_world_base,
        arm.ee_length_m,
        [0.0, 0.6, 1.5],
        0.04,
        np.zeros(6),
        g.lower,
        g.upper,
    )
    best = solve_grasp(*args)
    other = solve_grasp(*args, is_valid=lambda q: not np.allclose(q, best.q_pregrasp))
    assert other.motion_cost_rad >= best.motion_cost_rad
    assert not np.allclose(other.q_pregrasp, best.q_pregrasp)
    with pytest.raises(UnreachablePoseError, match="validity"):
        solve_grasp(*args, is_valid=lambda q: False)


def test_unreachable_fruit_raises(dual_arm: DualArmRobot) -> None:
    arm = dual_arm.arm("lower")
    g = arm.group
    with pytest.raises(UnreachablePoseError) as err:
        solve_grasp(
            arm.ur_model,
            arm.T_world_base,
            arm.ee_length_m,
            [0.0, 3.0, 1.0],
            0.04,
            np.zeros(6),
            g.lower,
            g.upper,
        )
    assert err.value.reason == "elbow"


def test_select_ik_solution_is_the_minimum_cost_branch() -> None:
    q_true = np.array([0.4, -1.1, 1.0, -0.5, 1.2, 0.3])
    from harvest_plan.robot.ik import ur_fk

    T = ur_fk("ur5", q_true)[None]
    lo, hi = np.full(6, -2 * np.pi), np.full(6, 2 * np.pi)
    q, k, costs = select_ik_solution("ur5", T, q_true + 0.01, lo, hi)
    np.testing.assert_allclose(q, q_true, atol=1e-9)
    assert k == 0 and costs.min() == pytest.approx(0.06, abs=1e-9)
    assert np.isfinite(costs).sum() == (~np.isnan(ur_ik("ur5", T[0])).any(axis=1)).sum()
