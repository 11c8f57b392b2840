"""Travel poses: the arms leave a drop pose that would sweep through something on the way."""

from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.executive.arm_configuration import ARMS, full_configuration
from harvest_plan.executive.backend import PlannerBackend
from harvest_plan.executive.drop_poses import drop_candidates, drop_configurations
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.platform_audit import audit_platform_move
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.executive.travel_pose import travel_poses
from harvest_plan.planning.timing import JointLimits
from harvest_plan.scene.scene import Box, Scene, Sphere


@pytest.fixture(scope="module")
def setup(dual_arm):
    backend = PlannerBackend(dual_arm)
    params = ExecutiveParams()
    q_drop = drop_configurations(dual_arm, params, [Scene(())], SceneSwitch(backend))
    cands = {a: drop_candidates(dual_arm, params, a) for a in ARMS}
    limits = {a: JointLimits.from_group(dual_arm.groups[a], 5.0) for a in ARMS}
    return backend, q_drop, cands, limits


def _forearm_fruit(dual_arm, q_drop, dx: float) -> Scene:
    """A 3 cm fruit ``dx`` ahead (+x) of the middle of the parked lower forearm."""
    q = full_configuration(dual_arm, "upper", q_drop["upper"], q_drop["lower"])
    a = dual_arm.frame_pose("lower_forearm_link", q)[:3, 3]
    b = dual_arm.frame_pose("lower_wrist_1_link", q)[:3, 3]
    return Scene((Sphere.at("fruit_3", 0.5 * (a + b) + [dx, 0.0, 0.0], 0.03),))


def test_a_free_move_keeps_the_parked_pose(dual_arm, setup) -> None:
    backend, q_drop, cands, limits = setup
    scene = _forearm_fruit(dual_arm, q_drop, -0.3)  # behind: the platform moves away from it
    poses = travel_poses(dual_arm, backend, scene, q_drop, 0.5, 0.005, cands, limits)
    assert len(poses) == 1 and poses[0].moved == () and poses[0].motion_s == 0.0
    assert all(np.array_equal(poses[0].q[a], q_drop[a]) for a in ARMS)


def test_the_arm_in_the_way_moves_to_a_pose_free_for_the_whole_move(dual_arm, setup) -> None:
    backend, q_drop, cands, limits = setup
    scene = _forearm_fruit(dual_arm, q_drop, 0.3)
    q_park = full_configuration(dual_arm, "upper", q_drop["upper"], q_drop["lower"])
    hits = audit_platform_move(dual_arm, backend, scene, q_park, 0.5, float, 0.005)
    assert [c.pair for c in hits] and hits[0].pair[0].startswith("lower_")
    poses = travel_poses(dual_arm, backend, scene, q_drop, 0.5, 0.005, cands, limits)
    assert poses and all(p.moved == ("lower",) for p in poses)  # one arm before two
    assert [p.motion_s for p in poses] == sorted(p.motion_s for p in poses)
    assert all(np.array_equal(p.q["upper"], q_drop["upper"]) for p in poses)
    for p in poses[:3]:
        q = full_configuration(dual_arm, "upper", p.q["upper"], p.q["lower"])
        assert audit_platform_move(dual_arm, backend, scene, q, 0.5, float, 0.005) == []


def test_no_free_pose_gives_none(dual_arm, setup) -> None:
    backend, q_drop, cands, limits = setup
    # A wall across the whole robot's reach, just ahead of it.
    T = np.eye(4)
    T[:3, 3] = [0.8, 0.0, 1.0]
    scene = Scene((Box("wall", (0.05, 4.0, 4.0), T),))
    assert travel_poses(dual_arm, backend, scene, q_drop, 1.0, 0.005, cands, limits) == []
