"""Planner-side throughput of a set of plans: one record shared by the throughput benchmarks.

Two ratios, each with its checks and its time over the same calls:

* ``planner_checks_per_s``: Σ ``n_checks`` / Σ (``planning_time_s`` + ``simplify_time_s``):
  every validity check of a plan (solve and simplification) over the time of both;
* ``solve_checks_per_s``: Σ ``solve_checks`` / Σ ``planning_time_s``: the solve call alone.

(Σ ``n_checks`` / Σ ``planning_time_s``, the ratio the issue quoted, divides the
simplification's checks by the solve's time alone; on short plans, where simplification
checks most, it overstates the rate up to threefold. It stays in the record as
``n_checks_per_planning_s``, for comparison with the issue's baseline, and is never printed
as a throughput.)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from harvest_plan.planning.planner import PlanResult


def planner_record(results: Sequence[PlanResult]) -> dict[str, Any]:
    """Success, times and throughputs of one planner configuration over its plans.

    A plan counts as solved only when it is an exact solution that passed the exact
    re-validation (whose time, ``validation_time_s``, is outside both ratios). Times in s;
    with ``PlanOptions.time_checker`` the checker's share of the solve and the floor (Σ solve
    checks / Σ the planner's own time) are filled in, else 0.
    """
    rs = list(results)
    solve = np.array([r.planning_time_s for r in rs])
    simplify = np.array([r.simplify_time_s for r in rs])
    plan_s = solve + simplify
    solved = [r.success for r in rs]
    checks = int(sum(r.n_checks for r in rs))
    solve_checks = int(sum(r.solve_checks for r in rs))
    check_s = sum(r.solve_check_time_s for r in rs)
    own = float(solve.sum()) - check_s - sum(r.solve_clearance_time_s for r in rs)
    return {
        "plans": len(rs),
        "solved": int(sum(solved)),
        "success": float(np.mean(solved)),
        "median_planning_time_s": float(np.median(solve)),
        "median_plan_s": float(np.median(plan_s)),
        "median_solved_plan_s": float(np.median(plan_s[solved])) if any(solved) else None,
        "median_validation_s": float(np.median([r.validation_time_s for r in rs])),
        "checks": checks,
        "solve_checks": solve_checks,
        "planning_time_s": float(solve.sum()),
        "simplify_time_s": float(simplify.sum()),
        "planner_checks_per_s": checks / float(plan_s.sum()),
        "solve_checks_per_s": solve_checks / float(solve.sum()),
        "n_checks_per_planning_s": checks / float(solve.sum()),
        "checker_share": check_s / float(solve.sum()),
        "floor_checks_per_s": solve_checks / own if check_s > 0 and own > 0 else 0.0,
    }


def describe(rec: dict[str, Any]) -> str:
    """One line of a :func:`planner_record`: success, median times, both ratios, floor."""
    line = (
        f"solved {rec['solved']}/{rec['plans']} ({100 * rec['success']:5.1f}%)  median solve "
        f"{1e3 * rec['median_planning_time_s']:6.1f} ms, plan {1e3 * rec['median_plan_s']:6.1f} ms"
        f" (+ exact validation {1e3 * rec['median_validation_s']:5.1f} ms)"
        f"  checks/s {rec['planner_checks_per_s'] / 1e3:6.1f}k (solve alone "
        f"{rec['solve_checks_per_s'] / 1e3:6.1f}k)"
    )
    if rec["checker_share"] > 0:
        line += (
            f", checker {100 * rec['checker_share']:4.1f}% of the solve, floor "
            f"{rec['floor_checks_per_s'] / 1e3:6.1f}k"
        )
    return line
