"""Planner registry and planning options of the compiled core.

The planners are OMPL's own (Debian ``libompl`` 1.5, C++), chosen by name. Their parameters
are OMPL's ``ParamSet`` entries, set by name as strings (``range``, ``goal_bias``,
``init_temperature``, …); :func:`planner_parameters` lists them with their defaults.

:class:`PlanOptions` holds what is ours rather than OMPL's: the optimisation objective (the
T-RRT clearance cost), motion-checking resolution, simplification and validation settings.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache
from typing import Any

from harvest_plan._core import planner_names as _planner_names
from harvest_plan._core import planner_params as _planner_params
from harvest_plan.exceptions import InvalidInputError, PlannerError

__all__ = [
    "GROW_FROM",
    "HARVEST_PLAN_OPTIONS",
    "OBJECTIVES",
    "PLANNER_DEFAULTS",
    "REQUIRED_PLANNERS",
    "PlanOptions",
    "PlannerParameter",
    "available_planners",
    "check_planner",
    "planner_parameters",
]

#: The planners every release must provide (the issue's list); more are available.
REQUIRED_PLANNERS = (
    "TRRT",
    "BiTRRT",
    "RRT",
    "RRTConnect",
    "RRTstar",
    "PRM",
    "PRMstar",
    "LazyPRM",
    "BITstar",
    "KPIECE1",
)

#: Where harvest_plan's defaults differ from OMPL's, per planner (user parameters override).
#: OMPL derives ``range`` as 20 % of the space extent (≈ 6 rad for a 6-joint arm with ±2π
#: limits) and uses a goal bias of 0.05; for single-tree planners among fruit and branches that
#: means few, long, mostly invalid extensions and a goal that is rarely reached. On the
#: standard problem set TRRT solved 44 % within 1 s with OMPL's defaults, and 100 % (median
#: 2.7 ms, p95 58 ms) with these plus ``PlanOptions``' ``grow_from="goal"`` and
#: ``joint_window_rad=1.0`` (range 0.5 gave p95 114 ms, 0.7 gave 140 ms), measured by
#: ``benchmarks/bench_planning.py``. RRT gets the same values so the comparison stays fair.
PLANNER_DEFAULTS: dict[str, dict[str, str]] = {
    "TRRT": {"range": "1.0", "goal_bias": "0.3"},
    "RRT": {"range": "1.0", "goal_bias": "0.3"},
}

#: Optimisation objectives (see :class:`PlanOptions`).
OBJECTIVES = ("default", "path_length", "clearance", "max_min_clearance")

#: Which end of a query a planner's (first) tree is rooted at (see :class:`PlanOptions`).
GROW_FROM = ("start", "goal")


@dataclass(frozen=True)
class PlannerParameter:
    """One OMPL planner parameter.

    Attributes:
        name: ParamSet name.
        default: Default value as OMPL prints it; ``"0"`` for values derived in ``setup()``
            (e.g. ``range`` becomes a fraction of the space extent).
        range: OMPL's range suggestion ``"low:step:high"`` (may be empty).
    """

    name: str
    default: str
    range: str


@dataclass(frozen=True)
class PlanOptions:
    """Settings of one planning query that are not OMPL planner parameters.

    Attributes:
        objective: ``"default"`` (``"clearance"`` for TRRT/BiTRRT, ``"path_length"`` for the
            rest), ``"path_length"`` (joint-space length, rad), ``"clearance"`` (T-RRT's
            mechanical work over the clearance cost below) or ``"max_min_clearance"`` (OMPL's
            objective maximising the smallest clearance along the path).
        clearance_safe_m: Clearance cost ``c(q) = clearance_weight * max(0, 1 - d(q) /
            clearance_safe_m)``, d = distance (m) from the robot to the nearest scene object that
            it may not touch. Zero beyond this distance, rising linearly to ``clearance_weight``
            at contact. T-RRT's transition test rejects uphill motions in c with a probability
            that adapts through its temperature, so paths keep away from fruit and wires.
        clearance_weight: Cost at contact (dimensionless).
        path_length_weight: Weight of joint-space length (per rad) in the mechanical-work
            motion cost ``max(0, c(q2) - c(q1)) + w * |q2 - q1|`` (OMPL's default 1e-5).
        motion_step_rad: Largest change of any joint between two states checked along a motion
            during planning, rad (infinity norm). OMPL's default (1 % of the space extent,
            0.3 rad for a 6-joint arm with ±2π limits) moves a UR5 wrist by ~0.25 m between
            checks, enough to skip a 4 mm wire or a fruit. 0.02 rad moves any point of our arms
            by at most ~2 cm, less than the radius of the smallest fruit (3.5 cm) and of the
            arm links, so nothing thinner than a link can pass between two checks unseen; the
            final word is the exact re-validation at ``validation_step_rad``.
        validation_step_rad: Joint step of the dense exact-mesh re-validation of the returned
            path, rad (≤ 0.01 as required). The core's self-check of a simplified path uses the
            same step with the planning model, so a fast path that passes it samples the same
            states and, the capsules containing the meshes, passes the validation too.
        simplify_time_limit_s: Safety budget of path simplification, s. The simplifier runs a
            fixed sequence of OMPL PathSimplifier steps (reduce vertices, collapse close
            vertices, then ``simplify_rounds`` rounds of shortcut + reduce vertices — no
            B-spline smoothing, whose extra vertices each cost a stop in rest-to-rest timing;
            every change is motion-checked) so that a seed gives one path; the budget is
            checked between steps, and a query that hits it is no longer repeatable.
        simplify_rounds: Most rounds of random shortcuts then vertex reduction (≥ 1); a round
            after the first runs only while the one before shortened the path by ≥ 0.1 %.
        shortcut_attempts: Shortcut attempts per round (OMPL ``shortcutPath``'s ``maxSteps``,
            ≥ 1); a round also ends after a quarter of that many attempts in a row fail.
            OMPL's default is one attempt per path state (6 for a 6-state path).
        shortcut_range_ratio: Longest shortcut tried, as a fraction of the path length
            (OMPL's ``rangeRatio``, in (0, 1]; OMPL's default 0.33). The defaults (3 rounds,
            20 attempts, 0.5) were chosen on problems disjoint from the benchmark's (30
            standard problems of seed 1, 3 runs each, RRT): median Sum 1.334 → 1.243 s,
            mean 1.565 → 1.407 s, for 1.6 ms more PathPlan than OMPL's single default pass.
        partial_shortcut_attempts: One-joint shortcuts per round, after the round's OMPL
            shortcuts (0: none; a round's partial shortcuts also end after half that many
            failures in a row). Each moves a single random joint linearly between two random
            points of the path while the other joints keep their motion, and is kept when the
            path gets shorter and every new motion is valid (the "partial shortcut" of
            Geraerts & Overmars, IJRR 2007). OMPL's shortcuts move all joints at once, so a
            joint that swings out and back while another one goes around an obstacle keeps its
            swing; partial shortcuts remove it, and the slowest joint's travel sets the
            execution time. Chosen on problems disjoint from the benchmark's
            (50 standard problems of seed 1, 5 runs each, RRT; Sum = PathPlan + Harvest):
            0 per round: median Sum 1.223 s, mean 1.473 s, median PathPlan 3.7 ms; 10: 1.222,
            1.430, 4.5 ms; 20: 1.199, 1.414, 6.1 ms; 50: 1.215, 1.408, 7.8 ms; 100: 1.215,
            1.396, 13.0 ms. 20 has the lowest median for a small part of the planning time.
        max_checks: Deterministic planning budget: the planner stops after this many
            state-validity checks, or at the time limit, whichever comes first. A seeded query
            that ends by this budget (solved or not) gives the same result on any machine at
            any load; one that ends by the clock does not. ``None``: the time limit only.
            Exact for single-threaded planners (T-RRT, RRT, RRT-Connect, RRT*, ...); PRM's
            roadmap grows in a second thread, so its stopping point still varies.
        repair: When a path planned with ``fast`` fails the exact validation, replan once with
            the exact model (at ``validation_step_rad``) instead of giving up.
        joint_window_rad: None plans within the full joint limits. A value w bounds each
            joint to ``[min(start, goal) - w, max(start, goal) + w]`` (within its limits),
            rad: a smaller space for the samplers (UR joints span ±2π, 4 turns), at the price
            of completeness for motions that need a joint to swing further. Default 1 rad
            (measured best on general problems too, see below).
        grow_from: ``"goal"`` solves the reversed query (goal → start) and returns the path
            reversed, so a single-tree planner (TRRT, RRT, …) roots its tree at the goal. A
            harvest goal (a pre-grasp under a fruit, among branches and other fruit) is the
            constrained end: a tree grown out of that pocket reaches the open start easily,
            while a tree grown from the start must hit the pocket exactly. Bidirectional
            planners are indifferent. ``"start"`` plans as given. Default ``"goal"``.

    General defaults. ``grow_from="goal"`` and ``joint_window_rad=1.0`` were first chosen on
    harvest problems; they were re-measured on general problems, the MotionBenchMaker-like
    sets of :mod:`harvest_plan.bench.moveit_problem_sets` (shelves, cage, box, table picks;
    seed 0, 5 problems per scenario, 2 seeds, 1 s, solved and exact-validated), against
    planning over the full joint limits. T-RRT, UR5 + gripper (70 runs): start/full limits
    26, goal/full 39, start/±1 rad 51, goal/±1 rad **68**; dual arm, upper arm (62 runs):
    20, 18, 37, **40**. RRT-Connect, UR5 + gripper: 66, 66, 68, 68. So the defaults stay
    the measured best. The harvest code does not rely on them: the executive, the ``plan``
    problem-file form and the harvest benchmark backend pass the named harvest profile
    :data:`HARVEST_PLAN_OPTIONS` (:meth:`harvest`) explicitly.
    """

    objective: str = "default"
    clearance_safe_m: float = 0.05
    clearance_weight: float = 1.0
    path_length_weight: float = 1e-5
    motion_step_rad: float = 0.02
    validation_step_rad: float = 0.01
    simplify_time_limit_s: float = 1.0
    simplify_rounds: int = 3
    shortcut_attempts: int = 20
    shortcut_range_ratio: float = 0.5
    partial_shortcut_attempts: int = 20
    repair: bool = True
    joint_window_rad: float | None = 1.0
    grow_from: str = "goal"
    max_checks: int | None = None

    @classmethod
    def harvest(cls, **overrides: Any) -> PlanOptions:
        """The harvest profile: :data:`HARVEST_PLAN_OPTIONS` with ``overrides`` applied.

        The harvest executive, the ``plan`` problem-file form and the harvest benchmark backend
        pass it explicitly; general problems use the class defaults.
        """
        return replace(HARVEST_PLAN_OPTIONS, **overrides)

    def __post_init__(self) -> None:
        if self.max_checks is not None and not (
            isinstance(self.max_checks, int) and self.max_checks > 0
        ):
            raise InvalidInputError(
                f"max_checks must be a positive integer or None, got {self.max_checks!r}"
            )
        for name, n, lowest in (
            ("simplify_rounds", self.simplify_rounds, 1),
            ("shortcut_attempts", self.shortcut_attempts, 1),
            ("partial_shortcut_attempts", self.partial_shortcut_attempts, 0),
        ):
            if isinstance(n, bool) or not isinstance(n, int) or not lowest <= n < 2**31:
                raise InvalidInputError(f"{name} must be an integer >= {lowest}, got {n!r}")
        if not 0 < self.shortcut_range_ratio <= 1:
            raise InvalidInputError(
                f"shortcut_range_ratio must be in (0, 1], got {self.shortcut_range_ratio}"
            )
        if self.grow_from not in GROW_FROM:
            raise InvalidInputError(
                f"unknown grow_from {self.grow_from!r}; valid: {', '.join(GROW_FROM)}"
            )
        if self.objective not in OBJECTIVES:
            raise InvalidInputError(
                f"unknown objective {self.objective!r}; valid: {', '.join(OBJECTIVES)}"
            )
        positive = {
            "clearance_safe_m": self.clearance_safe_m,
            "motion_step_rad": self.motion_step_rad,
            "validation_step_rad": self.validation_step_rad,
        }
        non_negative = {
            "clearance_weight": self.clearance_weight,
            "path_length_weight": self.path_length_weight,
            "simplify_time_limit_s": self.simplify_time_limit_s,
        }
        for name, v in positive.items():
            if not (v > 0 and v < float("inf")):
                raise InvalidInputError(f"{name} must be a positive finite number, got {v}")
        for name, v in non_negative.items():
            if not (v >= 0 and v < float("inf")):
                raise InvalidInputError(f"{name} must be a finite number >= 0, got {v}")
        if self.joint_window_rad is not None and not self.joint_window_rad > 0:
            raise InvalidInputError(f"joint_window_rad must be > 0, got {self.joint_window_rad}")
        if self.validation_step_rad > 0.01:
            raise InvalidInputError(
                f"validation_step_rad must be <= 0.01 rad, got {self.validation_step_rad}"
            )


HARVEST_PLAN_OPTIONS = PlanOptions(joint_window_rad=1.0, grow_from="goal")
"""The harvest profile: plan goal → start inside ±1 rad of the start-goal span.

