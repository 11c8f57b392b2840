"""Harvest executive: both arms pick a whole canopy stop in simulated time.

For each target, in harvest order, the arm it is assigned to runs one **cycle**:

    approach (planned, T-RRT by default) → insertion → twist → retreat → drop (planned)

(:mod:`harvest_plan.harvest.motion` builds the insertion/twist/retreat; the two planned
motions start or end at the arm's drop pose). Every path is timed with toppra
(:mod:`harvest_plan.planning.timing`) and validated with the exact collision model; a picked fruit
leaves the scene; a target with no valid motion within ``give_up_s`` of wall time is skipped
with its reason (the paper's give-up). A reproducible run (``planning_time_s`` set) bounds
planner calls by collision checks instead and gives up when its attempts are spent.

**Simulated time.** Each arm has a timeline of timed segments. Planning is placed on it
explicitly: the planner of an arm starts on its next target when the current twist starts
(so planning overlaps the twist, retreat and drop, and never idles the arm unless it takes
longer than those), and its measured wall time is the simulated time it takes. Only the first
target of each arm waits for its planner.

**Two arms.** Targets are split by reach (fruits only one arm can grasp go to it); the
fruits both reach are split by height (the upper arm takes the highest) so that the arms'
estimated work, fruits × (twist + other cycle time), is balanced. Each arm plans against
the scene with the other arm parked at its drop pose (where an arm waits whenever it
waits). The upper arm has priority: its timeline is built first, untouched by the lower
arm; each lower-arm cycle is then fitted into the upper arm's timeline
(:mod:`~harvest_plan.executive.lower_arm_fit`): if the swept volumes of the two arms over the
cycle's
time window (boxes around the link frames, inflated by ``swept_margin_m``) overlap, the two
arms are checked against each other in time (exact meshes, at every time sample of either
arm), and on contact the lower arm waits until the upper arm's segment ends, or after
``max_lower_delays`` such waits until the upper arm has finished (it planned with the upper
arm parked, so waiting is enough). A lower-arm cycle that would wait longer than
``lower_defer_wait_s`` is put back once behind the first of the lower arm's next
``lower_defer_tries`` targets that waits less (its solved cycle is kept and fitted again when
its turn comes: fruit picked meanwhile only remove obstacles).

**Audit.** At the end the whole run is replayed in time against the ground-truth scene (12-D
configurations, exact meshes, every fruit not yet picked, the target fruit allowed to touch
only its end-effector during insertion and twist) and every contact is reported.

The collision checks and planning go through a :class:`PlanningBackend`
(:class:`PlannerBackend` builds one over :mod:`harvest_plan.planning.planner`).

This module runs the stop; the steps live in their own modules: parameters and targets
(:mod:`~harvest_plan.executive.params`), drop poses (:mod:`~harvest_plan.executive.drop_poses`),
reachability (:mod:`~harvest_plan.executive.reachability`), one cycle
(:mod:`~harvest_plan.executive.cycle_planner`, :mod:`~harvest_plan.executive.cycle`), lower-arm
fitting
(:mod:`~harvest_plan.executive.lower_arm_fit`), the audit (:mod:`~harvest_plan.executive.audit`)
and the report
(:mod:`~harvest_plan.executive.report_builder`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from harvest_plan.executive.arm_configuration import ARMS, configurations_at, other_arm
from harvest_plan.executive.audit import audit_run
from harvest_plan.executive.backend import BackendPlan, PlannerBackend, PlanningBackend
from harvest_plan.executive.cycle import Cycle
from harvest_plan.executive.cycle_planner import CyclePlanner
from harvest_plan.executive.drop_poses import drop_configurations
from harvest_plan.executive.lower_arm_fit import LowerArmFit, LowerArmFitter
from harvest_plan.executive.params import UR_MOVEIT_ACCELERATION_RAD_S2, ExecutiveParams, Target
from harvest_plan.executive.reachability import Reachability
from harvest_plan.executive.report import Contact, FruitRecord, HarvestReport
from harvest_plan.executive.report_builder import FruitRecorder, RunStats, build_report
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.executive.timeline import ArmTimeline, Segment, playback_times
from harvest_plan.harvest.motion import twist_duration_s
from harvest_plan.planning.timing import JointLimits, hold
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import Scene

__all__ = [
    "ArmTimeline",
    "BackendPlan",
    "ExecutiveParams",
    "HarvestExecutive",
    "HarvestRun",
    "PlannerBackend",
    "PlanningBackend",
    "Segment",
    "Target",
    "UR_MOVEIT_ACCELERATION_RAD_S2",
]


@dataclass
class HarvestRun:
    """The result of :meth:`HarvestExecutive.run`.

    Attributes:
        report: The JSON-ready report.
        timelines: Per-arm timelines.
        picked_at_s: Ground-truth fruit name → simulated time it was picked, s.
        robot: The robot.
    """

    report: HarvestReport
    timelines: dict[str, ArmTimeline]
    picked_at_s: dict[str, float]
    robot: DualArmRobot

    def sample(self, dt_s: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
        """Full-robot configurations every ``dt_s`` over the run.

        Returns:
            ``(t (m,), q (m, nq))``, s and rad.
        """
        t = playback_times(max([tl.end_s for tl in self.timelines.values()] + [dt_s]), dt_s)
        return t, configurations_at(self.robot, self.timelines, t)


@dataclass
class _RunState:
    """What one :meth:`HarvestExecutive.run` accumulates (times in s)."""

    recorder: FruitRecorder
    timelines: dict[str, ArmTimeline]
    total: int
    progress: Callable[[int, int], None] | None
    records: dict[str, FruitRecord] = field(default_factory=dict)
    picked_at: dict[str, float] = field(default_factory=dict)  # planning-scene name → time
    picked_by: dict[str, str] = field(default_factory=dict)
    stats: RunStats = field(default_factory=RunStats)
    done: int = 0

    def finish(self, record: FruitRecord) -> None:
        """Store a target's record and report progress."""
        self.records[record.target] = record
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total)


