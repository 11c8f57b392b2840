from __future__ import annotations

import math

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.harvest.motion import (
    HarvestMotionParams,
    line_ik,
    plan_harvest_motion,
    tool0_from_tip,
    twist_duration_s,
    twist_waypoints,
    with_twist_start,
)
from harvest_plan.planning.timing import JointLimits
from harvest_plan.robot.ik import ur_fk

# Fruit centres (world, m) the upper (UR5) arm reaches from below without obstacles.
UPPER_FRUIT = [(0.0, 0.7, 1.5), (0.2, 0.72, 1.45), (-0.2, 0.68, 1.55)]


def _accept(path: np.ndarray, target_allowed: bool) -> tuple[bool, str]:
    return True, ""


def _world_fk(arm, q: np.ndarray) -> np.ndarray:
    return arm.T_world_base @ ur_fk(arm.ur_model, q)


@pytest.mark.parametrize("centre", UPPER_FRUIT)
def test_motion_reaches_fruit_from_below(dual_arm, centre) -> None:
    arm = dual_arm.arm("upper")
    radius = 0.045
    motion, why = plan_harvest_motion(arm, centre, radius, np.zeros(6), _accept)
    assert motion is not None, why
    q = dual_arm.neutral()
    q[arm.group.q_indices] = motion.q_grasp
    tip = dual_arm.frame_pose(arm.tip_frame, q)
    np.testing.assert_allclose(tip[:3, 3], centre, atol=1e-6)  # tip at the fruit centre
    assert tip[2, 2] > 1 - 1e-9  # tool z straight up
    q[arm.group.q_indices] = motion.q_pregrasp
    pre = dual_arm.frame_pose(arm.tip_frame, q)
    p = HarvestMotionParams()
    np.testing.assert_allclose(
        pre[:3, 3], np.asarray(centre) - [0, 0, radius + p.approach_m], atol=1e-6
    )
    # The insertion starts at the pre-grasp, ends at the grasp; the retreat comes back.
    np.testing.assert_allclose(motion.insertion.start, motion.q_pregrasp, atol=1e-9)
    np.testing.assert_allclose(motion.insertion.end, motion.q_grasp, atol=1e-9)
    np.testing.assert_allclose(motion.retreat.end, motion.q_retreat, atol=1e-9)


def test_insertion_is_a_vertical_straight_line(dual_arm) -> None:
    arm = dual_arm.arm("upper")
    motion, why = plan_harvest_motion(arm, UPPER_FRUIT[0], 0.045, np.zeros(6), _accept)
    assert motion is not None, why
    _, qs = motion.insertion.dense_samples(0.005)
    T = np.array([_world_fk(arm, q) for q in qs])
    xy = T[:, :2, 3]
    assert np.max(np.linalg.norm(xy - xy[0], axis=1)) < 1e-3  # within a millimetre of the line
    assert np.all(np.diff(T[:, 2, 3]) > -1e-6)  # rising
    assert np.all(T[:, 2, 2] > 1 - 1e-6)  # pointing up throughout


def test_twist_is_four_turns_within_limits_at_velocity_limit(dual_arm) -> None:
    arm = dual_arm.arm("lower")
    motion, why = plan_harvest_motion(arm, (0.0, 0.75, 0.8), 0.04, np.zeros(6), _accept)
    assert motion is not None, why
    tw = motion.twist
    assert motion.twist_rad == pytest.approx(8 * math.pi, abs=0.01)
    t, q = tw.dense_samples(0.05)
    assert np.all(q[:, 5] >= arm.group.lower[5]) and np.all(q[:, 5] <= arm.group.upper[5])
    np.testing.assert_allclose(q[:, :5], np.repeat(q[:1, :5], len(q), axis=0))  # wrist only
    assert np.max(np.abs(tw.velocities(t)[:, 5])) == pytest.approx(arm.group.velocity[5], rel=0.02)
    assert tw.duration_s >= 8 * math.pi / arm.group.velocity[5]
    slow, _ = plan_harvest_motion(
        arm,
        (0.0, 0.75, 0.8),
        0.04,
        np.zeros(6),
        _accept,
        HarvestMotionParams(twist_velocity_rad_s=1.0),
    )
    assert slow is not None and slow.twist.duration_s > 8 * math.pi / 1.0
    # The duration needs no grasp: every twist starts at a wrist_3 limit.
    assert twist_duration_s(arm, JointLimits.from_group(arm.group)) == pytest.approx(
        tw.duration_s, rel=1e-9
    )


