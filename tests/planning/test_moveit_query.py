"""A query from MoveIt files (harvest_plan/planning/moveit_query.py): group_name, start_state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harvest_plan.exceptions import JointLimitError, RobotModelError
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
