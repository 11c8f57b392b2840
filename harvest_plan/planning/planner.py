"""Collision-free joint-space planning for any URDF robot: OMPL planners over a compiled core.

:func:`plan` is the one-call entry point; :class:`Planner` keeps the compiled collision world
(meshes, capsules, scene) between queries, for benchmarks and the executive.

How a query runs:

1. start and goal are checked (shape, NaN, joint limits, exact-mesh collision) and errors are
   raised with the offending joint or colliding pair;
2. an OMPL planner plans in the joint group's space (the other joints fixed at ``q_fixed``),
   with validity and motion checks in C++ against the ``fast`` capsule model or the ``exact``
   meshes, motions checked every ``motion_step_rad``; by default the query is
   solved goal → start and reversed (``PlanOptions.grow_from``) inside a window of ±1 rad
   around the start-goal span (``PlanOptions.joint_window_rad``), with
   :data:`~harvest_plan.planning.options.PLANNER_DEFAULTS` for TRRT/RRT;
3. OMPL's PathSimplifier shortens and smooths the path (each change motion-checked);
4. the path is re-validated densely against the exact meshes (every joint step ≤ 0.01 rad);
   if that fails the query is replanned once with the exact model; a path that still fails
   is returned with status ``VALIDATION_FAILED`` and ``validated=False``, never as a solution.

Frames and units: configurations in rad (m for prismatic joints), scene in the URDF root frame
(``world``), distances in m, times in s.
"""

from __future__ import annotations

import logging
import os
import time
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan._core import (
    Contact,
    PlanOutcome,
    PlanSettings,
    SceneHandle,
    World,
    set_sphere_tree_cache_dir,
)
from harvest_plan._validation import as_array, as_bool, as_float, as_int, as_time_limit, short
from harvest_plan.collision.robot_cache import sphere_tree_dir
from harvest_plan.exceptions import (
    InvalidGoalError,
    InvalidInputError,
    InvalidStartError,
    JointLimitError,
    PlannerError,
    SceneError,
    _EndpointError,
)
from harvest_plan.planning.options import (
    DEFAULT_PLANNER,
    DEFAULT_TIME_LIMIT_S,
    MIN_STEP_RAD,
    MIN_SWEEP_M,
    PLANNER_DEFAULTS,
    UNREPEATABLE_PLANNERS,
    PlanOptions,
    check_planner,
    check_planner_params,
)
from harvest_plan.robot.robot import JointGroup, Robot
from harvest_plan.scene.scene import Scene

__all__ = ["PlanResult", "PlanStatus", "Planner", "plan"]

log = logging.getLogger(__name__)

# Planners of UNREPEATABLE_PLANNERS already warned about in this process.
_warned_unrepeatable: set[str] = set()

#: ``fast``: conservative capsules (+ exact primitives, mesh-checked loose pairs);
#: ``hybrid``: capsules first, exact meshes where the capsules report a collision (the exact
#: verdict at near-capsule cost in free space); ``exact``: the meshes (pairs culled by their
#: boxes, or Coal's broad phase beyond 200 active pairs; decided on the meshes' sphere trees
#: first).
COLLISION_MODELS = ("fast", "hybrid", "exact")


class PlanStatus(IntEnum):
    """Outcome of a query; values 0–8 mirror ``ompl::base::PlannerStatus::StatusType``."""

    UNKNOWN = 0
    INVALID_START = 1
    INVALID_GOAL = 2
    UNRECOGNIZED_GOAL_TYPE = 3
    TIMEOUT = 4
    APPROXIMATE_SOLUTION = 5
    EXACT_SOLUTION = 6
    CRASH = 7
    ABORT = 8
    #: Ours: the planner returned a path that the exact-mesh re-validation rejected (and the
    #: repair failed). The path is kept for inspection but is not collision-free.
    VALIDATION_FAILED = 100

    def __str__(self) -> str:
        return self.name

    def __format__(self, spec: str) -> str:
        return format(self.name, spec)


