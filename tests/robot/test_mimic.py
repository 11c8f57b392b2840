"""Mimic joints: followers locked at their relation's value, drivers never planned."""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan.exceptions import RobotModelError
from harvest_plan.robot.mimic import lock_mimic_joints
from harvest_plan.robot.robot import Robot

LIMIT = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'


def _link(name: str) -> str:
    shape = '<origin xyz="0 0 0.05"/><geometry><box size="0.05 0.05 0.05"/></geometry>'
    return f'<link name="{name}"><collision>{shape}</collision></link>'


def _gripper(jtype: str, mimic: str) -> str:
    """j0 drives j1 (a mimic) on a 3-link chain; j1's child carries the tip frame."""
    return (
        '<robot name="g">' + "".join(_link(n) for n in ("base", "a", "b")) +
        '<joint name="j0" type="revolute"><parent link="base"/><child link="a"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>{LIMIT}</joint>'
        f'<joint name="j1" type="{jtype}"><parent link="a"/><child link="b"/>'
        f'<origin xyz="0.1 0 0" rpy="0 0 0.2"/><axis xyz="0 1 0"/>{LIMIT}{mimic}</joint>'
        "</robot>"
    )  # fmt: skip


def _pose_of_b(urdf: str, q1: float) -> pin.SE3:
    """FK of link b with j1 free at q1 (the model without the mimic), j0 at 0."""
    model = pin.buildModelFromXML(urdf.replace("<mimic", "<ignored"))
    data = model.createData()
    q = pin.neutral(model)
    q[1] = q1
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId("b")]


@pytest.mark.parametrize("jtype", ["revolute", "prismatic"])
def test_a_follower_is_fixed_where_its_relation_puts_it(jtype: str) -> None:
    urdf = _gripper(jtype, '<mimic joint="j0" multiplier="2" offset="0.3"/>')
    robot = Robot(urdf)
    assert robot.mimic_followers == {"j1": "j0"}
    assert not robot.model.existJointName("j1")
    expected = _pose_of_b(urdf, 2 * 0.0 + 0.3)  # driver j0 at its neutral value, 0
    got = robot.frame_pose("b", pin.neutral(robot.model))
    np.testing.assert_allclose(got, expected.homogeneous, atol=1e-12)


def test_the_driver_is_held_out_of_planning(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="harvest_plan.robot"):
        robot = Robot(_gripper("revolute", '<mimic joint="j0"/>'))
    assert "j0" not in robot.groups["all"].joint_names
    (warning,) = [r.message for r in caplog.records if r.levelno == logging.WARNING]
    assert "joint 'j0' is left out of group 'all'" in warning and "['j1']" in warning
    with pytest.raises(RobotModelError, match=r"'j0' drives mimic joint\(s\) \['j1'\]"):
        robot._make_group("arm", ["j0"])


def test_a_mimic_of_no_joint_is_refused() -> None:
    with pytest.raises(RobotModelError, match="names no joint"):
        lock_mimic_joints(_gripper("revolute", '<mimic joint="nope"/>'))


def test_a_urdf_without_mimic_is_returned_unchanged() -> None:
    text = _gripper("revolute", "")
    assert lock_mimic_joints(text) == (text, {})


def _arm_with_gripper() -> Robot:
    """Arm joint ``arm`` (planned), then driver j0 and its mimic j1: nq = 2, group all = [arm]."""
    urdf = _gripper("revolute", '<mimic joint="j0" multiplier="1" offset="0"/>')
    urdf = urdf.replace('<robot name="g">', '<robot name="g">' + _link("root"), 1).replace(
        "</robot>",
        '<joint name="arm" type="revolute"><parent link="root"/><child link="base"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="1 0 0"/>{LIMIT}</joint></robot>',
    )
    return Robot(urdf, [])


def test_a_full_configuration_holds_the_driver_where_the_model_does(
    caplog: pytest.LogCaptureFixture,
) -> None:
    from harvest_plan.exceptions import InvalidInputError
    from harvest_plan.planning.planner import Planner

    robot = _arm_with_gripper()
    assert robot.model.nq == 2 and robot.groups["all"].joint_names == ("arm",)
    with pytest.raises(InvalidInputError, match=r"nq = 2 values, one per joint \(arm, j0\)"):
        robot.check_full([0.3])
    caplog.clear()  # the load's own warning about the driver
    with caplog.at_level(logging.WARNING, logger="harvest_plan.robot.robot"):
        np.testing.assert_array_equal(robot.check_full([0.3, 0.0]), [0.3, 0.0])
        assert not caplog.records
        for _ in range(2):
            np.testing.assert_array_equal(robot.check_full([0.3, 0.5]), [0.3, 0.0])
    assert [r.getMessage() for r in caplog.records] == [
        "q_fixed gives joint j0 = 0.5, but the model holds it at 0 (it drives mimic joints "
        "locked there); planning uses 0"
    ]
    res = Planner(robot, fast=False).plan(
        "all", [0.0], [0.5], q_fixed=[0.0, 0.5], collision="exact", seed=0
    )
    assert res.success and res.validated, res.message


def test_a_driver_may_be_held_at_a_given_value(caplog: pytest.LogCaptureFixture) -> None:
    # a gripper held open, as a MoveIt start state gives it: the follower sits where the
    # driver's given value puts it, and every completed configuration holds the driver there
    urdf = _gripper("revolute", '<mimic joint="j0" multiplier="2" offset="0.3"/>')
    with caplog.at_level(logging.WARNING, logger="harvest_plan.robot"):
        robot = Robot(urdf, mimic_driver_values={"j0": 0.4})
    assert "held at 0.4 (mimic_driver_values)" in caplog.text
    q = robot.rest_configuration()
    assert q[robot.model.idx_qs[robot.model.getJointId("j0")]] == 0.4
    model = pin.buildModelFromXML(urdf.replace("<mimic", "<ignored"))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array([0.4, 2 * 0.4 + 0.3]))
    np.testing.assert_allclose(
        robot.frame_pose("b", q), data.oMf[model.getFrameId("b")].homogeneous, atol=1e-12
    )
    with pytest.raises(RobotModelError, match="outside its limits"):
        Robot(urdf, mimic_driver_values={"j0": 5.0})
    with pytest.raises(RobotModelError, match="'zz', which drives no mimic joint"):
        Robot(urdf, mimic_driver_values={"zz": 0.1})
