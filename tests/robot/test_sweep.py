"""The sweep bound: no point of the collision geometry moves farther than Σ r_i |Δq_i|."""

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.sweep import certify_polyline, joint_sweep_radii, sweep_samples


@pytest.fixture(scope="module")
def robot():
    return DualArmRobot.default()


def _geometry_points(robot, q):
    """(n, 3) AABB corners of every collision object at ``q``, world (points it carries)."""
    data = robot.model.createData()
    gdata = pin.GeometryData(robot.collision_model)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q)
    pts = []
    for go, M in zip(robot.collision_model.geometryObjects, gdata.oMg, strict=True):
        go.geometry.computeLocalAABB()
        lo, hi = np.asarray(go.geometry.aabb_local.min_), np.asarray(go.geometry.aabb_local.max_)
        c = np.array(np.meshgrid(*zip(lo, hi, strict=True), indexing="ij")).reshape(3, -1).T
        pts.append(c @ M.rotation.T + M.translation)
    return np.vstack(pts)


@pytest.mark.parametrize("arm", ["upper", "lower"])
def test_no_point_moves_farther_than_the_bound(robot, arm):
    group = robot.groups[arm]
    r = joint_sweep_radii(robot, group)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(200):
        q0 = robot.neutral().copy()
        q0[group.q_indices] = rng.uniform(-np.pi, np.pi, group.dof)
        dq = rng.normal(size=group.dof) * rng.uniform(0.001, 0.05)
        q1 = q0.copy()
        q1[group.q_indices] += dq
        moved = np.linalg.norm(_geometry_points(robot, q1) - _geometry_points(robot, q0), axis=1)
        # The straight motion's displacement is at most its path length, which the bound caps.
        bound = float(np.abs(dq) @ r)
        assert moved.max() <= bound + 1e-12
        worst = max(worst, moved.max() / bound)
    assert worst > 0.3  # the bound is not vacuous (it is tight within ~3x on some motion)


def test_radii_shrink_along_the_chain(robot):
    r = joint_sweep_radii(robot, robot.groups["upper"])
    assert r.shape == (6,) and np.all(r > 0) and np.all(np.diff(r) <= 0)


def test_sweep_samples_keep_waypoints_and_bound_each_step():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, -0.5], [1.0, -0.5]])
    r = np.array([2.0, 0.5])
    s = sweep_samples(path, r, 0.1)
    assert np.allclose(s[0], path[0]) and np.allclose(s[-1], path[-1])
    for w in path:
        assert np.min(np.abs(s - w).sum(axis=1)) < 1e-12
    assert np.max(np.abs(np.diff(s, axis=0)) @ r) <= 0.1 + 1e-12
    assert len(s) == 1 + 20 + 3 + 1  # 2.0 m, 0.25 m and a repeated point (one sample)


def test_sweep_samples_refuse_bad_input():
    with pytest.raises(InvalidInputError, match="max_sweep_m"):
        sweep_samples(np.zeros((2, 2)), np.ones(2), 0.0)
    with pytest.raises(InvalidInputError, match="radii"):
        sweep_samples(np.zeros((2, 2)), np.ones(3), 0.1)
    with pytest.raises(InvalidInputError, match="path"):
        sweep_samples(np.array([[0.0, np.nan]]), np.ones(2), 0.1)


def _disc_clearance(centre: tuple[float, float], radius: float):
    """Distance of a point robot at q (2 joints, 1 m/rad) to a disc, m."""
    c = np.asarray(centre)

    def clearance_of(qs: np.ndarray) -> np.ndarray:
        return np.maximum(0.0, np.linalg.norm(qs - c, axis=1) - radius)

    return clearance_of


def test_a_segment_that_passes_clear_of_an_obstacle_is_proven() -> None:
    samples = np.array([[0.0, 0.0], [1.0, 0.0]])
    ok, n = certify_polyline(samples, np.ones(2), _disc_clearance((0.5, 0.1), 0.05))
    assert ok and n > 2  # the ends alone (0.46 m away) do not prove a 1 m sweep: bisected


def test_a_segment_through_an_obstacle_between_free_ends_is_refused() -> None:
    samples = np.array([[0.0, 0.1], [1.0, 0.1]])
    clearance = _disc_clearance((0.5, 0.1), 0.05)
    assert np.all(clearance(samples) > 0.0)  # both ends are free
    assert certify_polyline(samples, np.ones(2), clearance)[0] is False


def test_a_graze_below_the_floor_is_refused() -> None:
    # The way passes 10 µm from the disc: nothing closer than the 0.1 mm floor is proven.
    samples = np.array([[0.0, 0.0], [1.0, 0.0]])
    clearance = _disc_clearance((0.5, 0.06001), 0.06)
    assert certify_polyline(samples, np.ones(2), clearance)[0] is False
    assert certify_polyline(samples, np.ones(2), clearance, min_sweep_m=1e-6)[0] is True
