"""JSON report of a simulated harvest: per-fruit records, per-arm summaries, the totals.

Every time is simulated execution time in seconds (what the robot would take), except
``planning_time_s`` and ``wall_time_s``, which are measured wall-clock seconds of this
machine's computation. Planning is also placed on the simulated timeline (an arm that waits
for its planner waits in simulated time too) as ``planning_booked_s``: the wall time, or in a
reproducible run a fixed time per planner call; the breakdown's ``planning`` averages that.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from harvest_plan._io import write_json_atomic
from harvest_plan._validation import plural

__all__ = ["ArmSummary", "Contact", "FruitRecord", "HarvestReport"]

OUTCOMES = ("harvested", "skipped", "unreachable", "unassigned")
"""``harvested``; ``skipped`` (reachable but no valid motion/plan within the give-up time, with
the reason); ``unreachable`` (no arm has a collision-free IK grasp); ``unassigned`` (the run was
limited to fewer fruits)."""


@dataclass(frozen=True)
class FruitRecord:
    """What happened to one target.

    Attributes:
        target: Target name (a ``fruit_<i>`` scene name, or ``target_<k>`` for perception).
        ground_truth: Name of the orchard fruit the target was matched to (``None`` if none).
        centre_world: Target centre used for the grasp, ``world``, m.
        radius_m: Target radius, m.
        localisation_error_m: Distance target → matched ground-truth centre, m.
        reachable_by: Arms with a collision-free IK grasp of the ground-truth fruit.
        arm: Arm that was assigned the target.
        outcome: One of :data:`OUTCOMES`.
        reason: Why it was skipped or unreachable (empty when harvested).
        ik_branch: Closed-form IK branch of the grasp (0-7).
        q_grasp: Arm configuration at the grasp, rad.
        planner: Planner name used for the approach and drop motions.
        planning_time_s: Wall time spent solving and planning this fruit, s.
        planning_booked_s: Planning time placed on the simulated timeline, s: the wall time,
            or in a reproducible run ``ExecutiveParams.planning_time_s`` per planner call.
        approach_s: Drop/park pose → pre-grasp motion, s.
        insertion_s: Straight insertion, s.
        twist_s: Twist, s.
        retreat_s: Straight retreat, s.
        drop_s: Pre-grasp → drop pose motion, s.
        wait_s: Time the arm waited before this fruit's approach (for its planner or for the
            other arm), s.
        t_start_s: Simulated time the approach started, s.
        t_picked_s: Simulated time the twist ended, s.
        t_end_s: Simulated time the drop motion ended, s.
        validated: Every path of this fruit's cycle passed the exact-model check.
        plan_attempts: Approach/drop planner calls made for this fruit.
    """

    target: str
    ground_truth: str | None
    centre_world: tuple[float, float, float]
    radius_m: float
    localisation_error_m: float | None
    reachable_by: tuple[str, ...]
    arm: str | None
    outcome: str
    reason: str = ""
    ik_branch: int | None = None
    q_grasp: tuple[float, ...] | None = None
    planner: str = ""
    planning_time_s: float = 0.0
    planning_booked_s: float = 0.0
    approach_s: float = 0.0
    insertion_s: float = 0.0
    twist_s: float = 0.0
    retreat_s: float = 0.0
    drop_s: float = 0.0
    wait_s: float = 0.0
    t_start_s: float | None = None
    t_picked_s: float | None = None
    t_end_s: float | None = None
    validated: bool = False
    plan_attempts: int = 0

    @property
    def cycle_s(self) -> float:
        """Execution time of this fruit's cycle (motions, no waiting), s."""
        return self.approach_s + self.insertion_s + self.twist_s + self.retreat_s + self.drop_s


@dataclass(frozen=True)
class ArmSummary:
    """One arm over the run.

    Attributes:
        arm: Arm name.
        n_assigned: Targets assigned to it.
        n_harvested: Fruits it picked.
        busy_s: Time it spent moving or twisting, s.
        wait_planning_s: Time it stood still waiting for its planner, s.
        wait_other_arm_s: Time it stood still so as not to meet the other arm, s.
        end_s: When it finished its last motion, s.
    """

    arm: str
    n_assigned: int
    n_harvested: int
    busy_s: float
    wait_planning_s: float
    wait_other_arm_s: float
    end_s: float


@dataclass(frozen=True)
class Contact:
    """A contact found by the final audit of the executed run (exact meshes).

    Attributes:
        t_s: Simulated time of the first sample in contact, s.
        kind: ``"arm-arm"``, ``"self"``, ``"arm-fruit"``, ``"arm-trellis"`` or ``"arm-body"``.
        pair: The two names in contact (link or object names).
        phase: ``"work"`` (the arms' motions at a stop) or ``"travel"`` (the parked robot
            while the platform moves between stops).
    """

    t_s: float
    kind: str
    pair: tuple[str, str]
    phase: str = "work"


