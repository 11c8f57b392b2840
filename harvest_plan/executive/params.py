"""What the harvest executive is given: targets to pick and its parameters."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.harvest.motion import HarvestMotionParams
from harvest_plan.robot.robot import DEFAULT_ACCELERATION_RAD_S2

__all__ = ["UR_MOVEIT_ACCELERATION_RAD_S2", "ExecutiveParams", "Target"]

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
        approach_goals: Pre-grasp configurations tried per fruit when no planner reaches
            one: valid IK branches in least-motion order, each first as chosen and then with
            one joint 2π away (the same pose, reached along another route).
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
        max_sweep_m: Largest motion of any point of an arm between two exact checks of a
            motion (the executive's validation and the audit; twists excepted), m, on top of
            ``validation_step_rad``: a contact between two free samples can then be at most
            half of it deep (:mod:`harvest_plan.robot.sweep`). A joint step alone lets the
            UR5's tool move ~4 cm between checks and step over a branch's edge.
        certify_clearance: Also prove every validated motion free of the planning scene
            between its samples, from the arm's exact clearance there
            (:func:`~harvest_plan.robot.sweep.certify_polyline`): a motion that the samples
            call free but that passes within 0.1 mm of a scene object is refused. Self and
            arm-arm contacts stay sampled. Off by default for its cost (``make demo``: 1.6×
            the wall time; ``docs/tuning.md``); without it, a graze of up to ``max_sweep_m /
            2`` can hide between the executive's samples.
        twist_audit_step_rad: Largest wrist_3 step between audit samples of a twist, rad (the
            twist only spins the end-effector about its own axis).
        swept_margin_m: Inflation of the link boxes of the swept-volume test, m.
        max_lower_delays: Short delays (to the end of the upper arm's segment at the contact)
            a lower-arm cycle gets before it waits for the upper arm to finish.
        lower_defer_wait_s: A lower-arm cycle that would wait longer than this for the upper
            arm is put back once, behind the first of the lower arm's next
            ``lower_defer_tries`` targets that waits no longer (solved cycles are kept and
            fitted again when their turn comes), s; ``inf`` keeps the order. Seed 2 (2.7 m
            row, perception, ``--planning-time 0.5``), stop 2: with the order kept, two of
            the UR3's fruit waited 25.5 s and 26 s for the UR5.
        lower_defer_tries: How many of the next lower-arm targets are solved and fitted
            looking for one that waits less (each solve is booked planning time).
        replan_around_upper: A lower-arm cycle that would still wait longer than
            ``lower_defer_wait_s`` for the upper arm is planned again with the upper arm at
            the configuration where the two first meet (usually its twist, 8-9 s long), and
            fitted again; the new cycle is kept if it ends earlier (its planning is booked
            either way). The fitter still checks it in time against the upper arm's motion.
            Measured in ``docs/tuning.md``.
        rebalance_moves: Most fruit handed, one at a time, from the arm that ends a stop
            later to the other arm (its last harvested fruit the other arm reaches, simulated
            again and kept only if the stop ends earlier with no fewer fruit); 0 turns it off.
            Measured in ``docs/tuning.md``.
        rebalance_min_gap_s: Only an arm ending this much later than the other hands one
            over, s.
        cycle_overhead_estimate_s: Per arm, the estimated time of a cycle besides its twist
            (approach, insertion, retreat, drop), s; only used to split the fruits both arms
            reach so that the arms' estimated work (fruits × (twist + this)) is balanced. The
            defaults are the means over the default stops (seeds 0–9, ground-truth targets):
            3.6 s for the UR5, 6.0 s for the UR3 (its drop pose is farther from its fruit).
        spline_timing: Time planned paths as one spline (validated, linear fallback) rather
            than stopping at each waypoint.
        try_direct: Try the straight joint-space motion before calling the planner (reported
            as planner ``"direct"``).
        shortcut_iterations: Random shortcuts (exact-validated) applied to each planned path
            before timing; 0 keeps the planner's path.
        audit: Replay the run against the ground-truth scene at the end.
        planning_time_s: Simulated duration of each planner call, s (a planning job with no
            planner call, e.g. a direct motion, counts as one); ``None`` uses the measured
            wall time and the wall-clock limits above (realistic, but a planner call that ends
            near its time limit can end either way, so runs vary slightly). A number makes
            the whole run reproducible: the timeline uses it, each planner call
            is bounded by ``reproducible_max_checks`` collision checks instead of the clock,
            and ``give_up_s`` is not applied (``plan_attempts`` per planner bound the work).
        reproducible_max_checks: Checks budget of one planner call in a reproducible run
            (:class:`harvest_plan.planning.options.PlanOptions` ``max_checks``); 100,000 checks take
            about 0.5 s with the capsule model on this project's 2-core reference machine.
            Such a call keeps a wall-clock safety limit of ``max(10 s, plan_time_limit_s)``.
        seed: Base seed of every planner call.
    """

    planner: str = "TRRT"
    approach_goals: int = 4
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
    max_sweep_m: float = 0.005
    certify_clearance: bool = False
    twist_audit_step_rad: float = 0.1
    swept_margin_m: float = 0.1
    max_lower_delays: int = 8
    lower_defer_wait_s: float = 3.0
    lower_defer_tries: int = 3
    rebalance_moves: int = 3
    replan_around_upper: bool = True
    rebalance_min_gap_s: float = 2.0
    cycle_overhead_estimate_s: Mapping[str, float] = field(
        default_factory=lambda: {"upper": 3.6, "lower": 6.0}
    )
    spline_timing: bool = True
    try_direct: bool = True
    shortcut_iterations: int = 30
    audit: bool = True
    planning_time_s: float | None = None
    reproducible_max_checks: int = 100_000
    seed: int = 0

    @property
    def call_time_limit_s(self) -> float:
        """Wall-clock limit of one planner call, s (a safety net in reproducible runs)."""
        if self.planning_time_s is None:
            return self.plan_time_limit_s
        return max(10.0, self.plan_time_limit_s)

    @property
    def call_max_checks(self) -> int | None:
        """Checks budget of one planner call (``None``: the clock only)."""
        return None if self.planning_time_s is None else self.reproducible_max_checks
