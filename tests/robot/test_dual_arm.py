"""The dual-arm robot of urdf/: layout, frames, IK consistency with the URDF, SRDF."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from harvest_plan.exceptions import RobotModelError
from harvest_plan.paths import urdf_dir
from harvest_plan.robot.collision_matrix import adjacent_link_pairs
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.ik import ur_fk, ur_ik
from harvest_plan.robot.robot import Robot
from harvest_plan.robot.urdf_builder import ArmMount, DualArmLayout, build_dual_arm_urdf


def test_committed_urdf_is_what_the_generator_writes() -> None:
    assert (urdf_dir() / "dual_arm.urdf").read_text() == build_dual_arm_urdf()


def test_joint_velocity_limits_are_the_ur_datasheets(dual_arm: DualArmRobot) -> None:
    # UR5 (CB3): 180 deg/s on every joint; UR3 (CB3): 180 deg/s base/shoulder/elbow and
    # 360 deg/s on the wrists (example-robot-data's UR3 file carries the UR10's 2.16 rad/s).
    np.testing.assert_allclose(dual_arm.groups["upper"].velocity, np.full(6, np.pi))
    np.testing.assert_allclose(
        dual_arm.groups["lower"].velocity, np.array([1, 1, 1, 2, 2, 2]) * np.pi
    )


def test_example_robot_data_limits_are_kept_on_request() -> None:
    def velocity(urdf: str, joint: str) -> float:
        node = ET.fromstring(urdf).find(f"joint[@name='{joint}']/limit")
        assert node is not None
        return float(node.get("velocity", "nan"))

    raw = build_dual_arm_urdf(DualArmLayout(datasheet_joint_limits=False))
    assert velocity(raw, "lower_shoulder_pan_joint") == pytest.approx(2.16)  # the UR10's
    assert velocity(build_dual_arm_urdf(), "lower_shoulder_pan_joint") == pytest.approx(np.pi)


def test_a_model_without_datasheet_limits_is_refused() -> None:
    # A UR10 mount with datasheet limits asked for: no silent fallback to the file's values.
    layout = DualArmLayout(
        arms=(ArmMount("upper", "ur10", (0.0, 0.05, 1.1)), ArmMount("lower", "ur3", (0, 0.6, 0.35)))
    )
    with pytest.raises(RobotModelError, match="no datasheet joint limits for 'ur10'"):
        build_dual_arm_urdf(layout)
    raw = build_dual_arm_urdf(replace(layout, datasheet_joint_limits=False))
    assert ET.fromstring(raw).find("joint[@name='upper_shoulder_pan_joint']") is not None


def test_groups_and_frames(dual_arm: DualArmRobot) -> None:
    assert dual_arm.model.nq == 12
    both = dual_arm.groups["both"]
    assert sorted(both.q_indices.tolist()) == list(range(12))
    for name in (
        "cam_below_1_optical",
        "cam_below_2_optical",
        "cam_diagonal_optical",
        "cam_side_optical",
    ):
        assert dual_arm.model.existFrame(name)
    up, low = dual_arm.arm("upper"), dual_arm.arm("lower")
    assert (up.ur_model, low.ur_model) == ("ur5", "ur3")
    assert up.T_world_base[2, 3] > low.T_world_base[2, 3]  # UR5 above the UR3
    # Both arms on the trellis (+y) side of the body's front face.
    assert up.T_world_base[1, 3] > -0.2 and low.T_world_base[1, 3] > 0.2
    assert up.ee_length_m == pytest.approx(0.10)


def test_cameras_look_where_the_layout_says(dual_arm: DualArmRobot) -> None:
    q = dual_arm.neutral()
    for name in ("cam_below_1_optical", "cam_below_2_optical"):
        np.testing.assert_allclose(dual_arm.frame_pose(name, q)[:3, 2], [0, 0, 1], atol=1e-9)
    side = dual_arm.frame_pose("cam_side_optical", q)[:3, 2]
    down_20, up_50 = np.radians(110.0), np.radians(50.0)  # from world +z, towards +y
    np.testing.assert_allclose(side, [0, np.sin(down_20), np.cos(down_20)], atol=1e-9)
    diag = dual_arm.frame_pose("cam_diagonal_optical", q)
    np.testing.assert_allclose(diag[:3, 2], [0, np.sin(up_50), np.cos(up_50)], atol=1e-9)
    assert diag[1, 0] > 0.6  # the image's long axis runs across the canopy depth (+y)


def test_cameras_have_collision_housings(dual_arm: DualArmRobot) -> None:
    # Each camera is a D435-sized box right behind its optical origin, so arms avoid it.
    gm = dual_arm.collision_model
    for name in ("cam_below_1_optical", "cam_below_2_optical", "cam_diagonal_optical"):
        (gid,) = [g for g in range(len(gm.geometryObjects)) if dual_arm.link_of_geometry(g) == name]
        box = gm.geometryObjects[gid].geometry
        np.testing.assert_allclose(2 * np.asarray(box.halfSide), [0.09, 0.025, 0.025])
    no_housing = replace(DualArmLayout().cameras[0], housing_m=None)
    layout = replace(DualArmLayout(), cameras=(no_housing,))
    link = ET.fromstring(build_dual_arm_urdf(layout)).find(f"link[@name='{no_housing.name}']")
    assert link is not None and link.find("collision") is None


@pytest.mark.parametrize("arm", ["upper", "lower"])
def test_ik_matches_the_urdf_arm(dual_arm: DualArmRobot, arm: str) -> None:
    info = dual_arm.arm(arm)
    rng = np.random.default_rng(7)
    for q6 in rng.uniform(-np.pi, np.pi, (20, 6)):
        q = dual_arm.full_configuration(info.group, q6)
        T_base = dual_arm.frame_pose(info.base_frame, q)
        T = np.linalg.inv(T_base) @ dual_arm.frame_pose(info.tool_frame, q)
        np.testing.assert_allclose(ur_fk(info.ur_model, q6), T, atol=1e-9)
        sols = ur_ik(info.ur_model, T)
        d = np.abs(np.angle(np.exp(1j * (sols - q6)))).max(axis=1)
        assert np.nanmin(d) < 1e-6


def test_srdf_never_pairs_stay_free_in_fresh_samples(dual_arm: DualArmRobot) -> None:
    # Re-check the sampled "Never" classification on configurations the generator did not see.
    unfiltered = Robot.from_urdf(urdf_dir() / "dual_arm.urdf")
    never = dual_arm.disabled_link_pairs - adjacent_link_pairs(unfiltered)
    rng = np.random.default_rng(12345)
    lo, hi = unfiltered.model.lowerPositionLimit, unfiltered.model.upperPositionLimit
    for _ in range(300):
        for pair in unfiltered.colliding_link_pairs(rng.uniform(lo, hi)):
            assert pair not in never, f"{pair} collides but the SRDF says Never"


def test_home_is_collision_free_with_tools_up(dual_arm: DualArmRobot) -> None:
    q = dual_arm.home()
    assert not dual_arm.in_collision(q), dual_arm.colliding_link_pairs(q)
    for arm in ("upper", "lower"):
        info = dual_arm.arm(arm)
        info.group.check(q[info.group.q_indices])
        np.testing.assert_allclose(
            dual_arm.frame_pose(info.tip_frame, q)[:3, 2], [0, 0, 1], atol=1e-3
        )


def test_home_is_clear_of_the_default_orchard_canopy(dual_arm: DualArmRobot) -> None:
    from harvest_plan.planning.planner import Planner
    from harvest_plan.scene.orchard import generate_orchard

    scenes = [generate_orchard(seed=s).to_scene() for s in range(3)]
    planner = Planner(dual_arm, scenes[0])
    for scene in scenes:
        assert planner.is_free(dual_arm.home(), scene=scene), planner.explain(
            dual_arm.home(), scene=scene
        )
