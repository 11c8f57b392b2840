"""What the harvest executive is given: targets to pick and its parameters."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harvest_plan._validation import (
    as_array,
    as_bool,
    as_float,
    as_int,
    as_time_limit,
    short,
)
from harvest_plan.exceptions import InvalidInputError, PlannerError
from harvest_plan.harvest.motion import HarvestMotionParams
from harvest_plan.planning.options import MIN_STEP_RAD, MIN_SWEEP_M, check_planner
from harvest_plan.robot.robot import DEFAULT_ACCELERATION_RAD_S2

__all__ = [
    "MAX_COUNT",
    "MAX_PLAN_ATTEMPTS",
    "MAX_SHORTCUT_ITERATIONS",
    "MAX_STEP_RAD",
    "MAX_TARGET_RADIUS_M",
    "UR_MOVEIT_ACCELERATION_RAD_S2",
    "ExecutiveParams",
    "Target",
]

UR_MOVEIT_ACCELERATION_RAD_S2 = DEFAULT_ACCELERATION_RAD_S2
"""Joint acceleration limit of every UR joint, rad/s², from Universal Robots' MoveIt config
(``UniversalRobots/Universal_Robots_ROS2_Driver``, ``ur_moveit_config/config/joint_limits.yaml``,
``max_acceleration: 5.0`` for all six joints); the URDF has no acceleration field."""

MAX_TARGET_RADIUS_M = 1.0
"""Largest accepted :attr:`Target.radius_m`, m (fruit are a few cm across)."""

MAX_STEP_RAD = math.pi
"""Largest accepted ``validation_step_rad`` and ``twist_audit_step_rad``, rad (the smallest
is :data:`harvest_plan.planning.options.MIN_STEP_RAD`)."""

MAX_PLAN_ATTEMPTS = 100
"""Largest accepted ``ExecutiveParams.plan_attempts`` (planner calls per planner and motion;
in a reproducible run they alone bound a motion's planning work)."""

MAX_SHORTCUT_ITERATIONS = 10_000
"""Largest accepted ``ExecutiveParams.shortcut_iterations`` (each one is exact-checked)."""

MAX_COUNT = 1_000
"""Largest accepted ``approach_goals``, ``max_lower_delays``, ``lower_defer_tries`` and
``rebalance_moves`` of :class:`ExecutiveParams`."""

_ARM_KEYS = frozenset({"upper", "lower"})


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
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError(
                f"Target.name must be a non-empty string, got {type(self.name).__name__} "
                f"{short(self.name)}"
            )
        c = as_array(f"target {self.name!r}: Target.centre_world", self.centre_world, (3,))
        as_float(
            f"target {self.name!r}: Target.radius_m",
            self.radius_m,
            low=0.0,
            low_open=True,
            high=MAX_TARGET_RADIUS_M,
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

    def __post_init__(self) -> None:
        def name(field_name: str) -> str:
            return f"ExecutiveParams.{field_name}"

        _check_planner(name("planner"), self.planner)
        if not isinstance(self.fallback_planners, tuple):
            raise InvalidInputError(
                f"{name('fallback_planners')} must be a tuple of planner names, got "
                f"{type(self.fallback_planners).__name__} {short(self.fallback_planners)}"
            )
        for k, planner in enumerate(self.fallback_planners):
            _check_planner(f"{name('fallback_planners')}[{k}]", planner)
        if len(set(self.fallback_planners)) != len(self.fallback_planners):
            raise InvalidInputError(
                f"{name('fallback_planners')} lists a planner twice: "
                f"{short(self.fallback_planners)}"
            )
        as_int(name("approach_goals"), self.approach_goals, low=1, high=MAX_COUNT)
        as_time_limit(name("plan_time_limit_s"), self.plan_time_limit_s)
        as_int(name("plan_attempts"), self.plan_attempts, low=1, high=MAX_PLAN_ATTEMPTS)
        as_time_limit(name("give_up_s"), self.give_up_s)
        for flag in (
            "dual_arm",
            "certify_clearance",
            "replan_around_upper",
            "spline_timing",
            "try_direct",
            "audit",
        ):
            as_bool(name(flag), getattr(self, flag))
        if not isinstance(self.motion, HarvestMotionParams):
            raise InvalidInputError(
                f"{name('motion')} must be a HarvestMotionParams, got "
                f"{type(self.motion).__name__} {short(self.motion)}"
            )
        if self.acceleration_rad_s2 is not None:
            as_float(name("acceleration_rad_s2"), self.acceleration_rad_s2, low=0.0, low_open=True)
        for key, value in _per_arm(name("drop_tip_world"), self.drop_tip_world).items():
            as_array(f"{name('drop_tip_world')}[{key!r}]", value, (3,))
        for key, value in _per_arm(
            name("cycle_overhead_estimate_s"), self.cycle_overhead_estimate_s
        ).items():
            as_float(f"{name('cycle_overhead_estimate_s')}[{key!r}]", value, low=0.0)
        for step in ("validation_step_rad", "twist_audit_step_rad"):
            as_float(name(step), getattr(self, step), low=MIN_STEP_RAD, high=MAX_STEP_RAD)
        as_float(name("max_sweep_m"), self.max_sweep_m, low=MIN_SWEEP_M)
        as_float(name("swept_margin_m"), self.swept_margin_m, low=0.0)
        for count in ("max_lower_delays", "lower_defer_tries", "rebalance_moves"):
            as_int(name(count), getattr(self, count), low=0, high=MAX_COUNT)
        as_float(name("lower_defer_wait_s"), self.lower_defer_wait_s, low=0.0, allow_inf=True)
        as_float(name("rebalance_min_gap_s"), self.rebalance_min_gap_s, low=0.0)
        as_int(
            name("shortcut_iterations"),
            self.shortcut_iterations,
            low=0,
            high=MAX_SHORTCUT_ITERATIONS,
        )
        if self.planning_time_s is not None:
            as_time_limit(name("planning_time_s"), self.planning_time_s)
        as_int(name("reproducible_max_checks"), self.reproducible_max_checks, low=1, high=2**63 - 1)
        as_int(name("seed"), self.seed, low=0)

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


def _per_arm(field_name: str, value: Any) -> Mapping[str, Any]:
    """``value`` as a mapping with exactly the keys ``"upper"`` and ``"lower"``."""
    if not isinstance(value, Mapping):
        raise InvalidInputError(
            f"{field_name} must be a mapping with keys 'upper' and 'lower', got "
            f"{type(value).__name__} {short(value)}"
        )
    keys = set(value)
    if keys != _ARM_KEYS:
        raise InvalidInputError(
            f"{field_name} must have exactly the keys 'lower' and 'upper', got "
            f"{short(sorted(map(str, keys)))}"
        )
    return value


def _check_planner(field_name: str, planner: object) -> None:
    """Check that ``planner`` is a known planner name; errors start with ``field_name``.

    A non-string is an InvalidInputError, an unknown name the PlannerError of
    :func:`~harvest_plan.planning.options.check_planner`.
    """
    if not isinstance(planner, str):
        raise InvalidInputError(
            f"{field_name} must be a planner name, got {type(planner).__name__} {short(planner)}"
        )
    try:
        check_planner(planner)
    except PlannerError as e:
        raise PlannerError(f"{field_name}: {e}") from e
