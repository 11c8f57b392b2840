"""The harvest_plan backend of the benchmark, and where its problems come from.

:class:`HarvestPlanBackend` is what each benchmark worker builds once: the dual-arm robot and a
:class:`harvest_plan.planning.planner.Planner` (the compiled collision world), kept between runs;
the
scene is swapped only when the problem changes. It also turns a problem into the peer's plain
data (:class:`harvest_plan.bench.peer_python_ompl.PeerProblem`) with the same motion-check step.

Problem sources (:func:`load_problem_source`):

- ``"standard"``: ``harvest_plan.harvest.problems.standard_problems`` (the shared, seeded set);
- ``"reference"``: four reference-like targets (the paper's Table 3 planned four fruits from
  one position): the first four problems of a standard set generated with seed
  :data:`REFERENCE_SEED`, renamed ``target1`` … ``target4``;
- ``"moveit:DIR"``: a folder of ``sceneNNNN.yaml``/``requestNNNN.yaml`` pairs (MoveIt
  planning scenes and motion-plan requests, MotionBenchMaker's layout) for the robot given by
  ``urdf``/``srdf`` (:mod:`harvest_plan.bench.moveit_problems`); these plan with the general
  :class:`~harvest_plan.planning.options.PlanOptions` defaults, the harvest sources with the
  harvest profile (``PlanOptions.harvest()``);
- a path: a JSON problem file read by ``harvest_plan.harvest.problems.load_problems``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan.bench.problem import BenchProblem, PlanOutcome

__all__ = [
    "CLEARANCE_STEP_RAD",
    "REFERENCE_SEED",
    "HarvestPlanBackend",
    "load_problem_source",
    "to_bench_problem",
]

logger = logging.getLogger(__name__)

CLEARANCE_STEP_RAD = 0.02
"""Largest joint step between the path samples whose clearance is measured, rad."""

REFERENCE_SEED = 1000
"""Seed of the standard-set generator that the four reference-like targets are drawn from."""

_STATUS = {
    "EXACT_SOLUTION": "solved",
    "APPROXIMATE_SOLUTION": "approximate",
}
_STATUS_NAMES = {
    "UNKNOWN": "Unknown status",
    "INVALID_START": "Invalid start",
    "INVALID_GOAL": "Invalid goal",
    "UNRECOGNIZED_GOAL_TYPE": "Unrecognized goal type",
    "TIMEOUT": "Timeout",
    "APPROXIMATE_SOLUTION": "Approximate solution",
    "EXACT_SOLUTION": "Exact solution",
    "CRASH": "Crash",
    "ABORT": "Abort",
    "VALIDATION_FAILED": "Validation failed",
}


class HarvestPlanBackend:
    """Plans benchmark runs with harvest_plan's compiled core (one instance per worker)."""

    name = "harvest_plan"

    def __init__(self) -> None:
        from harvest_plan.planning.planner import Planner
        from harvest_plan.robot.dual_arm import DualArmRobot

        self.robot: Any = DualArmRobot.default()
        self.planner: Any = Planner(self.robot)
        self._default = (self.robot, self.planner)
        self._robots: dict[tuple[str, str, str], tuple[Any, Any]] = {}
        self._scene_of: str | None = None

    def _use_robot(self, problem: BenchProblem) -> None:
        """Switch to the problem's robot (``extra``: urdf, srdf, mimic_driver_values).

        Without ``extra["urdf"]``: the dual arm.
        """
        urdf = problem.extra.get("urdf")
        if urdf is None:
            pair = self._default
        else:
            held = dict(problem.extra.get("mimic_driver_values") or {})
            key = (str(urdf), str(problem.extra.get("srdf") or ""), repr(sorted(held.items())))
            if key not in self._robots:
                from harvest_plan.planning.planner import Planner
                from harvest_plan.robot.robot import Robot

                robot = Robot.from_urdf(
                    key[0], srdf_path=key[1] or None, mimic_driver_values=held or None
                )
                self._robots[key] = (robot, Planner(robot))
            pair = self._robots[key]
        if pair[1] is not self.planner:
            self.robot, self.planner = pair
            self._scene_of = None

    def _use_scene(self, problem: BenchProblem) -> None:
        self._use_robot(problem)
        if self._scene_of != problem.name:
            self.planner.set_scene(problem.scene)
            self._scene_of = problem.name

    def plan(
        self,
        problem: BenchProblem,
        planner: str,
        seed: int,
        time_limit_s: float,
        params: Mapping[str, Any],
        collision: str,
    ) -> PlanOutcome:
        """Plan one run (see :meth:`harvest_plan.planning.planner.Planner.plan`)."""
        from harvest_plan.planning.options import PlanOptions

        self._use_scene(problem)
        res = self.planner.plan(
            problem.joints,
            problem.start,
            problem.goal,
            planner=planner,
            time_limit_s=time_limit_s,
            seed=int(seed),
            collision=collision,
            q_fixed=problem.q_fixed,
            options=PlanOptions.harvest() if _is_harvest(problem) else PlanOptions(),
            **dict(params),
        )
        name = res.status.name
        status = _STATUS.get(name, "failed")
        if status == "solved" and not res.validated:
            status = "failed"  # never count an unvalidated path as a solution
        path = np.asarray(res.path) if len(res.path) else None
        return PlanOutcome(
            status=status,
            planner_status=_STATUS_NAMES.get(name, name),
            path=path,
            planning_time_s=res.planning_time_s,
            simplify_time_s=res.simplify_time_s,
            cost=res.cost if math.isfinite(res.cost) else math.nan,
            n_checks=res.n_checks,
            validated=res.validated if path is not None else None,
        )

    def joint_limits(self, problem: BenchProblem) -> tuple[np.ndarray, np.ndarray]:
        """The planned joints' URDF velocity limits and the robot model's acceleration limits."""
        from harvest_plan.planning.timing import JointLimits

        self._use_robot(problem)
        lim = JointLimits.from_group(self.robot.group(problem.joints))
        return np.array(lim.velocity_rad_s), np.array(lim.acceleration_rad_s2)

    def path_clearance_m(self, problem: BenchProblem, path: np.ndarray) -> float:
        """Smallest capsule-model distance to the scene along ``path``, m (a lower bound).

        The path is sampled so that no joint moves more than :data:`CLEARANCE_STEP_RAD`
        between samples; distances are capped at 1 m.
        """
        self._use_scene(problem)
        grp = self.robot.group(problem.joints)
        P = np.asarray(path, dtype=float)
        samples = [P[:1]]
        for a, b in zip(P[:-1], P[1:], strict=True):
            n = max(1, int(np.ceil(np.max(np.abs(b - a)) / CLEARANCE_STEP_RAD)))
            samples.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
        q_fixed = problem.q_fixed if problem.q_fixed is not None else self.planner.q_fixed
        Q = np.repeat(np.asarray(q_fixed)[None], sum(len(x) for x in samples), axis=0)
        Q[:, grp.q_indices] = np.concatenate(samples)
        return float(np.min(self.planner.clearance(Q, collision="fast")))

    def position_limits(self, problem: BenchProblem) -> tuple[np.ndarray, np.ndarray]:
        """The planned joints' URDF position limits, rad."""
        self._use_robot(problem)
        grp = self.robot.group(problem.joints)
        return np.asarray(grp.lower, dtype=float), np.asarray(grp.upper, dtype=float)

    def samples_free(self, problem: BenchProblem, qs: np.ndarray) -> bool:
        """Whether every row of ``qs`` is collision-free with the exact meshes.

        Consecutive rows are also joined by straight checked motions (at the validation step
        of ``PlanOptions``); dense samples of a timed spline are that close already.
        """
        from harvest_plan.planning.options import PlanOptions

        self._use_scene(problem)
        q_fixed = problem.q_fixed if problem.q_fixed is not None else self.planner.q_fixed
        ok, _, _ = self.planner.validate_path(
            problem.joints,
            np.asarray(qs, dtype=float),
            step_rad=PlanOptions().validation_step_rad,
            q_fixed=q_fixed,
        )
        return bool(ok)

    def simplify_time_limit_s(self) -> float:
        """harvest_plan's default simplification budget (``PlanOptions``), s."""
        from harvest_plan.planning.options import PlanOptions

        return float(PlanOptions().simplify_time_limit_s)

    def peer_problem(self, problem: BenchProblem) -> Any:
        """The problem as the peer's plain data, motion-checked at the core's step."""
        from harvest_plan.bench.peer_python_ompl import PeerProblem
        from harvest_plan.planning.options import PlanOptions

        self._use_robot(problem)
        q_fixed = problem.q_fixed if problem.q_fixed is not None else self.planner.q_fixed
        return PeerProblem.from_harvest(
            self.robot,
            problem.joints,
            problem.scene,
            problem.start,
            problem.goal,
            q_fixed=q_fixed,
            name=problem.name,
            motion_step_rad=PlanOptions().motion_step_rad,
        )


