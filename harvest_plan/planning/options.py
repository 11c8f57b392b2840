"""Planner registry and planning options of the compiled core.

The planners are OMPL's own (Debian ``libompl`` 1.5, C++), chosen by name. Their parameters
are OMPL's ``ParamSet`` entries, set by name as strings (``range``, ``goal_bias``,
``init_temperature``, …); :func:`planner_parameters` lists them with their defaults.

:class:`PlanOptions` holds what is ours rather than OMPL's: the optimisation objective (the
T-RRT clearance cost), motion-checking resolution, simplification and validation settings.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from functools import cache
from typing import Any

from harvest_plan._core import PlanSettings
from harvest_plan._core import planner_names as _planner_names
from harvest_plan._core import planner_params as _planner_params
from harvest_plan._validation import (
    MAX_TIME_LIMIT_S,
    as_bool,
    as_choice,
    as_float,
    as_int,
    short,
)
from harvest_plan.exceptions import InvalidInputError, PlannerError

__all__ = [
    "DEFAULT_PLANNER",
    "DEFAULT_TIME_LIMIT_S",
    "GROW_FROM",
    "HARVEST_PLAN_OPTIONS",
    "MIN_STEP_RAD",
    "MIN_SWEEP_M",
    "OBJECTIVES",
    "PLANNER_DEFAULTS",
    "REQUIRED_PLANNERS",
    "UNREPEATABLE_PLANNERS",
    "PlanOptions",
    "PlannerParameter",
    "available_planners",
    "check_planner",
    "check_planner_params",
    "planner_parameters",
]

#: The core's settings with their defaults: the one place the defaults of a query are defined
#: (C++ ``hp::PlanSettings``); :class:`PlanOptions` and :meth:`Planner.plan` read them here.
_CORE = PlanSettings()

#: Smallest joint step of a path check, rad (a smaller one would take hours on a long path).
MIN_STEP_RAD = 1e-5
#: Smallest sweep bound of the re-validation, m (0.1 mm).
MIN_SWEEP_M = 1e-4

#: Planner of a query when none is named.
DEFAULT_PLANNER: str = _CORE.planner
#: Planner time limit of a query when none is given, s.
DEFAULT_TIME_LIMIT_S: float = _CORE.time_limit_s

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

#: Planners whose seeded runs do not repeat, even under a checks budget: OMPL draws part of
#: their randomness from RNGs that a query cannot seed (the informed samplers of BIT*, ABIT*,
#: AIT* and Informed RRT*; the GNAT pivots that STRIDE's density estimate depends on). Every
#: other planner repeats a seeded run that ends at its first solution, and one that ends at a
#: checks budget where it checks what it adds (not the lazy planners' unchecked roadmaps).
UNREPEATABLE_PLANNERS = frozenset({"ABITstar", "AITstar", "BITstar", "InformedRRTstar", "STRIDE"})

#: Where harvest_plan's defaults differ from OMPL's, per planner (user parameters override).
#: OMPL's derived ``range`` (20 % of the space extent, ≈ 6 rad) and goal bias 0.05 give
#: single-tree planners few, long, mostly invalid extensions among fruit and branches; these
#: values solve far more of the standard set (measurements: docs/tuning.md). RRT gets the same
#: values so the comparison stays fair.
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
            path, rad (in [MIN_STEP_RAD, 0.01]). The core's self-check of a simplified path uses the
            same step with the planning model, so a fast path that passes it samples the same
            states and, the capsules containing the meshes, passes the validation too.
        max_sweep_m: Also re-validate the returned path at samples that no point of the
            robot's geometry moves more than this apart, m (``Σ r_i |Δq_i|``,
            :mod:`harvest_plan.robot.sweep`); None: the joint step alone. A joint step lets a
            UR5's tool move ~1-4 cm between samples, and a motion that grazes an obstacle
            between two free samples passes; with this bound a graze hidden between samples
            is at most ``max_sweep_m / 2`` deep. At least :data:`MIN_SWEEP_M`.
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
            20 attempts, 0.5) shorten execution for ~2 ms more planning than OMPL's single
            default pass, on problems disjoint from the benchmark's (docs/tuning.md).
        partial_shortcut_attempts: One-joint shortcuts per round, after the round's OMPL
            shortcuts (0: none; a round's partial shortcuts also end after half that many
            failures in a row). Each moves a single random joint linearly between two random
            points of the path while the other joints keep their motion, and is kept when the
            path gets shorter and every new motion is valid (the "partial shortcut" of
            Geraerts & Overmars, IJRR 2007). OMPL's shortcuts move all joints at once, so a
            joint that swings out and back while another one goes around an obstacle keeps its
            swing; partial shortcuts remove it, and the slowest joint's travel sets the
            execution time. 20 per round gave the lowest median planning + execution time for
            a small part of the planning time (grid: docs/tuning.md).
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
        pair_ordering: The planning checker tests first the pairs (robot-robot or
            robot-scene) that collided in its earlier checks (up to 32, most frequent first),
            placing only the objects they need and, on a robot of several branches (two arms
            on a fixed body), only the joints of the branches they touch; a state that
            collides where its neighbours along a motion did then costs one arm's kinematics
            and one pair test. With the ``fast`` model, its mesh-checked pairs and its groups
            of self pairs are also tried in the order of how often each collided. The tests
            are the same, so are the verdicts (and the seeded paths); False keeps the fixed
            order (for benchmarks).
        capsule_prefilter: With the ``fast`` model, the checker first tests the link
            capsules against the closed-form scene objects (spheres, capsules, cylinders
            through their bounding capsules, boxes) and against each other (robot boxes as
            boxes) in closed-form loops; pairs apart there are proven free, exact capsules
            overlapping each other or a box are proven colliding, and only the pairs in doubt
            reach Coal (self pairs group pair by group pair). Same verdicts (and seeded
            paths); False keeps the culled pair loops of before (for benchmarks).
        sphere_trees: With the ``fast`` model, a mesh-checked link pair whose capsules
            touch is first tested on sphere trees built once around its meshes (every
            triangle inside the leaves): apart there, it is proven free, and where two of
            its triangles provably cross, colliding, without Coal's hull and mesh tests; a
            mesh against a primitive (a tool cylinder) is decided against the exact solid.
            The ``exact`` model (and ``hybrid``'s exact part, and the exact re-validation of
            every returned path) decides its mesh pairs the same way first: two robot meshes
            on their trees, a robot mesh against a scene sphere, capsule, cylinder or box by
            the exact solid; Coal's mesh test decides the pairs left in doubt. A
            mesh-checked pair whose relative pose depends on one or two revolute joints (a
            forearm and its wrist) is first looked up in its joint table, built once from the
            same trees: a cell of those joints' grid is set where the pair is apart everywhere
            in it. Same verdicts (and seeded paths); False keeps Coal's tests alone (for
            benchmarks).
        compiled_kinematics: The checkers place the links with forward kinematics compiled
            per robot (a table of each joint's parent, placement and axis, each joint run
            with Pinocchio's own arithmetic) instead of Pinocchio's ``forwardKinematics``:
            the same placements bit for bit, so the same verdicts and seeded paths, without
            the per-joint dispatch. Robots with joints other than revolute or prismatic ones
            about a frame axis always use Pinocchio's. False is for benchmarks.
        time_checker: Time every validity and clearance call inside the planner (a steady
            clock pair per call; ``PlanResult.solve_check_time_s``), to measure the planner's
            own share of ``planning_time_s``. Off by default.

    General defaults: ``grow_from="goal"`` with a ±1 rad ``joint_window_rad`` measured best on
    general problems too (grid in ``docs/tuning.md``); the harvest code still passes the named
    harvest profile :data:`HARVEST_PLAN_OPTIONS` (:meth:`harvest`) explicitly.
    """

    objective: str = _CORE.objective
    clearance_safe_m: float = _CORE.clearance_safe_m
    clearance_weight: float = _CORE.clearance_weight
    path_length_weight: float = _CORE.path_length_weight
    motion_step_rad: float = _CORE.motion_step_rad
    validation_step_rad: float = _CORE.validation_step_rad
    max_sweep_m: float | None = 0.005
    simplify_time_limit_s: float = _CORE.simplify_time_limit_s
    simplify_rounds: int = _CORE.simplify_rounds
    shortcut_attempts: int = _CORE.shortcut_attempts
    shortcut_range_ratio: float = _CORE.shortcut_range_ratio
    partial_shortcut_attempts: int = _CORE.partial_shortcut_attempts
    repair: bool = True
    joint_window_rad: float | None = 1.0
    grow_from: str = "goal"
    max_checks: int | None = None  # the core's 0: no budget
    pair_ordering: bool = _CORE.pair_ordering
    capsule_prefilter: bool = _CORE.capsule_prefilter
    sphere_trees: bool = _CORE.sphere_trees
    compiled_kinematics: bool = _CORE.compiled_kinematics
    time_checker: bool = _CORE.time_checker

    @classmethod
    def harvest(cls, **overrides: Any) -> PlanOptions:
        """The harvest profile: :data:`HARVEST_PLAN_OPTIONS` with ``overrides`` applied.

        The harvest executive, the ``plan`` problem-file form and the harvest benchmark backend
        pass it explicitly; general problems use the class defaults.
        """
        unknown = sorted(set(overrides) - {f.name for f in fields(cls)})
        if unknown:
            raise InvalidInputError(
                f"PlanOptions has no field(s) {unknown}; fields: {[f.name for f in fields(cls)]}"
            )
        return replace(HARVEST_PLAN_OPTIONS, **overrides)

    def __post_init__(self) -> None:
        # Each field is checked and stored as the type the core takes (numpy scalars become
        # Python numbers), so a bad value is an InvalidInputError naming it, never a binding
        # TypeError or a silent cast.
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        if self.max_checks is not None:
            put("max_checks", as_int("max_checks", self.max_checks, low=1, high=2**63 - 1))
        for name, lowest in (
            ("simplify_rounds", 1),
            ("shortcut_attempts", 1),
            ("partial_shortcut_attempts", 0),
        ):
            put(name, as_int(name, getattr(self, name), low=lowest, high=2**31 - 1))
        put(
            "shortcut_range_ratio",
            as_float(
                "shortcut_range_ratio",
                self.shortcut_range_ratio,
                low=0.0,
                low_open=True,
                high=1.0,
            ),
        )
        put("grow_from", as_choice("grow_from", self.grow_from, GROW_FROM))
        put("objective", as_choice("objective", self.objective, OBJECTIVES))
        put("repair", as_bool("repair", self.repair))
        put("pair_ordering", as_bool("pair_ordering", self.pair_ordering))
        put("capsule_prefilter", as_bool("capsule_prefilter", self.capsule_prefilter))
        put("sphere_trees", as_bool("sphere_trees", self.sphere_trees))
        put("compiled_kinematics", as_bool("compiled_kinematics", self.compiled_kinematics))
        put("time_checker", as_bool("time_checker", self.time_checker))
        for name in ("clearance_safe_m", "motion_step_rad"):
            put(name, as_float(name, getattr(self, name), low=0.0, low_open=True))
        put(
            "validation_step_rad",
            as_float("validation_step_rad", self.validation_step_rad, low=MIN_STEP_RAD, high=0.01),
        )
        if self.max_sweep_m is not None:
            put("max_sweep_m", as_float("max_sweep_m", self.max_sweep_m, low=MIN_SWEEP_M))
        for name in ("clearance_weight", "path_length_weight"):
            put(name, as_float(name, getattr(self, name), low=0.0))
        put(
            "simplify_time_limit_s",
            as_float(
                "simplify_time_limit_s", self.simplify_time_limit_s, low=0.0, high=MAX_TIME_LIMIT_S
            ),
        )
        if self.joint_window_rad is not None:
            put(
                "joint_window_rad",
                as_float(
                    "joint_window_rad",
                    self.joint_window_rad,
                    low=0.0,
                    low_open=True,
                    allow_inf=True,
                ),
            )

    def core_settings(
        self,
        *,
        planner: str,
        params: Mapping[str, str],
        time_limit_s: float,
        seed: int,
        simplify: bool,
        collision: str,
        motion_step_rad: float | None = None,
    ) -> PlanSettings:
        """The core's settings of one query: these options plus the query's own values.

        Args:
            planner: OMPL planner name (checked).
            params: OMPL parameter values as strings (see :func:`check_planner_params`).
            time_limit_s: Planner time limit, s (checked).
            seed: Seed in [0, 2**32).
            simplify: Run the simplifier.
            collision: Checker model, ``"fast"``, ``"hybrid"`` or ``"exact"``.
            motion_step_rad: Motion-check step overriding :attr:`motion_step_rad`, rad.
        """
        s = PlanSettings()
        s.planner = planner
        s.params = dict(params)
        s.time_limit_s = time_limit_s
        s.max_checks = self.max_checks or 0
        s.seed = seed
        s.simplify = simplify
        s.simplify_time_limit_s = self.simplify_time_limit_s
        s.simplify_rounds = self.simplify_rounds
        s.shortcut_attempts = self.shortcut_attempts
        s.shortcut_range_ratio = self.shortcut_range_ratio
        s.partial_shortcut_attempts = self.partial_shortcut_attempts
        s.motion_step_rad = self.motion_step_rad if motion_step_rad is None else motion_step_rad
        s.validation_step_rad = self.validation_step_rad
        s.objective = self.objective
        s.clearance_safe_m = self.clearance_safe_m
        s.clearance_weight = self.clearance_weight
        s.path_length_weight = self.path_length_weight
        s.collision = collision
        s.pair_ordering = self.pair_ordering
        s.capsule_prefilter = self.capsule_prefilter
        s.sphere_trees = self.sphere_trees
        s.compiled_kinematics = self.compiled_kinematics
        s.time_checker = self.time_checker
        return s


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


