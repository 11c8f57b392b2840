"""Numerical IK for any URDF, pose goals in plan(), and the UR IK frame helper."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidGoalError, UnreachablePoseError
from harvest_plan.planning.planner import plan
from harvest_plan.planning.pose_goal import pose_error
from harvest_plan.robot.ik import tool_pose_in_base, ur_ik
from harvest_plan.robot.numerical_ik import numerical_ik
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.scene import Scene, Sphere


def _share() -> Path:
    import harvest_plan.paths as paths

    return Path(paths.default_package_dirs()[0]) / "example-robot-data" / "robots"


@pytest.fixture(scope="module")
def panda() -> Robot:
    d = _share() / "panda_description"
    return Robot.from_urdf(d / "urdf" / "panda.urdf", srdf_path=d / "srdf" / "panda.srdf")


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.from_urdf(_share() / "ur_description" / "urdf" / "ur5_robot.urdf")


PANDA_ARM = [f"panda_joint{i}" for i in range(1, 8)]


def _random_pose(robot: Robot, joints, frame: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    grp = robot.group(joints)
    q = robot.neutral()
    q[grp.q_indices] = np.random.default_rng(seed).uniform(grp.lower, grp.upper)
    return q, robot.frame_pose(frame, q)


@pytest.mark.parametrize("seed", range(4))
def test_numerical_ik_reproduces_the_pose_on_panda(panda, seed):
    _, T = _random_pose(panda, PANDA_ARM, "panda_hand", seed)
    sols = numerical_ik(panda, PANDA_ARM, "panda_hand", T, seed=seed)
    grp = panda.group(PANDA_ARM)
    for s in sols:
        assert np.all(s >= grp.lower) and np.all(s <= grp.upper)
        q = panda.neutral()
        q[grp.q_indices] = s
        dp, dr = pose_error(panda.frame_pose("panda_hand", q), T)
        assert dp <= 1e-6 and dr <= 1e-6


def test_numerical_ik_says_when_out_of_reach(panda):
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 0.5]
    with pytest.raises(UnreachablePoseError, match="no solution"):
        numerical_ik(panda, PANDA_ARM, "panda_hand", T, n_restarts=2, max_iter=50)


def test_plan_with_a_pose_goal_on_panda(panda):
    q0 = panda.neutral()
    grp = panda.group(PANDA_ARM)
    start = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
    q_goal_true = np.array([0.6, 0.2, -0.3, -1.7, 0.2, 2.0, 0.3])
    q0[grp.q_indices] = q_goal_true
    T = panda.frame_pose("panda_hand", q0)
    res = plan(
        panda,
        PANDA_ARM,
        Scene(()),
        start,
        goal_pose=T,
        goal_link="panda_hand",
        collision="exact",
        seed=3,
        time_limit_s=2.0,
    )
    assert res.success
    q_end = panda.neutral()
    q_end[grp.q_indices] = res.path[-1]
    dp, dr = pose_error(panda.frame_pose("panda_hand", q_end), T)
    assert dp <= 1e-6 and dr <= 1e-6


def test_pose_goal_refuses_when_every_solution_collides(panda):
    q = panda.neutral()
    grp = panda.group(PANDA_ARM)
    q[grp.q_indices] = [0.6, 0.2, -0.3, -1.7, 0.2, 2.0, 0.3]
    T = panda.frame_pose("panda_hand", q)
    blocker = Scene((Sphere.at("ball", T[:3, 3], 0.15),))
    with pytest.raises(InvalidGoalError, match="in collision"):
        plan(
            panda,
            PANDA_ARM,
            blocker,
            np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]),
            goal_pose=T,
            goal_link="panda_hand",
            collision="exact",
        )


@pytest.mark.parametrize("arm", ["upper", "lower"])
def test_dual_arm_pose_goal_uses_the_closed_form_exactly(dual_arm, arm):
    info = dual_arm.arm(arm)
    home = dual_arm.home()
    q = home.copy()
    q[info.group.q_indices] += np.array([0.2, -0.1, 0.15, 0.1, -0.2, 0.3])
    T = dual_arm.frame_pose(info.tool_frame, q)
    from harvest_plan.planning.planner import Planner
    from harvest_plan.planning.pose_goal import goal_from_pose

    planner = Planner(dual_arm, fast=False)
    g = goal_from_pose(planner, arm, T, info.tool_frame, home[info.group.q_indices], q_fixed=home)
    full = home.copy()
    full[info.group.q_indices] = g
    dp, dr = pose_error(dual_arm.frame_pose(info.tool_frame, full), T)
    assert dp <= 1e-6 and dr <= 1e-6


def test_ur_ik_frame_helper_recovers_q_from_a_robot_pose(ur5):
    rng = np.random.default_rng(0)
    grp = ur5.groups["all"]
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, size=6)
        T_world_tool = ur5.frame_pose("tool0", q)
        sols = ur_ik("ur5", tool_pose_in_base(ur5, T_world_tool, base_frame="base"))
        diff = np.angle(np.exp(1j * (sols - q)))  # mod 2π
        best = np.nanmin(np.max(np.abs(diff), axis=1))
        assert best < 1e-6
    # the trap the helper removes: the world pose passed straight in gives other joints
    wrong = ur_ik("ur5", T_world_tool)
    assert np.nanmin(np.max(np.abs(np.angle(np.exp(1j * (wrong - q)))), axis=1)) > 1e-3
    assert grp.dof == 6


@pytest.mark.parametrize("name", ["ur5_robot.urdf", "ur3_robot.urdf"])
def test_numerical_ik_on_single_ur_arms(name):
    robot = Robot.from_urdf(_share() / "ur_description" / "urdf" / name)
    joints = list(robot.groups["all"].joint_names)
    _, T = _random_pose(robot, joints, "tool0", 7)
    for s in numerical_ik(robot, joints, "tool0", T, n_restarts=5):
        q = robot.neutral()
        q[robot.group(joints).q_indices] = s
        dp, dr = pose_error(robot.frame_pose("tool0", q), T)
        assert dp <= 1e-6 and dr <= 1e-6
