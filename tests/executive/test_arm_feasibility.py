"""The single-arm exact check never rejects what the whole-robot exact check accepts."""

from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.executive.arm_configuration import full_configuration
from harvest_plan.executive.arm_feasibility import ArmFeasibility
from harvest_plan.executive.drop_poses import drop_configurations
from harvest_plan.executive.executive import ExecutiveParams, PlannerBackend
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.row import generate_row
from harvest_plan.scene.scene import Box, Scene


@pytest.fixture(scope="module")
def setup(dual_arm: DualArmRobot):
    row = generate_row(seed=1, length_m=1.8)
    scene = row.stop_scene(0.6, include=("posts", "wires", "branches"), half_width_m=1.6)
    backend = PlannerBackend(dual_arm)
    q_drop = drop_configurations(dual_arm, ExecutiveParams(), [scene], SceneSwitch(backend))
    return ArmFeasibility(dual_arm), backend, scene, q_drop


@pytest.mark.parametrize("arm", ["upper", "lower"])
def test_a_rejected_configuration_is_in_collision_for_the_whole_robot_too(setup, arm) -> None:
    check, backend, scene, q_drop = setup
    robot = check.robot
    other = "lower" if arm == "upper" else "upper"
    g = robot.groups[arm]
    rng = np.random.default_rng(7)
    qs = rng.uniform(np.maximum(g.lower, -np.pi), np.minimum(g.upper, np.pi), size=(400, 6))
    backend.set_scene(scene)
    full = np.stack([full_configuration(robot, arm, q, q_drop[other]) for q in qs])
    whole = backend.is_free(full)
    mine = np.array([check.is_free(arm, q, scene) for q in qs])
    # Sound: rejected here means in collision for the exact whole-robot model.
    assert not np.any(~mine & whole)
    # Not vacuous: it rejects a good share (trellis, body, itself) and accepts others.
    assert 20 < int((~mine).sum()) < 380


def test_the_other_arm_is_left_out_and_objects_count(setup) -> None:
    check, _, _, q_drop = setup
    robot = check.robot
    q = q_drop["lower"]
    # An obstacle around the upper arm's end-effector does not matter to the lower arm ...
    T = np.eye(4)
    T[:3, 3] = robot.frame_pose("upper_ee_tip", robot.home())[:3, 3]
    near_upper = Scene((Box("b", (0.3, 0.3, 0.3), T),))
    assert check.is_free("lower", q, Scene())
    assert check.is_free("lower", q, near_upper)
    # ... but one around its own end-effector does, unless it is ignored by name.
    q_full = robot.neutral()
    q_full[robot.groups["lower"].q_indices] = q
    T2 = np.eye(4)
    T2[:3, 3] = robot.frame_pose("lower_ee_tip", q_full)[:3, 3]
    on_lower = Scene((Box("c", (0.1, 0.1, 0.1), T2),))
    assert not check.is_free("lower", q, on_lower)
    assert check.is_free("lower", q, on_lower, ignore=frozenset({"c"}))