@dataclass(frozen=True)
class HarvestReport:
    """The whole run.

    Attributes:
        orchard_seed: Seed of the orchard stop (``None`` if unknown).
        targets_source: ``"ground-truth"`` or ``"perception"``.
        mode: ``"dual-arm"`` or ``"single-arm"`` (the upper arm only moves when the lower is
            parked, and vice versa).
        n_fruits: Fruits in the orchard stop.
        n_targets: Targets given to the executive.
        n_false_targets: Targets mapped to no ground-truth fruit (the demo's perception mode
            maps a target to the nearest unclaimed fruit within 5 cm, so these are perceived
            fruit that are not there; 0 with ground-truth targets).
        n_reachable: Ground-truth fruits that are *reachable*: some arm has an IK solution of
            the grasp whose end-effector touches nothing but the fruit (the issue's
            definition; the rest of the arm may collide).
        n_reachable_arm: Ground-truth fruits some arm can grasp with the whole robot
            collision-free (the other arm at its drop pose) — a stricter count.
        n_harvested: Targets picked.
        harvest_rate_reachable: Fraction of the ``n_reachable`` fruits that were picked.
        harvest_rate_reachable_arm: Fraction of the ``n_reachable_arm`` fruits that were
            picked.
        makespan_s: Simulated time from the start to the last arm's last motion, s.
        time_per_fruit_s: ``makespan_s / n_harvested``, s (``None`` if nothing was picked).
        single_arm_makespan_s: Makespan of the same fruit cycles done one at a time (one arm
            moving at a time, no overlap of planning with the other arm), s.
        single_arm_time_per_fruit_s: ``single_arm_makespan_s / n_harvested``, s (``None`` if
            nothing was picked).
        breakdown_mean_s: Mean per harvested fruit of planning, approach ("motion"),
            insertion, twist, retreat, drop and wait times, s.
        all_paths_validated: Every executed path passed the exact-model check.
        n_contacts: Contacts the final audit found outside the target insertion.
        contacts: The first contacts found (at most 50).
        n_audit_samples: Full-robot configurations checked by the audit.
        n_swept_overlaps: Lower-arm cycles whose swept volume could meet the upper arm's
            (those were checked in time against the upper arm's motion).
        n_lower_waits: Lower-arm cycles delayed to let the upper arm pass.
        n_rebalanced: Fruit handed from the busier arm to the other after the first
            schedule, because that ended the stop earlier (``ExecutiveParams.rebalance_moves``).
        n_replanned: Lower-arm cycles that would have waited long for the upper arm, planned
            again with the upper arm where it was in the way
            (``ExecutiveParams.replan_around_upper``).
        wall_time_s: Wall time of the run (planning, timing, audit), s.
        arms: Per-arm summaries.
        fruits: Per-target records, in harvest order.
        params: The executive's parameters.
    """

    orchard_seed: int | None
    targets_source: str
    mode: str
    n_fruits: int
    n_targets: int
    n_reachable: int
    n_reachable_arm: int
    n_harvested: int
    harvest_rate_reachable: float
    harvest_rate_reachable_arm: float
    makespan_s: float
    time_per_fruit_s: float | None
    single_arm_makespan_s: float
    single_arm_time_per_fruit_s: float | None
    breakdown_mean_s: dict[str, float]
    all_paths_validated: bool
    n_contacts: int
    contacts: tuple[Contact, ...]
    n_audit_samples: int
    n_swept_overlaps: int
    n_lower_waits: int
    n_rebalanced: int
    n_replanned: int
    wall_time_s: float
    arms: tuple[ArmSummary, ...]
    fruits: tuple[FruitRecord, ...]
    n_false_targets: int = 0
    params: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready mapping (tuples become lists)."""
        return asdict(self)

    def to_json(self, path: str | Path) -> Path:
        """Write the report as indented JSON (parents created) and return the path.

        The file is written atomically (a temporary file, then ``os.replace``): it is the
        whole report or, if anything fails, left as it was; NaN is refused (ValueError).
        """
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        return write_json_atomic(out, self.to_dict(), indent=2, default=float)

    def summary(self) -> str:
        """A few human-readable lines with the headline numbers."""
        b = self.breakdown_mean_s
        per = "-" if self.time_per_fruit_s is None else f"{self.time_per_fruit_s:.2f}"
        per1 = (
            "-"
            if self.single_arm_time_per_fruit_s is None
            else f"{self.single_arm_time_per_fruit_s:.2f}"
        )
        return (
            f"{self.mode}, targets from {self.targets_source}: "
            f"{plural(self.n_harvested, 'fruit', 'fruits')} harvested; "
            f"{100 * self.harvest_rate_reachable:.1f}% of the {self.n_reachable} "
            f"reachable (IK + free end-effector), {100 * self.harvest_rate_reachable_arm:.1f}% "
            f"of the {self.n_reachable_arm} with a collision-free arm; "
            f"{plural(self.n_fruits, 'fruit', 'fruits')} in the stop, "
            f"{plural(self.n_targets, 'target')} ({self.n_false_targets} with no fruit "
            "within 5 cm)\n"
            f"makespan {self.makespan_s:.1f} s = {per} s per fruit "
            f"(one arm at a time: {self.single_arm_makespan_s:.1f} s = {per1} s per fruit)\n"
            "per fruit: "
            + ", ".join(f"{k} {v:.2f} s" for k, v in b.items())
            + f"\npaths validated: {self.all_paths_validated}; contacts outside the target "
            f"insertion: {self.n_contacts}; wall time {self.wall_time_s:.1f} s"
        )
