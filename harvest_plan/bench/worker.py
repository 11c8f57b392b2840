"""The worker side of a sweep: build the backend once, plan a batch, record each run.

The same code runs in a local process pool and in Ray tasks.
"""

from __future__ import annotations

import atexit
import dataclasses
import importlib
import importlib.util
import logging
import math
import time
from collections.abc import Callable

import numpy as np

from harvest_plan.bench.config import Batch, WorkerSpec
from harvest_plan.bench.problem import (
    PEER_PREFIX,
    Backend,
    BenchProblem,
    PlanOutcome,
)
from harvest_plan.bench.records import RunRecord
from harvest_plan.exceptions import (
    InvalidGoalError,
    InvalidInputError,
    InvalidStartError,
    PlannerError,
    RobotModelError,
    SceneError,
    UnreachablePoseError,
)

__all__ = ["error_planner_status", "record_run", "run_batch"]

logger = logging.getLogger(__name__)


# Worker side (the same code for a local process pool and for Ray tasks).

_WORKER_CACHE: dict[str, tuple[WorkerSpec, Backend]] = {}
# The cached backend holds compiled objects (the collision world); dropping it before the
# interpreter tears modules down frees them while their extension is still loaded (nanobind
# otherwise reports every one of them as leaked at exit).
atexit.register(_WORKER_CACHE.clear)


def _import_factory(path: str) -> Callable[[], Backend]:
    mod, sep, attr = path.partition(":")
    if not sep:
        raise ValueError(f"backend must be 'module:factory', got {path!r}")
    obj = importlib.import_module(mod)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj  # type: ignore[return-value]


def _backend_for(spec: WorkerSpec) -> Backend:
    cached = _WORKER_CACHE.get(spec.digest)
    if cached is None:
        _WORKER_CACHE.clear()
        backend = _import_factory(spec.config.backend)()
        _WORKER_CACHE[spec.digest] = (spec, backend)
        return backend
    return cached[1]


def _path_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def _execution_time_s(
    path: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    timing: str,
    backend: Backend | None,
    problem: BenchProblem,
) -> tuple[float, str]:
    """Execution time of a solved path, s, and the timing used (``"spline"``/``"linear"``)."""
    from harvest_plan.planning.timing import JointLimits, time_for_execution, time_parameterize

    lim = JointLimits(velocity_rad_s=limits[0], acceleration_rad_s2=limits[1])
    if timing == "spline" and backend is not None:
        lo, hi = backend.position_limits(problem)

        def free(qs: np.ndarray) -> bool:
            return bool(backend.samples_free(problem, qs))

        traj = time_for_execution(path, lim, free, lo, hi)
    else:
        traj = time_parameterize(path, lim, "linear")
    used = "spline" if traj.interpolation == "spline" else "linear"
    return float(traj.duration_s), used


_INPUT_ERRORS = (InvalidInputError, PlannerError, RobotModelError, SceneError, UnreachablePoseError)


def error_planner_status(error: BaseException) -> str:
    """The ``planner_status`` of a run whose planner call raised ``error``.

    An endpoint the planner refused is OMPL's ``"Invalid start"``/``"Invalid goal"``, any other
    input error (a joint value out of limits, a wrong joint count, a bad parameter) is
    ``"Invalid input"``; anything else is a ``"Crash"``.
    """
    if isinstance(error, InvalidStartError):
        return "Invalid start"
    if isinstance(error, InvalidGoalError):
        return "Invalid goal"
    if isinstance(error, _INPUT_ERRORS):
        return "Invalid input"
    return "Crash"


def record_run(
    problem: BenchProblem,
    label: str,
    backend_name: str,
    seed: int,
    time_limit_s: float,
    out: PlanOutcome | None,
    limits: tuple[np.ndarray, np.ndarray] | None,
    error: str = "",
    t_start: float | None = None,
    extra_wall_s: float = 0.0,
    backend: Backend | None = None,
    timing: str = "spline",
    error_status: str = "Crash",
) -> RunRecord:
    """One run's record from a backend's outcome (``out=None``: the run raised ``error``).

    ``error_status`` is the ``planner_status`` of a run that raised (see
    :func:`error_planner_status`).
    """
    if out is None:
        return RunRecord(
            problem=problem.name, target=problem.target, planner=label, backend=backend_name,
            seed=int(seed), status="error", planner_status=error_status,
            time_limit_s=time_limit_s,
            planning_time_s=math.nan, first_solution_time_s=math.nan, simplify_time_s=math.nan,
            path_plan_s=math.nan, execution_time_s=math.nan, sum_s=math.nan,
            path_length_rad=math.nan, cost=math.nan, n_waypoints=0, n_checks=-1,
            validated=None, error=error,
            wall_time_s=_elapsed(t_start) + extra_wall_s,
        )  # fmt: skip
    path = None if out.path is None else np.asarray(out.path, dtype=float)
    path_plan = float(out.planning_time_s) + float(out.simplify_time_s or 0.0)
    exec_s = length = clearance = math.nan
    timed = ""
    if path is not None and len(path):
        length = _path_length(path)
        if out.status == "solved" and backend is not None:
            clearance = float(backend.path_clearance_m(problem, path))
        if out.status == "solved" and limits is not None:
            try:
                exec_s, timed = _execution_time_s(path, limits, timing, backend, problem)
            except Exception as e:  # the run stays solved; its Harvest time is unknown
                logger.warning("%s %s seed %d: time parameterisation failed: %s",
                               problem.name, label, seed, e)  # fmt: skip
                error = f"time parameterisation failed: {type(e).__name__}: {e}"
    return RunRecord(
        problem=problem.name,
        target=problem.target,
        planner=label,
        backend=backend_name,
        seed=int(seed),
        status=out.status,
        planner_status=out.planner_status,
        time_limit_s=float(time_limit_s),
        planning_time_s=float(out.planning_time_s),
        first_solution_time_s=float(out.first_solution_time_s),
        simplify_time_s=float(out.simplify_time_s or 0.0),
        path_plan_s=path_plan,
        execution_time_s=exec_s,
        sum_s=path_plan + exec_s,
        path_length_rad=length,
        cost=float(out.cost),
        n_waypoints=0 if path is None else len(path),
        n_checks=int(out.n_checks),
        validated=out.validated,
        error=error,
        wall_time_s=_elapsed(t_start) + extra_wall_s,
        min_clearance_m=clearance,
        timing=timed,
    )


