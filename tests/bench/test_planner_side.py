"""benchmarks/planner_side.py: the planner-side record's ratios (the timings are run by hand).

Each ratio must divide checks by the time of the same calls; success counts only validated
exact solutions.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

_ROOT = Path(__file__).resolve().parents[2]
if importlib.util.find_spec("benchmarks") is None:  # benchmarks/ lives beside the package
    sys.path.insert(0, str(_ROOT))

from benchmarks.planner_side import describe, planner_record  # noqa: E402
from harvest_plan.planning.planner import PlanResult, PlanStatus  # noqa: E402


def _result(solve_s: float, simplify_s: float, solve_checks: int, checks: int, **kw) -> PlanResult:
    return PlanResult(
        status=kw.pop("status", PlanStatus.EXACT_SOLUTION),
        path=np.zeros((2, 6)),
        planning_time_s=solve_s,
        simplify_time_s=simplify_s,
        n_checks=checks,
        cost=1.0,
        validated=kw.pop("validated", True),
        seed=0,
        planner="RRTConnect",
        solve_checks=solve_checks,
        **kw,
    )


def test_each_ratio_divides_the_checks_by_the_time_of_the_same_calls() -> None:
    # a short plan whose simplification checks most: 100 solve checks in 1 ms, 300 more in 2 ms
    rec = planner_record(
        [
            _result(1e-3, 2e-3, 100, 400, validation_time_s=0.4e-3),
            _result(3e-3, 1e-3, 500, 700, validation_time_s=0.6e-3),
        ]
    )
    assert rec["planner_checks_per_s"] == pytest.approx(1100 / 7e-3)
    assert rec["solve_checks_per_s"] == pytest.approx(600 / 4e-3)
    # the ratio (every check over the solve's time) is kept apart, and is larger
    assert rec["n_checks_per_planning_s"] == pytest.approx(1100 / 4e-3)
    assert rec["n_checks_per_planning_s"] > rec["planner_checks_per_s"]
    assert rec["median_plan_s"] == pytest.approx(3.5e-3)
    assert rec["median_validation_s"] == pytest.approx(0.5e-3)
    assert rec["median_planning_time_s"] == pytest.approx(2e-3)


def test_only_validated_exact_solutions_count_as_solved() -> None:
    rs = [
        _result(1e-3, 1e-3, 10, 20),
        _result(1e-3, 1e-3, 10, 20, validated=False),
        _result(5.0, 0.0, 10, 10, status=PlanStatus.APPROXIMATE_SOLUTION),
    ]
    rec = planner_record(rs)
    assert (rec["solved"], rec["plans"]) == (1, 3)
    assert rec["median_solved_plan_s"] == pytest.approx(2e-3)
    assert "solved 1/3" in describe(rec)


def test_the_floor_needs_the_timed_checker() -> None:
    untimed = planner_record([_result(1e-3, 0.0, 100, 100)])
    assert untimed["checker_share"] == 0 and untimed["floor_checks_per_s"] == 0
    assert "floor" not in describe(untimed)
    timed = planner_record([_result(1e-3, 0.0, 100, 100, solve_check_time_s=0.8e-3)])
    assert timed["checker_share"] == pytest.approx(0.8)
    assert timed["floor_checks_per_s"] == pytest.approx(100 / 0.2e-3)
    assert "floor" in describe(timed)