@dataclass(frozen=True)
class PlanResult:
    """Result of one planning query.

    Attributes:
        status: :class:`PlanStatus`. Only ``EXACT_SOLUTION`` with ``validated`` is a solution.
        path: (n, dof) read-only waypoints in joint order of ``joint_names``, rad; straight
            joint-space segments between them. Empty (0, dof) when nothing was found.
        planning_time_s: Wall time inside the OMPL planner(s), s (both attempts if repaired).
        simplify_time_s: Wall time of path simplification, s.
        n_checks: Collision checks (state validity calls) while planning and simplifying.
        cost: Path cost under ``objective`` (inf when no path).
        validated: True when every state of the path, densely interpolated at
            ``validation_step_rad``, is collision-free against the exact meshes and the scene.
        seed: Seed that reproduces the query (drawn at random when none was given).
        planner: OMPL planner name.
        message: Human-readable notes (model switches, repairs, validation failures).
        joint_names: Joints of the path columns.
        collision: Collision model the returned path was planned with (``fast``/``exact``).
        objective: Optimisation objective used.
        validation_time_s: Wall time of the exact re-validation(s), s.
        n_validation_checks: Exact checks spent on re-validation.
        repaired: True when the first path failed validation and the query was replanned.
        solve_checks: Validity checks inside the planner alone (``planning_time_s``; not
            simplifying).
        solve_check_time_s: Wall time of those checks, s (with ``PlanOptions.time_checker``;
            else 0). ``planning_time_s`` minus it (and ``solve_clearance_time_s``) is the
            planner's own work.
        solve_clearance_time_s: Wall time of the planner's clearance calls, s (likewise).
    """

    status: PlanStatus
    path: np.ndarray
    planning_time_s: float
    simplify_time_s: float
    n_checks: int
    cost: float
    validated: bool
    seed: int | None
    planner: str
    message: str = ""
    joint_names: tuple[str, ...] = ()
    collision: str = "fast"
    objective: str = ""
    validation_time_s: float = 0.0
    n_validation_checks: int = 0
    repaired: bool = False
    solve_checks: int = 0
    solve_check_time_s: float = 0.0
    solve_clearance_time_s: float = 0.0

    @property
    def success(self) -> bool:
        """True for an exact solution that passed the exact-mesh validation."""
        return self.status == PlanStatus.EXACT_SOLUTION and self.validated


class CapsuleLike(Protocol):
    """What :class:`Planner` reads from a capsule model (``harvest_plan.collision.capsules``)."""

    @property
    def capsules(self) -> Sequence[Any]:
        """Items with ``link_name``, ``T_link_capsule``, ``radius_m``, ``length_m``."""


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


_RECENT_SCENES = 4  # scene= snapshots a Planner keeps (see Planner._handle_for)