def test_excluded_branches_are_not_used(dual_arm) -> None:
    arm = dual_arm.arm("upper")
    first, why = plan_harvest_motion(arm, UPPER_FRUIT[0], 0.045, np.zeros(6), _accept)
    assert first is not None, why
    second, why = plan_harvest_motion(
        arm, UPPER_FRUIT[0], 0.045, np.zeros(6), _accept, exclude_branches=[first.ik_branch]
    )
    assert second is not None, why
    assert second.ik_branch != first.ik_branch
    none, why = plan_harvest_motion(
        arm, UPPER_FRUIT[0], 0.045, np.zeros(6), _accept, exclude_branches=range(8)
    )
    assert none is None and "excluded" in why


def test_twist_waypoints_sweep_between_limits(dual_arm) -> None:
    arm = dual_arm.arm("upper")
    q = with_twist_start(np.zeros(6), arm)
    pts, total = twist_waypoints(q, arm, 4.0)
    assert total == pytest.approx(8 * math.pi, abs=0.01)
    assert np.sum(np.abs(np.diff(pts[:, 5]))) == pytest.approx(total)
    assert pts[-1, 5] == pytest.approx(q[5])  # back where it started
    odd, total3 = twist_waypoints(q, arm, 3.0)
    assert total3 == pytest.approx(6 * math.pi, abs=0.01)
    assert np.all(odd[:, 5] <= arm.group.upper[5]) and np.all(odd[:, 5] >= arm.group.lower[5])


def test_line_ik_follows_a_straight_line(dual_arm) -> None:
    arm = dual_arm.arm("upper")
    T_tip = np.eye(4)
    T_tip[:3, 3] = (0.1, 0.7, 1.4)
    q0 = None
    from harvest_plan.robot.ik import ur_ik

    sols = ur_ik(arm.ur_model, np.linalg.solve(arm.T_world_base, tool0_from_tip(arm, T_tip)))
    q0 = sols[~np.isnan(sols).any(axis=1)][0]
    T1 = _world_fk(arm, q0)
    T1[:3, 3] += (0.05, 0.0, 0.1)
    line = line_ik(arm, q0, T1, step_m=0.005)
    assert line.ok, line.reason
    P = np.array([_world_fk(arm, q)[:3, 3] for q in line.q])
    d = P[-1] - P[0]
    s = (P - P[0]) @ d / (d @ d)
    assert np.max(np.linalg.norm(P[0] + s[:, None] * d - P, axis=1)) < 1e-9
    np.testing.assert_allclose(P[-1], T1[:3, 3], atol=1e-9)
    assert np.max(np.abs(np.diff(line.q, axis=0))) < 0.1


def test_unreachable_and_rejected_candidates_give_reasons(dual_arm) -> None:
    arm = dual_arm.arm("lower")
    motion, why = plan_harvest_motion(arm, (0.0, 3.0, 0.8), 0.04, np.zeros(6), _accept)
    assert motion is None and why
    calls: list[bool] = []

    def reject_pregrasp(path: np.ndarray, target_allowed: bool) -> tuple[bool, str]:
        calls.append(target_allowed)
        return target_allowed, "blocked"

    motion, why = plan_harvest_motion(arm, (0.0, 0.75, 0.8), 0.04, np.zeros(6), reject_pregrasp)
    assert motion is None
    assert "pre-grasp in collision" in why
    assert calls and not any(calls)  # only pre-grasp checks ran, with the target an obstacle


def test_twist_acceleration_parameter(dual_arm) -> None:
    arm = dual_arm.arm("upper")
    base, _ = plan_harvest_motion(arm, UPPER_FRUIT[0], 0.045, np.zeros(6), _accept)
    fast, _ = plan_harvest_motion(
        arm,
        UPPER_FRUIT[0],
        0.045,
        np.zeros(6),
        _accept,
        HarvestMotionParams(twist_acceleration_rad_s2=20.0),
    )
    assert base is not None and fast is not None
    assert fast.twist.duration_s < base.twist.duration_s
    t = np.linspace(0, fast.twist.duration_s, 500)
    assert np.max(np.abs(fast.twist.accelerations(t)[:, 5])) <= 20.0 * 1.001
    with pytest.raises(InvalidInputError, match="twist_acceleration_rad_s2"):
        HarvestMotionParams(twist_acceleration_rad_s2=-1.0)