def _is_harvest(problem: BenchProblem) -> bool:
    """Harvest problems (the dual-arm robot's sets) plan with the harvest profile."""
    return problem.extra.get("urdf") is None


def to_bench_problem(p: Any, target: str = "standard", name: str | None = None) -> BenchProblem:
    """A :class:`BenchProblem` from a ``harvest_plan.harvest.problems`` problem.

    Args:
        p: A problem with ``name``, ``joints`` (or ``group``), ``scene``, ``start``, ``goal`` and
            optionally ``q_fixed``.
        target: Report group.
        name: New name (default: the problem's).
    """
    joints = getattr(p, "joints", None) or getattr(p, "group", None)
    if joints is None:
        raise ValueError(f"problem {getattr(p, 'name', p)!r} names no joint group")
    extra: dict[str, Any] = {}
    scene = p.scene
    extra["n_obstacles"] = len(scene)
    extra["n_fruits"] = sum(1 for n in scene.names if str(n).startswith("fruit"))
    for key in ("arm", "fruit", "fruit_index", "seed", "kind", "start_kind"):
        v = getattr(p, key, None)
        if isinstance(v, int | float | str) and not isinstance(v, bool):
            extra[key] = v
    q_fixed = getattr(p, "q_fixed", None)
    return BenchProblem(
        name=name or str(p.name),
        target=target,
        joints=joints if isinstance(joints, str) else tuple(joints),
        scene=scene,
        start=np.asarray(p.start, dtype=float),
        goal=np.asarray(p.goal, dtype=float),
        q_fixed=None if q_fixed is None else np.asarray(q_fixed, dtype=float),
        extra=extra,
    )


