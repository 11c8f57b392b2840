"""IK tolerances are checked against documented ranges; no returned solution misses its pose."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.robot.ik import MAX_WRIST_TOL, ur_fk, ur_ik, ur_ik_with_reasons

T_SINGULAR = ur_fk("ur5", np.array([0.3, -1.0, 1.2, -0.5, 1e-7, 0.4]))  # |sin θ5| = 1e-7


@pytest.mark.parametrize(
    "tol", [2.0, -1e-9, math.nan, math.inf, MAX_WRIST_TOL * 1.01, "1e-9", None]
)
def test_bad_wrist_tol_is_refused(tol: object) -> None:
    with pytest.raises(InvalidInputError, match="wrist_tol"):
        ur_ik("ur5", T_SINGULAR, wrist_tol=tol)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="wrist_tol"):
        ur_ik_with_reasons("ur5", T_SINGULAR, wrist_tol=tol)  # type: ignore[arg-type]


@pytest.mark.parametrize("q6", [math.nan, math.inf, "0", None])
def test_bad_q6_ref_is_refused(q6: object) -> None:
    with pytest.raises(InvalidInputError, match="q6_ref"):
        ur_ik("ur5", T_SINGULAR, q6_ref=q6)  # type: ignore[arg-type]


def test_the_wrist_tol_2_repro_is_refused_not_answered() -> None:
    """``wrist_tol=2`` returned 8 "solutions" whose FK missed the pose by up to 1.93."""
    T = ur_fk("ur5", np.array([0.1, -1.2, 1.0, -1.0, 0.8, 0.2]))
    with pytest.raises(InvalidInputError, match=r"wrist_tol must be <= 1e-06, got 2"):
        ur_ik("ur5", T, wrist_tol=2)


@given(
    q=st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
    s5=st.floats(-MAX_WRIST_TOL, MAX_WRIST_TOL),
    tol=st.floats(0.0, MAX_WRIST_TOL),
    q6_ref=st.floats(-3.0, 3.0),
)
def test_every_returned_solution_reaches_the_pose(
    q: list[float], s5: float, tol: float, q6_ref: float
) -> None:
    """Near the wrist singularity too, in the scalar and the batched solver alike."""
    q[4] = math.asin(s5)
    T = ur_fk("ur5", np.array(q))
    for sols in (
        ur_ik("ur5", T, wrist_tol=tol, q6_ref=q6_ref),
        ur_ik("ur5", T[None], wrist_tol=tol, q6_ref=q6_ref)[0],
    ):
        ok = ~np.isnan(sols).any(axis=1)
        if ok.any():
            err = np.abs(ur_fk("ur5", sols[ok]) - T).max()
            assert err <= 1e-5


def test_singular_branches_are_fk_checked(monkeypatch: pytest.MonkeyPatch) -> None:
    """The FK check drops a singular branch that misses (forced here by a tight tolerance)."""
    import harvest_plan.robot.ik as ik

    full = ur_ik("ur5", T_SINGULAR, wrist_tol=MAX_WRIST_TOL)
    assert (~np.isnan(full).any(axis=1)).sum() >= 2
    monkeypatch.setattr(ik, "FK_CHECK_TOL", 1e-14)
    cut = ur_ik("ur5", T_SINGULAR, wrist_tol=MAX_WRIST_TOL)
    res = ur_ik_with_reasons("ur5", T_SINGULAR, wrist_tol=MAX_WRIST_TOL)
    assert (~np.isnan(cut).any(axis=1)).sum() < (~np.isnan(full).any(axis=1)).sum()
    assert res.valid.sum() == (~np.isnan(cut).any(axis=1)).sum()


@pytest.mark.parametrize("pose", ["abc", [[1, 2], [3]], {"x": 1}, None, np.full((4, 4), "a")])
def test_non_numeric_poses_and_joints_are_refused(pose: object) -> None:
    with pytest.raises(InvalidInputError, match="pose"):
        ur_ik("ur5", pose)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="q"):
        ur_fk("ur5", pose)  # type: ignore[arg-type]


def test_group_check_names_the_configuration(dual_arm) -> None:
    group = dual_arm.groups["upper"]
    with pytest.raises(InvalidInputError, match="start"):
        group.check("abc", "start")
    with pytest.raises(InvalidInputError, match="goal"):
        group.check([0.0] * 5, "goal")


@pytest.mark.parametrize("model", ["ur10", None, ["ur5"], 5])
def test_unknown_models_are_refused(model: object) -> None:
    with pytest.raises(InvalidInputError, match="unknown UR model"):
        ur_ik(model, T_SINGULAR)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="unknown UR model"):
        ur_fk(model, np.zeros(6))  # type: ignore[arg-type]
