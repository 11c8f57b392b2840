from __future__ import annotations

import math
from typing import Any

from harvest_plan.bench.records import RunRecord
from harvest_plan.bench.report_table import TABLE_FOOTER, format_table


def _rec(**kw: Any) -> RunRecord:
    base: dict[str, Any] = dict(
        problem="p0", target="t", planner="A", backend="x", seed=0, status="solved",
        planner_status="Exact solution", time_limit_s=1.0, planning_time_s=0.01,
        first_solution_time_s=math.nan, simplify_time_s=0.002, path_plan_s=0.012,
        execution_time_s=2.0, sum_s=2.012, path_length_rad=1.5, cost=0.3, n_waypoints=3,
        n_checks=42, validated=True, min_clearance_m=0.02,
    )  # fmt: skip
    base.update(kw)
    return RunRecord(**base)


def test_row_labels_name_the_statistics_and_the_footer_explains_pathplan() -> None:
    recs = [_rec(seed=s, path_plan_s=0.01 * (s + 1)) for s in range(20)]
    text = format_table(recs)
    rows = {ln.split("|")[2].strip() for ln in text.splitlines() if ln.startswith("|")}
    assert {
        "PathPlan [s] median / p95",
        "Harvest [s] median / p95",
        "Sum [s] median / p95",
        "clearance [mm] median / p5",
        "solved / runs",
    } <= rows
    # median 0.105, p95 0.1905 of 0.01 .. 0.20: the cell is in the order the label says.
    pp = next(ln for ln in text.splitlines() if "PathPlan [s]" in ln)
    assert pp.split("|")[3].strip() == "0.105 / 0.191"
    assert text.endswith(TABLE_FOOTER)
    assert "planning + simplification" in TABLE_FOOTER.replace(
        "solve call + path simplification", "planning + simplification"
    )
    assert "`time` is the solve call only" in TABLE_FOOTER
    assert not format_table(recs, footer=False).endswith(TABLE_FOOTER)