def check_planner_params(planner: str, params: Mapping[str, Any], dof: int = 6) -> dict[str, str]:
    """Check OMPL parameter values against what the planner declares; return them as strings.

    Each parameter's type and range come from OMPL's ``ParamSet`` range suggestion (see
    :func:`planner_parameters`): ``"0,1"`` is a boolean (``True``/``False`` or 0/1),
    ``"low:step:high"`` or ``"low:high"`` with integer bounds an integer, with decimal bounds
    a float, both within ``[low, high]``. Parameters without a declared range (T-RRT's
    temperatures and thresholds, KPIECE's fractions) are floats >= 0; ``inf`` is accepted only
    where it is the default (``cost_threshold``). Strings are accepted when they parse as the
    declared type. Floats are never truncated to integers.

    Args:
        planner: Planner name.
        params: Values by parameter name.
        dof: Joint count of the query's space.

    Returns:
        The values as the strings OMPL's ``ParamSet`` takes.

    Raises:
        PlannerError: unknown planner or parameter name (the message lists the valid ones).
        InvalidInputError: a value of the wrong type or outside the declared range (the message
            names the parameter).
    """
    declared = {p.name: p for p in planner_parameters(planner, dof)}
    out: dict[str, str] = {}
    for name, value in params.items():
        if name not in declared:
            raise PlannerError(
                f"unknown parameter {name!r} for planner {planner}; valid parameters: "
                f"{', '.join(sorted(declared)) or '(none)'}"
            )
        out[name] = _param_value(f"{planner} parameter {name}", declared[name], value)
    return out


