"""A solved run record with plausible values, for the bench tests (override any field)."""

from __future__ import annotations

import math
from typing import Any

from harvest_plan.bench.records import RunRecord


def make_record(**kw: Any) -> RunRecord:
    """A :class:`RunRecord` of a solved run; keyword arguments replace its fields."""
    base: dict[str, Any] = dict(
        problem="p0", target="t", planner="A", backend="x", seed=0, status="solved",
        planner_status="Exact solution", time_limit_s=1.0, planning_time_s=0.01,
        first_solution_time_s=math.nan, simplify_time_s=0.002, path_plan_s=0.012,
        execution_time_s=2.0, sum_s=2.012, path_length_rad=1.5, cost=0.3, n_waypoints=3,
        n_checks=42, validated=True,
    )  # fmt: skip
    base.update(kw)
    return RunRecord(**base)