Measured on the standard (harvest) problem set, see :data:`PLANNER_DEFAULTS`. Passed
explicitly by the harvest executive, the ``plan`` problem-file form and the harvest benchmark
backend, so their results do not depend on the general defaults.
"""


@cache
def available_planners() -> tuple[str, ...]:
    """Names of every OMPL planner the core exposes, sorted."""
    return tuple(sorted(_planner_names()))


def check_planner(name: str) -> str:
    """Return ``name`` if it is an available planner.

    Raises:
        PlannerError: unknown planner; the message lists the valid names.
    """
    if name not in available_planners():
        raise PlannerError(
            f"unknown planner {name!r}; valid planners: {', '.join(available_planners())}"
        )
    return name


@cache
def planner_parameters(name: str, dof: int = 6) -> tuple[PlannerParameter, ...]:
    """The OMPL parameters of a planner with their defaults (ours from :data:`PLANNER_DEFAULTS`).

    Args:
        name: Planner name (see :func:`available_planners`).
        dof: Joint count of the space the defaults are printed for.

    Raises:
        PlannerError: unknown planner.
    """
    check_planner(name)
    ours = PLANNER_DEFAULTS.get(name, {})
    return tuple(PlannerParameter(n, ours.get(n, v), r) for n, v, r in _planner_params(name, dof))