_Solved = tuple[Cycle | None, str, float, int]
"""A cycle solve: (cycle or None, reason, wall time s, planner calls)."""


class HarvestExecutive:
    """Plans and simulates the harvest of one orchard stop."""

    def __init__(
        self,
        robot: DualArmRobot,
        scene: Scene,
        backend: PlanningBackend,
        params: ExecutiveParams | None = None,
        ground_truth_scene: Scene | None = None,
        robot_backend: PlanningBackend | None = None,
    ) -> None:
        """Set up the executive.

        Args:
            robot: The dual-arm robot.
            scene: Planning scene (trellis and the fruits the robot knows of, ``fruit_*`` or
                target names), ``world``.
            backend: Checker/planner for ``scene`` and its variants.
            params: Parameters.
            ground_truth_scene: The real scene for reachability and the audit (default:
                ``scene``).
            robot_backend: Checker with an empty scene for the arm–arm time checks (default:
                ``backend`` with the scene swapped).

        Raises:
            InvalidInputError: If a drop pose has no collision-free IK solution.
        """
        self.robot = robot
        self.scene = scene
        self.truth = ground_truth_scene if ground_truth_scene is not None else scene
        self.backend = backend
        self.robot_backend = robot_backend
        self.params = params or ExecutiveParams()
        self.limits = {
            arm: JointLimits.from_group(robot.groups[arm], self.params.acceleration_rad_s2)
            for arm in ARMS
        }
        self._switch = SceneSwitch(backend)
        scenes = [self.truth] if self.truth is self.scene else [self.truth, self.scene]
        self.q_drop = drop_configurations(robot, self.params, scenes, self._switch)
        self._reach = Reachability(robot, self.params, self._switch, self.q_drop)
        self._cycles = CyclePlanner(
            robot, scene, self.params, self.limits, self._switch, self.q_drop
        )
        self._fitter = LowerArmFitter(robot, self.params, self.q_drop, self._switch, robot_backend)
        self._last_fit: LowerArmFit | None = None  # the last lower-arm fit of _schedule
        # (arm, target) → (removed objects, solve result) of this run (_solve)
        self._solved: dict[tuple[str, str], tuple[frozenset[str], _Solved]] = {}

    def forget_scene(self) -> None:
        """Treat the backend's scene as unknown (someone else has set another)."""
        self._switch.forget()

    def ee_reachable_by(
        self, centre: np.ndarray, radius: float, name: str | None, scene: Scene
    ) -> tuple[str, ...]:
        """Arms whose IK grasp of a fruit has a collision-free end-effector.

        See :meth:`harvest_plan.executive.reachability.Reachability.ee_reachable_by` (``centre``
        (3,)
        in ``world``, m; ``radius`` m; ``name`` the fruit's object in ``scene`` or ``None``).
        """
        return self._reach.ee_reachable_by(centre, radius, name, scene)

    def reachable_by(
        self, centre: np.ndarray, radius: float, name: str | None, scene: Scene
    ) -> tuple[str, ...]:
        """Arms with an IK grasp of a fruit whose whole configuration is collision-free.

        See :meth:`harvest_plan.executive.reachability.Reachability.reachable_by` (arguments as
        :meth:`ee_reachable_by`; the other arm is at its drop pose).
        """
        return self._reach.reachable_by(centre, radius, name, scene)

    def robot_allows(self, arm: str, centre: np.ndarray, radius: float) -> bool:
        """Whether ``arm``'s pick of a fruit is free of the robot itself.

        See :meth:`harvest_plan.executive.reachability.Reachability.robot_allows` (``centre``
        (3,) in ``world``, m; ``radius`` m).
        """
        return self._reach.robot_allows(arm, centre, radius)

    def scene_allows(self, arm: str, centre: np.ndarray, radius: float, scene: Scene) -> bool:
        """Whether ``arm``'s pick of a fruit has a robot-free grasp and a pre-grasp free in a scene.

        See :meth:`harvest_plan.executive.reachability.Reachability.scene_allows`.
        """
        return self._reach.scene_allows(arm, centre, radius, scene)

    def straight_approach(self, arm: str, centre: np.ndarray, radius: float, scene: Scene) -> bool:
        """Whether a straight motion from the drop pose reaches a free pre-grasp in a scene.

        See :meth:`harvest_plan.executive.reachability.Reachability.straight_approach`.
        """
        return self._reach.straight_approach(arm, centre, radius, scene)

    def cycle_estimate_s(self, arm: str) -> float:
        """Estimated duration of one of ``arm``'s cycles, s.

        Its exact twist time plus ``params.cycle_overhead_estimate_s[arm]``.
        """
        p = self.params
        twist = twist_duration_s(self.robot.arm(arm), self.limits[arm], p.motion)
        return twist + p.cycle_overhead_estimate_s[arm]

    def assign(
        self, targets: Sequence[Target]
    ) -> tuple[dict[str, list[Target]], dict[str, tuple[str, ...]]]:
        """Split targets between the arms by reach, then balance their estimated work.

        Fruits only one arm reaches go to it. Of the fruits both reach, the upper arm takes
        the highest ``k`` and the lower arm the rest, with ``k`` minimising the larger of the
        two arms' estimated work (fruits × :meth:`cycle_estimate_s`), so a faster arm takes
        more of them.

        Returns:
            ``(per-arm targets in harvest order, target name → arms that reach it)``.
        """
        reach = {
            t.name: self.reachable_by(t.centre_world, t.radius_m, t.name, self.scene)
            for t in targets
        }
        only = {arm: [t for t in targets if reach[t.name] == (arm,)] for arm in ARMS}
        shared = sorted(
            (t for t in targets if len(reach[t.name]) == 2), key=lambda t: -t.centre_world[2]
        )
        cost = {arm: self.cycle_estimate_s(arm) for arm in ARMS}
        n_up, n_low, n_sh = len(only["upper"]), len(only["lower"]), len(shared)

        def work(k: int) -> tuple[float, float]:
            up, low = (n_up + k) * cost["upper"], (n_low + n_sh - k) * cost["lower"]
            return max(up, low), abs(up - low)

        k = min(range(n_sh + 1), key=work)
        chosen = {
            "upper": {t.name for t in only["upper"]} | {t.name for t in shared[:k]},
            "lower": {t.name for t in only["lower"]} | {t.name for t in shared[k:]},
        }
        per_arm = {arm: [t for t in targets if t.name in chosen[arm]] for arm in ARMS}
        return per_arm, reach

    def run(
        self,
        targets: Sequence[Target],
        *,
        ground_truth_of: Mapping[str, str] | None = None,
        targets_source: str = "ground-truth",
        orchard_seed: int | None = None,
        progress: Callable[[int, int], None] | None = None,
        preferred_arm: Mapping[str, str] | None = None,
    ) -> HarvestRun:
        """Harvest the targets and simulate both arms.

        Args:
            targets: Targets in harvest order.
            ground_truth_of: Target name → ground-truth fruit name (default: identity for
                names in the ground-truth scene).
            targets_source: ``"ground-truth"`` or ``"perception"`` (stated in the report).
            orchard_seed: Seed of the orchard, for the report.
            progress: Called as ``progress(done, total)`` after each target.
            preferred_arm: Target name → the arm a caller's plan gave it (the row's stop
                planner); honoured where that arm reaches the target (whole robot
                collision-free), else :meth:`assign` decides. Targets not named are split by
                :meth:`assign`.

        Returns:
            The run (report, timelines, pick times).
        """
        wall0 = time.perf_counter()
        p = self.params
        truth_names = set(self.truth.names)
        gt = dict(ground_truth_of or {t.name: t.name for t in targets if t.name in truth_names})
        per_arm, reach = self.assign(targets)
        if preferred_arm:
            want = {
                t.name: preferred_arm[t.name]
                for t in targets
                if preferred_arm.get(t.name) in reach[t.name]
            }
            per_arm = {
                arm: [
                    t
                    for t in targets
                    if want.get(t.name) == arm or (t.name not in want and t in per_arm[arm])
                ]
                for arm in ARMS
            }
        self._solved = {}
        state = self._simulate(targets, per_arm, reach, gt, progress)
        if p.dual_arm:
            state = self._rebalance(state, targets, per_arm, reach, gt)

        picked_truth = {gt[n]: tp for n, tp in state.picked_at.items() if n in gt}
        contacts: list[Contact] = []
        n_samples = 0
        if p.audit:
            contacts, n_samples = audit_run(
                self.robot, self.truth, state.timelines, gt, p, self._switch
            )
        wall = time.perf_counter() - wall0
        report = build_report(
            p,
            self.truth,
            self._reach,
            targets,
            state.records,
            state.timelines,
            state.stats,
            contacts,
            n_samples,
            wall,
            targets_source,
            orchard_seed,
        )
        return HarvestRun(report, state.timelines, picked_truth, self.robot)

    def _simulate(
        self,
        targets: Sequence[Target],
        per_arm: Mapping[str, Sequence[Target]],
        reach: Mapping[str, tuple[str, ...]],
        gt: Mapping[str, str],
        progress: Callable[[int, int], None] | None,
    ) -> _RunState:
        """Solve and place every arm's targets (``per_arm``, each in harvest order)."""
        p = self.params
        state = _RunState(
            recorder=FruitRecorder(self.truth, dict(gt), dict(reach), p.planner),
            timelines={arm: ArmTimeline(arm, self.q_drop[arm]) for arm in ARMS},
            total=len(targets),
            progress=progress,
        )
        for t in targets:
            if not reach[t.name]:
                reason = "no arm has a collision-free IK grasp"
                state.finish(state.recorder.record(t, None, "unreachable", reason))
        t_offset = 0.0
        for arm in ARMS:
            if not p.dual_arm and arm == "lower":  # one arm at a time: after the upper arm
                t_offset = state.timelines["upper"].end_s
                state.timelines[arm].append(hold(self.q_drop[arm], 0.0), "wait", None, 0.0)
            self._harvest_arm(state, arm, per_arm[arm], t_offset)
        return state

    def _rebalance(
        self,
        state: _RunState,
        targets: Sequence[Target],
        per_arm: Mapping[str, Sequence[Target]],
        reach: Mapping[str, tuple[str, ...]],
        gt: Mapping[str, str],
    ) -> _RunState:
        """Hand the busier arm's last fruit to the other arm while that shortens the run.

        The split of :meth:`assign` (or the caller's plan) rests on estimated cycle times;
        executed cycles differ by seconds (planned detours, waits for the upper arm). While
        one arm ends more than ``params.rebalance_min_gap_s`` after the other, its last
        harvested target that the other arm also reaches moves to the end of the other arm's
        list and the stop is simulated again. Solved cycles are reused where still valid (a
        cycle planned with a superset of the obstacles it now meets), so a move costs the
        new cycle and the lower arm's fitting. A move is kept only if no fewer fruit are
        harvested and the stop ends earlier; at most ``params.rebalance_moves`` are kept.
        """
        p = self.params
        lists = {a: list(per_arm[a]) for a in ARMS}

        def score(st: _RunState) -> tuple[int, float]:
            n = sum(r.outcome == "harvested" for r in st.records.values())
            return n, -max(tl.end_s for tl in st.timelines.values())

        for _ in range(p.rebalance_moves):
            ends = {a: state.timelines[a].end_s for a in ARMS}
            busy = max(ARMS, key=lambda a: ends[a])
            idle = other_arm(busy)
            if ends[busy] - ends[idle] < p.rebalance_min_gap_s:
                break
            movable = [
                t
                for t in reversed(lists[busy])
                if idle in reach[t.name]
                and state.records[t.name].outcome == "harvested"
                and state.records[t.name].arm == busy
            ]
            if not movable:
                break
            t = movable[0]
            trial = {
                busy: [x for x in lists[busy] if x.name != t.name],
                idle: [*lists[idle], t],
            }
            moved = self._simulate(targets, trial, reach, gt, None)
            if score(moved) <= score(state):
                break
            moved.stats.rebalanced = state.stats.rebalanced + 1
            state, lists = moved, trial
        return state

    def _harvest_arm(
        self, state: _RunState, arm: str, targets: Sequence[Target], t_offset: float
    ) -> None:
        """Solve and place the cycles of one arm's targets, in order, from ``t_offset`` s.

        The planner of the first target starts at ``t_offset``; the planner of each next
        target starts when the current twist starts (or when the previous planning ends).
        """
        p = self.params
        tl = state.timelines[arm]
        plan_clock = t_offset
        arm_free = t_offset
        # A lower-arm cycle that would wait long for the upper arm is put back once, behind
        # the first of the next few targets that waits less (solved cycles are kept: later
        # picks only remove obstacles).
        pending = list(enumerate(targets))
        kept: dict[int, tuple[Cycle | None, str, float, int, float]] = {}
        put_back: set[int] = set()

        def solve(k: int, target: Target) -> tuple[Cycle | None, str, float, int, float]:
            nonlocal plan_clock
            if k in kept:
                return kept.pop(k)
            seed = p.seed * 100_003 + (0 if arm == "upper" else 50_000) + 17 * k
            # Gone by the time this cycle runs: this arm's earlier fruits (it picks them
            # first) and the other arm's fruits picked before planning starts.
            removed = frozenset(
                n
                for n, tp in state.picked_at.items()
                if state.picked_by[n] == arm or tp <= plan_clock
            )
            # Each arm plans with the other parked at its drop pose; the lower arm's cycles
            # are then checked in time against the upper arm's motion (_schedule).
            solved, reason, wall, calls = self._solve(arm, target, removed, seed)
            # Reproducible runs: each planner call (at least one per job) costs
            # planning_time_s.
            booked = wall if p.planning_time_s is None else p.planning_time_s * max(1, calls)
            plan_clock += booked
            return solved, reason, wall, calls, booked

        def replan_around_upper(
            k: int, target: Target, cycle: Cycle, t_ready: float, end: float
        ) -> tuple[tuple[Cycle | None, str, float, float, float] | None, tuple[float, int, float]]:
            """Plan a long-waiting lower cycle again around the upper arm where it blocks it.

            Returns ``(_schedule's result if the new cycle ends before ``end`` s, else None;
            (wall s, planner calls, booked s) of the new solve)``.
            """
            nonlocal plan_clock
            q_up = self._upper_in_the_way(state, cycle, t_ready)
            if q_up is None:
                return None, (0.0, 0, 0.0)
            removed = frozenset(
                n
                for n, tp in state.picked_at.items()
                if state.picked_by[n] == arm or tp <= plan_clock
            )
            seed = p.seed * 100_003 + 70_000 + 17 * k
            res, _, wall2, calls2 = self._cycles.solve(arm, target, q_up, removed, seed)
            booked2 = wall2 if p.planning_time_s is None else p.planning_time_s * max(1, calls2)
            plan_clock += booked2
            extra = (wall2, calls2, booked2)
            if res is None:
                return None, extra
            self._last_fit = None
            alt = self._schedule(state, arm, res, arm_free, plan_clock)
            if alt[0] is None or alt[2] + alt[0].duration_s >= end - 1e-9:
                return None, extra
            return alt, extra

        while pending:
            k, target = pending.pop(0)
            solved, reason, wall, calls, booked = solve(k, target)
            cycle: Cycle | None = None
            fit: LowerArmFit | None = None
            if solved is not None:
                self._last_fit = None
                cycle, reason, t0, wait_plan, wait_other = self._schedule(
                    state, arm, solved, arm_free, plan_clock
                )
                fit = self._last_fit
                trial = arm == "lower" and k not in put_back and bool(pending)
                if trial and cycle is not None and wait_other > p.lower_defer_wait_s:
                    put_back.add(k)
                    kept[k] = (solved, reason, wall, calls, booked)
                    for j, (k2, t2) in enumerate(pending[: p.lower_defer_tries]):
                        other = kept[k2] = solve(k2, t2)
                        if other[0] is None:
                            continue
                        alt = self._schedule(state, arm, other[0], arm_free, plan_clock)
                        if alt[0] is not None and alt[4] <= p.lower_defer_wait_s:
                            pending.insert(0, pending.pop(j))
                            pending.insert(1, (k, target))
                            break
                    else:
                        pending.insert(0, (k, target))
                    continue
                long_wait = cycle is not None and wait_other > p.lower_defer_wait_s
                if arm == "lower" and p.dual_arm and p.replan_around_upper and long_wait:
                    assert cycle is not None
                    fit_kept = self._last_fit
                    around, extra = replan_around_upper(
                        k, target, cycle, t0 - wait_other, t0 + cycle.duration_s
                    )
                    wall, calls, booked = wall + extra[0], calls + extra[1], booked + extra[2]
                    if around is not None:
                        cycle, reason, t0, wait_plan, wait_other = around
                        fit = self._last_fit
                        state.stats.replanned += 1
                    else:
                        self._last_fit = fit_kept
            if fit is not None:
                state.stats.overlaps += int(fit.overlapped)
            if cycle is None:
                skipped = state.recorder.record(
                    target,
                    arm,
                    "skipped",
                    reason,
                    planning_time_s=wall,
                    planning_booked_s=booked,
                    plan_attempts=calls,
                )
                state.finish(skipped)
                continue
            if fit is not None:
                state.stats.waits += int(fit.n_delays > 0)
            state.stats.wait_plan[arm] += wait_plan
            state.stats.wait_other[arm] += wait_other
            t_picked = cycle.append_to(tl, t0)
            state.picked_at[target.name] = t_picked
            state.picked_by[target.name] = arm
            arm_free = tl.end_s
            # The planner starts on the next target when this twist starts.
            t_twist = t0 + cycle.approach.duration_s + cycle.motion.insertion.duration_s
            plan_clock = max(plan_clock, t_twist)
            harvested = state.recorder.record(
                target,
                arm,
                "harvested",
                "",
                cycle=cycle,
                t0=t0,
                t_picked=t_picked,
                wait_s=wait_plan + wait_other,
                planning_booked_s=booked,
            )
            state.finish(harvested)

    def _solve(
        self, arm: str, target: Target, removed: frozenset[str], seed: int
    ) -> tuple[Cycle | None, str, float, int]:
        """:meth:`CyclePlanner.solve` with the other arm parked, reusing a valid earlier solve.

        A cycle solved earlier in this run for the same arm and target is still valid when
        it was planned with at least the obstacles it now meets (its ``removed`` set is a
        subset); a failed solve is reused only for the same scene.
        """
        hit = self._solved.get((arm, target.name))
        if hit is not None and (hit[0] == removed or (hit[0] <= removed and hit[1][0] is not None)):
            return hit[1]
        res = self._cycles.solve(arm, target, self.q_drop[other_arm(arm)], removed, seed)
        self._solved[(arm, target.name)] = (removed, res)
        return res

    def _upper_in_the_way(
        self, state: _RunState, cycle: Cycle, t_ready: float
    ) -> np.ndarray | None:
        """The upper arm's joints (6,), rad, where a lower cycle from ``t_ready`` s first meets it.

        ``None`` when they never meet.
        """
        upper = state.timelines["upper"]
        cand = self._fitter.cycle_timeline("lower", cycle, t_ready)
        t_hit = self._fitter.first_arm_contact(cand, upper, t_ready, cand.end_s)
        if t_hit is None:
            return None
        return upper.q_at(np.array([t_hit]))[0]

    def _schedule(
        self,
        state: _RunState,
        arm: str,
        cycle: Cycle,
        arm_free: float,
        plan_clock: float,
    ) -> tuple[Cycle | None, str, float, float, float]:
        """When a solved cycle starts: once the arm is free and its planning is done.

        In dual-arm mode a lower-arm cycle is then delayed until it never meets the upper
        arm (:class:`~harvest_plan.executive.lower_arm_fit.LowerArmFitter`), or skipped.

        Returns:
            ``(cycle or None, reason skipped, start s, wait for the planner s, wait for the
            other arm s)``.
        """
        t_ready = max(arm_free, plan_clock)
        wait_plan = t_ready - arm_free
        if arm != "lower" or not self.params.dual_arm:
            return cycle, "", t_ready, wait_plan, 0.0
        fit = self._fitter.fit(cycle, t_ready, state.timelines["upper"])
        self._last_fit = fit  # counted in the run's stats when its cycle is placed
        return fit.cycle, fit.reason, fit.t0_s, wait_plan, fit.t0_s - t_ready