def load_problem_source(
    source: str,
    *,
    n_standard: int = 50,
    seed: int = 0,
    urdf: str | Path | None = None,
    srdf: str | Path | None = None,
) -> list[BenchProblem]:
    """Problems of one source: ``"standard"``, ``"reference"``, ``"moveit:DIR"`` or a JSON file.

    Args:
        source: See the module docstring.
        n_standard: Size of the standard set.
        seed: Seed of the standard set.
        urdf: Robot of ``moveit:`` sources (required for them).
        srdf: Its SRDF (disabled collision pairs), optional.

    Raises:
        FileNotFoundError: ``source`` is neither keyword nor an existing file.
        HarvestPlanError: a ``moveit:`` folder without ``urdf``, or a file it cannot read.
    """
    from harvest_plan.harvest import problems as hp_problems

    if source.startswith("moveit:"):
        from harvest_plan.bench.moveit_problems import load_moveit_folder

        return load_moveit_folder(source.removeprefix("moveit:"), urdf=urdf, srdf=srdf)

    if source == "standard":
        return [to_bench_problem(p) for p in hp_problems.standard_problems(n_standard, seed=seed)]
    if source == "reference":
        ref = hp_problems.standard_problems(4, seed=REFERENCE_SEED)
        return [to_bench_problem(p, f"target{i + 1}", f"target{i + 1}") for i, p in enumerate(ref)]
    path = Path(source)
    if not path.is_file():
        raise FileNotFoundError(
            f"problem source {source!r} is neither 'standard', 'reference' nor a JSON file"
        )
    return [to_bench_problem(p, path.stem) for p in hp_problems.load_problems(path)]
