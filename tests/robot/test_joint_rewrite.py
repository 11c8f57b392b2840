"""Continuous joints modelled as revolute on [-2π, 2π]; velocity 0 or none gets a default."""

from __future__ import annotations

import logging
import math

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan.exceptions import RobotModelError
from harvest_plan.paths import example_robot_data_share
from harvest_plan.planning.planner import Planner, plan
from harvest_plan.robot.joint_rewrite import DEFAULT_VELOCITY
from harvest_plan.robot.robot import Robot

_BOX = '<box size="0.05 0.05 0.05"/>'


def _link(name: str) -> str:
    shape = f'<origin xyz="0 0 0.05"/><geometry>{_BOX}</geometry>'
    return f'<link name="{name}"><collision>{shape}</collision></link>'


def _two_joints(jtype0: str, limit0: str) -> str:
    """j0 (``jtype0`` about z) then a revolute j1 about y, on a 3-link chain."""
    return (
        '<robot name="r">' + _link("a") + _link("b") + _link("c") +
        f'<joint name="j0" type="{jtype0}"><parent link="a"/><child link="b"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>{limit0}</joint>'
        '<joint name="j1" type="revolute"><parent link="b"/><child link="c"/>'
        '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
        '<limit lower="-1" upper="1" velocity="2" effort="3"/></joint></robot>'
    )  # fmt: skip


def test_a_continuous_joint_is_one_revolute_value_on_two_turns(
    caplog: pytest.LogCaptureFixture,
) -> None:
    with caplog.at_level(logging.INFO, logger="harvest_plan.robot"):
        robot = Robot(_two_joints("continuous", ""))
    assert robot.model.nq == 2 and robot.continuous_joints == ("j0",)
    g = robot.groups["all"]
    np.testing.assert_allclose(g.lower, [-2 * math.pi, -1.0])
    np.testing.assert_allclose(g.upper, [2 * math.pi, 1.0])
    np.testing.assert_allclose(g.velocity, [DEFAULT_VELOCITY, 2.0])
    assert robot.model.effortLimit[0] == np.inf  # none given (as Pinocchio's continuous)
    assert [r.message for r in caplog.records].count(
        "continuous joint(s) ['j0'] modelled as revolute on [-2pi, 2pi] rad (no wrap-around)"
    ) == 1
    # The text the core builds from is the rewritten one, and the core sees the same joints.
    assert "continuous" not in robot.urdf_xml
    assert pin.buildModelFromXML(robot.urdf_xml).nq == 2
    core = Planner(robot, fast=False).world.joints
    assert [(n, iq) for n, iq, *_ in core] == [("j0", 0), ("j1", 1)]
    np.testing.assert_allclose(core[0][2:], [-2 * math.pi, 2 * math.pi, DEFAULT_VELOCITY])


def test_a_continuous_joint_keeps_its_velocity_and_plans_past_pi() -> None:
    robot = Robot(_two_joints("continuous", '<limit velocity="3" effort="4"/>'))
    g = robot.groups["all"]
    assert g.velocity[0] == 3.0 and robot.model.effortLimit[0] == 4.0
    res = plan(robot, "all", None, np.array([-3.0, 0.0]), np.array([3.0, 0.0]), seed=0)
    assert res.success and res.validated, res.message
    assert np.all(np.abs(res.path[:, 0]) <= 2 * math.pi)


def test_example_robot_data_continuous_robots_load() -> None:
    robots = example_robot_data_share() / "example-robot-data/robots"
    kinova = Robot.from_urdf(robots / "kinova_description/robots/kinova.urdf")
    assert kinova.continuous_joints and kinova.model.nq == kinova.groups["all"].dof
    pend = Robot.from_urdf(
        robots / "double_pendulum_description/urdf/double_pendulum_continuous.urdf"
    )
    assert pend.model.nq == 2 and pend.continuous_joints


@pytest.mark.parametrize(
    ("jtype", "kind"), [("floating", "floating (a free 6-DoF body)"), ("planar", "planar (x, y")]
)
def test_floating_and_planar_joints_are_refused_naming_the_kind(jtype: str, kind: str) -> None:
    with pytest.raises(RobotModelError) as e:
        Robot(_two_joints(jtype, ""))
    assert f"joint 'j0' is {kind}" in str(e.value)
    assert "continuous" not in str(e.value)


def test_velocity_zero_is_read_as_none_given_with_a_warning(
    caplog: pytest.LogCaptureFixture,
) -> None:
    limit = '<limit lower="-1" upper="1" velocity="0" effort="1"/>'
    with caplog.at_level(logging.WARNING, logger="harvest_plan.robot"):
        robot = Robot(_two_joints("revolute", limit))
    np.testing.assert_allclose(robot.groups["all"].velocity, [DEFAULT_VELOCITY, 2.0])
    assert Planner(robot, fast=False).world.joints[0][4] == DEFAULT_VELOCITY
    (warning,) = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert "['j0'] have no velocity limit" in warning.message
    with pytest.raises(RobotModelError, match=r"joint 'j0' <limit> velocity"):
        Robot(_two_joints("revolute", limit.replace('velocity="0"', 'velocity="-1"')))


def test_a_urdf_with_only_limited_joints_is_not_rewritten() -> None:
    text = _two_joints("revolute", '<limit lower="-1" upper="1" velocity="1" effort="1"/>')
    assert Robot(text).urdf_xml == text