class Planner:
    """Reusable planning context: compiled collision world of one robot plus a scene.

    Building it parses the URDF, loads the meshes, loads (or fits) the capsule model and
    samples which link pairs the capsules need disabled; reuse it across queries.
    Thread-safe for concurrent :meth:`plan` calls (the GIL is released while planning);
    :meth:`set_scene` and :meth:`set_q_fixed` affect later calls only.

    Args:
        robot: The robot (:class:`harvest_plan.robot.robot.Robot`, any URDF).
        scene: Obstacles in the URDF root frame (default: none).
        capsules: Fast model (``harvest_plan.collision.capsules.CapsuleModel`` or any object with
            ``capsules`` items carrying ``link_name``, ``T_link_capsule``, ``radius_m``,
            ``length_m``); default ``fit_capsules(robot)`` (cached). Links without capsules
            and non-mesh geometry keep their exact geometry in the fast model.
        fast: False builds the exact model only (``collision="fast"`` then raises).
        q_fixed: (nq,) full configuration for the joints outside a query's group (default:
            :meth:`~harvest_plan.robot.robot.Robot.rest_configuration`, the neutral
            configuration clamped into the joint limits), rad.
        pair_samples: Random configurations (uniform in the joint limits) used to find link
            pairs whose capsules are too loose: pairs that collide in >= 95 % of them (e.g. the
            UR5 shoulder housing sits 8–17 mm from the base mesh in every configuration) or in
            ``mesh_pair_excess`` more of them than the meshes do (neighbouring wrist links).
            The fast model checks those pairs with the exact meshes of both links, so it stays
            conservative while its free-rate stays close to the exact model's.
        pair_seed: Seed of that sampling.
        mesh_pair_excess: Excess collision rate (fraction of samples) above which a link pair
            is mesh-checked in the fast model; 1.0 keeps only the always-colliding rule.

    Raises:
        RobotModelError: the core cannot build the robot's geometry.
    """

    def __init__(
        self,
        robot: Robot,
        scene: Scene | None = None,
        *,
        capsules: CapsuleLike | None = None,
        fast: bool = True,
        q_fixed: npt.ArrayLike | None = None,
        pair_samples: int = 2000,
        pair_seed: int = 0,
        mesh_pair_excess: float = 0.05,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidInputError(
                f"Planner needs a harvest_plan.Robot (Robot.from_urdf, DualArmRobot.default()), "
                f"got {type(robot).__name__}"
            )
        fast = as_bool("fast", fast)
        pair_samples = as_int("pair_samples", pair_samples, low=1, high=1_000_000)
        pair_seed = as_int("pair_seed", pair_seed, low=0)
        mesh_pair_excess = as_float("mesh_pair_excess", mesh_pair_excess, low=0.0, high=1.0)
        if capsules is not None and not hasattr(capsules, "capsules"):
            raise InvalidInputError(
                "capsules must be a capsule model (harvest_plan.collision.capsules.fit_capsules), "
                f"got {type(capsules).__name__}"
            )
        if scene is not None and not isinstance(scene, Scene):
            raise InvalidInputError(f"scene must be a Scene or None, got {type(scene).__name__}")
        self.robot = robot
        self.exact_link_pairs: list[tuple[str, str]] = [
            (str(a), str(b)) for a, b in robot.active_link_pairs()
        ]
        if fast and capsules is None:
            from harvest_plan.collision.capsules import fit_capsules

            capsules = fit_capsules(robot)
        self._capsule_key = str(getattr(capsules, "key", "") or "") if fast else ""
        caps = list(capsules.capsules) if (fast and capsules is not None) else []
        links = [c.link_name for c in caps]
        T = np.array([np.asarray(c.T_link_capsule, dtype=np.float64) for c in caps]).reshape(
            -1, 4, 4
        )
        radius = np.array([c.radius_m for c in caps], dtype=np.float64)
        length = np.array([c.length_m for c in caps], dtype=np.float64)
        # The meshes' sphere trees are read from (and new ones written to) the disk cache.
        set_sphere_tree_cache_dir(str(sphere_tree_dir()))
        try:
            self.world = World(
                robot.urdf_xml,
                list(robot.package_dirs),
                self.exact_link_pairs,
                self.exact_link_pairs,
                links,
                np.ascontiguousarray(T),
                radius,
                length,
            )
        except ValueError as e:
            from harvest_plan.exceptions import RobotModelError

            raise RobotModelError(f"the planning core cannot build the robot: {e}") from e
        self.has_fast = fast and self.world.has_fast  # no meshes: primitives, exactly
        self.fast_mesh_link_pairs: tuple[tuple[str, str], ...] = ()
        if self.has_fast:
            self._choose_mesh_checked_pairs(pair_samples, pair_seed, mesh_pair_excess)
        self._link_names = [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY]
        self._q_fixed = robot.rest_configuration()
        self._radii: dict[tuple[str, ...], np.ndarray] = {}  # joint sweep radii per joint set
        if q_fixed is not None:
            self.set_q_fixed(q_fixed)
        self._scene = Scene(()) if scene is None else scene
        self._handle = self._make_handle(self._scene)
        # The last few scenes given as scene= and their core snapshots (a mesh's BVH takes
        # seconds to build for millions of triangles); keyed by id, held weakly.
        self._recent: list[tuple[weakref.ref[Scene], SceneHandle]] = []

    # ----------------------------------------------------------------- setup
    def _choose_mesh_checked_pairs(self, n: int, seed: int, excess: float) -> None:
        from harvest_plan.planning.pair_cache import cached_loose_pairs

        def sample() -> list[tuple[str, str]]:
            lo, hi = self._limits()
            m = max(int(n), 1)
            Q = np.random.default_rng(seed).uniform(lo, hi, size=(m, self.world.nq))
            fast = self.world.pair_counts(Q, "fast")
            exact = self.world.pair_counts(Q, "exact")
            return sorted(
                (str(p[0]), str(p[1]))
                for p, c in fast.items()
                if c >= 0.95 * m or (c - exact.get(p, 0)) > excess * m
            )

        loose = cached_loose_pairs(self, n, seed, excess, sample)
        if loose:
            log.info(
                "fast model: link pairs %s are checked with their meshes (their capsules collide "
                "in >= 95%% of random configurations or %.0f%% more often than the meshes)",
                loose,
                100 * excess,
            )
            self.world.set_link_pairs("fast", self.exact_link_pairs, loose)
        self.fast_mesh_link_pairs = tuple(loose)

    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        m = self.robot.model
        return np.asarray(m.lowerPositionLimit).copy(), np.asarray(m.upperPositionLimit).copy()

    def _make_handle(self, scene: Scene) -> SceneHandle:
        arrays = scene.to_arrays()
        n = len(arrays["names"])
        allowed = scene.allowed_pairs(self._link_names)
        links = set(self._link_names)
        unknown = sorted({link for _, link in allowed} - links)
        if unknown:
            raise SceneError(f"allowed-collision entries name unknown robot links {unknown}")
        try:
            return self.world.make_scene(
                np.ascontiguousarray(arrays["kind"], dtype=np.int32).reshape(n),
                np.ascontiguousarray(arrays["size"], dtype=np.float64).reshape(n, 3),
                np.ascontiguousarray(arrays["pose"], dtype=np.float64).reshape(n, 4, 4),
                list(arrays["names"]),
                [(str(o), str(link)) for o, link in allowed],
                [
                    (i, np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(T))
                    for i, V, T in arrays["meshes"]
                ],
            )
        except ValueError as e:
            raise SceneError(str(e)) from e

    @property
    def scene(self) -> Scene:
        """The current default scene."""
        return self._scene

    def set_scene(self, scene: Scene) -> None:
        """Replace the default scene of later queries (objects in the URDF root frame)."""
        if not isinstance(scene, Scene):
            raise InvalidInputError(
                f"set_scene takes a Scene (Scene(()) for none), got {type(scene).__name__}"
            )
        handle = self._make_handle(scene)
        self._scene, self._handle = scene, handle

    @property
    def q_fixed(self) -> np.ndarray:
        """(nq,) read-only configuration of the joints outside a query's group, rad."""
        return _readonly(self._q_fixed)

    def set_q_fixed(self, q: npt.ArrayLike) -> None:
        """Set the full configuration used for joints outside a query's group.

        Raises:
            InvalidInputError: wrong length, NaN, or outside the joint limits.
        """
        self._q_fixed = self.robot.check_full(q)

    # ---------------------------------------------------------------- checks
    def _full(self, q: npt.ArrayLike) -> np.ndarray:
        arr = as_array("q", q, finite=False)
        if arr.ndim == 1:
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != self.world.nq:
            raise InvalidInputError(
                f"q must be (nq,) or (m, nq) with nq = {self.world.nq}, got {np.shape(q)}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError("q contains NaN or inf")
        return np.ascontiguousarray(arr)

    def _handle_for(self, scene: Scene | None) -> SceneHandle:
        if scene is not None and not isinstance(scene, Scene):
            raise InvalidInputError(f"scene must be a Scene or None, got {type(scene).__name__}")
        if scene is None or scene is self._scene:
            return self._handle
        for ref, handle in self._recent:
            if ref() is scene:
                return handle
        handle = self._make_handle(scene)
        self._recent = [(r, h) for r, h in self._recent[-(_RECENT_SCENES - 1) :] if r() is not None]
        self._recent.append((weakref.ref(scene), handle))
        return handle

    def is_free(
        self, q: npt.ArrayLike, collision: str = "exact", scene: Scene | None = None
    ) -> np.ndarray | bool:
        """Collision-free verdict of full configurations.

        A verdict on collisions only: configurations outside the joint limits are checked as
        given (``robot.group(...).check`` tests the limits).

        Args:
            q: (nq,) or (m, nq) full configurations, rad.
            collision: ``"exact"`` (meshes) or ``"fast"`` (capsules).
            scene: Scene to check against (default: the current one).

        Returns:
            A bool for (nq,) input, else an (m,) bool array.
        """
        model = self._model(collision)
        Q = self._full(q)
        out = np.asarray(self.world.check(Q, model, "", self._handle_for(scene)), dtype=bool)
        return bool(out[0]) if np.ndim(q) == 1 else out

    def explain(
        self, q: npt.ArrayLike, collision: str = "exact", scene: Scene | None = None
    ) -> str:
        """The first colliding pair at full configuration q as text, or ``""`` when free."""
        hit = self.first_collision(q, collision, scene)
        return "" if hit is None else str(hit)

    def first_collision(
        self, q: npt.ArrayLike, collision: str = "exact", scene: Scene | None = None
    ) -> Contact | None:
        """The first colliding pair at full configuration q, or None when free.

        Returns:
            A ``Contact`` with ``link`` and ``object`` (the robot link and its collision
            object), ``other`` and ``other_object`` (the other link and object, or the scene
            object's name twice) and ``kind`` (``"robot-robot"`` or ``"robot-scene"``).
        """
        Q = as_array("q", q, (self.world.nq,))
        return self.world.first_collision(Q, self._model(collision), self._handle_for(scene))

    def clearance(
        self,
        q: npt.ArrayLike,
        collision: str = "fast",
        cap_m: float = 1.0,
        scene: Scene | None = None,
        joints: str | Sequence[str] | None = None,
    ) -> np.ndarray:
        """(m,) distance from the robot to the nearest scene object it may not touch, m.

        Capped at ``cap_m``; 0 in contact. Robot self-distance is not included. With
        ``joints`` (a group name or joint names), only the links those joints carry count.
        """
        Q = self._full(q)
        cap = as_float("cap_m", cap_m, low=0.0, low_open=True)
        moving = [] if joints is None else [int(i) for i in self.robot.group(joints).q_indices]
        return np.asarray(
            self.world.clearance(Q, self._model(collision), cap, self._handle_for(scene), moving)
        )

    def _model(self, collision: str) -> str:
        if collision not in COLLISION_MODELS:
            raise InvalidInputError(
                f"collision must be one of {COLLISION_MODELS}, got {collision!r}"
            )
        if collision in ("fast", "hybrid") and not self.has_fast:
            raise PlannerError("this Planner was built without a fast (capsule) model")
        return collision

    def validate_path(
        self,
        joints: str | Sequence[str],
        path: npt.ArrayLike,
        q_fixed: npt.ArrayLike | None = None,
        step_rad: float = 0.01,
        scene: Scene | None = None,
        max_sweep_m: float | None = None,
    ) -> tuple[bool, str, int]:
        """Dense exact-mesh check of a joint-space path.

        Every segment is interpolated so that no joint moves more than ``step_rad`` between
        checked states, and with ``max_sweep_m`` no point of the group's geometry more than
        that (m; the check of :meth:`plan`, ``PlanOptions.max_sweep_m``); each state is checked
        against the exact meshes and the scene.

        Args:
            joints: Group name or joint names of the path columns.
            path: (n, dof) waypoints, rad.
            q_fixed: (nq,) configuration of the other joints (default: the Planner's).
            step_rad: Largest joint step between checked states, rad.
            scene: Scene to check against (default: the current one).
            max_sweep_m: Largest sweep between checked states, m (None: the joint step only).

        Returns:
            ``(ok, message, n_checks)``; the message names the first colliding segment and pair.
        """
        grp = self.robot.group(joints)
        P = as_array("path", path, (None, grp.dof))
        if len(P) == 0:
            raise InvalidInputError(f"path must be (n, {grp.dof}) with n >= 1, got {P.shape}")
        outside = np.flatnonzero(np.any((P < grp.lower - 1e-9) | (P > grp.upper + 1e-9), axis=1))
        if len(outside):  # the group's own check names the first such waypoint and joint
            grp.check(P[outside[0]], f"path waypoint {outside[0]}")
        step_rad = as_float("step_rad", step_rad, low=MIN_STEP_RAD)
        sweep = (
            None if max_sweep_m is None else as_float("max_sweep_m", max_sweep_m, low=MIN_SWEEP_M)
        )
        qf = self._q_fixed if q_fixed is None else self.robot.check_full(q_fixed)
        return self._check_path(grp, P, qf, self._handle_for(scene), step_rad, sweep)

    # -------------------------------------------------------------- planning
    def plan(
        self,
        joints: str | Sequence[str],
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        planner: str = DEFAULT_PLANNER,
        time_limit_s: float = DEFAULT_TIME_LIMIT_S,
        seed: int | None = None,
        collision: str = "fast",
        q_fixed: npt.ArrayLike | None = None,
        simplify: bool = True,
        options: PlanOptions | None = None,
        scene: Scene | None = None,
        **planner_params: Any,
    ) -> PlanResult:
        """Plan a collision-free joint-space path of one joint group.

        Args:
            joints: Group name (``"upper"``, ``"both"``, …) or a list of joint names.
            start: (dof,) start configuration, rad.
            goal: (dof,) goal configuration, rad, or a (4, 4) pose of the arm's ``tool0`` in
                the URDF root frame (only for arm groups of a ``DualArmRobot``; solved with
                the closed-form IK, the collision-free branch nearest to ``start``).
            planner: OMPL planner name (see ``harvest_plan.planning.options.available_planners()``).
            time_limit_s: Planner time limit, s, in (0, 1e6] (simplification and validation
                come on top).
            seed: Seed; the same seed gives the same path for planners that stop at their
                first solution (TRRT, RRT, RRTConnect, …), except those of
                ``options.UNREPEATABLE_PLANNERS`` (warned once). None draws one (stored in the
                result).
            collision: ``"fast"`` (capsules; then exact re-validation), ``"hybrid"`` (capsules,
                meshes where they collide) or ``"exact"`` (meshes). A ``fast`` query whose
                start or goal touches the capsules but not the meshes runs as ``hybrid``.
            q_fixed: (nq,) configuration of the joints outside the group (default: the
                Planner's), rad.
            simplify: Run OMPL's path simplifier.
            options: Objective, resolutions and repair settings (:class:`PlanOptions`).
            scene: Scene for this query only (default: the Planner's current scene).
            **planner_params: OMPL parameters by name (``range=0.5``, ``goal_bias=0.1``, …).

        Returns:
            The :class:`PlanResult`; "no path within the time limit" is a status, not an error.

        Raises:
            InvalidInputError: wrong joint count, NaN/inf, a value of the wrong type (strings,
                mappings or ragged lists as start/goal, a non-integer seed, a non-bool
                ``simplify``, ``options`` that is not a :class:`PlanOptions`), a time limit
                outside (0, 1e6] s, or a planner parameter outside OMPL's declared range.
            InvalidStartError: start out of limits or in collision (exact meshes); the
                attributes name the colliding pair (``link``, ``other``, ``kind``) or the joint.
            InvalidGoalError: goal out of limits, in collision or unreachable (same attributes).
            PlannerError: unknown planner or planner parameter (the message lists valid names).
        """
        opts = _check_options(options)
        check_planner(planner)
        model = self._model(collision)
        time_limit = as_time_limit("time_limit_s", time_limit_s)
        do_simplify = as_bool("simplify", simplify)
        seed_ = None if seed is None else as_int("seed", seed, low=0, high=2**32 - 1)
        grp = self.robot.group(joints)
        if grp.dof == 0:
            raise InvalidInputError(
                f"group {grp.name!r} has no joint to plan: the robot has no revolute, continuous "
                "or prismatic joint outside the mimic drivers (a fixed-only URDF, or an "
                "unexpanded xacro file)"
            )
        still = [
            n for n, lo, hi in zip(grp.joint_names, grp.lower, grp.upper, strict=True) if hi <= lo
        ]
        if still:
            raise InvalidInputError(
                f"joint(s) {still} of group {grp.name!r} have no range (lower == upper limit) "
                "and cannot be planned; leave them out of the group (they stay at q_fixed)"
            )
        params = check_planner_params(
            planner, {**PLANNER_DEFAULTS.get(planner, {}), **planner_params}, grp.dof
        )
        qf = self._q_fixed if q_fixed is None else self.robot.check_full(q_fixed)
        handle = self._handle_for(scene)
        q_start, q_goal, model, notes = self._check_endpoints(grp, start, goal, qf, handle, model)
        if seed_ is None:
            seed_ = int.from_bytes(os.urandom(4), "little")
        elif planner in UNREPEATABLE_PLANNERS and planner not in _warned_unrepeatable:
            _warned_unrepeatable.add(planner)
            log.warning(
                "%s: a seeded run does not repeat (OMPL draws part of its randomness from RNGs "
                "a query cannot seed); the seed is recorded but does not reproduce the path",
                planner,
            )
        lower, upper = _joint_window(grp, q_start, q_goal, opts.joint_window_rad)
        # grow_from="goal": the planner solves goal → start; the path is reversed back.
        reverse = opts.grow_from == "goal"
        query = _Query(
            grp=grp,
            q_fixed=qf,
            lower=lower,
            upper=upper,
            q_from=q_goal if reverse else q_start,
            q_to=q_start if reverse else q_goal,
            reverse=reverse,
            handle=handle,
            options=opts,
            settings=opts.core_settings(
                planner=planner,
                params=params,
                time_limit_s=time_limit,
                seed=seed_,
                simplify=do_simplify,
                collision=model,
            ),
        )
        return self._validate_and_repair(query, *self._run_core(query), notes)

    def _check_endpoints(
        self,
        grp: JointGroup,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        qf: np.ndarray,
        handle: SceneHandle,
        model: str,
    ) -> tuple[np.ndarray, np.ndarray, str, list[str]]:
        """Start and goal checked (shape, limits, exact collision); goal poses solved by IK.

        Returns:
            ``(q_start, q_goal, model, notes)``: ``model`` becomes ``"hybrid"`` for a ``fast``
            query whose start or goal touches the capsules but not the meshes.
        """
        q_start = _check_config(grp, start, "start", InvalidStartError)
        goal_arr = as_array("goal", goal, finite=False)
        if goal_arr.shape == (4, 4):
            q_goal = self._goal_from_pose(grp, goal_arr, q_start, qf, handle)
        else:
            q_goal = _check_config(grp, goal_arr, "goal", InvalidGoalError)
        notes: list[str] = []
        for q, what, err in (
            (q_start, "start", InvalidStartError),
            (q_goal, "goal", InvalidGoalError),
        ):
            full = qf.copy()
            full[grp.q_indices] = q
            hit = self.world.first_collision(full, "exact", handle)
            if hit is not None:
                raise err(
                    f"{what} configuration is in collision (exact meshes): {hit}",
                    link=hit.link,
                    other=hit.other,
                    kind=hit.kind,
                )
            if model == "fast" and self.world.first_collision(full, "fast", handle) is not None:
                notes.append(
                    f"{what} collides with the conservative capsules but not with the meshes; "
                    "planned with the hybrid model"
                )
                model = "hybrid"
        return q_start, q_goal, model, notes

    def _run_core(
        self, query: _Query, settings: PlanSettings | None = None
    ) -> tuple[PlanOutcome, np.ndarray]:
        """One call of the core's planner; the path comes back start → goal of the query."""
        grp = query.grp
        try:
            out = self.world.plan(
                np.ascontiguousarray(grp.q_indices, dtype=np.int64),
                np.ascontiguousarray(query.q_fixed),
                np.ascontiguousarray(query.lower),
                np.ascontiguousarray(query.upper),
                np.ascontiguousarray(query.q_from),
                np.ascontiguousarray(query.q_to),
                query.settings if settings is None else settings,
                query.handle,
            )
        except ValueError as e:
            raise PlannerError(str(e)) from e
        path = np.asarray(out.path, dtype=np.float64).reshape(-1, grp.dof)
        return out, (path[::-1] if query.reverse else path)

    def _validate_and_repair(
        self, query: _Query, out: PlanOutcome, path: np.ndarray, notes: list[str]
    ) -> PlanResult:
        """Exact re-validation of the core's path; one exact replan when it fails."""
        opts, s = query.options, query.settings
        model = s.collision
        totals = _costs(out)
        vtime, vchecks, repaired, validated = 0.0, 0, False, False
        status = _status(out.status)
        if out.message:
            notes.append(str(out.message).strip().rstrip(";"))
        if len(path):
            validated, msg, n, dt = self._validate(query, path)
            vtime, vchecks = vtime + dt, vchecks + n
            if not validated and status == PlanStatus.EXACT_SOLUTION:
                notes.append(f"{model} path failed exact validation: {msg}")
                if opts.repair:
                    repaired, model = True, "exact"
                    # Motion checks no further apart than the validation's samples: a joint
                    # step, and with a sweep bound the step that moves no point further.
                    step = opts.validation_step_rad
                    if opts.max_sweep_m is not None:
                        reach = float(np.sum(self._sweep_radii(query.grp)))
                        step = min(step, opts.max_sweep_m / max(reach, 1e-9))
                    retry = opts.core_settings(
                        planner=s.planner,
                        params=s.params,
                        time_limit_s=s.time_limit_s,
                        seed=int(s.seed or 0) ^ 0x5A5A5A5A,
                        simplify=s.simplify,
                        collision="exact",
                        motion_step_rad=step,
                    )
                    out, path = self._run_core(query, retry)
                    totals = [a + b for a, b in zip(totals, _costs(out), strict=True)]
                    status, validated = _status(out.status), False
                    if len(path):
                        validated, msg, n, dt = self._validate(query, path)
                        vtime, vchecks = vtime + dt, vchecks + n
                    notes.append(
                        "replanned with the exact model: "
                        + ("validated" if validated else f"status {status.name}, {msg}")
                    )
                if status == PlanStatus.EXACT_SOLUTION and not validated:
                    status = PlanStatus.VALIDATION_FAILED
        return PlanResult(
            status=status,
            path=_readonly(path),
            planning_time_s=float(totals[0]),
            simplify_time_s=float(totals[1]),
            n_checks=int(totals[2]),
            cost=float(out.cost),
            validated=bool(validated),
            seed=s.seed,
            planner=s.planner,
            message="; ".join(notes),
            joint_names=query.grp.joint_names,
            collision=model,
            objective=str(out.objective),
            validation_time_s=vtime,
            n_validation_checks=vchecks,
            repaired=repaired,
            solve_checks=int(totals[3]),
            solve_check_time_s=float(totals[4]),
            solve_clearance_time_s=float(totals[5]),
        )

    def _validate(self, query: _Query, path: np.ndarray) -> tuple[bool, str, int, float]:
        """The exact re-validation of a query's path; also its time, s."""
        t0 = time.perf_counter()
        o = query.options
        ok, msg, n = self._check_path(
            query.grp, path, query.q_fixed, query.handle, o.validation_step_rad, o.max_sweep_m
        )
        return ok, msg, n, time.perf_counter() - t0

    def _check_path(
        self,
        grp: JointGroup,
        path: np.ndarray,
        q_fixed: np.ndarray,
        handle: SceneHandle,
        step: float,
        sweep: float | None,
    ) -> tuple[bool, str, int]:
        """Exact check at samples a joint step and (``sweep``, m) a bounded sweep apart.

        One pass over the path resampled to the sweep bound; the core samples each piece of it
        at the joint step.
        """

        def check(states: np.ndarray) -> tuple[bool, str, int]:
            out = self.world.validate_path(
                np.ascontiguousarray(states),
                np.ascontiguousarray(grp.q_indices, dtype=np.int64),
                np.ascontiguousarray(q_fixed),
                step,
                "exact",
                handle,
            )
            return bool(out.ok), str(out.message), int(out.n_checks)

        if sweep is None or len(path) < 2:
            return check(path)
        from harvest_plan.robot.sweep import sweep_pieces, sweep_samples

        dense = sweep_samples(path, self._sweep_radii(grp), sweep)
        ok, msg, n = check(dense)
        if not ok:
            # The message names a segment of the dense samples: name the path's instead.
            k = int(msg.split()[1]) if msg.startswith("segment ") else 0
            ends = np.cumsum(sweep_pieces(path, self._sweep_radii(grp), sweep))
            where = int(np.searchsorted(ends, k, side="right"))
            msg = (
                f"between waypoints {where} and {where + 1} (samples {step:g} rad and {sweep:g} m "
                f"of sweep apart): {msg.split(': ', 1)[-1]}"
            )
        return ok, msg, n

    def _sweep_radii(self, grp: JointGroup) -> np.ndarray:
        """The group's joint sweep radii, m/rad (computed once per joint set)."""
        from harvest_plan.robot.sweep import joint_sweep_radii

        if grp.joint_names not in self._radii:
            self._radii[grp.joint_names] = joint_sweep_radii(self.robot, grp)
        return self._radii[grp.joint_names]

    def _goal_from_pose(
        self,
        grp: JointGroup,
        T_world_tool: np.ndarray,
        q_start: np.ndarray,
        qf: np.ndarray,
        handle: SceneHandle,
    ) -> np.ndarray:
        arms: Mapping[str, Any] = getattr(self.robot, "arms", {})
        arm = arms.get(grp.name)
        if arm is None:
            raise InvalidInputError(
                f"a (4, 4) goal pose needs an arm group with closed-form IK (one of "
                f"{sorted(arms)}); group {grp.name!r} takes a (dof,) joint goal"
            )
        if not np.all(np.isfinite(T_world_tool)):
            raise InvalidInputError("goal pose contains NaN or inf")
        from harvest_plan.exceptions import UnreachablePoseError
        from harvest_plan.robot.ik_selection import select_ik_solution

        def free(q: np.ndarray) -> bool:
            full = qf.copy()
            full[grp.q_indices] = q
            return self.world.first_collision(full, "exact", handle) is None

        T_base_tool = np.linalg.inv(arm.T_world_base) @ T_world_tool
        try:
            q, _, _ = select_ik_solution(
                arm.ur_model, T_base_tool[None], q_start, grp.lower, grp.upper, is_valid=free
            )
        except UnreachablePoseError as e:
            raise InvalidGoalError(f"goal pose: {e}") from e
        return np.asarray(q, dtype=np.float64)


def _check_config(grp: JointGroup, q: Any, what: str, err: type[_EndpointError]) -> np.ndarray:
    """``grp.check`` with out-of-limits re-raised as ``err`` (start/goal error type)."""
    arr = as_array(what, q, finite=False)
    try:
        return grp.check(arr, what)
    except JointLimitError as e:
        raise err(str(e), joint=e.joint) from e


def _check_options(options: Any) -> PlanOptions:
    if options is None:
        return PlanOptions()
    if not isinstance(options, PlanOptions):
        raise InvalidInputError(
            f"options must be a PlanOptions or None, got {type(options).__name__} {short(options)}"
        )
    return options


def _joint_window(
    grp: JointGroup, q_start: np.ndarray, q_goal: np.ndarray, window_rad: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Joint bounds of a query: the limits, narrowed to the start-goal span ± the window."""
    lower = np.asarray(grp.lower, dtype=np.float64)
    upper = np.asarray(grp.upper, dtype=np.float64)
    if window_rad is not None:
        lower = np.maximum(lower, np.minimum(q_start, q_goal) - window_rad)
        upper = np.minimum(upper, np.maximum(q_start, q_goal) + window_rad)
    return lower, upper


def _status(value: int) -> PlanStatus:
    return PlanStatus(value) if value in PlanStatus._value2member_map_ else PlanStatus.UNKNOWN


def _costs(out: PlanOutcome) -> list[float]:
    return [
        out.planning_time_s,
        out.simplify_time_s,
        out.n_checks,
        out.solve_checks,
        out.solve_check_time_s,
        out.solve_clearance_time_s,
    ]


@dataclass(frozen=True)
class _Query:
    """One planning query as the core sees it (the path is reversed back when ``reverse``)."""

    grp: JointGroup
    q_fixed: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    q_from: np.ndarray
    q_to: np.ndarray
    reverse: bool
    handle: SceneHandle
    options: PlanOptions
    settings: PlanSettings


_CONTEXTS: weakref.WeakKeyDictionary[Robot, Planner] = weakref.WeakKeyDictionary()


def plan(
    robot: Robot,
    joints: str | Sequence[str],
    scene: Scene | None,
    start: npt.ArrayLike,
    goal: npt.ArrayLike | None = None,
    planner: str = DEFAULT_PLANNER,
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    seed: int | None = None,
    collision: str = "fast",
    q_fixed: npt.ArrayLike | None = None,
    simplify: bool = True,
    options: PlanOptions | None = None,
    *,
    goal_pose: npt.ArrayLike | None = None,
    goal_link: str | None = None,
    **planner_params: Any,
) -> PlanResult:
    """Plan a collision-free path for a joint group of any URDF robot (one call).

    The compiled world of ``robot`` is built on first use and kept for later calls, also
    for other objects of the same robot (same URDF, SRDF pairs and groups;
    :mod:`harvest_plan.planning.contexts`); the scene is per call. See :meth:`Planner.plan` for the
    arguments, result and errors.

    A pose goal for any robot: give ``goal_pose`` (4×4 ``T_world_link`` in the URDF root
    frame, m) and ``goal_link`` instead of ``goal``; the joint goal is the collision-free IK
    solution nearest to ``start`` (closed form for the dual-arm robot's UR arms, numerical
    IK otherwise; :func:`harvest_plan.planning.pose_goal.goal_from_pose`).

    Example:
        >>> robot = DualArmRobot.default()  # doctest: +SKIP
        >>> res = plan(robot, "upper", scene, q0, q1, planner="TRRT", seed=1)  # doctest: +SKIP
        >>> res.success, res.path.shape  # doctest: +SKIP
    """
    if not isinstance(robot, Robot):
        raise InvalidInputError(
            f"robot must be a harvest_plan Robot (e.g. DualArmRobot.default()), got "
            f"{type(robot).__name__}"
        )
    if not isinstance(collision, str):
        raise InvalidInputError(f"collision must be one of {COLLISION_MODELS}, got {collision!r}")
    pose_goal = goal_pose is not None or goal_link is not None
    if pose_goal:  # checked before any context is built for the robot
        if goal is not None or goal_pose is None or not goal_link:
            raise InvalidInputError("give either goal, or goal_pose together with goal_link")
        if not isinstance(goal_link, str):
            raise InvalidInputError(f"goal_link must be a link name, got {short(goal_link)}")
    pose_seed = 0 if seed is None else as_int("seed", seed, low=0, high=2**32 - 1)
    ctx = _CONTEXTS.get(robot)
    if ctx is None or (collision != "exact" and not ctx.has_fast):
        from harvest_plan.planning.contexts import shared_context

        ctx = shared_context(robot, collision != "exact", lambda r, f: Planner(r, fast=f))
        _CONTEXTS[robot] = ctx
    if goal_pose is not None and isinstance(goal_link, str):  # a pose goal, checked above
        from harvest_plan.planning.pose_goal import goal_from_pose

        goal = goal_from_pose(
            ctx,
            joints,
            goal_pose,
            goal_link,
            start,
            q_fixed=q_fixed,
            scene=scene if scene is not None else Scene(()),
            seed=pose_seed,
        )
    elif goal is None:
        raise InvalidInputError("give a goal (joint values) or goal_pose with goal_link")
    return ctx.plan(
        joints,
        start,
        goal,
        planner=planner,
        time_limit_s=time_limit_s,
        seed=seed,
        collision=collision,
        q_fixed=q_fixed,
        simplify=simplify,
        options=options,
        scene=scene if scene is not None else Scene(()),
        **planner_params,
    )
