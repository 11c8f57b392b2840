"""Robot loading from URDF/SRDF, groups, collision pairs, clear errors."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError, RobotModelError
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.ik import ur_ik
from harvest_plan.robot.robot import Robot
from harvest_plan.robot.srdf import read_srdf_disabled_pairs
from harvest_plan.robot.urdf_builder import ur_urdf_path


def test_generic_urdf_loads_with_all_group() -> None:
    robot = Robot.from_urdf(ur_urdf_path("ur5"))
    g = robot.groups["all"]
    assert g.dof == 6 and robot.model.nq == 6
    assert np.all(g.upper > g.lower) and np.all(g.velocity > 0)
    assert len(robot.collision_pairs()) > 0


def test_srdf_disables_exactly_its_pairs(tmp_path: Path) -> None:
    urdf = ur_urdf_path("ur5")
    full = Robot.from_urdf(urdf, disable_adjacent=False)  # every pair on different joints
    pair = full.active_link_pairs()[0]
    srdf = tmp_path / "r.srdf"
    srdf.write_text(
        f'<robot name="ur5"><disable_collisions link1="{pair[0]}" link2="{pair[1]}" '
        'reason="Never"/></robot>'
    )
    reduced = Robot.from_urdf(urdf, srdf_path=srdf)
    assert pair not in reduced.active_link_pairs()
    assert set(reduced.active_link_pairs()) == set(full.active_link_pairs()) - {pair}


def test_malformed_inputs_raise_robot_model_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(RobotModelError, match="not valid XML"):
        Robot.from_urdf(bad)
    with pytest.raises(RobotModelError, match="cannot read URDF"):
        Robot.from_urdf(tmp_path / "missing.urdf")
    bad_srdf = tmp_path / "bad.srdf"
    bad_srdf.write_text("<robot><disable_collisions link1='a'/></robot>")
    with pytest.raises(RobotModelError, match="link1 and link2"):
        read_srdf_disabled_pairs(bad_srdf)
    with pytest.raises(RobotModelError, match="no joint"):
        Robot.from_urdf(ur_urdf_path("ur3"), groups={"arm": ["nope_joint"]})


def test_group_check_names_the_problem(dual_arm: DualArmRobot) -> None:
    g = dual_arm.groups["upper"]
    with pytest.raises(InvalidInputError, match="6 values"):
        g.check(np.zeros(5))
    with pytest.raises(InvalidInputError, match="NaN"):
        g.check([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(InvalidInputError, match="upper_elbow_joint"):
        g.check([0, 0, 4.0, 0, 0, 0])
    with pytest.raises(RobotModelError, match="groups are"):
        dual_arm.group("middle")


def test_collision_check_detects_arm_arm_contact(dual_arm: DualArmRobot) -> None:
    # Put the upper arm's flange exactly where the lower arm's wrist is (lower arm at home).
    q = dual_arm.home()
    assert not dual_arm.in_collision(q)
    up = dual_arm.arm("upper")
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # tool pointing down onto the target
    sols = np.empty((0, 6))
    for frame in ("lower_ee_tip", "lower_wrist_3_link", "lower_wrist_1_link", "lower_forearm_link"):
        T_target = dual_arm.frame_pose(frame, q) @ flip
        cand = ur_ik("ur5", np.linalg.inv(up.T_world_base) @ T_target)
        sols = cand[~np.isnan(cand).any(axis=1)]
        if len(sols):
            break
    assert len(sols) > 0
    q[up.group.q_indices] = sols[0]
    pairs = dual_arm.colliding_link_pairs(q)
    assert dual_arm.in_collision(q)
    assert any({a.split("_")[0], b.split("_")[0]} == {"upper", "lower"} for a, b in pairs), pairs


def test_visual_model_is_built_on_first_use_and_names_a_missing_mesh() -> None:
    # Planning needs only the collision geometry; the visual meshes are loaded when a
    # preview asks for them, and a missing one is named then.
    xml = (
        '<robot name="r"><link name="base"><collision><geometry><box size="0.1 0.1 0.1"/>'
        '</geometry></collision><visual><geometry><mesh filename="/nonexistent/arm.dae"/>'
        '</geometry></visual></link><joint name="j" type="revolute"><parent link="base"/>'
        '<child link="tip"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" '
        'velocity="1"/></joint><link name="tip"><collision><geometry><sphere radius="0.05"/>'
        "</geometry></collision></link></robot>"
    )
    robot = Robot(xml)
    assert robot.model.nq == 1 and "visual_model" not in vars(robot)
    with pytest.raises(RobotModelError, match=r"(?s)visual model.*nonexistent/arm\.dae"):
        _ = robot.visual_model
    ur5 = Robot.from_urdf(ur_urdf_path("ur5"))
    assert len(ur5.visual_model.geometryObjects) > 0
    assert ur5.visual_model is ur5.visual_model  # built once


def test_a_mesh_path_relative_to_the_urdf_resolves_from_any_working_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import trimesh

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=(0.1, 0.1, 0.2)).export(tmp_path / "meshes" / "body.stl")
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(
        '<robot name="r"><link name="base"/><link name="arm"><collision><geometry>'
        '<mesh filename="meshes/body.stl"/></geometry></collision></link>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        "</robot>"
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    robot = Robot.from_urdf(urdf)
    (geom,) = robot.collision_model.geometryObjects
    assert Path(geom.meshPath) == tmp_path / "meshes" / "body.stl"
    assert robot.package_dirs[-1] == str(tmp_path)
    # the caller's folders come first; a missing mesh is still named
    (tmp_path / "meshes" / "body.stl").unlink()
    with pytest.raises(RobotModelError, match="meshes/body.stl"):
        Robot.from_urdf(urdf)


def _ur10() -> Path:
    return ur_urdf_path("ur5").with_name("ur10_robot.urdf")


def test_without_srdf_adjacent_links_are_not_checked(caplog: pytest.LogCaptureFixture) -> None:
    """UR10 without an SRDF: shoulder and upper-arm meshes touch at the joint in every state,
    so with adjacent pairs checked no configuration was collision-free."""
    from harvest_plan.robot.collision_matrix import adjacent_link_pairs

    with caplog.at_level(logging.INFO, logger="harvest_plan.robot"):
        robot = Robot.from_urdf(_ur10())
    assert robot.adjacent_disabled
    assert ("shoulder_link", "upper_arm_link") in robot.disabled_link_pairs
    assert robot.disabled_link_pairs == adjacent_link_pairs(robot)
    assert any("adjacent link pairs" in r.message for r in caplog.records)
    g = robot.groups["all"]
    rng = np.random.default_rng(0)
    free = [
        not robot.in_collision(robot.full_configuration(g, rng.uniform(g.lower, g.upper)))
        for _ in range(20)
    ]
    assert sum(free) >= 10, free
    # the same rule for URDF text; explicit pairs (even none) are taken as the whole list
    assert Robot(robot.urdf_xml).disabled_link_pairs == robot.disabled_link_pairs
    assert Robot(robot.urdf_xml, disabled_link_pairs=()).disabled_link_pairs == frozenset()
    checked_all = Robot.from_urdf(_ur10(), disable_adjacent=False)
    assert ("shoulder_link", "upper_arm_link") in checked_all.active_link_pairs()


def test_with_srdf_only_its_pairs_are_disabled_unless_asked(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    srdf = tmp_path / "r.srdf"
    srdf.write_text(
        '<robot name="ur10"><disable_collisions link1="base_link" link2="wrist_3_link" '
        'reason="Never"/></robot>'
    )
    robot = Robot.from_urdf(_ur10(), srdf_path=srdf)
    assert robot.disabled_link_pairs == {("base_link", "wrist_3_link")}
    assert not robot.adjacent_disabled
    both = Robot.from_urdf(_ur10(), srdf_path=srdf, disable_adjacent=True)
    assert (
        both.disabled_link_pairs
        == robot.disabled_link_pairs | Robot.from_urdf(_ur10()).disabled_link_pairs
    )
    # an SRDF without any <disable_collisions> (kinova's) checks every pair: said, not silent
    srdf.write_text(
        '<robot name="ur10"><group name="arm"><joint name="elbow_joint"/></group></robot>'
    )
    with caplog.at_level(logging.WARNING, logger="harvest_plan.robot"):
        empty = Robot.from_urdf(_ur10(), srdf_path=srdf)
    assert empty.disabled_link_pairs == frozenset()
    assert any("has no <disable_collisions>" in r.message for r in caplog.records)


def test_a_urdf_passed_as_the_srdf_is_refused(tmp_path: Path) -> None:
    with pytest.raises(RobotModelError, match=r"SRDF .*ur10_robot\.urdf is a URDF"):
        Robot.from_urdf(_ur10(), srdf_path=_ur10())
    other = tmp_path / "x.srdf"
    other.write_text("<sdf/>")
    with pytest.raises(RobotModelError, match="root element must be <robot>"):
        read_srdf_disabled_pairs(other)


@pytest.mark.parametrize(
    ("groups", "match"),
    [
        ({"arm": []}, r"group 'arm' is empty"),
        ({"arm": ["shoulder_pan_joint", "elbow_joint", "shoulder_pan_joint"]},
         r"group 'arm' names joint\(s\) \['shoulder_pan_joint'\] more than once"),
    ],
)  # fmt: skip
def test_empty_groups_and_repeated_joints_are_refused(groups: dict, match: str) -> None:
    with pytest.raises(RobotModelError, match=match):
        Robot.from_urdf(ur_urdf_path("ur5"), groups=groups)
    robot = Robot.from_urdf(ur_urdf_path("ur5"))
    with pytest.raises(RobotModelError, match=match.replace("arm", "custom")):
        robot.group(next(iter(groups.values())))


@pytest.mark.parametrize("bad", [None, 5, {"arm": 1}, b"arm", [1, 2]])
def test_joints_that_are_not_names_are_refused(bad) -> None:
    robot = Robot.from_urdf(ur_urdf_path("ur5"))
    with pytest.raises(InvalidInputError, match="joint names|group name"):
        robot.group(bad)


def test_a_robot_without_moving_joints_has_an_empty_all_group() -> None:
    box = '<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>'
    xml = (
        f'<robot name="r"><link name="a">{box}</link><link name="b">{box}</link>'
        '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>'
    )
    assert Robot(xml).groups["all"].dof == 0


def test_a_mirrored_mesh_collides_where_its_mirror_image_is(tmp_path: Path) -> None:
    """talos_reduced scales meshes by -1; Coal's BVH and the core must use the mirrored mesh."""
    import coal
    import trimesh

    from harvest_plan.planning.planner import Planner
    from harvest_plan.scene.scene import Box, Scene

    mesh = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    mesh.apply_translation((0.15, 0.0, 0.0))  # occupies x in [0.1, 0.2]
    mesh.export(tmp_path / "off.stl")
    xml = (
        '<robot name="r"><link name="base"/><link name="arm"><collision><geometry>'
        f'<mesh filename="{tmp_path / "off.stl"}" scale="-1 1 1"/></geometry></collision></link>'
        '<joint name="j" type="prismatic"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    robot = Robot(xml)
    (go,) = robot.collision_model.geometryObjects
    for planner in (Planner(robot, fast=False), Planner(robot)):
        for x, hit in ((-0.2, True), (0.2, False)):  # a box across the mirrored face x = -0.2
            T = np.eye(4)
            T[0, 3] = x
            res = coal.CollisionResult()
            coal.collide(
                go.geometry, coal.Transform3s(), coal.Box(0.06, 0.06, 0.06),
                coal.Transform3s(np.eye(3), T[:3, 3]), coal.CollisionRequest(), res,
            )  # fmt: skip
            assert res.isCollision() == hit
            scene = Scene((Box("b", (0.06, 0.06, 0.06), T),))
            assert np.asarray(planner.is_free(np.zeros((1, 1)), scene=scene))[0] == (not hit)
