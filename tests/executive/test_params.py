from __future__ import annotations

import math

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError, PlannerError
from harvest_plan.executive.params import ExecutiveParams, Target


def test_the_defaults_construct() -> None:
    p = ExecutiveParams()
    assert p.planner == "TRRT" and p.fallback_planners == ("RRTConnect",)
    assert p.seed == 0 and p.planning_time_s is None


def test_documented_non_defaults_still_construct() -> None:
    ExecutiveParams(
        planner="RRTConnect",  # the same planner as the fallback is allowed
        fallback_planners=(),
        acceleration_rad_s2=None,
        lower_defer_wait_s=math.inf,  # "inf keeps the order"
        rebalance_moves=0,
        shortcut_iterations=0,
        planning_time_s=0.4,
        validation_step_rad=0.5,
        max_sweep_m=10.0,
        seed=np.int64(7),  # type: ignore[arg-type]
        drop_tip_world={"upper": np.array([0.0, 0.45, 1.2]), "lower": [0.0, 0.45, 0.9]},  # type: ignore[dict-item]
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("planner", 5),
        ("planner", None),
        ("approach_goals", 0),
        ("approach_goals", -2),
        ("approach_goals", 2.0),
        ("fallback_planners", "RRTConnect"),
        ("fallback_planners", ["RRTConnect"]),
        ("fallback_planners", (5,)),
        ("fallback_planners", ("RRTConnect", "RRTConnect")),
        ("plan_time_limit_s", -1.0),
        ("plan_time_limit_s", 0.0),
        ("plan_time_limit_s", math.nan),
        ("plan_time_limit_s", math.inf),
        ("plan_time_limit_s", "1"),
        ("plan_attempts", 0),
        ("plan_attempts", 10**9),
        ("plan_attempts", True),
        ("give_up_s", -1.0),
        ("give_up_s", math.nan),
        ("dual_arm", "no"),
        ("dual_arm", 1),
        ("certify_clearance", None),
        ("replan_around_upper", "yes"),
        ("spline_timing", 0),
        ("try_direct", "False"),
        ("audit", 1.0),
        ("motion", None),
        ("motion", {}),
        ("acceleration_rad_s2", -5.0),
        ("acceleration_rad_s2", 0.0),
        ("acceleration_rad_s2", math.nan),
        ("drop_tip_world", {"upper": (math.nan, 0.0, 0.0), "lower": (0.0, 0.45, 0.9)}),
        ("drop_tip_world", {"upper": (0.0, 0.45), "lower": (0.0, 0.45, 0.9)}),
        ("drop_tip_world", {"upper": "abc", "lower": (0.0, 0.45, 0.9)}),
        ("drop_tip_world", {"upper": (0.0, 0.45, 1.2)}),
        ("drop_tip_world", {"upper": (0, 0, 1), "lower": (0, 0, 1), "middle": (0, 0, 1)}),
        ("drop_tip_world", (0.0, 0.45, 1.2)),
        ("validation_step_rad", 0.0),
        ("validation_step_rad", 1e-12),
        ("validation_step_rad", math.nan),
        ("validation_step_rad", 10.0),
        ("max_sweep_m", -1.0),
        ("max_sweep_m", 1e-9),
        ("twist_audit_step_rad", 0.0),
        ("swept_margin_m", -0.1),
        ("swept_margin_m", math.inf),
        ("max_lower_delays", -1),
        ("max_lower_delays", 10**9),
        ("lower_defer_wait_s", -1.0),
        ("lower_defer_wait_s", math.nan),
        ("lower_defer_tries", -1),
        ("rebalance_moves", -1),
        ("rebalance_moves", 1.5),
        ("rebalance_min_gap_s", -2.0),
        ("cycle_overhead_estimate_s", {"upper": -1.0, "lower": 6.0}),
        ("cycle_overhead_estimate_s", {"upper": "3.6", "lower": 6.0}),
        ("cycle_overhead_estimate_s", {"upper": 3.6}),
        ("cycle_overhead_estimate_s", 3.6),
        ("shortcut_iterations", -1),
        ("shortcut_iterations", 10**9),
        ("planning_time_s", -1.0),
        ("planning_time_s", 0.0),
        ("planning_time_s", math.nan),
        ("reproducible_max_checks", 0),
        ("reproducible_max_checks", 1e5),
        ("seed", -1),
        ("seed", "x"),
        ("seed", 1.0),
    ],
)
def test_a_bad_executive_parameter_is_named_in_the_error(field: str, value: object) -> None:
    with pytest.raises(InvalidInputError, match=f"ExecutiveParams.{field}"):
        ExecutiveParams(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value"),
    [("planner", "Foo"), ("fallback_planners", ("Nope",)), ("fallback_planners", ("RRT", "x"))],
)
def test_an_unknown_planner_is_a_planner_error_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(PlannerError, match=f"ExecutiveParams.{field}.*unknown planner"):
        ExecutiveParams(**{field: value})  # type: ignore[arg-type]


def test_a_target_keeps_a_read_only_copy_of_its_centre() -> None:
    c = [0.0, 0.7, 1.0]
    t = Target("fruit_0", c, 0.04)  # type: ignore[arg-type]
    assert t.centre_world.dtype == np.float64 and not t.centre_world.flags.writeable
    np.testing.assert_array_equal(t.centre_world, c)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("a", [0, 0, 1], "x"), "radius_m"),
        (("a", [0, 0, 1], True), "radius_m"),
        (("a", [0, 0, 1], math.nan), "radius_m"),
        (("a", [0, 0, 1], 0.0), "radius_m"),
        (("a", [0, 0, 1], -0.04), "radius_m"),
        (("a", [0, 0, 1], 1e9), "radius_m"),
        (("a", "abc", 0.04), "centre_world"),
        (("a", None, 0.04), "centre_world"),
        (("a", [0, 0], 0.04), "centre_world"),
        (("a", [0, math.inf, 1], 0.04), "centre_world"),
        (("a", [0, "x", 1], 0.04), "centre_world"),
        (("a", [True, False, True], 0.04), "centre_world"),
        ((5, [0, 0, 1], 0.04), "name"),
        (("", [0, 0, 1], 0.04), "name"),
    ],
)
def test_a_bad_target_is_named_in_the_error(args: tuple[object, ...], field: str) -> None:
    with pytest.raises(InvalidInputError, match=f"Target.{field}"):
        Target(*args)  # type: ignore[arg-type]
