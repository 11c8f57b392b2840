"""Harvest executive: both arms pick a whole canopy stop in simulated time.

For each target, in harvest order, the arm it is assigned to runs one **cycle**:

    approach (planned, T-RRT by default) → insertion → twist → retreat → drop (planned)

(:mod:`harvest_plan.harvest_motion` builds the insertion/twist/retreat; the two planned
motions start or end at the arm's drop pose). Every path is timed with toppra
(:mod:`harvest_plan.timing`) and validated with the exact collision model; a picked fruit
leaves the scene; a target with no valid motion within ``give_up_s`` of wall time is skipped
with its reason (the paper's give-up).

**Simulated time.** Each arm has a timeline of timed segments. Planning is placed on it
explicitly: the planner of an arm starts on its next target when the current twist starts
(so planning overlaps the twist, retreat and drop, and never idles the arm unless it takes
longer than those), and its measured wall time is the simulated time it takes. Only the first
target of each arm waits for its planner.

**Two arms.** Targets are split by reach (fruits only one arm can grasp go to it) and the
rest balanced between the arms by height. Each arm plans against the scene with the other
arm parked at its drop pose (where an arm waits whenever it waits). The upper arm has
priority: its timeline is built first, untouched by the lower arm; each lower-arm cycle is
then fitted into the upper arm's timeline: if the swept
volumes of the two arms over the cycle's time window (boxes around the link frames,
inflated by ``swept_margin_m``) overlap, the two arms are checked against each other in time
(exact meshes, at every time sample of either arm), and on contact the lower arm waits until the
upper arm's segment ends (it planned with the upper arm parked, so waiting is enough).

**Audit.** At the end the whole run is replayed in time against the ground-truth scene (12-D
configurations, exact meshes, every fruit not yet picked, the target fruit allowed to touch
only its end-effector during insertion and twist) and every contact is reported.

The collision checks and planning go through a :class:`PlanningBackend`;
:func:`default_backend` builds one over :mod:`harvest_plan.planning`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from harvest_plan.backend import BackendPlan, PlannerBackend, PlanningBackend
from harvest_plan.dual_arm import DualArmRobot
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.grasp import grasp_poses_from_below
from harvest_plan.harvest_motion import (
    HarvestMotion,
    HarvestMotionParams,
    plan_harvest_motion,
    with_twist_start,
)
from harvest_plan.report import ArmSummary, Contact, FruitRecord, HarvestReport
from harvest_plan.robot import DEFAULT_ACCELERATION_RAD_S2
from harvest_plan.scene import Box, Capsule, Scene, Sphere
from harvest_plan.timeline import ArmTimeline, Segment
from harvest_plan.timing import JointLimits, Trajectory, hold, time_parameterize

logger = logging.getLogger(__name__)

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

ARMS = ("upper", "lower")

UR_MOVEIT_ACCELERATION_RAD_S2 = DEFAULT_ACCELERATION_RAD_S2
"""Joint acceleration limit of every UR joint, rad/s², from Universal Robots' MoveIt config
(``UniversalRobots/Universal_Robots_ROS2_Driver``, ``ur_moveit_config/config/joint_limits.yaml``,
``max_acceleration: 5.0`` for all six joints); the URDF has no acceleration field."""


@dataclass(frozen=True)
class Target:
    """A fruit to pick.

    Attributes:
        name: Target name; for ground-truth targets the scene name of the fruit.
        centre_world: (3,) centre in ``world``, m.
        radius_m: Radius, m.
    """

    name: str
    centre_world: np.ndarray
    radius_m: float

    def __post_init__(self) -> None:
        c = np.asarray(self.centre_world, dtype=float).reshape(-1)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise InvalidInputError(f"target {self.name!r}: centre must be 3 finite numbers")
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise InvalidInputError(
                f"target {self.name!r}: radius must be > 0, got {self.radius_m}"
            )
        c.setflags(write=False)
        object.__setattr__(self, "centre_world", c)


@dataclass(frozen=True)
class ExecutiveParams:
    """Parameters of the executive (times in s, lengths in m, angles in rad).

    Attributes:
        planner: Planner name for the approach and drop motions.
        fallback_planners: Planners tried, in order, when ``planner`` finds no valid path in
            its attempts (the planner that produced each path is in the report).
        plan_time_limit_s: Time limit of one planner call, s.
        plan_attempts: Planner calls (different seeds) per planner and motion.
        give_up_s: Wall time after which a target is skipped, s (the paper gives up at 10 s).
        dual_arm: Use both arms at once; False runs one arm at a time (the upper arm's
            cycles, then the lower arm's, never overlapping).
        motion: Insertion/twist/retreat parameters.
        acceleration_rad_s2: Joint acceleration limit for timing (every joint, the twist
            included), rad/s²; ``None`` = the robot model's default. The default 5.0 is the
            ``max_acceleration`` of every UR joint in Universal Robots' own MoveIt
            configuration (``UniversalRobots/Universal_Robots_ROS2_Driver``,
            ``ur_moveit_config/config/joint_limits.yaml``: "the robot does not inherently have
            any limits on joint accelerations (only on torques) ... chosen conservatively");
            URDFs carry no acceleration limit.
        drop_tip_world: Per arm, the end-effector tip position of the drop pose (tool up),
            ``world``, m. The defaults sit just below and in front of each arm's band, where a
            catching conveyor/net under the canopy takes the fruit (as harvesters of this kind
            drop it), so the drop and the next approach are short: upper (0, 0.45, 1.20) just
            below the upper band (fruit y ≈ 0.53–0.65 m, z ≥ 1.2 m), lower (0, 0.45, 0.90) in
            front of the lower band's middle (fruit y ≈ 0.75–0.9 m, z 0.6–1.1 m). Closer
            lower tips (y 0.55, z 0.75) fold the UR3 over its pedestal on some seeds.
        validation_step_rad: Largest joint step between exact checks, rad.
        twist_audit_step_rad: Largest wrist_3 step between audit samples of a twist, rad (the
            twist only spins the end-effector about its own axis).
        swept_margin_m: Inflation of the link boxes of the swept-volume test, m.
        max_lower_delays: Times a lower-arm cycle may be delayed before it is skipped.
        spline_timing: Time planned paths as one spline (validated, linear fallback) rather
            than stopping at each waypoint.
        try_direct: Try the straight joint-space motion before calling the planner (reported
            as planner ``"direct"``).
        shortcut_iterations: Random shortcuts (exact-validated) applied to each planned path
            before timing; 0 keeps the planner's path.
        audit: Replay the run against the ground-truth scene at the end.
        planning_time_s: Simulated duration of each planning job, s; ``None`` uses the
            measured wall time (realistic, but the timeline then varies slightly from run to
            run); a number makes the whole run reproducible.
        seed: Base seed of every planner call.
    """

    planner: str = "TRRT"
    fallback_planners: tuple[str, ...] = ("RRTConnect",)
    plan_time_limit_s: float = 1.0
    plan_attempts: int = 2
    give_up_s: float = 10.0
    dual_arm: bool = True
    motion: HarvestMotionParams = field(default_factory=HarvestMotionParams)
    acceleration_rad_s2: float | None = UR_MOVEIT_ACCELERATION_RAD_S2
    drop_tip_world: Mapping[str, tuple[float, float, float]] = field(
        default_factory=lambda: {"upper": (0.0, 0.45, 1.20), "lower": (0.0, 0.45, 0.90)}
    )
    validation_step_rad: float = 0.01
    twist_audit_step_rad: float = 0.1
    swept_margin_m: float = 0.1
    max_lower_delays: int = 8
    spline_timing: bool = True
    try_direct: bool = True
    shortcut_iterations: int = 30
    audit: bool = True
    planning_time_s: float | None = None
    seed: int = 0


@dataclass
class _Cycle:
    target: Target
    motion: HarvestMotion
    approach: Trajectory
    drop: Trajectory
    planning_time_s: float
    attempts: int
    planners: str = ""

    @property
    def duration_s(self) -> float:
        return (
            self.approach.duration_s
            + self.motion.insertion.duration_s
            + self.motion.twist.duration_s
            + self.motion.retreat.duration_s
            + self.drop.duration_s
        )


@dataclass
class _Stats:
    overlaps: int = 0
    waits: int = 0
    wait_other: dict[str, float] = field(default_factory=lambda: dict.fromkeys(ARMS, 0.0))
    wait_plan: dict[str, float] = field(default_factory=lambda: dict.fromkeys(ARMS, 0.0))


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
        end = max([tl.end_s for tl in self.timelines.values()] + [dt_s])
        t = np.arange(0.0, end + dt_s, dt_s)
        q = np.tile(self.robot.neutral(), (t.size, 1))
        for arm, tl in self.timelines.items():
            q[:, self.robot.groups[arm].q_indices] = tl.q_at(t)
        return t, q


# ----------------------------------------------------------------------------- executive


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
        self._scene_key: object = None
        self._reach_cache: dict[object, tuple[str, ...]] = {}
        self._coal_cache: dict[int, list[tuple[str, object, object]]] = {}
        self.q_drop = self._drop_configurations()

    # ---------------------------------------------------------------- scene handling
    def _use_scene(
        self, base: Scene, removed: frozenset[str], allowed: tuple[tuple[str, str], ...]
    ) -> None:
        key = (id(base), removed, allowed)
        if key == self._scene_key:
            return
        names = set(base.names)
        scene = base.without(sorted(removed & names))
        allowed_ok = [p for p in allowed if p[0] in set(scene.names)]
        if allowed_ok:
            scene = scene.with_allowed(allowed_ok)
        self.backend.set_scene(scene)
        self._scene_key = key

    def _full(self, arm: str, q_arm: np.ndarray, q_other: np.ndarray) -> np.ndarray:
        q = self.robot.neutral()
        q[self.robot.groups[arm].q_indices] = q_arm
        other = "lower" if arm == "upper" else "upper"
        q[self.robot.groups[other].q_indices] = q_other
        return q

    # ---------------------------------------------------------------- drop poses
    def _drop_candidates(self, arm: str) -> list[np.ndarray]:
        """IK solutions (tool up, wrist_3 at the twist start) of tips near the configured one.

        Ordered by the tip's distance to ``drop_tip_world[arm]``, then by joint distance to an
        elbow-up, wrist_2 = +π/2 reference (the branch most grasps from below use).
        """
        from harvest_plan.ik import nearest_equivalent, ur_ik

        info = self.robot.arm(arm)
        tip0 = np.asarray(self.params.drop_tip_world[arm], dtype=float)
        steps = (0.0, -0.05, 0.05, -0.1, 0.1, -0.15, 0.15)
        offsets = sorted(
            ((0.0, dy, dz) for dy in steps for dz in steps), key=lambda o: float(np.linalg.norm(o))
        )
        q_ref = np.array([math.pi / 2, -math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2, 0.0])
        out: list[np.ndarray] = []
        for off in offsets:
            T = grasp_poses_from_below(tip0 + off, 0.01, info.ee_length_m, [0.0], 0.0)[0]
            sols = ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, T))
            sols = nearest_equivalent(sols, q_ref, info.group.lower, info.group.upper)
            sols = sols[~np.isnan(sols).any(axis=1)]
            sols = sols[np.argsort(np.abs(sols - q_ref).sum(axis=1), kind="stable")]
            margin = self.params.motion.twist_joint_margin_rad
            out.extend(with_twist_start(q, info, margin) for q in sols)
        return out

    def _drop_configurations(self) -> dict[str, np.ndarray]:
        """Collision-free drop poses near ``drop_tip_world`` (both scenes, both arms)."""
        cands = {arm: self._drop_candidates(arm) for arm in ARMS}
        for arm in ARMS:
            if not cands[arm]:
                raise InvalidInputError(
                    f"no drop pose of the {arm} arm near {self.params.drop_tip_world[arm]} is "
                    "reachable; change ExecutiveParams.drop_tip_world"
                )
        chosen = {arm: cands[arm][0] for arm in ARMS}
        scenes = [self.truth] if self.truth is self.scene else [self.truth, self.scene]

        def free(q: np.ndarray) -> bool:
            for sc in scenes:
                self._use_scene(sc, frozenset(), ())
                if not bool(self.backend.is_free(q[None])[0]):
                    return False
            return True

        for _ in range(2):  # the upper arm first, the lower around it, then the upper again
            for arm in ARMS:
                other = "lower" if arm == "upper" else "upper"
                for q in cands[arm]:
                    if free(self._full(arm, q, chosen[other])):
                        chosen[arm] = q
                        break
        qf = self._full("upper", chosen["upper"], chosen["lower"])
        if not free(qf):
            raise InvalidInputError(
                "no collision-free pair of drop poses within 0.15 m of "
                f"{dict(self.params.drop_tip_world)} ({self.backend.contacts(qf)}); change "
                "ExecutiveParams.drop_tip_world"
            )
        return chosen

    # ---------------------------------------------------------------- reachability
    def ee_reachable_by(
        self, centre: np.ndarray, radius: float, name: str | None, scene: Scene
    ) -> tuple[str, ...]:
        """Arms with an IK grasp of a fruit whose end-effector is collision-free.

        The issue's definition of a *reachable* fruit: some IK solution of the grasp pose
        exists within the joint limits, and the end-effector there (its exact collision
        geometry, checked with Coal) touches no scene object but the fruit itself; the rest
        of the arm is not checked (:meth:`reachable_by` checks it). The end-effector is
        axially symmetric and its pose is fixed by the grasp, so any one solution decides.
        """
        import coal
        import pinocchio as pin

        from harvest_plan.ik import nearest_equivalent, ur_ik

        shapes = self._coal_scene(scene)
        model, gmodel = self.robot.model, self.robot.collision_model
        data, gdata = model.createData(), pin.GeometryData(gmodel)
        out = []
        for arm in ARMS:
            info = self.robot.arm(arm)
            T = grasp_poses_from_below(
                centre, radius, info.ee_length_m, [0.0], self.params.motion.grasp_tip_offset_m
            )[0]
            sols = ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, T))
            sols = nearest_equivalent(sols, np.zeros(6), info.group.lower, info.group.upper)
            sols = sols[~np.isnan(sols).any(axis=1)]
            if sols.size == 0:
                continue
            q = self.robot.neutral()
            q[info.group.q_indices] = sols[0]
            pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
            free = True
            for gid, go in enumerate(gmodel.geometryObjects):
                if self.robot.link_of_geometry(gid) != f"{arm}_ee":
                    continue
                T_ee = coal.Transform3s(gdata.oMg[gid].rotation, gdata.oMg[gid].translation)
                for obj_name, shape, T_obj in shapes:
                    if obj_name == name:
                        continue
                    req, res = coal.CollisionRequest(), coal.CollisionResult()
                    if coal.collide(go.geometry, T_ee, shape, T_obj, req, res):
                        free = False
                        break
                if not free:
                    break
            if free:
                out.append(arm)
        return tuple(out)

    def _coal_scene(self, scene: Scene) -> list[tuple[str, object, object]]:
        """Scene primitives as Coal shapes with their poses (cached per scene)."""
        import coal

        key = id(scene)
        if key not in self._coal_cache:
            items = []
            for obj in scene.objects:
                if isinstance(obj, Sphere):
                    shape = coal.Sphere(obj.radius_m)
                elif isinstance(obj, Box):
                    shape = coal.Box(*obj.size_m)
                elif isinstance(obj, Capsule):
                    shape = coal.Capsule(obj.radius_m, obj.length_m)
                else:
                    shape = coal.Cylinder(obj.radius_m, obj.length_m)
                T = coal.Transform3s(obj.pose[:3, :3].copy(), obj.pose[:3, 3].copy())
                items.append((obj.name, shape, T))
            self._coal_cache[key] = items
        return self._coal_cache[key]

    def reachable_by(
        self, centre: np.ndarray, radius: float, name: str | None, scene: Scene
    ) -> tuple[str, ...]:
        """Arms with an IK grasp of a fruit whose configuration is collision-free.

        The fruit (scene object ``name``) may touch the end-effector; the other arm is at
        its drop pose.
        """
        key = (id(scene), name, tuple(np.round(np.asarray(centre, dtype=float), 9)), radius)
        if key in self._reach_cache:
            return self._reach_cache[key]
        out = []
        for arm in ARMS:
            info = self.robot.arm(arm)
            other = "lower" if arm == "upper" else "upper"
            allowed: tuple[tuple[str, str], ...] = ()
            if name is not None and name in set(scene.names):
                allowed = ((name, f"{arm}_ee"),)
            self._use_scene(scene, frozenset(), allowed)
            T = grasp_poses_from_below(
                centre, radius, info.ee_length_m, [0.0], self.params.motion.grasp_tip_offset_m
            )[0]
            from harvest_plan.ik import nearest_equivalent, ur_ik

            sols = ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, T))
            sols = nearest_equivalent(sols, np.zeros(6), info.group.lower, info.group.upper)
            sols = sols[~np.isnan(sols).any(axis=1)]
            if sols.size == 0:
                continue
            qs = np.stack(
                [
                    self._full(
                        arm,
                        with_twist_start(s, info, self.params.motion.twist_joint_margin_rad),
                        self.q_drop[other],
                    )
                    for s in sols
                ]
            )
            if bool(np.any(self.backend.is_free(qs))):
                out.append(arm)
        self._reach_cache[key] = tuple(out)
        return tuple(out)

    # ---------------------------------------------------------------- one cycle
    def _time_path(
        self, arm: str, path: np.ndarray, q_fixed: np.ndarray
    ) -> tuple[Trajectory, bool]:
        group = self.robot.groups[arm]
        lim = self.limits[arm]
        if self.params.spline_timing and len(path) > 2:
            traj = time_parameterize(path, lim, "spline")
            _, qs = traj.dense_samples(self.params.validation_step_rad)
            inside = np.all(qs >= group.lower - 1e-9) and np.all(qs <= group.upper + 1e-9)
            if inside:
                ok, _ = self.backend.validate(group, qs, q_fixed, self.params.validation_step_rad)
                if ok:
                    return traj, True
        traj = time_parameterize(path, lim, "linear")
        ok, _ = self.backend.validate(
            group, traj.waypoints, q_fixed, self.params.validation_step_rad
        )
        return traj, ok

    def _reverse(self, arm: str, traj: Trajectory) -> Trajectory:
        """The same geometric path backwards, re-timed (rest to rest, same limits)."""
        path = traj.waypoints[::-1]
        interp = "spline" if traj.interpolation == "spline" else "linear"
        if traj.interpolation == "hold":
            return hold(path[0], 0.0)
        return time_parameterize(path, self.limits[arm], interp)  # type: ignore[arg-type]

    def _shortcut(self, arm: str, path: np.ndarray, q_fixed: np.ndarray, seed: int) -> np.ndarray:
        """Shorten a valid joint path by random shortcuts checked with the exact model.

        ``shortcut_iterations`` times, two points are drawn on the path (uniformly in joint
        path length) and joined by a straight segment if that segment is collision-free;
        then waypoints whose removal keeps the path valid are dropped. Seeded, so
        deterministic.
        """
        n_iter = self.params.shortcut_iterations
        if n_iter <= 0 or len(path) <= 2:
            return path
        group = self.robot.groups[arm]
        step = self.params.validation_step_rad
        rng = np.random.default_rng(seed)

        def ok(a: np.ndarray, b: np.ndarray) -> bool:
            return self.backend.validate(group, np.stack([a, b]), q_fixed, step)[0]

        pts = [np.asarray(q, dtype=float) for q in path]
        for _ in range(n_iter):
            if len(pts) <= 2:
                break
            seg = np.array([np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:], strict=True)])
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            s1, s2 = np.sort(rng.uniform(0.0, cum[-1], 2))
            i1 = int(np.clip(np.searchsorted(cum, s1, side="right") - 1, 0, len(seg) - 1))
            i2 = int(np.clip(np.searchsorted(cum, s2, side="right") - 1, 0, len(seg) - 1))
            if i1 == i2:
                continue
            p1 = pts[i1] + (s1 - cum[i1]) / max(seg[i1], 1e-12) * (pts[i1 + 1] - pts[i1])
            p2 = pts[i2] + (s2 - cum[i2]) / max(seg[i2], 1e-12) * (pts[i2 + 1] - pts[i2])
            if ok(p1, p2):
                pts = pts[: i1 + 1] + [p1, p2] + pts[i2 + 1 :]
        k = 0
        while k + 2 < len(pts):  # drop waypoints that are not needed
            if ok(pts[k], pts[k + 2]):
                del pts[k + 1]
            else:
                k += 1
        return np.array(pts)

    def _plan_motion(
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
        useless wrist swings.
        """
        group = self.robot.groups[arm]
        if np.max(np.abs(start - goal)) < 1e-9:
            return hold(start, 0.0), 0, "", ""
        if self.params.try_direct:
            traj, ok = self._time_path(arm, np.stack([start, goal]), q_fixed)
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
                    min(self.params.plan_time_limit_s, left),
                    seed + attempt,
                )
                status = f"{planner}: {res.status}"
                if not (res.solved and res.validated):
                    continue
                path = np.tile(start, (len(res.path), 1))
                path[:, idx] = res.path
                path = self._shortcut(arm, path, q_fixed, seed + attempt)
                traj, ok = self._time_path(arm, path, q_fixed)
                if ok:
                    return traj, attempts, "", planner
                status = f"{planner}: timed path failed validation"
        return None, attempts, status, ""

    def _solve_cycle(
        self, arm: str, target: Target, q_other: np.ndarray, removed: frozenset[str], seed: int
    ) -> tuple[_Cycle | None, str, float, int]:
        """Solve and plan one cycle; returns (cycle, reason, wall time s, planner calls)."""
        t_start = time.perf_counter()
        deadline = t_start + self.params.give_up_s
        info = self.robot.arm(arm)
        group = self.robot.groups[arm]
        q_drop = self.q_drop[arm]
        q_fixed = self._full(arm, q_drop, q_other)
        in_scene = target.name in set(self.scene.names)
        allowed = ((target.name, f"{arm}_ee"),) if in_scene else ()

        def validate(path: np.ndarray, target_allowed: bool) -> tuple[bool, str]:
            self._use_scene(self.scene, removed, allowed if target_allowed else ())
            return self.backend.validate(group, path, q_fixed, self.params.validation_step_rad)

        motion, why = plan_harvest_motion(
            info,
            target.centre_world,
            target.radius_m,
            q_drop,
            validate,
            self.params.motion,
            self.limits[arm],
        )
        if motion is None:
            return None, f"no valid grasp/insertion: {why}", time.perf_counter() - t_start, 0
        self._use_scene(self.scene, removed, ())
        approach, n1, st1, pl1 = self._plan_motion(
            arm, q_drop, motion.q_pregrasp, q_fixed, seed, deadline
        )
        if approach is None:
            return None, f"no approach path ({st1})", time.perf_counter() - t_start, n1
        self._use_scene(self.scene, removed | {target.name}, ())
        drop: Trajectory | None = None
        n2, st2, pl2 = 0, "", ""
        if np.max(np.abs(motion.q_retreat - motion.q_pregrasp)) < 1e-9:
            # Back the way it came (the same curve; validated again all the same).
            rev = self._reverse(arm, approach)
            _, qs = rev.dense_samples(self.params.validation_step_rad)
            if self.backend.validate(
                self.robot.groups[arm], qs, q_fixed, self.params.validation_step_rad
            )[0]:
                drop, pl2 = rev, "reverse"
        if drop is None:
            drop, n2, st2, pl2 = self._plan_motion(
                arm, motion.q_retreat, q_drop, q_fixed, seed + 1000, deadline
            )
        if drop is None:
            return None, f"no drop path ({st2})", time.perf_counter() - t_start, n1 + n2
        wall = time.perf_counter() - t_start
        used = "/".join(dict.fromkeys(x for x in (pl1, pl2) if x))
        return _Cycle(target, motion, approach, drop, wall, n1 + n2, used), "", wall, n1 + n2

    # ---------------------------------------------------------------- assignment
    def assign(
        self, targets: Sequence[Target]
    ) -> tuple[dict[str, list[Target]], dict[str, tuple[str, ...]]]:
        """Split targets between the arms by reach, then balance by height.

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
        # The upper arm takes the highest shared fruits until the counts balance.
        n_total = len(only["upper"]) + len(only["lower"]) + len(shared)
        k = int(np.clip(math.ceil(n_total / 2) - len(only["upper"]), 0, len(shared)))
        chosen = {
            "upper": {t.name for t in only["upper"]} | {t.name for t in shared[:k]},
            "lower": {t.name for t in only["lower"]} | {t.name for t in shared[k:]},
        }
        per_arm = {arm: [t for t in targets if t.name in chosen[arm]] for arm in ARMS}
        return per_arm, reach

    # ---------------------------------------------------------------- simulation
    def run(
        self,
        targets: Sequence[Target],
        *,
        ground_truth_of: Mapping[str, str] | None = None,
        targets_source: str = "ground-truth",
        orchard_seed: int | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> HarvestRun:
        """Harvest the targets and simulate both arms.

        Args:
            targets: Targets in harvest order.
            ground_truth_of: Target name → ground-truth fruit name (default: identity for
                names in the ground-truth scene).
            targets_source: ``"ground-truth"`` or ``"perception"`` (stated in the report).
            orchard_seed: Seed of the orchard, for the report.
            progress: Called as ``progress(done, total)`` after each target.

        Returns:
            The run (report, timelines, pick times).
        """
        wall0 = time.perf_counter()
        p = self.params
        truth_names = set(self.truth.names)
        gt = dict(ground_truth_of or {t.name: t.name for t in targets if t.name in truth_names})
        per_arm, reach = self.assign(targets)
        timelines = {arm: ArmTimeline(arm, self.q_drop[arm]) for arm in ARMS}
        records: dict[str, FruitRecord] = {}
        picked_at: dict[str, float] = {}  # planning-scene name → time
        picked_by: dict[str, str] = {}
        done = [0]
        total = len(targets)
        stats = _Stats()

        def tick() -> None:
            done[0] += 1
            if progress is not None:
                progress(done[0], total)

        for t in targets:
            if not reach[t.name]:
                records[t.name] = self._record(
                    t, gt, reach, None, "unreachable", "no arm has a collision-free IK grasp"
                )
                tick()

        order = ["upper", "lower"]
        t_offset = 0.0
        for idx_arm, arm in enumerate(order):
            other = order[1 - idx_arm]
            tl = timelines[arm]
            if not p.dual_arm and idx_arm == 1:
                t_offset = timelines[order[0]].end_s
                tl.append(hold(self.q_drop[arm], 0.0), "wait", None, 0.0)
            plan_clock = t_offset
            arm_free = t_offset
            for k, target in enumerate(per_arm[arm]):
                seed = p.seed * 100_003 + (0 if arm == "upper" else 50_000) + 17 * k
                # Gone by the time this cycle runs: this arm's earlier fruits (it picks them
                # first) and the other arm's fruits picked before planning starts.
                removed = frozenset(
                    n for n, tp in picked_at.items() if picked_by[n] == arm or tp <= plan_clock
                )
                # Each arm plans with the other parked at its drop pose; the lower arm's cycles
                # are then checked in time against the upper arm's motion (_fit_lower).
                cycle, reason, wall, calls = self._solve_cycle(
                    arm, target, self.q_drop[other], removed, seed
                )
                plan_clock += wall if p.planning_time_s is None else p.planning_time_s
                if cycle is None:
                    records[target.name] = self._record(
                        target,
                        gt,
                        reach,
                        arm,
                        "skipped",
                        reason,
                        planning_time_s=wall,
                        plan_attempts=calls,
                    )
                    tick()
                    continue
                t0 = max(arm_free, plan_clock)
                wait_plan = t0 - arm_free
                wait_other = 0.0
                if idx_arm == 1 and p.dual_arm:
                    t_ready = t0
                    fitted, t0, plan_clock, n_delays, overlapped, reason = self._fit_lower(
                        cycle, t0, plan_clock, timelines[other]
                    )
                    stats.overlaps += int(overlapped)
                    if fitted is None:
                        records[target.name] = self._record(
                            target,
                            gt,
                            reach,
                            arm,
                            "skipped",
                            reason,
                            planning_time_s=wall,
                            plan_attempts=calls,
                        )
                        tick()
                        continue
                    stats.waits += int(n_delays > 0)
                    wait_other = t0 - t_ready
                    cycle = fitted
                stats.wait_plan[arm] += wait_plan
                stats.wait_other[arm] += wait_other
                t_picked = self._commit(tl, cycle, t0)
                picked_at[target.name] = t_picked
                picked_by[target.name] = arm
                arm_free = tl.end_s
                # The planner starts on the next target when this twist starts.
                t_twist = t0 + cycle.approach.duration_s + cycle.motion.insertion.duration_s
                plan_clock = max(plan_clock, t_twist)
                records[target.name] = self._record(
                    target,
                    gt,
                    reach,
                    arm,
                    "harvested",
                    "",
                    cycle=cycle,
                    t0=t0,
                    t_picked=t_picked,
                    wait_s=wait_plan + wait_other,
                )
                tick()

        picked_truth = {gt[n]: tp for n, tp in picked_at.items() if n in gt}
        contacts: list[Contact] = []
        n_samples = 0
        if p.audit:
            contacts, n_samples = self._audit(timelines, records, gt)
        wall = time.perf_counter() - wall0
        report = self._report(
            targets,
            records,
            timelines,
            stats,
            contacts,
            n_samples,
            wall,
            targets_source,
            orchard_seed,
            gt,
        )
        return HarvestRun(report, timelines, picked_truth, self.robot)

    def _commit(self, tl: ArmTimeline, cycle: _Cycle, t0: float) -> float:
        name = cycle.target.name
        m = cycle.motion
        tl.append(cycle.approach, "approach", name, t0)
        tl.append(m.insertion, "insertion", name, tl.end_s)
        tw = tl.append(m.twist, "twist", name, tl.end_s)
        tl.append(m.retreat, "retreat", name, tl.end_s)
        tl.append(cycle.drop, "drop", name, tl.end_s)
        return tw.t1_s

    def _cycle_timeline(self, arm: str, cycle: _Cycle, t0: float) -> ArmTimeline:
        tl = ArmTimeline(arm, self.q_drop[arm])
        tl.append(hold(self.q_drop[arm], 0.0), "wait", None, t0)
        self._commit(tl, cycle, t0)
        return tl

    def _fit_lower(
        self, cycle: _Cycle, t0: float, plan_clock: float, upper: ArmTimeline
    ) -> tuple[_Cycle | None, float, float, int, bool, str]:
        """Delay a lower-arm cycle until it never meets the upper arm.

        The cycle was planned with the upper arm parked, so only the arm–arm contacts in
        time can invalidate it: the lower arm (waiting at its drop pose, where the upper arm
        planned around it) starts when the upper arm's segment at the first contact ends.

        Returns:
            ``(cycle or None, start time s, planner clock s, delays, swept volumes overlapped,
            reason)``.
        """
        p = self.params
        overlapped = False
        for n_delay in range(p.max_lower_delays + 1):
            cand = self._cycle_timeline("lower", cycle, t0)
            t1 = cand.end_s
            t_hit = None
            if self._swept_overlap(cand, upper, t0, t1):
                overlapped = True
                t_hit = self._first_arm_contact(cand, upper, t0, t1)
            if t_hit is None:
                return cycle, t0, plan_clock, n_delay, overlapped, ""
            seg_end = [s.t1_s for s in upper.segments if s.t0_s <= t_hit <= s.t1_s]
            t0 = max(max(seg_end) if seg_end else t_hit, t0 + 0.25)
        return (
            None,
            t0,
            plan_clock,
            p.max_lower_delays,
            overlapped,
            (f"blocked by the upper arm after {p.max_lower_delays} delays"),
        )

    def _link_boxes(self, tl: ArmTimeline, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box of the arm's link origins over times ``t`` (world, m)."""
        import pinocchio as pin

        model = self.robot.model
        data = model.createData()
        q = np.tile(self.robot.neutral(), (t.size, 1))
        q[:, self.robot.groups[tl.arm].q_indices] = tl.q_at(t)
        pts: list[np.ndarray] = []
        frames = [f for f in range(model.nframes) if model.frames[f].name.startswith(f"{tl.arm}_")]
        for qk in q:
            pin.framesForwardKinematics(model, data, qk)
            pts.extend(data.oMf[f].translation.copy() for f in frames)
        arr = np.array(pts)
        return arr.min(axis=0), arr.max(axis=0)

    def _swept_overlap(self, a: ArmTimeline, b: ArmTimeline, t0: float, t1: float) -> bool:
        t = np.linspace(t0, t1, max(2, int((t1 - t0) / 0.05)))
        lo_a, hi_a = self._link_boxes(a, t)
        lo_b, hi_b = self._link_boxes(b, t)
        m = self.params.swept_margin_m
        return bool(np.all(lo_a - m <= hi_b + m) and np.all(lo_b - m <= hi_a + m))

    def _robot_checker(self) -> PlanningBackend:
        if self.robot_backend is not None:
            return self.robot_backend
        self._use_scene(Scene(), frozenset(), ())
        return self.backend

    def _first_arm_contact(
        self, lower: ArmTimeline, upper: ArmTimeline, t0: float, t1: float
    ) -> float | None:
        p = self.params
        t = np.union1d(
            lower.sample_times(t0, t1, p.validation_step_rad, p.twist_audit_step_rad),
            upper.sample_times(t0, t1, p.validation_step_rad, p.twist_audit_step_rad),
        )
        q = np.tile(self.robot.neutral(), (t.size, 1))
        q[:, self.robot.groups["lower"].q_indices] = lower.q_at(t)
        q[:, self.robot.groups["upper"].q_indices] = upper.q_at(t)
        checker = self._robot_checker()
        if checker is self.backend:
            self._scene_key = "robot-only"
        free = checker.is_free(q)
        bad = np.nonzero(~free)[0]
        return float(t[bad[0]]) if bad.size else None

    # ---------------------------------------------------------------- audit and report
    def _audit(
        self,
        timelines: dict[str, ArmTimeline],
        records: Mapping[str, FruitRecord],
        gt: Mapping[str, str],
    ) -> tuple[list[Contact], int]:
        """Replay both arms against the ground-truth scene; return contacts and sample count."""
        p = self.params
        end = max(tl.end_s for tl in timelines.values())
        t = np.union1d(
            *(
                tl.sample_times(0.0, end, p.validation_step_rad, p.twist_audit_step_rad)
                for tl in timelines.values()
            )
        )
        q = np.tile(self.robot.neutral(), (t.size, 1))
        for arm, tl in timelines.items():
            q[:, self.robot.groups[arm].q_indices] = tl.q_at(t)
        # Scene state changes: a fruit may touch its arm's end-effector from insertion start
        # to twist end; it is gone after the twist.
        events: list[tuple[float, str, str, str]] = []
        for arm, tl in timelines.items():
            for seg in tl.segments:
                name = gt.get(seg.target) if seg.target is not None else None
                if name is None:
                    continue
                if seg.kind == "insertion":
                    events.append((seg.t0_s, "allow", name, f"{arm}_ee"))
                if seg.kind == "twist":
                    events.append((seg.t1_s, "remove", name, f"{arm}_ee"))
        events.sort()
        bounds = [0.0] + [e[0] for e in events] + [math.inf]
        allowed: set[tuple[str, str]] = set()
        removed: set[str] = set()
        contacts: list[Contact] = []
        prev_bad = False
        for i in range(len(bounds) - 1):
            if i > 0:
                _, kind, name, link = events[i - 1]
                if kind == "allow":
                    allowed.add((name, link))
                else:
                    removed.add(name)
                    allowed.discard((name, link))
            mask = (t >= bounds[i]) & (t < bounds[i + 1])
            if not np.any(mask):
                continue
            self._use_scene(self.truth, frozenset(removed), tuple(sorted(allowed)))
            free = self.backend.is_free(q[mask])
            # One contact record per run of consecutive colliding samples.
            before = np.concatenate([[not prev_bad], free[:-1]])
            for k in np.nonzero(~free & before)[0]:
                qk = q[mask][k]
                for pair in self.backend.contacts(qk):
                    contacts.append(Contact(float(t[mask][k]), _contact_kind(pair), pair))
            prev_bad = bool(not free[-1])
        return contacts, int(t.size)

    def _record(
        self,
        target: Target,
        gt: Mapping[str, str],
        reach: Mapping[str, tuple[str, ...]],
        arm: str | None,
        outcome: str,
        reason: str,
        *,
        cycle: _Cycle | None = None,
        t0: float | None = None,
        t_picked: float | None = None,
        wait_s: float = 0.0,
        planning_time_s: float = 0.0,
        plan_attempts: int = 0,
    ) -> FruitRecord:
        name = gt.get(target.name)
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
            reachable_by=reach.get(target.name, ()),
            arm=arm,
            outcome=outcome,
            reason=reason,
            planning_time_s=planning_time_s,
            plan_attempts=plan_attempts,
            planner=self.params.planner,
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

    def _report(
        self,
        targets: Sequence[Target],
        records: Mapping[str, FruitRecord],
        timelines: Mapping[str, ArmTimeline],
        stats: _Stats,
        contacts: list[Contact],
        n_samples: int,
        wall: float,
        source: str,
        seed: int | None,
        gt: Mapping[str, str],
    ) -> HarvestReport:
        fruits = tuple(records[t.name] for t in targets)
        harvested = [f for f in fruits if f.outcome == "harvested"]
        n_h = len(harvested)
        # Reachability of the ground truth (the denominator of the harvest rate).
        truth_fruits = [
            o for o in self.truth.objects if isinstance(o, Sphere) and o.name.startswith("fruit")
        ]
        reach_truth = {
            o.name: self.reachable_by(o.position, o.radius_m, o.name, self.truth)
            for o in truth_fruits
        }
        reachable_arm = {n for n, r in reach_truth.items() if r}
        reachable = {
            o.name
            for o in truth_fruits
            if self.ee_reachable_by(o.position, o.radius_m, o.name, self.truth)
        } | reachable_arm
        harvested_truth = {f.ground_truth for f in harvested if f.ground_truth}
        makespan = max(tl.end_s for tl in timelines.values())
        first_plan = {
            a: next(
                (
                    f.planning_time_s
                    if self.params.planning_time_s is None
                    else self.params.planning_time_s
                    for f in harvested
                    if f.arm == a
                ),
                0.0,
            )
            for a in ARMS
        }
        single = sum(f.cycle_s for f in harvested) + max(first_plan.values(), default=0.0)
        keys = ("planning", "motion", "insertion", "twist", "retreat", "drop", "wait")
        if n_h:
            vals = np.array(
                [
                    [
                        f.planning_time_s,
                        f.approach_s,
                        f.insertion_s,
                        f.twist_s,
                        f.retreat_s,
                        f.drop_s,
                        f.wait_s,
                    ]
                    for f in harvested
                ]
            )
            breakdown = {k: float(v) for k, v in zip(keys, vals.mean(axis=0), strict=True)}
        else:
            breakdown = dict.fromkeys(keys, 0.0)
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
        params = asdict(self.params)
        params["drop_tip_world"] = {k: list(v) for k, v in self.params.drop_tip_world.items()}
        return HarvestReport(
            orchard_seed=seed,
            targets_source=source,
            mode="dual-arm" if self.params.dual_arm else "single-arm",
            n_fruits=len(truth_fruits),
            n_targets=len(targets),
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
            breakdown_mean_s=breakdown,
            all_paths_validated=all(f.validated for f in harvested),
            n_contacts=len(contacts),
            contacts=tuple(contacts[:50]),
            n_audit_samples=n_samples,
            n_swept_overlaps=int(stats.overlaps),
            n_lower_waits=int(stats.waits),
            wall_time_s=float(wall),
            arms=arms,
            fruits=fruits,
            params=params,
        )


def _contact_kind(pair: tuple[str, str]) -> str:
    a, b = pair
    names = (a, b)
    if any(n.startswith(("fruit", "target")) for n in names):
        return "arm-fruit"
    if any(n.startswith(("branch", "post", "wire")) for n in names):
        return "arm-trellis"
    arms = {n.split("_", 1)[0] for n in names}
    if arms == {"upper", "lower"}:
        return "arm-arm"
    if any(n.startswith(("body", "cam")) for n in names):
        return "arm-body"
    return "self"
