"""Building the run's JSON-ready report: one record per target, then the totals.

Times in s (simulated unless named wall), positions in ``world``, m.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from harvest_plan.executive.arm_configuration import ARMS
from harvest_plan.executive.cycle import Cycle
from harvest_plan.executive.params import ExecutiveParams, Target
from harvest_plan.executive.reachability import Reachability
from harvest_plan.executive.report import ArmSummary, Contact, FruitRecord, HarvestReport
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.scene.scene import Scene, Sphere

__all__ = ["BREAKDOWN_FIELDS", "FruitRecorder", "RunStats", "build_report"]

BREAKDOWN_FIELDS = {
    "planning": "planning_booked_s",
    "motion": "approach_s",
    "insertion": "insertion_s",
    "twist": "twist_s",
    "retreat": "retreat_s",
    "drop": "drop_s",
    "wait": "wait_s",
}
"""Report breakdown key → the :class:`FruitRecord` field it averages."""


@dataclass
class RunStats:
    """Counters of a run.

    Attributes:
        overlaps: Lower-arm cycles whose swept volume met the upper arm's.
        waits: Lower-arm cycles delayed for the upper arm.
        wait_other: Per arm, time waited for the other arm, s.
        wait_plan: Per arm, time waited for its planner, s.
        rebalanced: Fruit handed from the busier arm to the other (``_rebalance``).
        replanned: Lower-arm cycles planned again around the upper arm instead of waiting.
    """

    overlaps: int = 0
    waits: int = 0
    wait_other: dict[str, float] = field(default_factory=lambda: dict.fromkeys(ARMS, 0.0))
    wait_plan: dict[str, float] = field(default_factory=lambda: dict.fromkeys(ARMS, 0.0))
    rebalanced: int = 0
    replanned: int = 0


@dataclass(frozen=True)
class FruitRecorder:
    """Builds the record of each target of one run.

    Attributes:
        truth: The ground-truth scene (for the localisation error).
        gt: Target name → ground-truth fruit name.
        reach: Target name → arms that reach it.
        planner: The configured planner (reported when no cycle was solved).
    """

    truth: Scene
    gt: Mapping[str, str]
    reach: Mapping[str, tuple[str, ...]]
    planner: str

    def record(
        self,
        target: Target,
        arm: str | None,
        outcome: str,
        reason: str,
        *,
        cycle: Cycle | None = None,
        t0: float | None = None,
        t_picked: float | None = None,
        wait_s: float = 0.0,
        planning_time_s: float = 0.0,
        planning_booked_s: float = 0.0,
        plan_attempts: int = 0,
    ) -> FruitRecord:
        """The record of one target.

        Args:
            target: The target.
            arm: Arm it was assigned to (``None`` if unreachable).
            outcome: ``"harvested"``, ``"skipped"`` or ``"unreachable"``.
            reason: Why it was not harvested.
            cycle: The harvested cycle (fills in the motion times and the grasp).
            t0: Cycle start, s.
            t_picked: Pick time (twist end), s.
            wait_s: Time the cycle waited for its planner and the other arm, s.
            planning_time_s: Wall time spent on a target without a cycle, s.
            planning_booked_s: Planning time placed on the simulated timeline, s.
            plan_attempts: Planner calls on a target without a cycle.
        """
        name = self.gt.get(target.name)
        err = None
        if name is not None and name in set(self.truth.names):
            err = float(np.linalg.norm(self.truth.get(name).position - target.centre_world))
        base = FruitRecord(
            target=target.name,
            ground_truth=name,
            centre_world=(
                float(target.centre_world[0]),
                float(target.centre_world[1]),
                float(target.centre_world[2]),
            ),
            radius_m=float(target.radius_m),
            localisation_error_m=err,
            reachable_by=self.reach.get(target.name, ()),
            arm=arm,
            outcome=outcome,
            reason=reason,
            planning_time_s=planning_time_s,
            planning_booked_s=planning_booked_s,
            plan_attempts=plan_attempts,
            planner=self.planner,
        )
        if cycle is None:
            return base
        m = cycle.motion
        return replace(
            base,
            ik_branch=m.ik_branch,
            q_grasp=tuple(float(v) for v in m.q_grasp),
            planning_time_s=cycle.planning_time_s,
            approach_s=cycle.approach.duration_s,
            insertion_s=m.insertion.duration_s,
            twist_s=m.twist.duration_s,
            retreat_s=m.retreat.duration_s,
            drop_s=cycle.drop.duration_s,
            wait_s=wait_s,
            t_start_s=t0,
            t_picked_s=t_picked,
            t_end_s=(t0 or 0.0) + cycle.duration_s,
            validated=True,
            plan_attempts=cycle.attempts,
            planner=cycle.planners,
        )


def _breakdown(harvested: Sequence[FruitRecord]) -> dict[str, float]:
    """Mean time per phase of the harvested fruits, s (zeros if none)."""
    if not harvested:
        return dict.fromkeys(BREAKDOWN_FIELDS, 0.0)
    vals = np.array([[getattr(f, a) for a in BREAKDOWN_FIELDS.values()] for f in harvested])
    return {k: float(v) for k, v in zip(BREAKDOWN_FIELDS, vals.mean(axis=0), strict=True)}


def build_report(
    params: ExecutiveParams,
    truth: Scene,
    reachability: Reachability,
    targets: Sequence[Target],
    records: Mapping[str, FruitRecord],
    timelines: Mapping[str, ArmTimeline],
    stats: RunStats,
    contacts: list[Contact],
    n_samples: int,
    wall: float,
    source: str,
    seed: int | None,
) -> HarvestReport:
    """The run's report.

    Args:
        params: Executive parameters (stated in the report).
        truth: The ground-truth scene; its ``fruit*`` spheres are the fruits.
        reachability: Reachability queries (for the harvest rates' denominators).
        targets: Targets in harvest order.
        records: Target name → its record.
        timelines: Per-arm timelines.
        stats: Run counters.
        contacts: Audit contacts (the first 50 are kept).
        n_samples: Audit sample count.
        wall: Wall time of the run, s.
        source: ``"ground-truth"`` or ``"perception"``.
        seed: Orchard seed.
    """
    fruits = tuple(records[t.name] for t in targets)
    harvested = [f for f in fruits if f.outcome == "harvested"]
    n_h = len(harvested)
    # Reachability of the ground truth (the denominator of the harvest rate).
    truth_fruits = [
        o for o in truth.objects if isinstance(o, Sphere) and o.name.startswith("fruit")
    ]
    reach_truth = {
        o.name: reachability.reachable_by(o.position, o.radius_m, o.name, truth)
        for o in truth_fruits
    }
    reachable_arm = {n for n, r in reach_truth.items() if r}
    reachable = {
        o.name
        for o in truth_fruits
        if reachability.ee_reachable_by(o.position, o.radius_m, o.name, truth)
    } | reachable_arm
    harvested_truth = {f.ground_truth for f in harvested if f.ground_truth}
    makespan = max(tl.end_s for tl in timelines.values())
    first_plan = {
        a: next((f.planning_booked_s for f in harvested if f.arm == a), 0.0) for a in ARMS
    }
    single = sum(f.cycle_s for f in harvested) + max(first_plan.values(), default=0.0)
    arms = tuple(
        ArmSummary(
            arm=a,
            n_assigned=sum(1 for f in fruits if f.arm == a),
            n_harvested=sum(1 for f in harvested if f.arm == a),
            busy_s=float(
                sum(s.trajectory.duration_s for s in timelines[a].segments if s.kind != "wait")
            ),
            wait_planning_s=float(stats.wait_plan[a]),
            wait_other_arm_s=float(stats.wait_other[a]),
            end_s=float(timelines[a].end_s),
        )
        for a in ARMS
    )
    params_out = asdict(params)
    params_out["drop_tip_world"] = {k: list(v) for k, v in params.drop_tip_world.items()}
    return HarvestReport(
        orchard_seed=seed,
        targets_source=source,
        mode="dual-arm" if params.dual_arm else "single-arm",
        n_fruits=len(truth_fruits),
        n_targets=len(targets),
        n_false_targets=sum(1 for f in fruits if f.ground_truth is None),
        n_reachable=len(reachable),
        n_reachable_arm=len(reachable_arm),
        n_harvested=n_h,
        harvest_rate_reachable=(
            len(harvested_truth & reachable) / len(reachable) if reachable else 0.0
        ),
        harvest_rate_reachable_arm=(
            len(harvested_truth & reachable_arm) / len(reachable_arm) if reachable_arm else 0.0
        ),
        makespan_s=float(makespan),
        time_per_fruit_s=float(makespan / n_h) if n_h else None,
        single_arm_makespan_s=float(single),
        single_arm_time_per_fruit_s=float(single / n_h) if n_h else None,
        breakdown_mean_s=_breakdown(harvested),
        all_paths_validated=all(f.validated for f in harvested),
        n_contacts=len(contacts),
        contacts=tuple(contacts[:50]),
        n_audit_samples=n_samples,
        n_swept_overlaps=int(stats.overlaps),
        n_lower_waits=int(stats.waits),
        n_rebalanced=int(stats.rebalanced),
        n_replanned=int(stats.replanned),
        wall_time_s=float(wall),
        arms=arms,
        fruits=fruits,
        params=params_out,
    )
