"""Robot loading from URDF/SRDF, groups, collision pairs, clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError, RobotModelError
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.ik import ur_ik
from harvest_plan.robot.robot import Robot, read_srdf_disabled_pairs
from harvest_plan.robot.urdf_builder import ur_urdf_path


def test_generic_urdf_loads_with_all_group() -> None:
    robot = Robot.from_urdf(ur_urdf_path("ur5"))
    g = robot.groups["all"]
    assert g.dof == 6 and robot.model.nq == 6
    assert np.all(g.upper > g.lower) and np.all(g.velocity > 0)
    assert len(robot.collision_pairs()) > 0


def test_srdf_disables_exactly_its_pairs(tmp_path: Path) -> None:
    urdf = ur_urdf_path("ur5")
    full = Robot.from_urdf(urdf)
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
