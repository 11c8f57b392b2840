"""The reference paper's Table 3, from many seeded runs: per target, PathPlan / Harvest / Sum.

Yoshida et al. (2022), Table 3, gives one run per planner and target: PathPlan (planning time),
Harvest (time to execute the harvest motion) and their Sum. Here every cell is ``median / p95``
over all runs of that planner on that target's problems, a ``clearance`` row gives a lower bound
on the smallest robot–obstacle distance along the path (``median / p5``, mm: how close the arm
came to fruit and branches, measured on the conservative capsules, so it reads 0 where they touch
although the exact meshes are apart) and a ``solved`` row counts the runs that returned a
validated path to the goal.

- PathPlan is taken over every run (a failed run still spent its time).
- Harvest and Sum are taken over the runs that returned a path; a planner that solved none shows
  ``—``.

Each metric's row label says its statistics ("median / p95", clearance "median / p5"), and the
table ends with a footer (:data:`TABLE_FOOTER`) that says what PathPlan includes: the planner's
solve call **plus path simplification**. The Planner Arena database of the same sweep
(``benchmark.db``, ``ompl_logs/``) follows OMPL's names instead: its ``time`` is the solve call
alone, ``simplification time`` the simplification, and ``path plan time`` the table's PathPlan.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from harvest_plan.bench.records import RunRecord

__all__ = ["TABLE_FOOTER", "Summary", "estimate_sweep_time_s", "format_table", "summarise"]

TABLE_FOOTER = textwrap.fill(
    "Cells: median / p95 over the seeded runs of each planner on each target (clearance: "
    "median / p5, the close calls). PathPlan = the planner's solve call + path simplification, "
    "over every run (a failed run still spent its time); Harvest = the path's execution time "
    "after time-parameterisation (URDF velocity limits, 5 rad/s^2 for every joint) and Sum = "
    "PathPlan + Harvest, over the runs that returned a "
    "path; clearance = a lower bound on the smallest robot-obstacle distance along the path "
    "(the conservative capsule model, so 0 where the capsules touch though the meshes are apart; "
    "every solved path passed the exact check). The Planner Arena "
    "database (benchmark.db, ompl_logs/) uses OMPL's names: its `time` is the solve call only "
    "(planning, no simplification), `simplification time` the simplification and `path plan "
    "time` this table's PathPlan.",
    width=100,
)
"""The note printed under :func:`format_table`'s table (Markdown: a blank line, then text)."""


@dataclass(frozen=True)
class Summary:
    """Statistics of one planner on one target.

    Attributes:
        target: Target label.
        planner: Planner label.
        n_runs: Runs.
        n_solved: Runs that returned a path to the goal.
        n_validated: Solved runs whose path passed the exact-model check (``None`` verdicts do
            not count).
        path_plan_median_s: Median PathPlan over all runs, s.
        path_plan_p95_s: 95th percentile of PathPlan over all runs, s.
        harvest_median_s: Median execution time over solved runs, s (NaN if none).
        harvest_p95_s: 95th percentile execution time over solved runs, s (NaN if none).
        sum_median_s: Median Sum over solved runs, s (NaN if none).
        sum_p95_s: 95th percentile Sum over solved runs, s (NaN if none).
        clearance_median_m: Median of the runs' smallest clearance along the path (solved
            runs), m (NaN if unknown).
        clearance_p5_m: Its 5th percentile (the close calls), m.
    """

    target: str
    planner: str
    n_runs: int
    n_solved: int
    n_validated: int
    path_plan_median_s: float
    path_plan_p95_s: float
    harvest_median_s: float
    harvest_p95_s: float
    sum_median_s: float
    sum_p95_s: float
    clearance_median_m: float = math.nan
    clearance_p5_m: float = math.nan

    @property
    def success_rate(self) -> float:
        """``n_solved / n_runs``."""
        return self.n_solved / self.n_runs if self.n_runs else math.nan


def _stats(values: Sequence[float], q: float = 95) -> tuple[float, float]:
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return math.nan, math.nan
    return float(np.median(v)), float(np.percentile(v, q))


def _ordered(items: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(items))


def summarise(records: Iterable[RunRecord]) -> list[Summary]:
    """One :class:`Summary` per (target, planner), targets and planners in first-seen order."""
    recs = list(records)
    out: list[Summary] = []
    for target in _ordered(r.target for r in recs):
        of_target = [r for r in recs if r.target == target]
        for planner in _ordered(r.planner for r in recs):
            runs = [r for r in of_target if r.planner == planner]
            if not runs:
                continue
            solved = [r for r in runs if r.has_path]
            pp = _stats([r.path_plan_s for r in runs])
            hv = _stats([r.execution_time_s for r in solved])
            sm = _stats([r.sum_s for r in solved])
            cl = _stats([r.min_clearance_m for r in solved], q=5)
            out.append(
                Summary(
                    target=target,
                    planner=planner,
                    n_runs=len(runs),
                    n_solved=len(solved),
                    n_validated=sum(1 for r in solved if r.validated),
                    path_plan_median_s=pp[0],
                    path_plan_p95_s=pp[1],
                    harvest_median_s=hv[0],
                    harvest_p95_s=hv[1],
                    sum_median_s=sm[0],
                    sum_p95_s=sm[1],
                    clearance_median_m=cl[0],
                    clearance_p5_m=cl[1],
                )
            )
    return out


