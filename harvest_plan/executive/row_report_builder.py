"""The row report assembled from a finished row run (one record per real fruit)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict

import numpy as np

from harvest_plan.executive.arm_configuration import ARMS
from harvest_plan.executive.fruit_map import MapRecord
from harvest_plan.executive.row_params import ARM_REACH_X_M
from harvest_plan.executive.row_report import (
    ROW_OUTCOMES,
    RowArmSummary,
    RowFruitRecord,
    RowReport,
    RowStopSummary,
    arm_time_in,
    mean_breakdown,
)
from harvest_plan.executive.row_run import RowRun

__all__ = ["build_row_report"]


def build_row_report(
    run: RowRun,
    reach: Mapping[int, tuple[str, ...]],
    bound: tuple[float, float, float],
    targets_source: str,
    wall_start: float,
) -> RowReport:
    """The run's :class:`~harvest_plan.executive.row_report.RowReport`, checked.

    Args:
        run: The finished run.
        reach: Row fruit index → arms that reach it from some stop (``RowHarvester.reachable``).
        bound: ``(makespan lower bound, non-overlap time, arms part)``, s
            (``RowHarvester.lower_bound_s``).
        targets_source: Where the targets came from (``"perception"`` or ``"ground-truth"``).
        wall_start: ``time.perf_counter()`` when the report's work (reachability, bound)
            started; its wall time counts as the audit stage.
    """
    w_report = wall_start
    rp = run.row_params
    fruits, n_false = _fruit_records(run, reach)
    harvested = [f for f in fruits if f.outcome == "harvested"]
    n_h = len(harvested)
    makespan = run.makespan_s
    lb, fixed, lp = bound
    parked = sum(st.travel_in_s + st.perceive_s for st in run.stops)
    stops = _stop_summaries(run, harvested)
    arms = _arm_summaries(run, harvested, parked)
    picked_exec = [
        f
        for st in run.stops
        for _, res in st.runs
        for f in res.report.fruits
        if f.outcome == "harvested" and run.truth_of.get(f.target) in run.picked
    ]
    n_reach = sum(f.reachable for f in fruits)
    params = {
        "executive": {k: v for k, v in asdict(run.params).items() if k != "drop_tip_world"},
        "row": asdict(run.row.params),
        "harvest": asdict(rp),
    }
    rep = RowReport(
        row_seed=run.row.params.seed,
        row_length_m=run.row.length_m,
        targets_source=targets_source,
        mode="dual-arm" if run.params.dual_arm else "single-arm",
        n_fruits=len(fruits),
        n_reachable=n_reach,
        n_harvested=n_h,
        n_by_outcome={o: sum(f.outcome == o for f in fruits) for o in ROW_OUTCOMES},
        n_contacts=len(run.contacts),
        contacts=tuple(run.contacts),
        n_stops=len(run.stops),
        n_map_fruit=len(run.fruit_map),
        n_false_map_fruit=n_false,
        makespan_s=makespan,
        makespan_lower_bound_s=lb,
        makespan_ratio=makespan / lb if lb > 0 else None,
        lower_bound_parts_s={"platform": fixed, "arms_lp": lp},
        time_per_fruit_s=makespan / n_h if n_h else None,
        breakdown_mean_s=mean_breakdown(
            picked_exec, parked, n_h, sum(st.stow_s for st in run.stops)
        ),
        harvest_rate_reachable=n_h / n_reach if n_reach else 0.0,
        stops=tuple(stops),
        arms=tuple(arms),
        wall_time_s=run.wall_s + time.perf_counter() - w_report,
        stage_wall_s={**run.stage_wall_s, "audit": time.perf_counter() - w_report},
        fruits=tuple(fruits),
        params=params,
    )
    rep.check()
    return rep


def _fruit_records(
    run: RowRun, reach: Mapping[int, tuple[str, ...]]
) -> tuple[list[RowFruitRecord], int]:
    """One record per real fruit of the row, and the number of false map fruit."""
    g = run.row.geometry
    fmap = run.fruit_map
    rp = run.row_params
    # Map records never matched during the run: nearest real fruit within match_m.
    assoc: dict[int, list[MapRecord]] = {}
    n_false = 0
    for rec in fmap.records:
        i = run.truth_of.get(rec.name)
        if i is None:
            d = np.linalg.norm(g.fruit_centre - rec.centre_row, axis=1)
            j = int(np.argmin(d))
            i = j if d[j] <= rp.match_m else None
        if i is None:
            n_false += 1
            continue
        assoc.setdefault(i, []).append(rec)
    exec_records = {
        (k, f.target): f
        for st in run.stops
        for _, res in st.runs
        for f in res.report.fruits
        for k in [st.index]
    }
    visited = [st.x_m for st in run.stops]
    fruits: list[RowFruitRecord] = []
    for i in range(g.n_fruits):
        recs = assoc.get(i, [])
        tries = [a for r in recs for a in run.attempts.get(r.name, [])]
        stop_i: int | None = None
        arm_i: str | None = None
        t_i: float | None = None
        if i in run.picked:
            stop_i, arm_i, t_i, _ = run.picked[i]
            outcome, why = "harvested", ""
        elif not reach[i]:
            outcome = "unreachable"
            why = "no arm has a free-end-effector IK grasp from any stop"
        elif all(abs(g.fruit_centre[i, 0] - x) > ARM_REACH_X_M for x in visited):
            outcome = "not_reached"
            why = f"no stop of the run was within {ARM_REACH_X_M} m of it along the row"
        elif not recs:
            outcome, why = "not_detected", "never detected"
        elif all(r.uncertain for r in recs):
            outcome, why = "avoided_uncertain", "only low-scoring detections"
        elif tries:
            stop_i, _, why = tries[-1]
            outcome = "given_up"
            arm_i = next(
                (
                    exec_records[(stop_i, r.name)].arm
                    for r in recs
                    if (stop_i, r.name) in exec_records
                ),
                None,
            )
        else:
            outcome, why = "not_planned", "the map gave no stop a free grasp of it"
        fruits.append(
            RowFruitRecord(
                ground_truth=f"fruit_{i}",
                outcome=outcome,
                stop=stop_i,
                arm=arm_i,
                reachable=bool(reach[i]) or outcome == "harvested",
                centre_row=(
                    float(g.fruit_centre[i, 0]),
                    float(g.fruit_centre[i, 1]),
                    float(g.fruit_centre[i, 2]),
                ),
                map_names=tuple(r.name for r in recs),
                seen_at=tuple(sorted({s for r in recs for s in r.seen_at})),
                picked_at_s=t_i,
                reason=why,
                history=tuple(f"stop {s}: {e}" for r in recs for s, e in r.history),
            )
        )
    return fruits, n_false


def _stop_summaries(run: RowRun, harvested: list[RowFruitRecord]) -> list[RowStopSummary]:
    """Per stop: times, counts and each arm's busy and idle time there."""
    rp = run.row_params
    stops: list[RowStopSummary] = []
    for st in run.stops:
        busy = {
            a: arm_time_in(run.timelines[a].segments, st.work_start_s, st.leave_s) for a in ARMS
        }
        work = (
            st.leave_s
            - st.work_start_s
            - (st.perceive_s - rp.platform.settle_s - rp.platform.capture_s)
        )
        stops.append(
            RowStopSummary(
                index=st.index,
                x_m=st.x_m,
                arrive_s=st.arrive_s,
                travel_in_s=st.travel_in_s,
                perceive_s=st.perceive_s,
                work_s=work,
                leave_s=st.leave_s,
                n_targets=len(st.targets),
                n_harvested=sum(1 for f in harvested if f.stop == st.index),
                n_new_after_look=st.n_new_after_look,
                busy_s=busy,
                idle_s={a: work - busy[a] for a in ARMS},
                wall_s=st.wall_s,
                n_occupied=st.n_occupied,
                occupancy_wall_s=st.occupancy_wall_s,
                stow_s=st.stow_s,
                travel_note=st.travel_note,
                n_rebalanced=sum(res.report.n_rebalanced for _, res in st.runs),
                n_replanned=sum(res.report.n_replanned for _, res in st.runs),
                n_expected_unseen=st.n_expected_unseen,
            )
        )
    return stops


def _arm_summaries(
    run: RowRun, harvested: list[RowFruitRecord], parked: float
) -> list[RowArmSummary]:
    """Per arm over the whole row: fruit, busy, parked and idle time, s."""
    makespan = run.makespan_s
    arms: list[RowArmSummary] = []
    for a in ARMS:
        total_busy = arm_time_in(run.timelines[a].segments, 0.0, makespan)
        arms.append(
            RowArmSummary(
                arm=a,
                n_harvested=sum(1 for f in harvested if f.arm == a),
                busy_s=total_busy,
                parked_s=parked,
                idle_s=makespan - total_busy - parked,
            )
        )
    return arms
