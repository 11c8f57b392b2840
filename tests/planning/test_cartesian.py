"""Straight-line moves for any robot: the link stays on the line, clear statuses otherwise."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan.exceptions import InvalidStartError
from harvest_plan.planning.cartesian import CartesianStatus, plan_cartesian
from harvest_plan.planning.planner import Planner
from harvest_plan.scene.scene import Box, Scene


def _arm(dual_arm):
    info = dual_arm.arm("upper")
    q = dual_arm.home()
    return info, q, q[info.group.q_indices].copy()


def _offset(T: np.ndarray, d) -> np.ndarray:
    out = T.copy()
    out[:3, 3] += np.asarray(d, dtype=float)
    return out


def test_straight_move_follows_the_line(dual_arm):
    info, home, start = _arm(dual_arm)
    T0 = dual_arm.frame_pose(info.tool_frame, home)
    T1 = _offset(T0, [0.0, 0.0, -0.08])
    res = plan_cartesian(dual_arm, "upper", Scene(()), start, T1, info.tool_frame, q_fixed=home)
    assert res.success and res.fraction == 1.0
    grp = info.group
    for q in res.path:
        full = home.copy()
        full[grp.q_indices] = q
        T = dual_arm.frame_pose(info.tool_frame, full)
        # on the segment: distance from the line through T0 and T1 below 1e-6 m
        p = T[:3, 3] - T0[:3, 3]
        axis = (T1[:3, 3] - T0[:3, 3]) / 0.08
        assert np.linalg.norm(p - (p @ axis) * axis) < 1e-6
        assert np.linalg.norm(pin.log3(T[:3, :3].T @ T0[:3, :3])) < 1e-6
    full = home.copy()
    full[grp.q_indices] = res.path[-1]
    np.testing.assert_allclose(dual_arm.frame_pose(info.tool_frame, full), T1, atol=1e-8)


def test_an_obstacle_on_the_line_gives_collision(dual_arm):
    info, home, start = _arm(dual_arm)
    T0 = dual_arm.frame_pose(info.tool_frame, home)
    tip = dual_arm.frame_pose(info.tip_frame, home)
    T1 = _offset(T0, 0.15 * T0[:3, 2])  # forward along the tool axis
    block = np.eye(4)
    block[:3, 3] = tip[:3, 3] + 0.10 * T0[:3, 2]
    scene = Scene((Box("block", (0.05, 0.05, 0.05), block),))
    res = plan_cartesian(dual_arm, "upper", scene, start, T1, info.tool_frame, q_fixed=home)
    assert res.status == CartesianStatus.COLLISION and not res.success
    assert "block" in res.message
    # what comes back is the collision-free part of the line, and fraction says how much:
    # the tip reaches the block's face (5 of the 7.5 cm to it) before it touches it
    assert 0.0 < res.fraction < 1.0
    assert len(res.path) == round(res.fraction * 30) + 1  # 15 cm at 5 mm steps
    planner = Planner(dual_arm, fast=False)
    ok, _, _ = planner.validate_path("upper", res.path, q_fixed=home, step_rad=0.002, scene=scene)
    assert ok
    full = home.copy()
    full[dual_arm.group("upper").q_indices] = res.path[-1]
    reached = dual_arm.frame_pose(info.tip_frame, full)[:3, 3] - tip[:3, 3]
    assert 0.02 < float(reached @ T0[:3, 2]) < 0.10


def test_out_of_reach_is_a_status(dual_arm):
    info, home, start = _arm(dual_arm)
    T0 = dual_arm.frame_pose(info.tool_frame, home)
    res = plan_cartesian(
        dual_arm, "upper", Scene(()), start, _offset(T0, [3.0, 0, 0]), info.tool_frame,
        q_fixed=home, step_m=0.02,
    )  # fmt: skip
    assert res.status in (CartesianStatus.UNREACHABLE, CartesianStatus.JOINT_JUMP)
    assert 0.0 < res.fraction < 1.0 and res.message


def test_start_in_collision_raises(dual_arm):
    info, home, start = _arm(dual_arm)
    tip = dual_arm.frame_pose(info.tip_frame, home)
    scene = Scene((Box("on_tip", (0.1, 0.1, 0.1), _offset(np.eye(4), tip[:3, 3])),))
    with pytest.raises(InvalidStartError, match="in collision"):
        plan_cartesian(dual_arm, "upper", scene, start, tip, info.tool_frame, q_fixed=home)


def test_a_step_that_needs_too_many_poses_is_refused(dual_arm):
    from harvest_plan.exceptions import InvalidInputError
    from harvest_plan.planning.cartesian import MAX_CARTESIAN_POSES

    info, home, start = _arm(dual_arm)
    T1 = _offset(dual_arm.frame_pose(info.tool_frame, home), [0.0, 0.0, -0.08])
    with pytest.raises(
        InvalidInputError, match=f"needs 80000000 poses.*at most {MAX_CARTESIAN_POSES}"
    ):
        plan_cartesian(
            dual_arm, "upper", Scene(()), start, T1, info.tool_frame, step_m=1e-9, q_fixed=home
        )


@pytest.mark.parametrize(
    "change, match",
    [
        ({"link": 5}, "link must be a link or frame name"),
        ({"link": None}, "link must be a link or frame name"),
        ({"planner": "x"}, "planner must be a Planner"),
        ({"planner": object()}, "planner must be a Planner"),
        ({"scene": "x"}, "scene must be a Scene"),
        ({"robot": None}, "robot must be a harvest_plan Robot"),
    ],
)
def test_bad_arguments_are_named_not_raw_errors(dual_arm, change, match):
    from harvest_plan.exceptions import InvalidInputError

    info, home, start = _arm(dual_arm)
    T1 = _offset(dual_arm.frame_pose(info.tool_frame, home), [0.0, 0.0, -0.02])
    kw = {"robot": dual_arm, "scene": Scene(()), "link": info.tool_frame, **change}
    robot, scene, link = kw.pop("robot"), kw.pop("scene"), kw.pop("link")
    with pytest.raises(InvalidInputError, match=match):
        plan_cartesian(robot, "upper", scene, start, T1, link, q_fixed=home, **kw)