def _cell(median: float, p95: float) -> str:
    if not math.isfinite(median):
        return "—"
    return f"{_num(median)} / {_num(p95)}"


def _num(x: float) -> str:
    if x >= 100:
        return f"{x:.0f}"
    if x >= 1:
        return f"{x:.2f}"
    return f"{x:.3f}"


def format_table(
    records: Iterable[RunRecord],
    *,
    planners: Sequence[str] | None = None,
    footer: bool = True,
) -> str:
    """The Table 3 layout as a Markdown table: rows per target and metric, a column per planner.

    Args:
        records: Runs of a sweep.
        planners: Column order (default: first-seen order).
        footer: Append :data:`TABLE_FOOTER` (what the cells and PathPlan mean, and how
            PathPlan maps to the Planner Arena database's ``time``) after a blank line.

    Returns:
        The table text; time cells are ``median / p95`` in seconds, clearance cells
        ``median / p5`` in mm, ``solved`` cells ``solved/runs``; each row label says so.
    """
    summaries = summarise(records)
    cols = list(planners) if planners is not None else _ordered(s.planner for s in summaries)
    by_key = {(s.target, s.planner): s for s in summaries}
    header = ["Target", "", *cols]
    rows: list[list[str]] = []
    for target in _ordered(s.target for s in summaries):
        metrics: list[tuple[str, list[str]]] = [
            ("PathPlan [s] median / p95", []),
            ("Harvest [s] median / p95", []),
            ("Sum [s] median / p95", []),
            ("clearance [mm] median / p5", []),
            ("solved / runs", []),
        ]
        for p in cols:
            s = by_key.get((target, p))
            if s is None:
                for _, cells in metrics:
                    cells.append("")
                continue
            metrics[0][1].append(_cell(s.path_plan_median_s, s.path_plan_p95_s))
            metrics[1][1].append(_cell(s.harvest_median_s, s.harvest_p95_s))
            metrics[2][1].append(_cell(s.sum_median_s, s.sum_p95_s))
            metrics[3][1].append(
                "—"
                if not math.isfinite(s.clearance_median_m)
                else f"{1e3 * s.clearance_median_m:.0f} / {1e3 * s.clearance_p5_m:.0f}"
            )
            metrics[4][1].append(f"{s.n_solved}/{s.n_runs}")
        for i, (name, cells) in enumerate(metrics):
            rows.append([target if i == 0 else "", name, *cells])
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = [
        "| " + " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + " |",
        "|" + "|".join("-" * (w + 2) for w in widths) + "|",
    ]
    lines += [
        "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |" for r in rows
    ]
    if footer:
        lines += ["", TABLE_FOOTER]
    return "\n".join(lines)


def estimate_sweep_time_s(
    records: Iterable[RunRecord],
    *,
    n_problems: int,
    n_runs: int,
    workers: int,
    planners: Sequence[str] | None = None,
) -> dict[str, float]:
    """Extrapolate a sweep's wall-clock time from measured runs.

    Each planner's mean per-run worker time (``RunRecord.wall_time_s``: planning,
    simplification, validation and time-parameterisation) times ``n_problems * n_runs``, divided
    by ``workers`` (perfect load balance; worker start-up and report writing not included).

    Args:
        records: Measured runs (a subset of the sweep).
        n_problems: Problems of the full sweep.
        n_runs: Seeded runs per planner per problem of the full sweep.
        workers: Parallel workers of the full sweep.
        planners: Planners of the full sweep (default: those in ``records``).

    Returns:
        Seconds per planner, plus ``"total"``.

    Raises:
        ValueError: A planner has no measured run with a wall time.
    """
    recs = list(records)
    names = list(planners) if planners is not None else _ordered(r.planner for r in recs)
    out: dict[str, float] = {}
    for p in names:
        walls = [r.wall_time_s for r in recs if r.planner == p and math.isfinite(r.wall_time_s)]
        if not walls:
            raise ValueError(f"no measured run of planner {p!r} to extrapolate from")
        out[p] = float(np.mean(walls)) * n_problems * n_runs / max(workers, 1)
    out["total"] = sum(out.values())
    return out
