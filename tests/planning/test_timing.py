from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.planning.timing import (
    JointLimits,
    concatenate,
    hold,
    time_for_execution,
    time_parameterize,
)

VEL = np.array([3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
ACC = 3.0
TOL = 1.001  # toppra is given limits 1% tighter than these


def _random_paths(n: int = 6, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-2.0, 2.0, size=(int(rng.integers(2, 7)), 6)) for _ in range(n)]


@pytest.mark.parametrize("interpolation", ["linear", "spline"])
def test_limits_respected_and_endpoints_exact(interpolation: str) -> None:
    lim = JointLimits(VEL, ACC)
    for path in _random_paths():
        traj = time_parameterize(path, lim, interpolation)  # type: ignore[arg-type]
        t = np.linspace(0.0, traj.duration_s, 400)
        assert np.all(np.abs(traj.velocities(t)) <= VEL * TOL)
        assert np.all(np.abs(traj.accelerations(t)) <= ACC * TOL)
        np.testing.assert_allclose(traj.positions(0.0)[0], path[0], atol=1e-6)
        np.testing.assert_allclose(traj.positions(traj.duration_s)[0], path[-1], atol=1e-6)
        # At rest at both ends.
        assert np.all(np.abs(traj.velocities([0.0, traj.duration_s])) < 1e-3)


def test_duration_above_kinematic_lower_bound() -> None:
    lim = JointLimits(VEL, ACC)
    for path in _random_paths(seed=1):
        traj = time_parameterize(path, lim, "linear")
        # Each segment needs at least distance / vmax on its slowest joint.
        bound = sum(
            np.max(np.abs(np.diff(path[i : i + 2], axis=0)) / VEL) for i in range(len(path) - 1)
        )
        assert traj.duration_s >= bound - 1e-6


def test_linear_passes_through_waypoints_and_stays_on_segments() -> None:
    lim = JointLimits(VEL, ACC)
    path = _random_paths(1, seed=2)[0]
    traj = time_parameterize(path, lim, "linear")
    for k, tk in enumerate(traj.segment_times_s):
        np.testing.assert_allclose(traj.positions(tk)[0], path[k], atol=1e-6)
    # Every sample lies on the segment of its piece.
    t, q = traj.dense_samples(0.01)
    idx = np.clip(np.searchsorted(traj.segment_times_s, t, side="right") - 1, 0, len(path) - 2)
    a, b = path[idx], path[idx + 1]
    d = b - a
    s = np.clip(np.sum((q - a) * d, axis=1) / np.sum(d * d, axis=1), 0, 1)
    assert np.max(np.linalg.norm(a + s[:, None] * d - q, axis=1)) < 1e-6


def test_dense_samples_step() -> None:
    traj = time_parameterize(_random_paths(1, seed=3)[0], JointLimits(VEL, ACC), "spline")
    t, q = traj.dense_samples(0.01)
    assert t[0] == 0.0 and t[-1] == pytest.approx(traj.duration_s)
    assert np.all(np.diff(t) > 0)
    assert np.max(np.abs(np.diff(q, axis=0))) <= 0.01 + 1e-9


def test_twist_time_matches_trapezoid() -> None:
    # 4 turns of one joint at 3.2 rad/s, 3 rad/s²: t = d/v + v/a.
    traj = time_parameterize(np.array([[0.0], [8 * np.pi]]), JointLimits([3.2], [3.0]))
    assert traj.duration_s == pytest.approx(8 * np.pi / 3.2 + 3.2 / 3.0, rel=0.01)


def test_hold_and_concatenate() -> None:
    lim = JointLimits(VEL, ACC)
    a = time_parameterize(np.array([np.zeros(6), np.ones(6)]), lim)
    h = hold(a.end, 0.5)
    b = time_parameterize(np.array([np.ones(6), np.zeros(6)]), lim)
    c = concatenate([a, h, b])
    assert c.duration_s == pytest.approx(a.duration_s + 0.5 + b.duration_s)
    np.testing.assert_allclose(c.positions(a.duration_s + 0.25)[0], np.ones(6), atol=1e-9)
    np.testing.assert_allclose(c.positions(c.duration_s)[0], np.zeros(6), atol=1e-6)
    with pytest.raises(InvalidInputError):
        concatenate([a, a])  # a ends at ones, a starts at zeros


def test_duplicate_waypoints_and_single_point() -> None:
    lim = JointLimits(VEL, ACC)
    traj = time_parameterize(np.zeros((3, 6)), lim)
    assert traj.duration_s == 0.0
    traj = time_parameterize(np.array([np.zeros(6), np.zeros(6), np.ones(6)]), lim)
    assert traj.waypoints.shape == (2, 6)


def test_from_group_uses_model_limits(dual_arm) -> None:
    group = dual_arm.groups["lower"]
    lim = JointLimits.from_group(group)
    np.testing.assert_allclose(lim.velocity_rad_s, group.velocity)
    np.testing.assert_allclose(lim.acceleration_rad_s2, group.acceleration)
    half = JointLimits.from_group(group, acceleration_rad_s2=1.0, velocity_scale=0.5)
    np.testing.assert_allclose(half.velocity_rad_s, 0.5 * group.velocity)
    assert np.all(half.acceleration_rad_s2 == 1.0)


@pytest.mark.parametrize(
    "bad",
    [np.full((2, 6), np.nan), np.zeros((2, 5)), np.zeros((2, 2, 6))],
)
def test_bad_waypoints_raise(bad: np.ndarray) -> None:
    with pytest.raises(InvalidInputError):
        time_parameterize(bad, JointLimits(VEL, ACC))


def test_bad_limits_and_interpolation_raise() -> None:
    with pytest.raises(InvalidInputError):
        JointLimits(VEL, -1.0)
    with pytest.raises(InvalidInputError):
        JointLimits(np.zeros(6), 1.0)
    with pytest.raises(InvalidInputError):
        time_parameterize(np.zeros((2, 6)), JointLimits(VEL, ACC), "cubic")  # type: ignore[arg-type]


def test_execution_timing_keeps_the_spline_only_where_its_samples_are_free() -> None:
    lim = JointLimits(VEL, ACC)
    path = np.array([[0.0] * 6, [1.0, 0.5, 0, 0, 0, 0], [1.5, -0.5, 0.2, 0, 0, 0]])
    lo, hi = np.full(6, -np.pi), np.full(6, np.pi)
    seen: list[np.ndarray] = []

    def free(qs: np.ndarray) -> bool:
        seen.append(qs)
        return True

    smooth = time_for_execution(path, lim, free, lo, hi)
    assert smooth.interpolation == "spline"
    # It checked the spline's own samples, at most 0.01 rad apart, not the polyline's.
    (qs,) = seen
    assert np.max(np.abs(np.diff(qs, axis=0))) <= 0.01 + 1e-9
    np.testing.assert_allclose(qs, smooth.dense_samples(0.01)[1])
    linear = time_parameterize(path, lim, "linear")
    assert smooth.duration_s < linear.duration_s  # no stop at the middle waypoint

    # A spline sample in collision, or one past a joint limit, gives the polyline.
    blocked = time_for_execution(path, lim, lambda qs: False, lo, hi)
    assert blocked.interpolation == "linear"
    assert blocked.duration_s == pytest.approx(linear.duration_s)
    at_the_limit = hi.copy()
    at_the_limit[1] = 0.5  # the waypoint's value; the spline overshoots it (to 0.513 rad)
    assert time_for_execution(path, lim, free, lo, at_the_limit).interpolation == "linear"
    # Out and back: the spline is no faster than stopping at the turn, so nothing is checked.
    seen.clear()
    reversal = np.array([[0.0] * 6, [1.0, 0, 0, 0, 0, 0], [0.0, 0.05, 0, 0, 0, 0]])
    back = time_for_execution(reversal, lim, free, lo, hi)
    assert back.interpolation == "linear" and seen == []
    assert back.duration_s <= time_parameterize(reversal, lim, "spline").duration_s
    # Two waypoints: one straight segment, nothing to check.
    seen.clear()
    assert time_for_execution(path[:2], lim, free, lo, hi).interpolation == "linear"
    assert seen == []


def test_dense_samples_also_bound_the_sweep() -> None:
    lim = JointLimits(np.full(3, 2.0), np.full(3, 5.0))
    traj = time_parameterize(np.array([[0.0, 0.0, 0.0], [1.0, 0.2, -0.5]]), lim, "linear")
    r = np.array([1.0, 0.5, 0.1])
    t0, q0 = traj.dense_samples(0.05)
    t1, q1 = traj.dense_samples(0.05, r, 0.004)
    for t, q in ((t0, q0), (t1, q1)):
        assert t[0] == 0.0 and t[-1] == pytest.approx(traj.duration_s)
        assert np.max(np.abs(np.diff(q, axis=0))) <= 0.05 + 1e-12
    assert np.max(np.abs(np.diff(q1, axis=0)) @ r) <= 0.004 + 1e-12
    assert len(t1) > 5 * len(t0)  # 1.07 m of sweep at 4 mm vs 1 rad at 0.05 rad
    with pytest.raises(InvalidInputError, match="max_sweep_m"):
        traj.dense_samples(0.05, r, 0.0)


def test_constraints_kept_per_limits_time_each_limits_as_new_ones() -> None:
    """Limits that differ in one joint's velocity or acceleration get their own constraints."""
    from harvest_plan.planning import timing

    path = _random_paths(1, 11)[0]
    vel2 = VEL.copy()
    vel2[2] *= 0.5
    limits = [JointLimits(VEL, ACC), JointLimits(VEL, 2.0 * ACC), JointLimits(vel2, ACC)]
    kept = [time_parameterize(path, lim, "linear").duration_s for lim in limits * 2]
    fresh = []
    for lim in limits * 2:
        timing._constraints.cache_clear()
        fresh.append(time_parameterize(path, lim, "linear").duration_s)
    assert kept == fresh
    assert len(set(kept)) == 3
