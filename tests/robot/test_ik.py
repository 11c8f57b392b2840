"""Closed-form UR IK against Pinocchio FK of example-robot-data's URDFs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvest_plan.exceptions import InvalidInputError, UnreachablePoseError
from harvest_plan.robot.ik import (
    T_BASELINK_BASE,
    nearest_equivalent,
    ur_fk,
    ur_ik,
    ur_ik_single,
    ur_ik_with_reasons,
)
from harvest_plan.robot.robot import Robot
from harvest_plan.robot.urdf_builder import ur_urdf_path

MODELS = ("ur3", "ur5")


class PinFK:
    """tool0 pose in the DH base frame from Pinocchio (the reference FK)."""

    def __init__(self, model: str) -> None:
        self.robot = Robot.from_urdf(ur_urdf_path(model))

    def __call__(self, q: np.ndarray) -> np.ndarray:
        T_base = self.robot.frame_pose("base", q)
        return np.linalg.inv(T_base) @ self.robot.frame_pose("tool0", q)


@pytest.fixture(scope="module", params=MODELS)
def arm(request: pytest.FixtureRequest) -> tuple[str, PinFK]:
    return request.param, PinFK(request.param)


def _angle_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * (a - b))))


def _pose_error(T1: np.ndarray, T2: np.ndarray) -> tuple[float, float]:
    pos = float(np.linalg.norm(T1[:3, 3] - T2[:3, 3]))
    rot = float(np.linalg.norm(pin.log3(T1[:3, :3].T @ T2[:3, :3])))
    return pos, rot


def _is_singular(q: np.ndarray, tol: float = 1e-3) -> bool:
    # Wrist (sin θ5 ≈ 0) or elbow (sin θ3 ≈ 0): branches merge or θ6 is free.
    return abs(np.sin(q[4])) < tol or abs(np.sin(q[2])) < tol


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_fk_ik_roundtrip_against_pinocchio(arm: tuple[str, PinFK], data: st.DataObject) -> None:
    model, fk = arm
    q = np.array(data.draw(st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6)))
    T = fk(q)
    # At a wrist singularity θ6 is free and IK uses q6_ref for it; with a stretched elbow
    # too, only some θ6 reach the pose, so pass the true one as the reference.
    q6_ref = q[5] if abs(np.sin(q[4])) < 1e-6 else 0.0
    sols = ur_ik(model, T, q6_ref=q6_ref)
    assert sols.shape == (8, 6)
    valid = ~np.isnan(sols).any(axis=1)
    # An exactly stretched elbow may look unreachable after FK rounding (documented in
    # harvest_plan.robot.ik); everywhere else a reachable pose has a solution.
    stretched = abs(np.sin(q[2])) < 1e-6
    assert valid.any() or stretched
    # At a singularity the pose is ill-conditioned: FK rounding (1e-11) moves the
    # solution by ~sqrt(1e-11), so the bar there is looser.
    tol = 1e-5 if _is_singular(q) else 1e-9
    for s in sols[valid]:
        pos, rot = _pose_error(fk(s), T)
        assert pos < tol and rot < tol
    if not _is_singular(q):
        assert _angle_dist(sols[valid], q).max(axis=1).min() < 1e-6


def test_dh_fk_matches_pinocchio(arm: tuple[str, PinFK]) -> None:
    model, fk = arm
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, (50, 6)):
        pos, rot = _pose_error(ur_fk(model, q), fk(q))
        assert pos < 1e-9 and rot < 1e-9


def test_base_frame_is_base_link_rotated_by_pi(arm: tuple[str, PinFK]) -> None:
    _, fk = arm
    q = np.zeros(6)
    T = np.linalg.inv(fk.robot.frame_pose("base_link", q)) @ fk.robot.frame_pose("base", q)
    np.testing.assert_allclose(T, T_BASELINK_BASE, atol=1e-9)


def test_batch_matches_single_pose_path() -> None:
    rng = np.random.default_rng(0)
    for model in MODELS:
        T = ur_fk(model, rng.uniform(-np.pi, np.pi, (300, 6)))
        batch = ur_ik(model, T)
        single = np.stack([ur_ik(model, t) for t in T])
        np.testing.assert_array_equal(np.isnan(batch), np.isnan(single))
        np.testing.assert_allclose(batch, single, atol=1e-10, equal_nan=True)


def test_wrist_singularity_solutions_still_reach_pose() -> None:
    q = np.array([0.3, -1.0, 1.2, 0.4, 0.0, 0.7])  # θ5 = 0: joints 4 and 6 aligned
    T = ur_fk("ur5", q)
    res = ur_ik_with_reasons("ur5", T)
    assert res.wrist_singular[0].any()
    for s in res.q[0][res.valid[0]]:
        pos, rot = _pose_error(ur_fk("ur5", s), T)
        assert pos < 1e-9 and rot < 1e-9


def test_unreachable_pose_has_no_solution_and_a_reason() -> None:
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.5]  # 2 m away: beyond a UR5's 0.85 m reach
    assert np.isnan(ur_ik("ur5", T)).all()
    res = ur_ik_with_reasons("ur5", T)
    assert res.reason[0] == "elbow"
    with pytest.raises(UnreachablePoseError) as err:
        ur_ik_single("ur5", T)
    assert err.value.reason == res.reason[0]
    T[:3, 3] = [0.0, 0.0, 0.3]  # wrist centre on the base axis
    assert ur_ik_with_reasons("ur5", T).reason[0] == "shoulder"


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.full((4, 4), np.nan), "NaN"),
        (np.diag([1.0, 1.0, 1.0, np.inf]), "NaN or inf"),
        (np.eye(3), "shape"),
        (np.zeros((2, 3, 4)), "shape"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "orthonormal"),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), "det"),
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1.0]]), "bottom row"),
    ],
)
def test_bad_pose_raises_clear_error(bad: np.ndarray, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        ur_ik("ur5", bad)
    with pytest.raises(InvalidInputError):
        ur_ik("ur5", np.stack([np.eye(4), bad]) if bad.shape == (4, 4) else bad)


def test_unknown_model_and_bad_q() -> None:
    with pytest.raises(InvalidInputError, match="ur10"):
        ur_ik("ur10", np.eye(4))
    with pytest.raises(InvalidInputError, match="NaN"):
        ur_fk("ur5", [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(InvalidInputError, match="shape"):
        ur_fk("ur5", [0, 0, 0])


def test_nearest_equivalent_respects_limits() -> None:
    lo, hi = np.full(6, -2 * np.pi), np.full(6, 2 * np.pi)
    q = np.array([3.0, -3.0, 0.1, 0.0, 1.0, -1.0])
    ref = np.array([-3.0, 3.0, 0.0, 6.0, 1.0, -1.0])
    out = nearest_equivalent(q, ref, lo, hi)
    np.testing.assert_allclose(np.cos(out), np.cos(q), atol=1e-12)
    assert np.all(np.abs(out - ref) <= np.pi + 1e-12)
    narrow = nearest_equivalent(np.array([3.0] * 6), np.zeros(6), np.full(6, -1.0), np.ones(6))
    assert np.isnan(narrow).all()