def _param_value(field: str, p: PlannerParameter, value: Any) -> str:
    if p.range == "0,1":
        if isinstance(value, str) and value.strip().lower() in ("0", "1", "true", "false"):
            return "1" if value.strip().lower() in ("1", "true") else "0"
        if isinstance(value, numbers.Integral) and not isinstance(value, bool) and value in (0, 1):
            return str(int(value))
        return "1" if as_bool(field, value) else "0"
    parts = p.range.split(":") if p.range else []
    if len(parts) in (2, 3) and all(_is_int_text(x) for x in parts):
        low, high = int(parts[0]), int(parts[-1])
        if isinstance(value, str):
            value = _parse(field, value, int)
        return str(as_int(field, value, low=low, high=high))
    if isinstance(value, str):
        value = _parse(field, value, float)
    if len(parts) in (2, 3):
        low_f, high_f = float(parts[0]), float(parts[-1])
        return repr(as_float(field, value, low=low_f, high=high_f))
    allow_inf = p.default == "inf"
    x = as_float(field, value, low=0.0, allow_inf=allow_inf)
    return repr(x) if math.isfinite(x) else "inf"


def _is_int_text(text: str) -> bool:
    t = text.strip().lstrip("+-")
    return t.isdigit()


def _parse(field: str, text: str, kind: type) -> Any:
    try:
        return kind(text.strip())
    except ValueError:
        raise InvalidInputError(
            f"{field} must be {'an integer' if kind is int else 'a number'}, got {short(text)}"
        ) from None
