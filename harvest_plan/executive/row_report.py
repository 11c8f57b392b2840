"""The report of a row harvest: one record per real fruit of the row, and totals that add up.

Every counter of :class:`RowReport` is a count over its ``fruits`` records (or, for
``n_contacts``, the length of ``contacts``); :meth:`RowReport.check` recomputes them and
``tests/executive/test_row_report.py`` proves it on a run. Times are simulated seconds on
the row clock unless named ``wall``.

Outcomes (:data:`ROW_OUTCOMES`, each real fruit gets exactly one, first match wins):

* ``harvested``: a map fruit matched to it (nearest real centre within 5 cm) was picked;
  such a record is ``reachable`` whatever the analysis below says (the run reached it, e.g.
  from the map's estimate of its centre, a few mm off, where the true centre's grasp from
  below touches a neighbour), so ``n_harvested <= n_reachable`` record by record;
* ``unreachable``: no arm has an IK grasp from below with a collision-free end-effector
  (the real scene, all fruit present) from any candidate stop of the row;
* ``not_reached``: reachable from some candidate stop, but no stop of the run came within
  :data:`~harvest_plan.executive.row_params.ARM_REACH_X_M` of it along the row (a run with
  fewer stops than the row needs);
* ``not_detected``: reachable, but no map fruit lies within 5 cm of it (every look missed it);
* ``avoided_uncertain``: only low-scoring detections found it: it was an obstacle, not a target;
* ``given_up``: a target of some stop, but no valid motion was found (the reason is the
  executive's: no collision-free grasp/insertion, no approach/drop path …);
* ``not_planned``: detected and certain, but the map (its estimate and its neighbours) gave no
  stop a free grasp of it, so no stop took it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan._io import write_json_atomic
from harvest_plan._validation import plural
from harvest_plan.exceptions import HarvestPlanError
from harvest_plan.executive.report import Contact
from harvest_plan.executive.report_builder import BREAKDOWN_FIELDS

__all__ = [
    "ROW_OUTCOMES",
    "RowArmSummary",
    "RowFruitRecord",
    "RowReport",
    "RowStopSummary",
    "arm_time_in",
    "mean_breakdown",
]

ROW_OUTCOMES = (
    "harvested",
    "unreachable",
    "not_reached",
    "not_detected",
    "avoided_uncertain",
    "given_up",
    "not_planned",
)
"""The closed set of outcomes (see the module docs)."""


@dataclass(frozen=True)
class RowFruitRecord:
    """One real fruit of the row.

    Attributes:
        ground_truth: Its name (``fruit_<i>``, i its index in the row).
        outcome: One of :data:`ROW_OUTCOMES`.
        stop: Stop it was picked at (harvested) or last attempted at (given up), else ``None``.
        arm: Arm that picked it (or last tried).
        reachable: Graspable by some arm from some candidate stop (the ``unreachable`` test).
        centre_row: (x, y, z) centre in the row frame, m.
        map_names: Map fruit matched to it.
        seen_at: Stops whose images found it.
        picked_at_s: Pick time (twist end), s.
        reason: Why it was not harvested (empty when harvested).
        history: The map records' histories, ``"stop k: event"``.
    """

    ground_truth: str
    outcome: str
    stop: int | None
    arm: str | None
    reachable: bool
    centre_row: tuple[float, float, float]
    map_names: tuple[str, ...] = ()
    seen_at: tuple[int, ...] = ()
    picked_at_s: float | None = None
    reason: str = ""
    history: tuple[str, ...] = ()


@dataclass(frozen=True)
class RowStopSummary:
    """One stop.

    Attributes:
        index: Stop number.
        x_m: Platform position, m.
        arrive_s: Arrival, s.
        travel_in_s: Travel to it, s.
        perceive_s: Settling and captures, s.
        work_s: Arm time there (last arm's end − first arm's start), s.
        leave_s: Departure, s.
        n_targets: Map fruit given to it.
        n_harvested: Records harvested there.
        n_new_after_look: New certain fruit that re-perception found there.
        busy_s: Per arm, motion time there, s.
        idle_s: Per arm, ``work_s − busy``, s.
        wall_s: Wall time spent there, s.
        n_occupied: Occupancy obstacles (boxes and blob spheres) of the last pass there
            (0: layer off).
        occupancy_wall_s: Wall time building the occupancy layer there, s.
        stow_s: Arm motion to a travel pose before leaving and back to the drop poses
            after arriving there (in ``work_s`` and ``busy_s``), s.
        travel_note: Why the arms left it parked although the planning scene expected a
            contact on the way (empty otherwise).
        n_rebalanced: Fruit handed from the arm that would have ended later to the other
            (``HarvestReport.n_rebalanced`` over its passes).
        n_replanned: Lower-arm cycles planned again around the upper arm instead of
            waiting for it (``HarvestReport.n_replanned`` over its passes).
        n_expected_unseen: Expected fruit beyond the map's frontier that its plan priced
            (:mod:`~harvest_plan.executive.unseen_load`; none are targets).
    """

    index: int
    x_m: float
    arrive_s: float
    travel_in_s: float
    perceive_s: float
    work_s: float
    leave_s: float
    n_targets: int
    n_harvested: int
    n_new_after_look: int
    busy_s: dict[str, float]
    idle_s: dict[str, float]
    wall_s: float
    n_occupied: int = 0
    occupancy_wall_s: float = 0.0
    stow_s: float = 0.0
    travel_note: str = ""
    n_rebalanced: int = 0
    n_replanned: int = 0
    n_expected_unseen: int = 0


@dataclass(frozen=True)
class RowArmSummary:
    """One arm over the row.

    Attributes:
        arm: Arm name.
        n_harvested: Records it harvested.
        busy_s: Motion time, s.
        parked_s: Time parked while the platform travelled, settled or captured, s.
        idle_s: ``makespan − busy − parked``, s (waiting for the planner, the other arm, or
            the other arm's last fruit at a stop).
    """

    arm: str
    n_harvested: int
    busy_s: float
    parked_s: float
    idle_s: float


@dataclass(frozen=True)
class RowReport:
    """The row harvest (see the module docs).

    Attributes:
        row_seed: Seed of the row.
        row_length_m: Row length, m.
        targets_source: ``"perception"`` or ``"ground-truth"``.
        mode: ``"dual-arm"`` or ``"single-arm"``.
        n_fruits: Records (real fruit of the row).
        n_reachable: Records with ``reachable``.
        n_harvested: Records ``harvested``.
        n_by_outcome: Records per outcome.
        n_contacts: ``len(contacts)``: audit contacts outside the target insertion.
        contacts: The contacts.
        n_stops: Stops made.
        n_map_fruit: Fruit in the fused map (certain and uncertain).
        n_false_map_fruit: Map fruit matched to no real fruit.
        makespan_s: Row clock at the end of the last stop's work, s.
        makespan_lower_bound_s: The assignment bound (``stop_planner.assignment_lower_bound_s``:
            HiGHS's proven integer dual bound, at least the LP relaxation) over the harvested
            fruit and visited stops with each fruit's shortest possible cycle, plus
            travel/settling/captures (the stop planner's module docs), s.
        makespan_ratio: ``makespan_s / makespan_lower_bound_s``.
        lower_bound_parts_s: ``{"platform": …, "arms_lp": …}``, s (``arms_lp``: the
            assignment bound, named for the LP it once was).
        time_per_fruit_s: ``makespan_s / n_harvested`` (``None``: nothing picked), s.
        breakdown_mean_s: Mean per harvested fruit: planning, approach (motion), insertion,
            twist, retreat, drop, wait, platform (travel + settle + capture time over the
            row / harvested) and stow (both arms' motion to and from travel poses /
            harvested), s. The sum is one arm's cycle per fruit; with both arms working at
            once, ``time_per_fruit_s`` is about half of it.
        harvest_rate_reachable: ``n_harvested / n_reachable``.
        stops: Per-stop figures.
        arms: Per-arm figures.
        wall_time_s: Wall time of the run and of this report, s (the preview is not in it).
        stage_wall_s: Wall time per stage, s: perceive, plan (stop planning and its
            coverage), execute (the stops' executive runs, their own audits included), audit
            (this report: the reachability of every real fruit and the bound).
        fruits: One record per real fruit, by index.
        params: The parameters (executive, row, platform).
    """

    row_seed: int
    row_length_m: float
    targets_source: str
    mode: str
    n_fruits: int
    n_reachable: int
    n_harvested: int
    n_by_outcome: dict[str, int]
    n_contacts: int
    contacts: tuple[Contact, ...]
    n_stops: int
    n_map_fruit: int
    n_false_map_fruit: int
    makespan_s: float
    makespan_lower_bound_s: float
    makespan_ratio: float | None
    lower_bound_parts_s: dict[str, float]
    time_per_fruit_s: float | None
    breakdown_mean_s: dict[str, float]
    harvest_rate_reachable: float
    stops: tuple[RowStopSummary, ...]
    arms: tuple[RowArmSummary, ...]
    wall_time_s: float
    stage_wall_s: dict[str, float]
    fruits: tuple[RowFruitRecord, ...]
    params: dict[str, Any] = field(default_factory=dict)

    def check(self) -> None:
        """Recompute every counter from the records; raise if one disagrees.

        Raises:
            HarvestPlanError: Naming the counter that does not add up.
        """
        recs = self.fruits
        want = {
            "n_fruits": len(recs),
            "n_reachable": sum(r.reachable for r in recs),
            "n_harvested": sum(r.outcome == "harvested" for r in recs),
            "n_contacts": len(self.contacts),
            "n_stops": len(self.stops),
        }
        for name, value in want.items():
            if getattr(self, name) != value:
                raise HarvestPlanError(
                    f"{name} = {getattr(self, name)} but the records say {value}"
                )
        by = {o: sum(r.outcome == o for r in recs) for o in ROW_OUTCOMES}
        if by != self.n_by_outcome or sum(by.values()) != len(recs):
            raise HarvestPlanError(f"n_by_outcome {self.n_by_outcome} != records {by}")
        if sum(s.n_harvested for s in self.stops) != self.n_harvested:
            raise HarvestPlanError("the stops' n_harvested do not add up to n_harvested")
        if sum(a.n_harvested for a in self.arms) != self.n_harvested:
            raise HarvestPlanError("the arms' n_harvested do not add up to n_harvested")
        if any(r.outcome not in ROW_OUTCOMES for r in recs):
            raise HarvestPlanError("an outcome is outside ROW_OUTCOMES")
        if any(r.outcome == "harvested" and not r.reachable for r in recs):
            raise HarvestPlanError("a harvested record is not reachable")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready mapping."""
        return asdict(self)

    def to_json(self, path: str | Path) -> Path:
        """Write the report atomically as indented JSON and return the path."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        return write_json_atomic(out, self.to_dict(), indent=2, default=float)

    def summary(self) -> str:
        """One line of headline numbers that agree with each other and the records."""
        per = "-" if self.time_per_fruit_s is None else f"{self.time_per_fruit_s:.2f}"
        ratio = "-" if self.makespan_ratio is None else f"{self.makespan_ratio:.3f}"
        pct = 100.0 * self.harvest_rate_reachable
        travel = sum(c.phase == "travel" for c in self.contacts)
        where = f" ({travel} while the platform travelled)" if travel else ""
        return (
            f"{self.mode} row (seed {self.row_seed}, {self.row_length_m:.1f} m, "
            f"{plural(self.n_stops, 'stop')}, {self.targets_source}): {self.n_harvested} of "
            f"{self.n_reachable} reachable fruit harvested ({pct:.1f}%), {self.n_fruits} in "
            f"the row; {plural(self.n_contacts, 'contact')}{where}; makespan "
            f"{self.makespan_s:.1f} s, "
            f"bound {self.makespan_lower_bound_s:.1f} s (ratio {ratio}), {per} s per fruit; "
            f"wall {self.wall_time_s:.1f} s"
        )


def arm_time_in(segments: Any, t0: float, t1: float) -> float:
    """Motion time (non-wait segments) of a timeline within ``[t0, t1]``, s."""
    total = 0.0
    for s in segments:
        if s.kind == "wait":
            continue
        a, b = max(s.t0_s, t0), min(s.t1_s, t1)
        if b > a:
            total += b - a
    return float(total)


def mean_breakdown(
    records: list[Any], platform_s: float, n_harvested: int, stow_s: float = 0.0
) -> dict[str, float]:
    """Mean per harvested fruit of each phase (executive records), the platform and stow, s."""
    keys = BREAKDOWN_FIELDS
    out = dict.fromkeys([*keys, "platform", "stow"], 0.0)
    if not records or n_harvested == 0:
        return out
    vals = np.array([[getattr(f, a) for a in keys.values()] for f in records])
    out.update({k: float(v) for k, v in zip(keys, vals.mean(axis=0), strict=True)})
    out["platform"] = platform_s / n_harvested
    out["stow"] = stow_s / n_harvested
    return out
