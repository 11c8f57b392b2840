"""PlannerBackend: contacts come from the core's structured report, not from parsed text."""

from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.executive.backend import PlannerBackend
from harvest_plan.paths import example_robot_data_share
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.collision_matrix import adjacent_link_pairs
from harvest_plan.robot.dual_arm import ARM_JOINTS
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.scene import Scene, Sphere

_UR5 = example_robot_data_share() / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"


@pytest.fixture(scope="module")
def backend() -> PlannerBackend:
    raw = Robot.from_urdf(_UR5)
    robot = Robot(
        raw.urdf_xml,
        raw.package_dirs,
        disabled_link_pairs=adjacent_link_pairs(raw),
        groups={"arm": list(ARM_JOINTS)},
        urdf_path=_UR5,
    )
    return PlannerBackend(robot, collision="exact", planner=Planner(robot, fast=False))  # type: ignore[arg-type]


def test_contacts_name_the_link_and_the_scene_object(backend):
    robot = backend.robot
    q = np.array([0.0, -1.0, 1.0, 0.0, 0.5, 0.0])
    tip = robot.frame_pose("ee_link", q)[:3, 3]
    # A name that text parsing would misread: the pair is read from the report's fields.
    name = "fruit 'x' (link y)"
    backend.set_scene(Scene((Sphere.at(name, tip, 0.04),)))
    (pair,) = backend.contacts(q)
    links = {f.name for f in robot.model.frames}
    assert pair[0] in links and pair[1] == name
    hit = backend.planner.first_collision(q)
    assert hit.kind == "robot-scene" and (hit.link, hit.other) == pair
    backend.set_scene(Scene((Sphere.at("far", (5.0, 5.0, 5.0), 0.04),)))
    assert backend.contacts(q) == []


def test_self_contacts_name_both_links(backend):
    robot = backend.robot
    backend.set_scene(Scene(()))
    rng = np.random.default_rng(3)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for q in rng.uniform(lo, hi, size=(500, robot.model.nq)):
        if not backend.is_free(q)[0]:
            (pair,) = backend.contacts(q)
            hit = backend.planner.first_collision(q)
            assert hit.kind == "robot-robot" and pair == (hit.link, hit.other)
            assert pair[0] != pair[1]
            assert tuple(sorted(pair)) in {tuple(sorted(p)) for p in robot.active_link_pairs()}
            return
    pytest.fail("no self-collision in 500 random configurations")


def test_clearance_counts_only_the_links_the_group_moves(dual_arm) -> None:
    be = PlannerBackend(dual_arm)
    q = dual_arm.home()
    elbow = dual_arm.frame_pose("lower_forearm_link", q)[:3, 3]
    be.set_scene(Scene((Sphere.at("fruit_0", elbow + [0.0, 0.0, 0.2], 0.02),)))
    lower, upper = dual_arm.groups["lower"], dual_arm.groups["upper"]
    d_lower = float(be.clearance(lower, q[None], 1.0)[0])
    d_upper = float(be.clearance(upper, q[None], 1.0)[0])
    assert 0.0 < d_lower < 0.2  # the fruit is 20 cm from the lower elbow's frame
    assert d_upper > d_lower  # the lower arm's nearness does not count for the upper arm
    assert float(be.clearance(lower, q[None], 0.01)[0]) == pytest.approx(0.01)  # capped
    touching = Scene((Sphere.at("fruit_0", elbow, 0.02),))
    be.set_scene(touching)
    assert float(be.clearance(lower, q[None], 1.0)[0]) == 0.0
