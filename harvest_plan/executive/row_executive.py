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
from dataclasses import replace

import numpy as np

from harvest_plan.exceptions import HarvestPlanError, InvalidInputError
from harvest_plan.executive.arm_configuration import (
    ARMS,
    configurations_at,
    full_configuration,
    other_arm,
)
from harvest_plan.executive.audit import audit_run
from harvest_plan.executive.backend import PlanningBackend
from harvest_plan.executive.cycle_cost import CycleCostModel
from harvest_plan.executive.cycle_planner import CyclePlanner
from harvest_plan.executive.drop_poses import drop_candidates
from harvest_plan.executive.executive import HarvestExecutive
from harvest_plan.executive.fruit_map import FruitMap, MapRecord
from harvest_plan.executive.occupancy import occupancy_obstacles
from harvest_plan.executive.params import ExecutiveParams, Target
from harvest_plan.executive.platform_audit import audit_platform_move
from harvest_plan.executive.row_params import ARM_REACH_X_M, Perceiver, RowHarvestParams
from harvest_plan.executive.row_report import (
    RowReport,
)
from harvest_plan.executive.row_report_builder import build_row_report
from harvest_plan.executive.row_run import RowRun, RowStop
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.executive.stop_planner import (
    Option,
    assignment_lower_bound_s,
    plan_stops,
)
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.executive.travel_pose import travel_poses
from harvest_plan.executive.unseen_load import frontier_m, reach_along_row_m, unseen_options
from harvest_plan.planning.timing import JointLimits, Trajectory
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.row import Row
from harvest_plan.scene.scene import Scene, Sphere

__all__ = ["RowHarvester"]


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
        """Set up the harvest of ``row`` with one shared planning ``backend``.

        Raises:
            InvalidInputError: ``robot``, ``row``, ``params`` or ``row_params`` of the wrong type.
        """
        for name, value, kind, want in (
            ("robot", robot, DualArmRobot, "a DualArmRobot"),
            ("row", row, Row, "a Row (generate_row)"),
            ("params", params, (ExecutiveParams, type(None)), "ExecutiveParams or None"),
            ("row_params", row_params, (RowHarvestParams, type(None)), "RowHarvestParams or None"),
        ):
            if not isinstance(value, kind):
                raise InvalidInputError(
                    f"RowHarvester: {name} must be {want}, got {type(value).__name__}"
                )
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
        self.costs = CycleCostModel(
            robot, self.q_drop, self.limits, self.params.motion, self.rp.costs
        )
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
                if abs(rec.centre_row[0] - x) > ARM_REACH_X_M:
                    continue
                c = rec.centre_row - np.array([x, 0.0, 0.0])
                for a in self._probe.ee_reachable_by(c, rec.radius_m, rec.name, scene):
                    if not self._probe.robot_allows(a, c, rec.radius_m):
                        continue
                    if self.rp.scene_checked_options and not self._probe.scene_allows(
                        a, c, rec.radius_m, scene
                    ):
                        continue
                    kind = (
                        "direct"
                        if self._probe.straight_approach(a, c, rec.radius_m, scene)
                        else "planned"
                    )
                    cost = self.costs.estimate_s(a, c, rec.radius_m, kind)
                    if not math.isfinite(cost):
                        continue  # no cycle exists (the bound's floor): no option
                    # One arm at a time: both arms' work adds up in one time per stop.
                    label = a if self.params.dual_arm else "one"
                    out[rec.name].append(Option(s, label, cost))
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
        self.costs.reset()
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
                and r.centre_row[0] <= ahead[-1] + ARM_REACH_X_M
            ]
            options = self._options(live, ahead, known)
            stop_cost = (
                pp.speed_m_s / pp.acceleration_m_s2 + pp.settle_s + pp.capture_s
            ) + rp.stop_overhead_s
            expected: dict[str, list[Option]] = {}
            front = frontier_m(fmap.records)
            # Only the row's last plan (its end within reach of the last candidate) prices
            # them: earlier, a stop past the horizon can still take what is not seen yet.
            last = ahead[-1] + reach_along_row_m(live, options, ahead) >= L - 1e-9
            if rp.unseen_window_m is not None and front is not None and last:
                expected = unseen_options(
                    live,
                    options,
                    frontier=front,
                    row_end_m=L,
                    n_candidates=len(ahead),
                    window_m=rp.unseen_window_m,
                    grid_m=rp.grid_m,
                )
            stop.n_expected_unseen = len(expected)
            plan = plan_stops({**options, **expected}, len(ahead), stop_cost, forced_open=[0])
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
        """The planning scene at ``stop`` now: :meth:`_known_scene` plus its occupancy obstacles."""
        x, k = stop.x_m, stop.index
        scene = known(x)
        if self.rp.occupancy is None or stop.points is None:
            return scene
        wo = time.perf_counter()
        trellis = self.row.view(x, self.rp.view_half_width_m)[0]
        live = [r for r in run.fruit_map.live_records()]
        obstacles = occupancy_obstacles(
            stop.points,
            self.rp.occupancy,
            np.array([r.centre_row - [x, 0.0, 0.0] for r in live]).reshape(-1, 3),
            np.array([r.radius_m for r in live]),
            np.vstack([trellis.post_p0, trellis.wire_p0, trellis.branch_p0]),
            np.vstack([trellis.post_p1, trellis.wire_p1, trellis.branch_p1]),
            np.concatenate([trellis.post_radius, trellis.wire_radius, trellis.branch_radius]),
            prefix=f"occupied_{k}_{len(stop.runs)}",
        )
        stop.n_occupied = len(obstacles)
        stop.occupancy_wall_s += time.perf_counter() - wo
        return scene.with_objects(obstacles)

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
        reaches the fruit). After the pass, each harvested cycle teaches the stop planner's
        cost model (:attr:`costs`) its arm's excess over the cycle's floor.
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
        for f in res.report.fruits:
            if f.outcome == "harvested" and f.arm in ARMS:
                kind = "direct" if str(f.planner).startswith("direct") else "planned"
                self.costs.learn(
                    str(f.arm), np.asarray(f.centre_world), f.radius_m, f.cycle_s, kind
                )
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
        options: dict[str, list[Option]] = {}
        for i, (centre_row, radius) in self.picked_targets(run).items():
            opts = []
            for s, st in enumerate(run.stops):
                c = centre_row - np.array([st.x_m, 0.0, 0.0])
                for a in ARMS:
                    lb = self.costs.floor_s(a, c, radius)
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
                    if abs(c[0] - x) > ARM_REACH_X_M or len(arms) == 2:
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
        """The run's :class:`~harvest_plan.executive.row_report.RowReport` (checked).

        See :func:`~harvest_plan.executive.row_report_builder.build_row_report`.
        """
        w_report = time.perf_counter()
        reach = self.reachable()
        return build_row_report(run, reach, self.lower_bound_s(run), targets_source, w_report)
