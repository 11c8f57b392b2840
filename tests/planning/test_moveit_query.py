"""A query from MoveIt files (harvest_plan/planning/moveit_query.py): group_name, start_state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harvest_plan.exceptions import JointLimitError, RobotModelError, SceneError
from harvest_plan.planning.moveit_query import query_from_moveit
from harvest_plan.robot.robot import Robot
from tests.moveit_support import TWO_JOINT_URDF, two_joint_request

_SRDF = (
    '<robot name="two"><group name="arm"><chain base_link="l0" tip_link="l2"/></group>'
    '<group name="wrist"><joint name="j1"/></group>'
    '<disable_collisions link1="l1" link2="l2" reason="Adjacent"/></robot>'
)


def _files(tmp_path: Path, start: tuple[float, float] = (0.0, 0.0), extra: str = "") -> Robot:
    (tmp_path / "two.urdf").write_text(TWO_JOINT_URDF)
    (tmp_path / "two.srdf").write_text(_SRDF)
    (tmp_path / "scene.yaml").write_text("world: {collision_objects: []}\n")
    (tmp_path / "request.yaml").write_text(two_joint_request(start, extra=extra))
    return Robot.from_urdf(tmp_path / "two.urdf", srdf_path=tmp_path / "two.srdf")


def _query(tmp_path: Path, robot: Robot, srdf: bool = True):
    return query_from_moveit(
        robot, tmp_path / "scene.yaml", tmp_path / "request.yaml",
        srdf_path=tmp_path / "two.srdf" if srdf else None,
    )  # fmt: skip


def test_unknown_group_name_is_an_error_naming_the_known_groups(tmp_path):
    robot = _files(tmp_path, extra="group_name: nosuchgroup\n")
    with pytest.raises(RobotModelError) as exc:
        _query(tmp_path, robot)
    msg = str(exc.value)
    assert "request.yaml: group_name 'nosuchgroup' is not a group" in msg
    assert "known groups: all, arm, wrist" in msg
    plain = Robot.from_urdf(tmp_path / "two.urdf")  # the SRDF's groups are the robot's too
    assert set(plain.groups) == {"all"} and {"arm", "wrist"} <= set(robot.groups)
    with pytest.raises(RobotModelError, match=r"known groups: all \(no SRDF given"):
        _query(tmp_path, plain, srdf=False)


@pytest.mark.parametrize("srdf", [True, False])
def test_a_group_the_srdf_could_not_load_is_refused_with_its_reason(tmp_path, srdf):
    robot = _files(tmp_path, extra="group_name: body\n")
    (tmp_path / "two.srdf").write_text(
        _SRDF.replace("</robot>", '<group name="body"><joint name="ghost"/></group></robot>')
    )
    robot = Robot.from_urdf(tmp_path / "two.urdf", srdf_path=tmp_path / "two.srdf")
    assert "body" in robot.srdf_unloaded and "arm" in robot.groups
    with pytest.raises(RobotModelError, match="group_name 'body' is an SRDF group that was not "
                       "loaded: .*names no joint 'ghost'"):  # fmt: skip
        _query(tmp_path, robot, srdf=srdf)


@pytest.mark.parametrize("group", ["arm", "all"])
def test_known_group_names_are_accepted(tmp_path, group):
    robot = _files(tmp_path, extra=f"group_name: {group}\n")
    q = _query(tmp_path, robot)
    assert q.joints == ("j0", "j1") and q.request.group == group


def test_start_state_out_of_limits_names_start_state_and_the_joint(tmp_path):
    robot = _files(tmp_path, start=(5.0, 0.0))
    with pytest.raises(JointLimitError) as exc:
        _query(tmp_path, robot)
    msg = str(exc.value)
    assert "request.yaml: start_state joint j0 = 5.0000 is outside its limits" in msg
    assert "q_fixed" not in msg
    assert (exc.value.joint, exc.value.value, exc.value.upper) == ("j0", 5.0, 1.0)


def test_start_state_within_limits_is_the_start_and_q_fixed(tmp_path):
    robot = _files(tmp_path, start=(0.25, -0.5))
    q = _query(tmp_path, robot)
    np.testing.assert_array_equal(q.start, [0.25, -0.5])
    np.testing.assert_array_equal(q.q_fixed, [0.25, -0.5])


def test_joints_the_request_leaves_out_start_where_the_scene_has_them(tmp_path):
    robot = _files(tmp_path)
    # The request gives j1 only; the scene's robot_state gives both (MoveIt applies the
    # request's start_state over the scene's current state).
    (tmp_path / "request.yaml").write_text(
        "start_state: {joint_state: {name: [j1], position: [0.25]}}\n"
        "goal_constraints:\n  - joint_constraints: [{joint_name: j0, position: 0.5}]\n"
    )
    (tmp_path / "scene.yaml").write_text(
        "robot_state: {joint_state: {name: [j0, j1], position: [-0.5, 0.75]}}\n"
        "world: {collision_objects: []}\n"
    )
    q = _query(tmp_path, robot)
    assert q.joints == ("j0",) and q.start.tolist() == [-0.5]
    assert q.q_fixed[robot.group(["j1"]).q_indices].tolist() == [0.25]
    (tmp_path / "scene.yaml").write_text("world: {collision_objects: []}\n")
    with pytest.raises(
        SceneError,
        match="neither start_state.joint_state nor the scene's robot_state gives a position .*'j0'",
    ):
        _query(tmp_path, robot)


def test_names_the_robot_lacks_are_errors_naming_the_request(tmp_path):
    robot = _files(tmp_path)
    (tmp_path / "request.yaml").write_text(
        "start_state: {joint_state: {name: [j0, finger], position: [0, 0]}}\n"
        "goal_constraints:\n  - joint_constraints: [{joint_name: finger, position: 0.5}]\n"
    )
    with pytest.raises(
        RobotModelError, match=r"request\.yaml: goal_constraints name joints .*finger"
    ):
        _query(tmp_path, robot)


def test_a_pose_goal_may_be_given_in_a_link_fixed_to_the_root(tmp_path):
    _files(tmp_path)
    # a link fixed to the root, 0.5 m along x and turned 90 degrees about z
    mount = (
        '<link name="mount"/><joint name="m" type="fixed"><parent link="l0"/>'
        '<child link="mount"/><origin xyz="0.5 0 0" rpy="0 0 1.5707963267948966"/></joint>'
    )
    (tmp_path / "two.urdf").write_text(TWO_JOINT_URDF.replace("</robot>", mount + "</robot>"))
    robot = Robot.from_urdf(tmp_path / "two.urdf", srdf_path=tmp_path / "two.srdf")
    region = "constraint_region: {primitive_poses: [{position: [0.1, 0.0, 0.3]}]}"
    (tmp_path / "request.yaml").write_text(
        "start_state: {joint_state: {name: [j0, j1], position: [0, 0]}}\n"
        "goal_constraints:\n  - position_constraints:\n"
        f"      - {{link_name: l2, header: {{frame_id: mount}}, {region}}}\n"
        "    orientation_constraints:\n"
        "      - {link_name: l2, header: {frame_id: /mount}, orientation: [0, 0, 0, 1]}\n"
    )
    q = _query(tmp_path, robot)
    assert q.goal_link == "l2"
    # (0.1, 0, 0.3) in the mount frame is (0.5, 0.1, 0.3) in world; the mount's turn too
    np.testing.assert_allclose(q.goal_pose[:3, 3], [0.5, 0.1, 0.3], atol=1e-12)
    np.testing.assert_allclose(q.goal_pose[:2, :2], [[0, -1], [1, 0]], atol=1e-12)
    (tmp_path / "request.yaml").write_text(
        (tmp_path / "request.yaml").read_text().replace("frame_id: mount", "frame_id: l2")
    )
    with pytest.raises(SceneError, match="unknown frame 'l2'; give the goal in world or in a"):
        _query(tmp_path, robot)


def test_a_scene_start_outside_limits_is_clamped_but_the_requests_own_is_refused(tmp_path):
    robot = _files(tmp_path)
    scene = "robot_state: {joint_state: {name: [j0, j1], position: [5.0, 0.25]}}\n"
    (tmp_path / "scene.yaml").write_text(scene + "world: {collision_objects: []}\n")
    (tmp_path / "request.yaml").write_text(
        "goal_constraints:\n  - joint_constraints: [{joint_name: j1, position: 0.5}]\n"
    )
    q = _query(tmp_path, robot)  # j0 comes from the scene only: clamped to its upper limit
    assert q.q_fixed[robot.group(["j0"]).q_indices].tolist() == [1.0]
    assert q.start.tolist() == [0.25]
    (tmp_path / "request.yaml").write_text(two_joint_request((5.0, 0.25)))
    with pytest.raises(JointLimitError, match="start_state joint j0"):
        _query(tmp_path, robot)  # the same value given by the request is an error


def _gripper_urdf(tmp_path: Path) -> Path:
    """The two-joint arm with a finger f (0 to 0.04 m) that g mimics, written to two.urdf."""
    fingers = (
        '<link name="f1"><collision><geometry><box size="0.02 0.02 0.02"/></geometry>'
        '</collision></link><link name="f2"/>'
        '<joint name="f" type="prismatic"><parent link="l2"/><child link="f1"/>'
        '<axis xyz="1 0 0"/><limit lower="0" upper="0.04" velocity="1" effort="1"/></joint>'
        '<joint name="g" type="prismatic"><parent link="l2"/><child link="f2"/>'
        '<axis xyz="-1 0 0"/><limit lower="0" upper="0.04" velocity="1" effort="1"/>'
        '<mimic joint="f"/></joint>'
    )
    urdf = tmp_path / "two.urdf"
    urdf.write_text(TWO_JOINT_URDF.replace("</robot>", fingers + "</robot>"))
    return urdf


def test_a_gripper_opening_in_the_files_is_where_the_robot_holds_it(tmp_path):
    from harvest_plan.planning.moveit_query import moveit_driver_values

    _files(tmp_path)
    urdf = _gripper_urdf(tmp_path)
    (tmp_path / "request.yaml").write_text(
        two_joint_request().replace("name: [j0, j1]", "name: [j0, j1, f]")
        .replace("position: [0.0, 0.0]", "position: [0.0, 0.0, 0.04]")
    )  # fmt: skip
    closed = Robot.from_urdf(urdf, srdf_path=tmp_path / "two.srdf")
    with pytest.raises(RobotModelError, match=r"puts mimic driver 'f' at 0.04, but this robot"):
        _query(tmp_path, closed)  # its locked finger would not be the request's finger
    held = moveit_driver_values(urdf, tmp_path / "scene.yaml", tmp_path / "request.yaml")
    assert held == {"f": 0.04}
    robot = Robot.from_urdf(urdf, srdf_path=tmp_path / "two.srdf", mimic_driver_values=held)
    q = _query(tmp_path, robot)
    assert q.q_fixed[robot.model.idx_qs[robot.model.getJointId("f")]] == 0.04


def test_driver_values_are_read_from_the_start_states_alone_and_clamped(tmp_path, caplog):
    from harvest_plan.planning.moveit_query import moveit_driver_values

    _files(tmp_path)
    urdf = _gripper_urdf(tmp_path)
    (tmp_path / "scene.yaml").write_text(
        "robot_state: {joint_state: {name: [f], position: [0.04001]}}\n"
        "world: {collision_objects: []}\n"
    )
    # a pose goal in a robot link's frame: only a robot knows it, and it is not needed here
    (tmp_path / "request.yaml").write_text(
        "goal_constraints:\n  - position_constraints:\n"
        "      - {link_name: l2, header: {frame_id: l0},"
        " constraint_region: {primitive_poses: [{position: [0.1, 0, 0.3]}]}}\n"
        "    orientation_constraints:\n"
        "      - {link_name: l2, header: {frame_id: l0}, orientation: [0, 0, 0, 1]}\n"
    )
    with caplog.at_level("WARNING"):
        held = moveit_driver_values(urdf, tmp_path / "scene.yaml", tmp_path / "request.yaml")
    assert held == {"f": 0.04} and "outside its limits" in caplog.text
    robot = Robot.from_urdf(urdf, srdf_path=tmp_path / "two.srdf", mimic_driver_values=held)
    assert _query(tmp_path, robot).goal_link == "l2"  # the scene's 0.04001, clamped, is held
