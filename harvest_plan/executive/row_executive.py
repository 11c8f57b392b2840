"""Harvest a whole row: the platform stops, perceives, picks, looks again, and moves on.

Per stop (platform at ``x`` in the row frame, :mod:`harvest_plan.scene.row`):

1. **perceive**: the platform settles, the four cameras capture (``PlatformParams``); the
   caller's ``perceive(x, picked)`` returns the stop's targets and uncertain fruit (robot
   ``world``), fused into the row's :class:`~harvest_plan.executive.fruit_map.FruitMap`.
2. **plan the stops**: :func:`~harvest_plan.executive.stop_planner.plan_stops` over the live
   certain fruit of the map and candidate stops from here on (the platform only drives
   forwards), the current stop forced open; the fruit it gives this stop are its targets.
3. **execute**: one :class:`~harvest_plan.executive.executive.HarvestExecutive` run at this
   stop (its planning scene: the known trellis + every live map fruit, certain or not, as a
   sphere; its ground truth: the row's real fruit still there), audited against the truth.
4. **look again** (re-perception, cheap: only when this stop picked something, one capture,
   no platform motion): fruit hidden behind picked ones may now be found; new certain fruit
   this stop can take are harvested in a second pass.
5. **travel** to the next open stop of the plan (at most ``max_step_m`` ahead while the
   cameras have not yet seen the rest of the row), or stop at the row's end.

Times are simulated seconds on one row clock; both arms are parked at their drop poses
while the platform travels, settles or captures, unless the planning scene says a parked arm
would sweep through something on the way: it then moves to a travel pose first
(:mod:`~harvest_plan.executive.travel_pose`, segments ``stow``) and back to its drop pose
before the next pass (segments ``unstow``). Both count as the arm's work at the stop; the
makespan bound leaves them out (they are this executive's choice, not the task's).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from harvest_plan.exceptions import HarvestPlanError
from harvest_plan.executive.arm_configuration import (
    ARMS,
    configurations_at,
    full_configuration,
    other_arm,
)
from harvest_plan.executive.audit import audit_run
from harvest_plan.executive.backend import PlanningBackend
from harvest_plan.executive.cycle_planner import CyclePlanner
from harvest_plan.executive.drop_poses import drop_candidates
from harvest_plan.executive.executive import HarvestExecutive, HarvestRun
from harvest_plan.executive.fruit_map import FruitMap, MapRecord, Observation
from harvest_plan.executive.occupancy import OccupancyParams, occupancy_boxes
from harvest_plan.executive.params import ExecutiveParams, Target
from harvest_plan.executive.platform_audit import audit_platform_move
from harvest_plan.executive.report import Contact
from harvest_plan.executive.row_report import (
    ROW_OUTCOMES,
    RowArmSummary,
    RowFruitRecord,
    RowReport,
    RowStopSummary,
    arm_time_in,
    mean_breakdown,
)
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.executive.stop_planner import (
    Option,
    assignment_lower_bound_s,
    cycle_lower_bound_s,
    plan_stops,
)
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.executive.travel_pose import travel_poses
from harvest_plan.harvest.motion import twist_duration_s
from harvest_plan.planning.timing import JointLimits, Trajectory
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.row import PlatformParams, Row
from harvest_plan.scene.scene import Scene, Sphere

__all__ = ["RowHarvestParams", "RowRun", "RowStop", "StopObservation", "RowHarvester"]


@dataclass(frozen=True)
class StopObservation:
    """What one capture at one stop found (robot ``world`` frame of that stop).

    Attributes:
        targets: Fruit the detector accepts.
        uncertain: Fruit found only by low-scoring detections (avoided, not picked).
        wall_s: Wall time of the perception, s.
        points_world: (n, 3) depth points of the capture, ``world`` m (``None``: no cloud,
            no occupancy layer at this stop).
    """

    targets: list[Observation]
    uncertain: list[Observation] = field(default_factory=list)
    wall_s: float = 0.0
    points_world: np.ndarray | None = None


Perceiver = Callable[[float, frozenset[int]], StopObservation]
"""``perceive(x_platform_m, picked row fruit indices) → StopObservation``."""


@dataclass(frozen=True)
class RowHarvestParams:
    """Parameters of a row harvest (lengths m, times s).

    Attributes:
        platform: The platform's motion and capture times.
        grid_m: Spacing of the candidate stops, m.
        horizon_m: Candidate stops reach this far ahead of the platform, m.
        max_step_m: Largest move while the row's rest is unseen, m (the cameras see about
            ±0.8 m along x; the arms reach about ±0.5 m, so a fruit first seen after a step
            of 1 m is still within reach of a later stop).
        view_half_width_m: Crop of each stop's scene along x, m.
        reperceive: Look again after a stop's picks (step 4 of the module docs).
        max_stops: Safety bound on the number of stops.
        same_fruit_m: The map's same-fruit distance, m (perception's 0.05 m rule).
        match_m: A map fruit is the real fruit whose centre is nearest within this, m.
        fruit_padding_m: Map fruit are planning obstacles with their radius grown by
            this, m (the target itself may touch its cup). 5 mm by default: across stops a
            fruit's estimate comes from the best single look, and the arms graze neighbours
            within the localisation error; seed 1 (2.7 m, perception, ``--planning-time
            0.5``): 0 mm 50/52 harvested with 4 contacts (3 arm-fruit), 5 mm 50/52 with 1
            (an end-effector–branch graze, the executive's, not the map's).
        occupancy: The occupancy layer from the depth clouds
            (:mod:`~harvest_plan.executive.occupancy`); ``None`` turns it off. The default
            takes the fruit-coloured pixels only: on seed 2 (2.7 m, perception) a fruit the
            detector missed (751 depth points on it from one camera) was hit without it;
            with it, 1–22 boxes per stop. With every pixel (``points="all"``) each leaf
            voxel is an obstacle too: 477–624 boxes per stop, and on seed 0 (1.8 m) 33 of
            44 reachable fruit harvested with 2 contacts.
        travel_pose_tries: Free travel poses tried, best first, until the arms' moves to
            one plan (:mod:`~harvest_plan.executive.travel_pose`).
        scene_checked_options: A stop's option for a fruit also needs a grasp and pre-grasp
            free in that stop's known scene (the map's neighbours of the fruit included;
            :meth:`~harvest_plan.executive.executive.HarvestExecutive.scene_allows`).
    """

    platform: PlatformParams = field(default_factory=PlatformParams)
    grid_m: float = 0.1
    horizon_m: float = 1.0
    max_step_m: float = 1.0
    view_half_width_m: float = 1.6
    reperceive: bool = True
    max_stops: int = 50
    same_fruit_m: float = 0.05
    match_m: float = 0.05
    occupancy: OccupancyParams | None = field(default_factory=OccupancyParams)
    fruit_padding_m: float = 0.005
    travel_pose_tries: int = 3
    scene_checked_options: bool = True


@dataclass
class RowStop:
    """One stop of the run.

    Attributes:
        index: Stop number (0 first).
        x_m: Platform position along the row, m.
        arrive_s: When the platform stopped, s (row clock).
        travel_in_s: Travel time to get here, s.
        perceive_s: Settling and captures here, s (arms parked).
        work_start_s: When the arms started here, s.
        leave_s: When the last arm finished here, s.
        runs: The executive runs here (first pass, and the pass after re-perception).
        targets: Map fruit given to this stop.
        n_new_after_look: New certain map fruit found by re-perception.
        wall_s: Wall time spent at this stop (perception, planning, audit), s.
        points: The latest depth cloud here (``world``), or ``None``.
        n_occupied: Occupancy boxes of the last pass here.
        occupancy_wall_s: Wall time building the occupancy layer here, s.
        stow_s: Arm motion to a travel pose before leaving and back to the drop poses
            after arriving (the ``stow`` and ``unstow`` segments here, one arm after the
            other), s.
        travel_note: Why the arms left this stop parked although the planning scene
            expects a contact on the way (empty otherwise).
    """

    index: int
    x_m: float
    arrive_s: float
    travel_in_s: float
    perceive_s: float = 0.0
    work_start_s: float = 0.0
    leave_s: float = 0.0
    runs: list[tuple[float, HarvestRun]] = field(default_factory=list)
    targets: list[str] = field(default_factory=list)
    n_new_after_look: int = 0
    wall_s: float = 0.0
    points: np.ndarray | None = None
    n_occupied: int = 0
    occupancy_wall_s: float = 0.0
    stow_s: float = 0.0
    travel_note: str = ""


@dataclass
class RowRun:
    """The whole row harvest (simulated times on the row clock, s).

    Attributes:
        row: The row.
        robot: The robot.
        params: Executive parameters.
        row_params: Row-harvest parameters.
        stops: The stops in order.
        fruit_map: The fused map.
        timelines: Per arm, the row timeline (robot frame joint values).
        platform: ``(t0_s, t1_s, x0_m, x1_m)`` moves of the platform.
        picked: Row fruit index → ``(stop, arm, time s, map name)``.
        contacts: Audit contacts (with the row clock's times).
        n_audit_samples: Configurations the audits checked.
        truth_of: Map name → row fruit index it was matched to.
        attempts: Map name → ``(stop, outcome, reason)`` of every attempt.
        wall_s: Wall time of the run, s.
        stage_wall_s: Wall time per stage (perceive, plan, execute, audit), s.
    """

    row: Row
    robot: DualArmRobot
    params: ExecutiveParams
    row_params: RowHarvestParams
    stops: list[RowStop]
    fruit_map: FruitMap
    timelines: dict[str, ArmTimeline]
    platform: list[tuple[float, float, float, float]]
    picked: dict[int, tuple[int, str, float, str]]
    contacts: list[Contact]
    n_audit_samples: int
    truth_of: dict[str, int]
    attempts: dict[str, list[tuple[int, str, str]]]
    wall_s: float = 0.0
    stage_wall_s: dict[str, float] = field(default_factory=dict)

    @property
    def makespan_s(self) -> float:
        """End of the last stop's work, s."""
        return self.stops[-1].leave_s if self.stops else 0.0

    def platform_x_at(self, t_s: np.ndarray) -> np.ndarray:
        """Platform x at row-clock times, m."""
        t = np.asarray(t_s, dtype=float)
        x = np.full(t.shape, self.stops[0].x_m if self.stops else 0.0)
        pp = self.row_params.platform
        for t0, _t1, x0, x1 in self.platform:
            x = np.where(t >= t0, pp.position_at(x0, x1, t - t0), x)
        return x

    def sample(self, dt_s: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t (m,), q (m, nq), T_row_world (m, 4, 4))`` every ``dt_s`` over the run."""
        end = max(self.makespan_s, dt_s)
        t = np.arange(0.0, end + dt_s, dt_s)
        q = configurations_at(self.robot, self.timelines, t)
        poses = np.tile(np.eye(4), (t.size, 1, 1))
        poses[:, 0, 3] = self.platform_x_at(t)
        return t, q, poses


class RowHarvester:
    """Harvests one row (see the module docs)."""

    def __init__(
        self,
        robot: DualArmRobot,
        row: Row,
        backend: PlanningBackend,
        params: ExecutiveParams | None = None,
        row_params: RowHarvestParams | None = None,
    ) -> None:
        """Set up the harvest of ``row`` with one shared planning ``backend``."""
        self.robot = robot
        self.row = row
        self.backend = backend
        self.params = params or ExecutiveParams()
        self.rp = row_params or RowHarvestParams()
        self.limits = {
            arm: JointLimits.from_group(robot.groups[arm], self.params.acceleration_rad_s2)
            for arm in ARMS
        }
        trellis = row.stop_scene(0.0, include=("posts", "wires", "branches"))
        probe = HarvestExecutive(robot, trellis, backend, self.params)
        self.q_drop = probe.q_drop
        self._probe = probe
        self.cycle_estimate = {a: probe.cycle_estimate_s(a) for a in ARMS}
        self._cycles_done: dict[str, list[float]] = {a: [] for a in ARMS}
        self._travel_candidates = {a: drop_candidates(robot, self.params, a) for a in ARMS}
        L = row.length_m
        self.candidates = np.round(np.arange(0.0, L + 1e-9, self.rp.grid_m), 9)

    # --- coverage -------------------------------------------------------------------------

    def _options(
        self, records: Sequence[MapRecord], cands: np.ndarray, known: Callable[[float], Scene]
    ) -> dict[str, list[Option]]:
        """Map fruit → (candidate, arm) options with an IK grasp and a free end-effector.

        And a pick sequence free of the robot itself
        (:meth:`~harvest_plan.executive.executive.HarvestExecutive.robot_allows`): on seed 0
        (2.7 m, perception) the stop planner gave ``fruit_14`` (z 0.64 m) to the lower arm
        at x 0.9, where every pre-grasp folds the UR3's forearm into its pedestal; x 0.3-0.6
        and 1.0-1.3 pick it.
        """
        out: dict[str, list[Option]] = {rec.name: [] for rec in records}
        for s, x in enumerate(cands):  # one scene at a time: the backend keeps it
            scene = known(float(x))
            for rec in records:
                if abs(rec.centre_row[0] - x) > 0.9:
                    continue
                c = rec.centre_row - np.array([x, 0.0, 0.0])
                for a in self._probe.ee_reachable_by(c, rec.radius_m, rec.name, scene):
                    if not self._probe.robot_allows(a, c, rec.radius_m):
                        continue
                    if self.rp.scene_checked_options and not self._probe.scene_allows(
                        a, c, rec.radius_m, scene
                    ):
                        continue
                    # One arm at a time: both arms' work adds up in one time per stop.
                    label = a if self.params.dual_arm else "one"
                    out[rec.name].append(Option(s, label, self.cycle_estimate[a]))
        return out

    def _known_scene(self, fmap: FruitMap) -> Callable[[float], Scene]:
        """Known scene at a platform x: the trellis and every live map fruit as a sphere."""
        cache: dict[float, Scene] = {}

        def at(x: float) -> Scene:
            if x not in cache:
                trellis = self.row.stop_scene(
                    x,
                    include=("posts", "wires", "branches"),
                    half_width_m=self.rp.view_half_width_m,
                )
                shift = np.array([x, 0.0, 0.0])
                cache[x] = trellis.with_objects(
                    Sphere.at(r.name, r.centre_row - shift, r.radius_m + self.rp.fruit_padding_m)
                    for r in fmap.live_records()
                    if abs(r.centre_row[0] - x) <= self.rp.view_half_width_m
                )
            return cache[x]

        return at

    def _match(self, rec: MapRecord, picked: Mapping[int, object]) -> int | None:
        """The real fruit (row index) nearest to a map record within ``match_m``."""
        g = self.row.geometry
        d = np.linalg.norm(g.fruit_centre - rec.centre_row, axis=1)
        for i in np.argsort(d):
            if d[i] > self.rp.match_m:
                return None
            if int(i) not in picked:
                return int(i)
        return None

    # --- the run --------------------------------------------------------------------------

    def run(
        self,
        perceive: Perceiver,
        *,
        progress: Callable[[str, int, int], None] | None = None,
    ) -> RowRun:
        """Harvest the row.

        Args:
            perceive: The stop's perception (see :data:`Perceiver`).
            progress: ``progress(stage, fruit attempted, fruit known)`` at each stage change
                and after each attempted fruit (stages: perceive, plan, execute, audit).

        Returns:
            The run.
        """
        wall0 = time.perf_counter()
        p, rp, pp = self.params, self.rp, self.rp.platform
        self.cycle_estimate = {a: self._probe.cycle_estimate_s(a) for a in ARMS}
        self._cycles_done = {a: [] for a in ARMS}
        fmap = FruitMap(rp.same_fruit_m)
        timelines = {a: ArmTimeline(a, self.q_drop[a]) for a in ARMS}
        stages = dict.fromkeys(("perceive", "plan", "execute", "audit"), 0.0)
        run = RowRun(
            self.row,
            self.robot,
            p,
            rp,
            [],
            fmap,
            timelines,
            [],
            {},
            [],
            0,
            {},
            {},
            stage_wall_s=stages,
        )
        attempted = 0

        def tick(stage: str) -> None:
            if progress is not None:
                progress(stage, attempted, len(fmap.live_records(certain_only=True)) + attempted)

        clock = 0.0
        x = float(self.candidates[0])
        travel_in = 0.0
        L = self.row.length_m
        for k in range(rp.max_stops):
            stop_wall = time.perf_counter()
            stop = RowStop(k, x, clock, travel_in)
            run.stops.append(stop)
            tick("perceive")
            w = time.perf_counter()
            obs = perceive(x, frozenset(run.picked))
            stop.points = obs.points_world
            fmap.fuse(k, x, obs.targets)
            fmap.fuse(k, x, obs.uncertain, uncertain=True)
            stages["perceive"] += time.perf_counter() - w
            clock += pp.settle_s + pp.capture_s
            stop.perceive_s += pp.settle_s + pp.capture_s
            tick("plan")
            w = time.perf_counter()
            ahead = self.candidates[
                (self.candidates >= x - 1e-9) & (self.candidates <= x + rp.horizon_m + 1e-9)
            ]
            known = self._known_scene(fmap)
            live = [
                r
                for r in fmap.live_records(certain_only=True)
                if not any(s == k for s, _, _ in run.attempts.get(r.name, ()))
                and r.centre_row[0] <= ahead[-1] + 0.9
            ]
            options = self._options(live, ahead, known)
            stop_cost = pp.speed_m_s / pp.acceleration_m_s2 + pp.settle_s + pp.capture_s
            plan = plan_stops(options, len(ahead), stop_cost, forced_open=[0])
            here = [r for r in live if plan.assignment.get(r.name, (-1, ""))[0] == 0]
            for r in live:
                if not options[r.name]:
                    fmap.note(r.name, k, "no stop ahead can grasp it (map)")
            stages["plan"] += time.perf_counter() - w
            stop.work_start_s = clock
            arm_of = {r.name: plan.assignment[r.name][1] for r in here}
            clock = self._execute(run, stop, here, clock, known, tick, stages, arm_of)
            attempted += len(here)
            if rp.reperceive and any(v[0] == k for v in run.picked.values()):
                tick("perceive")
                w = time.perf_counter()
                obs = perceive(x, frozenset(run.picked))
                stop.points = obs.points_world
                new = fmap.fuse(k, x, obs.targets)
                fmap.fuse(k, x, obs.uncertain, uncertain=True)
                stages["perceive"] += time.perf_counter() - w
                clock += pp.capture_s
                stop.perceive_s += pp.capture_s
                known2 = self._known_scene(fmap)
                fresh = [r for r in new if not r.uncertain]
                opts = self._options(fresh, np.array([x]), known2)
                second = [r for r in fresh if opts[r.name]]
                stop.n_new_after_look = len(fresh)
                if second:
                    clock = self._execute(run, stop, second, clock, known2, tick, stages)
                    attempted += len(second)
            later = [ahead[s] for s in plan.open_stops if s > 0]
            nxt: float | None = None
            if later:
                nxt = float(min(later))
            elif x + rp.max_step_m < L + 1e-9 and x < L - 1e-9:
                nxt = float(min(x + rp.max_step_m, L))
            if nxt is not None:
                w = time.perf_counter()
                clock = self._stow(run, stop, nxt - x, clock)
                stages["execute"] += time.perf_counter() - w
            stop.leave_s = clock
            stop.wall_s = time.perf_counter() - stop_wall
            if nxt is None:
                break
            travel_in = pp.travel_time_s(nxt - x)
            run.platform.append((clock, clock + travel_in, x, nxt))
            clock += travel_in
            x = nxt
        self._audit_platform(run)
        run.wall_s = time.perf_counter() - wall0
        tick("audit")
        return run

    def _audit_platform(self, run: RowRun) -> None:
        """Add the contacts of the parked robot during every platform move to ``run``."""
        pp = self.rp.platform
        for t0, t1, x0, x1 in run.platform:
            gone = frozenset(i for i, v in run.picked.items() if v[2] <= t0)
            truth = self.row.stop_scene(
                x0, exclude_fruit=gone, half_width_m=self.rp.view_half_width_m
            )
            q = configurations_at(self.robot, run.timelines, np.array([t0]))[0]
            ts = np.linspace(t0, t1, 256)
            xs = pp.position_at(x0, x1, ts - t0) - x0

            def time_of(d: float, ts: np.ndarray = ts, xs: np.ndarray = xs) -> float:
                return float(np.interp(d, xs, ts))

            run.contacts.extend(
                audit_platform_move(
                    self.robot,
                    self.backend,
                    truth,
                    q,
                    x1 - x0,
                    time_of,
                    self.params.max_sweep_m,
                )
            )
        self._probe.forget_scene()

    def _planning_scene(self, run: RowRun, stop: RowStop, known: Callable[[float], Scene]) -> Scene:
        """The planning scene at ``stop`` now: :meth:`_known_scene` plus its occupied boxes."""
        x, k = stop.x_m, stop.index
        scene = known(x)
        if self.rp.occupancy is None or stop.points is None:
            return scene
        wo = time.perf_counter()
        trellis = self.row.view(x, self.rp.view_half_width_m)[0]
        live = [r for r in run.fruit_map.live_records()]
        boxes = occupancy_boxes(
            stop.points,
            self.rp.occupancy,
            np.array([r.centre_row - [x, 0.0, 0.0] for r in live]).reshape(-1, 3),
            np.array([r.radius_m for r in live]),
            np.vstack([trellis.post_p0, trellis.wire_p0, trellis.branch_p0]),
            np.vstack([trellis.post_p1, trellis.wire_p1, trellis.branch_p1]),
            np.concatenate([trellis.post_radius, trellis.wire_radius, trellis.branch_radius]),
            prefix=f"occupied_{k}_{len(stop.runs)}",
        )
        stop.n_occupied = len(boxes)
        stop.occupancy_wall_s += time.perf_counter() - wo
        return scene.with_objects(boxes)

    def _truth_at(self, run: RowRun, x: float) -> Scene:
        """The real scene at platform ``x``: the trellis and every real fruit not yet picked."""
        return self.row.stop_scene(
            x, exclude_fruit=frozenset(run.picked), half_width_m=self.rp.view_half_width_m
        )

    def _stow(self, run: RowRun, stop: RowStop, distance_m: float, clock: float) -> float:
        """Move the arms to a travel pose if the planned move would hit; returns the clock, s.

        Tries the free travel poses (:func:`~harvest_plan.executive.travel_pose.travel_poses`)
        best first, until one whose moves out plan; if none does, the arms stay parked and
        ``stop.travel_note`` says why.
        """
        scene = self._planning_scene(run, stop, self._known_scene(run.fruit_map))
        park = {a: run.timelines[a].q_end for a in ARMS}
        poses = travel_poses(
            self.robot,
            self.backend,
            scene,
            park,
            distance_m,
            self.params.max_sweep_m,
            self._travel_candidates,
            self.limits,
        )
        self._probe.forget_scene()
        if poses and not poses[0].moved:
            return clock
        if not poses:
            stop.travel_note = "no travel pose is free for the move"
            return clock
        for pose in poses[: self.rp.travel_pose_tries]:
            moved = self._move_arms(run, stop, pose.q, pose.moved, clock, scene, "stow")
            if moved > clock:
                return moved
        stop.travel_note = (
            f"no planned motion reaches any of the {min(len(poses), self.rp.travel_pose_tries)} "
            "best free travel poses"
        )
        return clock

    def _move_arms(
        self,
        run: RowRun,
        stop: RowStop,
        goal: Mapping[str, np.ndarray],
        order: Sequence[str],
        clock: float,
        scene: Scene,
        kind: str,
    ) -> float:
        """Move the arms in ``order`` one after the other to ``goal``; returns the clock, s.

        Each move is planned in ``scene`` with the other arm where it is
        (:meth:`~harvest_plan.executive.cycle_planner.CyclePlanner.plan_motion`), appended to
        the row timelines as ``kind`` segments, and audited against the real scene; arms
        already at their goal stay. If a move of a ``stow`` finds no path, nothing moves and
        the clock is returned unchanged; an ``unstow`` without a path raises.

        Raises:
            HarvestPlanError: If an arm cannot get back to its drop pose.
        """
        cur = {a: run.timelines[a].q_end for a in ARMS}
        todo = [a for a in order if np.max(np.abs(np.asarray(goal[a]) - cur[a])) > 1e-9]
        if not todo:
            return clock
        switch = SceneSwitch(self.backend)
        switch.use(scene, frozenset(), ())
        planner = CyclePlanner(self.robot, scene, self.params, self.limits, switch, self.q_drop)
        moves: list[tuple[str, Trajectory]] = []
        for a in todo:
            q_fixed = full_configuration(self.robot, a, cur[a], cur[other_arm(a)])
            target = np.asarray(goal[a], dtype=float)
            seed = self.params.seed * 1000 + 500 + stop.index
            deadline = time.perf_counter() + self.params.give_up_s
            traj, _, status, _ = planner.plan_motion(a, cur[a], target, q_fixed, seed, deadline)
            if traj is None:
                self._probe.forget_scene()
                if kind == "unstow":
                    raise HarvestPlanError(
                        f"stop {stop.index}: the {a} arm cannot get back from its travel pose "
                        f"to its drop pose ({status})"
                    )
                return clock
            moves.append((a, traj))
            cur[a] = target
        local = {a: ArmTimeline(a, run.timelines[a].q_end) for a in ARMS}
        t = 0.0
        for a, traj in moves:
            local[a].append(traj, kind, None, t)
            t += traj.duration_s
        if self.params.audit:
            contacts, n = audit_run(
                self.robot, self._truth_at(run, stop.x_m), local, {}, self.params, switch
            )
            run.contacts.extend(replace(c, t_s=c.t_s + clock) for c in contacts)
            run.n_audit_samples += n
        self._probe.forget_scene()
        for a, tl in local.items():
            for seg in tl.segments:
                if seg.kind != "wait":
                    run.timelines[a].append(seg.trajectory, kind, None, clock + seg.t0_s)
        stop.stow_s += t
        return clock + t

    def _execute(
        self,
        run: RowRun,
        stop: RowStop,
        records: Sequence[MapRecord],
        clock: float,
        known: Callable[[float], Scene],
        tick: Callable[[str], None],
        stages: dict[str, float],
        arm_of: Mapping[str, str] | None = None,
    ) -> float:
        """One executive pass at ``stop`` over ``records``; returns the new clock, s.

        Arms away from the executive's drop poses (a travel pose) go back first. ``arm_of``
        is the stop plan's arm per map fruit (the executive honours it where that arm
        reaches the fruit). After the pass, each arm's cycle estimate for the stop planner
        becomes the mean of its executed cycles so far in this row.
        """
        if not records:
            return clock
        w = time.perf_counter()
        x, k = stop.x_m, stop.index
        tick("execute")
        scene = self._planning_scene(run, stop, known)
        truth = self._truth_at(run, x)
        shift = np.array([x, 0.0, 0.0])
        targets = sorted(
            (Target(r.name, r.centre_row - shift, r.radius_m) for r in records),
            key=lambda t: (round(float(t.centre_world[0]) / 0.05), float(t.centre_world[2])),
        )
        gt: dict[str, str] = {}
        for r in records:
            i = self._match(r, run.picked)
            if i is not None:
                run.truth_of[r.name] = i
                gt[r.name] = self.row.fruit_name(i)
            stop.targets.append(r.name)
        params = replace(self.params, seed=self.params.seed * 1000 + k)
        ex = HarvestExecutive(self.robot, scene, self.backend, params, ground_truth_scene=truth)
        clock = self._move_arms(run, stop, ex.q_drop, ("lower", "upper"), clock, scene, "unstow")
        ex.forget_scene()
        res = ex.run(
            targets,
            ground_truth_of=gt,
            targets_source="row",
            orchard_seed=None,
            preferred_arm=arm_of,
        )
        for f in res.report.fruits:
            run.attempts.setdefault(f.target, []).append((k, f.outcome, f.reason))
            if f.outcome == "harvested":
                run.fruit_map.mark_picked(f.target, k)
                i = run.truth_of.get(f.target)
                if i is not None:
                    run.picked[i] = (k, str(f.arm), clock + float(f.t_picked_s or 0.0), f.target)
            else:
                run.fruit_map.note(f.target, k, f"{f.outcome}: {f.reason}")
        for c in res.report.contacts:
            run.contacts.append(replace(c, t_s=c.t_s + clock))
        run.n_audit_samples += res.report.n_audit_samples
        for a in ARMS:
            for seg in res.timelines[a].segments:
                if seg.kind == "wait":
                    continue
                run.timelines[a].append(seg.trajectory, seg.kind, seg.target, clock + seg.t0_s)
        stop.runs.append((clock, res))
        for a in ARMS:
            cycles = [
                f.cycle_s for f in res.report.fruits if f.outcome == "harvested" and f.arm == a
            ]
            self._cycles_done[a].extend(cycles)
            if self._cycles_done[a]:
                self.cycle_estimate[a] = float(np.mean(self._cycles_done[a]))
        stages["execute"] += time.perf_counter() - w
        return clock + res.report.makespan_s

    # --- the bound ------------------------------------------------------------------------

    def lower_bound_s(self, run: RowRun) -> tuple[float, float, float]:
        """``(makespan lower bound, non-overlap time, arms part)``, s (see stop_planner docs).

        Fruit: those harvested, at the poses the executive picked them at
        (:meth:`picked_targets`); stops: those visited; options: every (stop, arm) where
        the arm has a candidate cycle of that target, with the arm's shortest possible cycle
        (:func:`~harvest_plan.executive.stop_planner.cycle_lower_bound_s`; every IK
        candidate is kept: also dropping those whose grasp or pre-grasp the static trellis
        forbids, checked with the exact meshes, moved the bound by at most 0.2 s on seeds
        0-2 for 3-10 s of wall time). One arm at a time (single-arm mode) shares one
        time per stop. The arms part is the assignment's proven bound
        (:func:`~harvest_plan.executive.stop_planner.assignment_lower_bound_s`).
        Non-overlap time: travel, settling and captures (arms parked).
        """
        options = self.bound_options(run)
        lp = assignment_lower_bound_s(options, len(run.stops))
        fixed = sum(st.travel_in_s + st.perceive_s for st in run.stops)
        return fixed + lp, fixed, lp

    def bound_options(self, run: RowRun) -> dict[str, list[Option]]:
        """The bound's options: ``fruit_<i>`` → its (stop, arm, cycle bound) options."""
        mp = self.params.motion
        twist = {a: twist_duration_s(self.robot.arm(a), self.limits[a], mp) for a in ARMS}
        options: dict[str, list[Option]] = {}
        for i, (centre_row, radius) in self.picked_targets(run).items():
            opts = []
            for s, st in enumerate(run.stops):
                c = centre_row - np.array([st.x_m, 0.0, 0.0])
                for a in ARMS:
                    info = self.robot.arm(a)
                    lb = cycle_lower_bound_s(
                        info, c, radius, self.q_drop[a], self.limits[a], mp, twist_s=twist[a]
                    )
                    if math.isfinite(lb):
                        opts.append(Option(s, a if self.params.dual_arm else "one", lb))
            options[f"fruit_{i}"] = opts
        return options

    @staticmethod
    def picked_targets(run: RowRun) -> dict[int, tuple[np.ndarray, float]]:
        """Row fruit index → (centre ``row`` m, radius m) of the target it was picked as.

        The pose the executive grasped it at (the map's estimate at that stop), which is the
        task the bound is about; with perception it differs from the real pose by the
        localisation error.
        """
        out: dict[int, tuple[np.ndarray, float]] = {}
        for i, (k, _arm, _t, name) in run.picked.items():
            st = run.stops[k]
            for _, res in st.runs:
                for f in res.report.fruits:
                    if f.target == name and f.outcome == "harvested":
                        centre = np.asarray(f.centre_world, dtype=float) + [st.x_m, 0.0, 0.0]
                        out[i] = (centre, float(f.radius_m))
        return out

    # --- the report -----------------------------------------------------------------------

    def reachable(self) -> dict[int, tuple[str, ...]]:
        """Row fruit index → arms with a free-end-effector IK grasp from some candidate stop.

        In the real scene, where fruit that are themselves reachable may be picked first: the
        fixpoint of "reachable if some arm's grasp from below, from some candidate stop, has
        an end-effector that touches neither the trellis nor any fruit outside the reachable
        set" (starting from the empty set; each round can only add fruit). The definition of
        ``unreachable``.
        """
        g = self.row.geometry
        out: dict[int, tuple[str, ...]] = {}
        todo = set(range(g.n_fruits))
        while True:
            scenes: dict[float, Scene] = {}
            added = False
            for i in sorted(todo):
                c, r = g.fruit_centre[i], float(g.fruit_radius[i])
                arms: set[str] = set()
                for x in self.candidates:
                    if abs(c[0] - x) > 0.9 or len(arms) == 2:
                        continue
                    xf = float(x)
                    if xf not in scenes:
                        scenes[xf] = self.row.stop_scene(
                            xf,
                            exclude_fruit=frozenset(out),
                            half_width_m=self.rp.view_half_width_m,
                        )
                    cw = c - np.array([xf, 0.0, 0.0])
                    arms |= set(self._probe.ee_reachable_by(cw, r, f"fruit_{i}", scenes[xf]))
                if arms:
                    out[i] = tuple(a for a in ARMS if a in arms)
                    added = True
            todo -= set(out)
            if not added or not todo:
                break
        return {i: out.get(i, ()) for i in range(g.n_fruits)}

    def report(self, run: RowRun, targets_source: str) -> RowReport:
        """The run's :class:`~harvest_plan.executive.row_report.RowReport` (checked)."""
        w_report = time.perf_counter()
        g = self.row.geometry
        fmap = run.fruit_map
        reach = self.reachable()
        # Map records never matched during the run: nearest real fruit within match_m.
        assoc: dict[int, list[MapRecord]] = {}
        n_false = 0
        for rec in fmap.records:
            i = run.truth_of.get(rec.name)
            if i is None:
                d = np.linalg.norm(g.fruit_centre - rec.centre_row, axis=1)
                j = int(np.argmin(d))
                i = j if d[j] <= self.rp.match_m else None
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
        harvested = [f for f in fruits if f.outcome == "harvested"]
        n_h = len(harvested)
        makespan = run.makespan_s
        lb, fixed, lp = self.lower_bound_s(run)
        parked = sum(st.travel_in_s + st.perceive_s for st in run.stops)
        stops = []
        for st in run.stops:
            busy = {
                a: arm_time_in(run.timelines[a].segments, st.work_start_s, st.leave_s) for a in ARMS
            }
            work = (
                st.leave_s
                - st.work_start_s
                - (st.perceive_s - self.rp.platform.settle_s - self.rp.platform.capture_s)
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
                )
            )
        arms = []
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
        picked_exec = [
            f
            for st in run.stops
            for _, res in st.runs
            for f in res.report.fruits
            if f.outcome == "harvested" and run.truth_of.get(f.target) in run.picked
        ]
        n_reach = sum(f.reachable for f in fruits)
        params = {
            "executive": {k: v for k, v in asdict(self.params).items() if k != "drop_tip_world"},
            "row": asdict(self.row.params),
            "harvest": asdict(self.rp),
        }
        rep = RowReport(
            row_seed=self.row.params.seed,
            row_length_m=self.row.length_m,
            targets_source=targets_source,
            mode="dual-arm" if self.params.dual_arm else "single-arm",
            n_fruits=len(fruits),
            n_reachable=n_reach,
            n_harvested=n_h,
            n_by_outcome={o: sum(f.outcome == o for f in fruits) for o in ROW_OUTCOMES},
            n_contacts=len(run.contacts),
            contacts=tuple(run.contacts),
            n_stops=len(run.stops),
            n_map_fruit=len(fmap),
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