def _elapsed(t_start: float | None) -> float:
    return math.nan if t_start is None else time.perf_counter() - t_start


def run_batch(spec: WorkerSpec, batch: Batch) -> list[RunRecord]:
    """Plan one batch in this process and return its records (worker entry point).

    A run whose planner call raises is recorded with status ``"error"``, the exception text
    and, as ``planner_status``, what kind of failure it was (:func:`error_planner_status`: an
    input error is ``"Invalid input"``, not a ``"Crash"``); the other runs of the batch go on.
    """
    backend = _backend_for(spec)
    cfg = spec.config
    problem = spec.problems[batch.problem_index]
    limits = backend.joint_limits(problem)
    records: list[RunRecord] = []
    if batch.kind == "plan":
        (planner,) = batch.planners
        tl = cfg.time_limit_for(planner)
        params = cfg.planner_params.get(planner, {})
        for seed in batch.seeds:
            t0 = time.perf_counter()
            try:
                out = backend.plan(problem, planner, seed, tl, params, cfg.collision)
                records.append(
                    record_run(problem, planner, backend.name, seed, tl, out, limits, t_start=t0,
                            backend=backend, timing=cfg.timing)
                )  # fmt: skip
            except Exception as e:  # recorded, retried on resume
                logger.warning("%s %s seed %d raised %r", problem.name, planner, seed, e)
                records.append(
                    record_run(problem, planner, backend.name, seed, tl, None, None,
                            error=f"{type(e).__name__}: {e}", t_start=t0,
                            error_status=error_planner_status(e))
                )  # fmt: skip
        return records
    if batch.kind != "peer":
        raise ValueError(f"unknown batch kind {batch.kind!r}")
    from harvest_plan.bench.peer_python_ompl import run_peer

    try:
        peer_problem = backend.peer_problem(problem)
        if cfg.peer_motion_step_rad is not None:
            peer_problem = dataclasses.replace(
                peer_problem, motion_step_rad=cfg.peer_motion_step_rad
            )
        runs = run_peer(
            [peer_problem],
            planners=batch.planners,
            seeds=batch.seeds,
            time_limit_s={p: cfg.time_limit_for(p) for p in batch.planners},
            planner_params={p: cfg.planner_params.get(PEER_PREFIX + p, {}) for p in batch.planners},
            simplify_time_limit_s=backend.simplify_time_limit_s(),
            collision_method=cfg.peer_collision,
        )
    except Exception as e:  # the child crashed: every run of the batch is an error row
        logger.warning("peer batch of %s failed: %s", problem.name, e)
        return [
            record_run(problem, PEER_PREFIX + p, "ompl_py", s, cfg.time_limit_for(p), None, None,
                    error=f"{type(e).__name__}: {e}")
            for p in batch.planners
            for s in batch.seeds
        ]  # fmt: skip
    for r in runs:
        label = PEER_PREFIX + r.planner
        tl = cfg.time_limit_for(r.planner)
        if r.status == "error":
            records.append(
                record_run(problem, label, "ompl_py", r.seed, tl, None, None, r.error,
                        t_start=time.perf_counter(), extra_wall_s=r.wall_time_s)
            )  # fmt: skip
            continue
        # as for harvest_plan, a path that fails the exact re-check is not a solution
        rejected = r.status == "solved" and r.validated is False
        out = PlanOutcome(
            status="failed" if rejected else r.status,
            planner_status="Validation failed" if rejected else r.planner_status,
            path=r.path if len(r.path) else None,
            planning_time_s=r.planning_time_s,
            simplify_time_s=r.simplify_time_s,
            n_checks=r.n_checks,
            validated=r.validated,
        )
        records.append(
            record_run(problem, label, "ompl_py", r.seed, tl, out, limits,
                    t_start=time.perf_counter(), extra_wall_s=r.wall_time_s, backend=backend,
                    timing=cfg.timing)
        )  # fmt: skip
    return records
