"""Solving one harvest cycle: grasp/insertion/twist/retreat, planned approach and drop, timing.

The insertion, twist and retreat come from :func:`harvest_plan.harvest.motion.plan_harvest_motion`;
the approach (drop pose → pre-grasp) and the drop (retreat end → drop pose) are planned here
(straight joint motion first, then the planners), shortcut, timed with toppra and validated
with the exact model, with the other arm parked. Joint values in rad, times in s.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterator, Mapping

import numpy as np

from harvest_plan.executive.arm_configuration import full_configuration
from harvest_plan.executive.cycle import Cycle
from harvest_plan.executive.params import ExecutiveParams, Target
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.harvest.motion import HarvestMotion, plan_harvest_motion
from harvest_plan.planning.shortcut import shortcut_path
from harvest_plan.planning.timing import (
    JointLimits,
    Trajectory,
    hold,
    time_for_execution,
    time_parameterize,
)
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.sweep import certify_polyline, joint_sweep_radii, sweep_samples
from harvest_plan.scene.scene import Scene

__all__ = ["CyclePlanner"]


MotionSolver = Callable[[np.ndarray, list[int]], tuple[HarvestMotion | None, str]]
"""``(q_reference (6,) rad, IK branches to exclude) → (motion or None, reason)`` for one fruit."""


class CyclePlanner:
    """Solves cycles of one robot in the planning scene."""

    def __init__(
        self,
        robot: DualArmRobot,
        scene: Scene,
        params: ExecutiveParams,
        limits: Mapping[str, JointLimits],
        switch: SceneSwitch,
        q_drop: Mapping[str, np.ndarray],
    ) -> None:
        """Set up the planner.

        Args:
            robot: The dual-arm robot.
            scene: Planning scene, ``world``.
            params: Executive parameters.
            limits: Per arm, its joint limits for timing.
            switch: The shared backend.
            q_drop: Per arm, its drop pose (6,), rad (where every cycle starts and ends).
        """
        self.robot = robot
        self.scene = scene
        self.params = params
        self.limits = limits
        self.switch = switch
        self.backend = switch.backend
        self.q_drop = q_drop
        self.sweep_radii = {a: joint_sweep_radii(robot, robot.groups[a]) for a in q_drop}

    def validate(self, arm: str, path: np.ndarray, q_fixed: np.ndarray) -> tuple[bool, str]:
        """Exact check of the polyline ``path`` ((n, 6), rad) of ``arm``; (free, why).

        Against the backend's current scene, at samples no joint ``validation_step_rad`` and
        no point of the arm ``max_sweep_m`` apart (:mod:`harvest_plan.robot.sweep`); with
        ``certify_clearance``, the arm's clearance to the scene at those samples (bisected
        where it is small) then proves every straight piece between them free of the scene
        (:func:`~harvest_plan.robot.sweep.certify_polyline`). Without it, a contact between
        two free samples is at most ``max_sweep_m / 2`` deep.
        """
        p = self.params
        group = self.robot.groups[arm]
        path = sweep_samples(path, self.sweep_radii[arm], p.max_sweep_m)
        ok, msg = self.backend.validate(group, path, q_fixed, p.validation_step_rad)
        if not ok or not p.certify_clearance:
            return ok, msg

        def clearance_of(qs: np.ndarray) -> np.ndarray:
            full = np.tile(q_fixed, (len(qs), 1))
            full[:, group.q_indices] = qs
            return self.backend.clearance(group, full, p.max_sweep_m)

        proven, _ = certify_polyline(path, self.sweep_radii[arm], clearance_of)
        if not proven:
            return False, "passes within 0.1 mm of a scene object (clearance not proven)"
        return True, ""

    def time_path(self, arm: str, path: np.ndarray, q_fixed: np.ndarray) -> tuple[Trajectory, bool]:
        """Time a ``(n, 6)`` path (spline if valid, else linear); return it and its validity."""
        group = self.robot.groups[arm]
        lim = self.limits[arm]
        step = self.params.validation_step_rad

        def free(qs: np.ndarray) -> bool:
            return bool(self.validate(arm, qs, q_fixed)[0])

        if not self.params.spline_timing:
            traj = time_parameterize(path, lim, "linear")
        else:
            traj = time_for_execution(path, lim, free, group.lower, group.upper, step)
            if traj.interpolation == "spline":
                return traj, True  # its dense samples were checked
        return traj, free(traj.waypoints)

    def reverse(self, arm: str, traj: Trajectory) -> Trajectory:
        """The same geometric path backwards, re-timed (rest to rest, same limits)."""
        path = traj.waypoints[::-1]
        interp = "spline" if traj.interpolation == "spline" else "linear"
        if traj.interpolation == "hold":
            return hold(path[0], 0.0)
        return time_parameterize(path, self.limits[arm], interp)  # type: ignore[arg-type]

    def shortcut(self, arm: str, path: np.ndarray, q_fixed: np.ndarray, seed: int) -> np.ndarray:
        """``path`` shortened by ``shortcut_iterations`` exact-checked random shortcuts."""

        def ok(a: np.ndarray, b: np.ndarray) -> bool:
            return self.validate(arm, np.stack([a, b]), q_fixed)[0]

        return shortcut_path(path, ok, self.params.shortcut_iterations, seed)

    def plan_motion(
        self,
        arm: str,
        start: np.ndarray,
        goal: np.ndarray,
        q_fixed: np.ndarray,
        seed: int,
        deadline: float,
    ) -> tuple[Trajectory | None, int, str, str]:
        """Plan, time and validate one motion; returns (trajectory, calls, status, planner).

        The straight joint-space motion is tried first (``"direct"``). When start and goal
        share the wrist_3 angle (the twist start), the planner plans the other five joints
        only: wrist_3 just spins the cylindrical end-effector, so planning it would only add
        useless wrist swings. ``deadline`` is a ``time.perf_counter()`` value, s.
        """
        group = self.robot.groups[arm]
        if np.max(np.abs(start - goal)) < 1e-9:
            return hold(start, 0.0), 0, "", ""
        if self.params.try_direct:
            traj, ok = self.time_path(arm, np.stack([start, goal]), q_fixed)
            if ok:
                return traj, 0, "", "direct"
        plan_group, idx = group, np.arange(group.dof)
        if abs(start[-1] - goal[-1]) < 1e-9:
            plan_group = self.robot.group(list(group.joint_names[:-1]))
            idx = np.arange(group.dof - 1)
        qf = q_fixed.copy()
        qf[group.q_indices] = start
        attempts = 0
        status = ""
        for planner in (self.params.planner, *self.params.fallback_planners):
            for attempt in range(self.params.plan_attempts):
                left = deadline - time.perf_counter()
                if left <= 0:
                    return None, attempts, status or "give-up time reached", planner
                attempts += 1
                res = self.backend.plan(
                    plan_group,
                    start[idx],
                    goal[idx],
                    qf,
                    planner,
                    min(self.params.call_time_limit_s, left),
                    seed + attempt,
                    max_checks=self.params.call_max_checks,
                )
                status = f"{planner}: {res.status}"
                if not (res.solved and res.validated):
                    continue
                path = np.tile(start, (len(res.path), 1))
                path[:, idx] = res.path
                path = self.shortcut(arm, path, q_fixed, seed + attempt)
                traj, ok = self.time_path(arm, path, q_fixed)
                if ok:
                    return traj, attempts, "", planner
                status = f"{planner}: timed path failed validation"
        return None, attempts, status, ""

    def _approach_goals(
        self,
        first: HarvestMotion,
        q_drop: np.ndarray,
        motion_for: MotionSolver,
    ) -> Iterator[HarvestMotion]:
        """Pre-grasp goals in the order they are tried when an approach is not found.

        The valid IK branches in least-motion order (``first`` is the best), each followed
        by its windings (:meth:`_windings`).
        """
        tried: list[int] = []
        motion: HarvestMotion | None = first
        while motion is not None:
            yield from self._windings(motion, q_drop, motion_for)
            tried.append(motion.ik_branch)
            motion, _ = motion_for(q_drop, tried)

    def _windings(
        self,
        motion: HarvestMotion,
        q_drop: np.ndarray,
        motion_for: MotionSolver,
    ) -> Iterator[HarvestMotion]:
        """``motion``, then the same IK branch with one joint turning the other way round.

        A joint with a range over 2π reaches the same angle two ways; the selector takes
        the one nearer ``q_drop``, whose route may be blocked (e.g. an upper arm swinging
        down past its pedestal) while the other way is open. An alternative is that joint's
        value 2π away on the other side of ``q_drop`` (a value 2π further on the same side
        only adds a full turn). They come proximal joint first (the joints that move the big
        links), each re-solved (insertion, twist, retreat) from a reference with that joint
        moved; wrist_3 is never shifted (the twist sets it).
        """
        yield motion
        group = self.robot.groups[motion.arm]
        others = [b for b in range(8) if b != motion.ik_branch]
        for j in range(group.dof - 1):
            way = motion.q_pregrasp[j] - q_drop[j]
            alt = motion.q_pregrasp[j] - math.copysign(2.0 * math.pi, way)
            if way == 0.0 or not group.lower[j] <= alt <= group.upper[j]:
                continue
            q_ref = q_drop.copy()
            q_ref[j] = alt
            cand, _ = motion_for(q_ref, others)
            if cand is not None and not np.allclose(cand.q_pregrasp, motion.q_pregrasp):
                yield cand

    def solve(
        self, arm: str, target: Target, q_other: np.ndarray, removed: frozenset[str], seed: int
    ) -> tuple[Cycle | None, str, float, int]:
        """Solve and plan one cycle; returns (cycle, reason, wall time s, planner calls).

        Args:
            arm: The arm.
            target: The target.
            q_other: The other arm's configuration (6,), rad, during the whole cycle.
            removed: Scene objects gone by then (fruits picked before).
            seed: Seed of the planner calls.
        """
        t_start = time.perf_counter()
        # Reproducible runs bound each call by checks, so no wall-clock give-up either.
        reproducible = self.params.planning_time_s is not None
        deadline = math.inf if reproducible else t_start + self.params.give_up_s
        info = self.robot.arm(arm)
        q_drop = self.q_drop[arm]
        q_fixed = full_configuration(self.robot, arm, q_drop, q_other)
        in_scene = target.name in set(self.scene.names)
        allowed = ((target.name, f"{arm}_ee"),) if in_scene else ()

        def validate(path: np.ndarray, target_allowed: bool) -> tuple[bool, str]:
            self.switch.use(self.scene, removed, allowed if target_allowed else ())
            return self.validate(arm, path, q_fixed)

        def motion_for(q_ref: np.ndarray, exclude: list[int]) -> tuple[HarvestMotion | None, str]:
            return plan_harvest_motion(
                info,
                target.centre_world,
                target.radius_m,
                q_ref,
                validate,
                self.params.motion,
                self.limits[arm],
                exclude_branches=exclude,
            )

        motion, why = motion_for(q_drop, [])
        if motion is None:
            return None, f"no valid grasp/insertion: {why}", time.perf_counter() - t_start, 0
        failures: list[str] = []
        n1 = 0
        approach: Trajectory | None = None
        goals = self._approach_goals(motion, q_drop, motion_for)
        for cand in itertools.islice(goals, self.params.approach_goals):
            self.switch.use(self.scene, removed, ())
            approach, n, st1, pl1 = self.plan_motion(
                arm, q_drop, cand.q_pregrasp, q_fixed, seed + 2000 * len(failures), deadline
            )
            n1 += n
            if approach is not None:
                motion = cand
                break
            q_txt = np.array2string(cand.q_pregrasp, precision=2, floatmode="fixed")
            failures.append(f"IK branch {cand.ik_branch} {q_txt}: {st1}")
        if approach is None:
            wall = time.perf_counter() - t_start
            return None, f"no approach path ({'; '.join(failures)})", wall, n1
        self.switch.use(self.scene, removed | {target.name}, ())
        drop: Trajectory | None = None
        n2, st2, pl2 = 0, "", ""
        if np.max(np.abs(motion.q_retreat - motion.q_pregrasp)) < 1e-9:
            # Back the way it came (the same curve; validated again all the same).
            rev = self.reverse(arm, approach)
            _, qs = rev.dense_samples(
                self.params.validation_step_rad, self.sweep_radii[arm], self.params.max_sweep_m
            )
            if self.validate(arm, qs, q_fixed)[0]:
                drop, pl2 = rev, "reverse"
        if drop is None:
            drop, n2, st2, pl2 = self.plan_motion(
                arm, motion.q_retreat, q_drop, q_fixed, seed + 1000, deadline
            )
        if drop is None:
            return None, f"no drop path ({st2})", time.perf_counter() - t_start, n1 + n2
        wall = time.perf_counter() - t_start
        used = "/".join(dict.fromkeys(x for x in (pl1, pl2) if x))
        return Cycle(target, motion, approach, drop, wall, n1 + n2, used), "", wall, n1 + n2
