"""Planner benchmark sweep: problems × planners × seeded runs, over processes or a Ray cluster.

Every run is planned with a time limit and recorded as a
:class:`~harvest_plan.bench.records.RunRecord`
(status, planning and simplification time, path length, cost, execution time after
time-parameterisation, their sum, seed). The sweep is

- **parallel**: batches (one problem × planner × its missing seeds) go to a pool of ``spawn``ed
  worker processes, or to Ray tasks (``executor="ray"``) through the very same
  :func:`run_batch`; a progress bar counts runs;
- **resumable**: each finished batch is appended to ``runs.jsonl`` in the output folder; a
  re-run with the same settings skips every ``(problem, planner, seed)`` already there (runs that
  ended in an exception are retried);
- **reported** as JSON/CSV rows, OMPL benchmark logs plus the Planner Arena SQLite database, the
  reference paper's Table 3 (median and p95) and box plots.

The peer column (PyPI ``ompl`` planners with a Python collision callback, labels ``py-<name>``)
runs through :mod:`harvest_plan.bench.peer_python_ompl`, always in a separate interpreter: the
wheel's libompl must never share a process with ``harvest_plan._core``. Peer batches are whole
problems (all peer planners × seeds), because OMPL seeds once per process.

Workers build their backend (robot model, compiled worlds) once and keep it between batches.

Usage (``harvest-plan bench`` takes the same arguments)::

    python -m harvest_plan.bench.runner --problems reference --runs 20 \
        --peer-planners RRT,RRTConnect,PRM,RRTstar --out bench_ref
    python -m harvest_plan.bench.runner --problems standard --n-problems 50 --runs 20 \
        --out bench_std
    python -m harvest_plan.bench.runner --problems my_problems.json --planners TRRT,RRTConnect
    python -m harvest_plan.bench.runner ... --executor ray [--ray-address auto]   # pip install ray

then ``bench_ref/table.md`` (Table 3), ``bench_ref/plots/*.png``, ``bench_ref/runs.csv`` and
``bench_ref/benchmark.db`` (upload to plannerarena.org).
"""

from __future__ import annotations

import argparse
import atexit
import concurrent.futures as cf
import dataclasses
import datetime as _dt
import hashlib
import importlib
import importlib.util
import json
import logging
import math
import multiprocessing
import os
import pickle
import platform
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan.bench.problem import (
    DEFAULT_BACKEND,
    DEFAULT_PLANNERS,
    OPTIMIZING_PLANNERS,
    PEER_PREFIX,
    REFERENCE_PLANNERS,
    Backend,
    BenchProblem,
    PlanOutcome,
)
from harvest_plan.bench.records import RunKey, RunRecord, RunStore, write_csv, write_json

__all__ = [
    "DEFAULT_PLANNERS",
    "OPTIMIZING_PLANNERS",
    "PEER_PREFIX",
    "REFERENCE_PLANNERS",
    "Backend",
    "Batch",
    "BenchProblem",
    "PlanOutcome",
    "SweepConfig",
    "SweepResult",
    "main",
    "run_batch",
    "run_sweep",
]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepConfig:
    """Settings of a sweep (every run of an output folder must share them).

    Attributes:
        planners: harvest_plan planner names.
        peer_planners: PyPI-wheel planner names for the peer column (labels ``py-<name>``).
        seeds: Run seeds; each planner runs once per seed per problem.
        time_limit_s: Time limit of non-optimising planners, s.
        optimizing_time_limit_s: Time limit of :data:`OPTIMIZING_PLANNERS` (the reference used
            10 s), s.
        collision: harvest_plan collision model for planning (``"fast"`` or ``"exact"``).
        timing: How a solved path's execution time ("Harvest") is computed: ``"spline"``
            (the harvest executive's rule, :func:`harvest_plan.planning.timing.time_for_execution`:
            one cubic spline through the waypoints where it is faster and its dense samples
            are collision-free, else the polyline) or ``"linear"`` (always the polyline,
            stopping at every waypoint).
        planner_params: Per planner name, parameters passed to it by name.
        backend: ``"module:factory"`` of the :class:`Backend` workers build.
        peer_motion_step_rad: Euclidean joint-space step of the peer's motion checks, rad
            (``None``: the backend's choice, harvest_plan's ``motion_step_rad``).
        peer_collision: The peer's collision callback: ``"broadphase"`` (Pinocchio's broad
            phase) or ``"pairs"`` (every pair in turn).
    """

    planners: tuple[str, ...] = DEFAULT_PLANNERS
    peer_planners: tuple[str, ...] = ()
    seeds: tuple[int, ...] = tuple(range(20))
    time_limit_s: float = 1.0
    optimizing_time_limit_s: float = 1.0
    collision: str = "fast"
    timing: str = "spline"
    planner_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    backend: str = DEFAULT_BACKEND
    peer_motion_step_rad: float | None = None
    peer_collision: str = "broadphase"

    def __post_init__(self) -> None:
        if not self.planners and not self.peer_planners:
            raise ValueError("no planners given")
        if not self.seeds:
            raise ValueError("no seeds given (need at least one run per planner)")
        if self.timing not in ("spline", "linear"):
            raise ValueError(f"timing must be 'spline' or 'linear', got {self.timing!r}")
        if self.peer_collision not in ("broadphase", "pairs"):
            raise ValueError(
                f"peer_collision must be 'broadphase' or 'pairs', got {self.peer_collision!r}"
            )
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds repeat: {self.seeds}")
        for name, v in (
            ("time_limit_s", self.time_limit_s),
            ("optimizing_time_limit_s", self.optimizing_time_limit_s),
        ):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0 s, got {v}")
        for p in (*self.planners, *self.peer_planners):
            if not p or any(c in p for c in ";\n ,"):
                raise ValueError(f"planner names hold no spaces, commas or ';': {p!r}")

    def time_limit_for(self, planner: str) -> float:
        """Time limit of ``planner`` (a harvest_plan name or a peer's), s."""
        base = planner.removeprefix(PEER_PREFIX)
        return self.optimizing_time_limit_s if base in OPTIMIZING_PLANNERS else self.time_limit_s

    def labels(self) -> tuple[str, ...]:
        """Every planner label of the sweep (peers prefixed)."""
        return (*self.planners, *(PEER_PREFIX + p for p in self.peer_planners))

    def fingerprint(self) -> dict[str, Any]:
        """The settings that change what a run means (checked when a sweep resumes)."""
        return {
            "time_limit_s": self.time_limit_s,
            "optimizing_time_limit_s": self.optimizing_time_limit_s,
            "collision": self.collision,
            "timing": self.timing,
            "planner_params": {k: dict(v) for k, v in sorted(self.planner_params.items())},
            "backend": self.backend,
            "peer_motion_step_rad": self.peer_motion_step_rad,
            "peer_collision": self.peer_collision,
        }


@dataclass(frozen=True)
class Batch:
    """A unit of work for one worker.

    Attributes:
        kind: ``"plan"`` (a harvest_plan planner) or ``"peer"`` (all peer planners).
        problem_index: Index into the sweep's problem tuple.
        planners: Planner names (one for ``"plan"``; the peer names for ``"peer"``).
        seeds: Seeds to run.
    """

    kind: str
    problem_index: int
    planners: tuple[str, ...]
    seeds: tuple[int, ...]

    @property
    def n_runs(self) -> int:
        """Runs in the batch."""
        return len(self.planners) * len(self.seeds)


@dataclass(frozen=True)
class WorkerSpec:
    """Everything a worker needs, sent once per worker (process pool) or by reference (Ray)."""

    problems: tuple[BenchProblem, ...]
    config: SweepConfig
    digest: str


@dataclass(frozen=True)
class SweepResult:
    """What a sweep produced.

    Attributes:
        records: Every run of the sweep's problems × planners × seeds (resumed ones included).
        n_new_runs: Runs planned by this call (the rest were resumed from ``runs.jsonl``).
        wall_time_s: Wall-clock time of this call's planning, s.
        files: Output files by role (``"jsonl"``, ``"json"``, ``"csv"``, ``"table"``, ``"db"``,
            ``"logs"``, ``"plots"``).
        table: The Table 3 text.
    """

    records: tuple[RunRecord, ...]
    n_new_runs: int
    wall_time_s: float
    files: Mapping[str, Any]
    table: str


# ---------------------------------------------------------------------------------------------
# Worker side (the same code for a local process pool and for Ray tasks).

_WORKER_CACHE: dict[str, tuple[WorkerSpec, Backend]] = {}
_POOL_SPEC: WorkerSpec | None = None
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


def _record(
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
) -> RunRecord:
    if out is None:
        return RunRecord(
            problem=problem.name, target=problem.target, planner=label, backend=backend_name,
            seed=int(seed), status="error", planner_status="Crash", time_limit_s=time_limit_s,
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

    A run whose planner call raises is recorded with status ``"error"`` and the exception
    text; the other runs of the batch go on.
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
                    _record(problem, planner, backend.name, seed, tl, out, limits, t_start=t0,
                            backend=backend, timing=cfg.timing)
                )  # fmt: skip
            except Exception as e:  # recorded, retried on resume
                logger.warning("%s %s seed %d raised %r", problem.name, planner, seed, e)
                records.append(
                    _record(problem, planner, backend.name, seed, tl, None, None,
                            error=f"{type(e).__name__}: {e}", t_start=t0)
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
            _record(problem, PEER_PREFIX + p, "ompl_py", s, cfg.time_limit_for(p), None, None,
                    error=f"{type(e).__name__}: {e}")
            for p in batch.planners
            for s in batch.seeds
        ]  # fmt: skip
    for r in runs:
        label = PEER_PREFIX + r.planner
        tl = cfg.time_limit_for(r.planner)
        if r.status == "error":
            records.append(
                _record(problem, label, "ompl_py", r.seed, tl, None, None, r.error,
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
            _record(problem, label, "ompl_py", r.seed, tl, out, limits,
                    t_start=time.perf_counter(), extra_wall_s=r.wall_time_s, backend=backend,
                    timing=cfg.timing)
        )  # fmt: skip
    return records


def _pool_init(spec: WorkerSpec) -> None:
    global _POOL_SPEC
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _POOL_SPEC = spec
    _exit_with_parent()


def _exit_with_parent(poll_s: float = 1.0) -> None:
    """End this worker within ``poll_s`` once the sweep's driver is gone.

    A driver killed by a signal never shuts its pool down, and its workers would go on
    planning (and competing for the CPU with the next sweep) with nobody to read their
    results: a daemon thread watches the parent pid and exits the process when it changes.
    """
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _pool_run_batch(batch: Batch) -> list[RunRecord]:
    if _POOL_SPEC is None:
        raise RuntimeError("worker was not initialised")
    return run_batch(_POOL_SPEC, batch)


# ---------------------------------------------------------------------------------------------
# Driver side.


def _digest(problems: Sequence[BenchProblem], config: SweepConfig) -> str:
    h = hashlib.sha256()
    h.update(pickle.dumps(config, protocol=4))
    h.update(pickle.dumps([p.name for p in problems], protocol=4))
    return h.hexdigest()[:16]


def plan_batches(
    problems: Sequence[BenchProblem], config: SweepConfig, done: Mapping[RunKey, RunRecord]
) -> list[Batch]:
    """The batches still to run, given the finished runs ``done`` (errors count as not done)."""
    finished = {k for k, r in done.items() if r.status != "error"}
    batches: list[Batch] = []
    for i, prob in enumerate(problems):
        for planner in config.planners:
            missing = tuple(s for s in config.seeds if (prob.name, planner, s) not in finished)
            if missing:
                batches.append(Batch("plan", i, (planner,), missing))
        if config.peer_planners:
            need = any(
                (prob.name, PEER_PREFIX + p, s) not in finished
                for p in config.peer_planners
                for s in config.seeds
            )
            if need:  # whole problem: OMPL seeds once per process
                batches.append(Batch("peer", i, tuple(config.peer_planners), config.seeds))
    return batches


def _check_resume(out_dir: Path, problems: Sequence[BenchProblem], config: SweepConfig) -> None:
    meta = out_dir / "sweep.json"
    if meta.exists():
        old_meta = json.loads(meta.read_text())
        old = old_meta.get("fingerprint")
        new = json.loads(json.dumps(config.fingerprint()))
        if old_meta.get("core_sha256") not in (None, _core_fingerprint()):
            logger.warning(
                "%s holds runs of another harvest_plan._core build (%s, now %s); resumed and "
                "new runs will mix builds", out_dir, old_meta.get("core_sha256"),
                _core_fingerprint(),
            )  # fmt: skip
        if old is not None and old != new:
            raise ValueError(
                f"{out_dir} holds runs made with other settings ({old}); these settings are "
                f"{new}. Use another output folder, or delete {out_dir / 'runs.jsonl'} to restart"
            )
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [p.name for p in problems]
    if len(set(names)) != len(names):
        raise ValueError("problem names must be unique within a sweep")
    meta.write_text(
        json.dumps(
            {
                "fingerprint": config.fingerprint(),
                "planners": list(config.labels()),
                "seeds": list(config.seeds),
                "problems": names,
                "host": platform.node(),
                "cpus": os.cpu_count(),
                "python": sys.version.split()[0],
                "platform": platform.platform(),
                "updated": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                "core_sha256": _core_fingerprint(),
            },
            indent=1,
        )
    )


def _core_fingerprint() -> dict[str, str]:
    """sha256 (first 16 hex digits) of each compiled extension of ``harvest_plan._core``.

    Recorded in ``sweep.json`` before and after a sweep: a core rebuilt while a sweep runs
    mixes two builds in one table (the sweep warns).
    """
    spec = importlib.util.find_spec("harvest_plan")
    if spec is None or not spec.submodule_search_locations:
        return {}
    out = {}
    for loc in spec.submodule_search_locations:
        for so in sorted((Path(loc) / "_core").glob("*.so")):
            out[so.name] = hashlib.sha256(so.read_bytes()).hexdigest()[:16]
    return out


def _progress(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="run", disable=not enabled, dynamic_ncols=True, smoothing=0.05)


def _execute_local(
    spec: WorkerSpec,
    batches: Sequence[Batch],
    workers: int,
    sink: Callable[[list[RunRecord]], None],
) -> None:
    if workers <= 0:  # in this process (debugging; loads the backend here)
        for b in batches:
            sink(run_batch(spec, b))
        return
    crashed = _run_pool(spec, batches, workers, sink)
    if crashed:
        # A worker died (a crash in native code, or the OOM killer) and took the pool with
        # it; the batches in flight are retried one by one, each in a fresh process, so a
        # batch that crashes again is identified and recorded as crashed (retried on resume).
        logger.warning("a worker died; retrying %d batches one by one", len(crashed))
        for b in crashed:
            if _run_pool(spec, [b], 1, sink):
                sink(_crash_records(spec, b))


def _run_pool(
    spec: WorkerSpec,
    batches: Sequence[Batch],
    workers: int,
    sink: Callable[[list[RunRecord]], None],
) -> list[Batch]:
    """Run batches on a fresh spawned pool; return the batches lost to a dead worker."""
    ctx = multiprocessing.get_context("spawn")
    lost: list[Batch] = []
    with cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_pool_init, initargs=(spec,)
    ) as pool:
        futures = {pool.submit(_pool_run_batch, b): b for b in batches}
        try:
            for fut in cf.as_completed(futures):
                try:
                    recs = fut.result()
                except cf.process.BrokenProcessPool:
                    lost.append(futures[fut])
                    continue
                sink(recs)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return lost


def _crash_records(spec: WorkerSpec, batch: Batch) -> list[RunRecord]:
    problem = spec.problems[batch.problem_index]
    peer = batch.kind == "peer"
    return [
        _record(problem, (PEER_PREFIX if peer else "") + p,
                "ompl_py" if peer else spec.config.backend, s,
                spec.config.time_limit_for(p), None, None,
                error="the worker process died while planning this batch (native crash or "
                "out of memory)")
        for p in batch.planners
        for s in batch.seeds
    ]  # fmt: skip


def _execute_ray(
    spec: WorkerSpec,
    batches: Sequence[Batch],
    workers: int,
    sink: Callable[[list[RunRecord]], None],
    address: str | None,
) -> None:
    try:
        import ray
    except ImportError as e:
        raise RuntimeError(
            "executor='ray' needs Ray: pip install 'ray>=2.9' (the optional 'ray' extra)"
        ) from e
    started_here = False
    if not ray.is_initialized():
        env_vars = {"OMP_NUM_THREADS": "1"}
        runtime_env: dict[str, Any] = {"env_vars": env_vars}
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address:  # a cluster: harvest_plan must be installed on the nodes
            kwargs["address"] = address
        else:  # a local instance: workers see what this process sees, like a spawned pool
            kwargs["num_cpus"] = max(1, workers)
            env_vars["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p and Path(p).is_dir())
        kwargs["runtime_env"] = runtime_env
        ray.init(**kwargs)
        started_here = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_batch)
        spec_ref = ray.put(spec)
        pending = {remote.remote(spec_ref, b) for b in batches}
        while pending:
            ready, rest = ray.wait(list(pending), num_returns=1)
            pending = set(rest)
            for ref in ready:
                sink(ray.get(ref))
    finally:
        if started_here:
            ray.shutdown()


def run_sweep(
    problems: Sequence[BenchProblem],
    config: SweepConfig,
    out_dir: Path | str,
    *,
    executor: str = "process",
    workers: int = 1,
    ray_address: str | None = None,
    progress: bool = True,
    write_db: bool = True,
    plots: bool = True,
) -> SweepResult:
    """Run (or resume) a sweep and write every report.

    Args:
        problems: The problems, names unique.
        config: Planners, seeds, limits.
        out_dir: Output folder: ``runs.jsonl`` (resume point), ``runs.json``, ``runs.csv``,
            ``sweep.json``, ``table.md``, ``ompl_logs/*.log``, ``benchmark.db``, ``plots/*.png``.
        executor: ``"process"`` (a local pool of ``workers`` spawned processes; ``workers=0``
            plans in this process) or ``"ray"`` (Ray tasks, one CPU each).
        workers: Local worker processes (for Ray without an address: CPUs of the local
            instance).
        ray_address: Address of a running Ray cluster (``"auto"``, ``"ray://host:10001"``);
            ``None`` starts a local instance. Every node needs harvest_plan installed.
        progress: Show a progress bar (tqdm, on stderr).
        write_db: Run ``ompl_benchmark_statistics`` on the logs (needs the PyPI ``ompl`` wheel).
        plots: Write the box plots.

    Returns:
        The runs and the files written.

    Raises:
        ValueError: ``out_dir`` holds runs made with other settings, names repeat, or an
            unknown executor.
    """
    from harvest_plan.bench.ompl_log import run_benchmark_statistics, write_ompl_logs
    from harvest_plan.bench.plots import box_plots
    from harvest_plan.bench.report_table import format_table

    if executor not in ("process", "ray"):
        raise ValueError(f"executor must be 'process' or 'ray', got {executor!r}")
    out = Path(out_dir)
    _check_resume(out, problems, config)
    store = RunStore(out / "runs.jsonl")
    done = store.load()
    batches = plan_batches(problems, config, done)
    spec = WorkerSpec(tuple(problems), config, _digest(problems, config))
    n_new = sum(b.n_runs for b in batches)
    logger.info("%d runs to plan in %d batches (%d resumed)", n_new, len(batches), len(done))
    t0 = time.perf_counter()
    bar = _progress(n_new, progress)

    def sink(recs: list[RunRecord]) -> None:
        store.append(recs)
        bar.update(len(recs))

    try:
        if executor == "ray":
            _execute_ray(spec, batches, workers, sink, ray_address)
        else:
            _execute_local(spec, batches, workers, sink)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    meta = json.loads((out / "sweep.json").read_text())
    if n_new and meta.get("core_sha256") != _core_fingerprint():
        logger.warning(
            "harvest_plan._core changed while this sweep ran (%s -> %s): its runs mix two builds; "
            "rerun into a fresh folder for one-build numbers",
            meta.get("core_sha256"), _core_fingerprint(),
        )  # fmt: skip

    wanted = {(p.name, lbl, s) for p in problems for lbl in config.labels() for s in config.seeds}
    all_runs = store.load()
    records = tuple(
        sorted(
            (r for k, r in all_runs.items() if k in wanted),
            key=lambda r: (r.problem, config.labels().index(r.planner), r.seed),
        )
    )
    order = {p.name: i for i, p in enumerate(problems)}
    records = tuple(sorted(records, key=lambda r: order[r.problem]))
    files: dict[str, Any] = {
        "jsonl": store.path,
        "json": write_json(out / "runs.json", records),
        "csv": write_csv(out / "runs.csv", records),
    }
    table = format_table(records, planners=config.labels())
    (out / "table.md").write_text(table + "\n")
    files["table"] = out / "table.md"
    settings = {
        lbl: {
            "time_limit_s": config.time_limit_for(lbl),
            "collision": "exact meshes (python callback)" if lbl.startswith(PEER_PREFIX)
            else config.collision,
            **{f"param.{k}": v for k, v in config.planner_params.get(lbl, {}).items()},
        }
        for lbl in config.labels()
    }  # fmt: skip
    info = {p.name: {k: v for k, v in p.extra.items() if isinstance(v, int | float | str)}
            for p in problems}  # fmt: skip
    if records:
        logs = write_ompl_logs(out / "ompl_logs", records, planner_settings=settings,
                               problem_info=info)  # fmt: skip
        files["logs"] = logs
        if write_db:
            files["db"] = run_benchmark_statistics(logs, out / "benchmark.db")
        if plots:
            files["plots"] = box_plots(records, out / "plots", planners=config.labels())
    return SweepResult(records, n_new, wall, files, table)


# ---------------------------------------------------------------------------------------------
# Command line.


def _load_problem_sources(
    sources: Sequence[str],
    n_standard: int,
    seed: int,
    cache_dir: Path | None = None,
    urdf: str | None = None,
    srdf: str | None = None,
) -> list[BenchProblem]:
    """Problems of every source; cached in ``cache_dir/problems.pkl`` for resumed sweeps.

    The standard set takes about a minute to generate; a re-run with the same sources, size
    and seed reads the cache instead (any other arguments regenerate it).
    """
    from harvest_plan.bench.harvest_backend import load_problem_source

    key: dict[str, Any] = {"sources": list(sources), "n_standard": n_standard, "seed": seed}
    if urdf is not None:  # only then, so caches of harvest sweeps keep their key
        key["robot"] = [str(urdf), str(srdf or "")]
    cache = None if cache_dir is None else cache_dir / "problems.pkl"
    if cache is not None and cache.exists():
        try:
            stored_key, stored = pickle.loads(cache.read_bytes())
            if stored_key == key:
                logger.info("problems read from %s", cache)
                return list(stored)
        except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as e:
            logger.warning("ignoring unreadable problem cache %s: %s", cache, e)
    problems: list[BenchProblem] = []
    for src in sources:
        problems.extend(
            load_problem_source(src, n_standard=n_standard, seed=seed, urdf=urdf, srdf=srdf)
        )
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_bytes(pickle.dumps((key, problems), protocol=4))
    return problems


def _split(text: str) -> tuple[str, ...]:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def build_parser() -> argparse.ArgumentParser:
    """The ``harvest-plan bench`` / ``python -m harvest_plan.bench.runner`` argument parser."""
    ap = argparse.ArgumentParser(
        prog="harvest-plan bench",
        description="Benchmark planners on harvest problems: seeded runs with time limits, "
        "OMPL logs + Planner Arena database, the reference's Table 3, box plots.",
    )
    ap.add_argument(
        "--problems", action="append", default=None, metavar="SOURCE",
        help="'reference' (the 4 reference-like targets), 'standard' (the standard set), "
        "'moveit:DIR' (sceneNNNN.yaml/requestNNNN.yaml pairs for --urdf) or a JSON problem "
        "file; repeatable (default: reference and standard)",
    )  # fmt: skip
    ap.add_argument("--urdf", default=None, help="robot of moveit: sources")
    ap.add_argument("--srdf", default=None, help="its SRDF (disabled collision pairs)")
    ap.add_argument("--n-problems", type=int, default=50, help="size of the standard set")
    ap.add_argument("--problem-seed", type=int, default=0, help="seed of the standard set")
    ap.add_argument("--planners", default=",".join(DEFAULT_PLANNERS), help="comma-separated")
    ap.add_argument(
        "--peer-planners", default="",
        help="PyPI-ompl planners for the peer column, comma-separated "
        "(e.g. RRT,RRTConnect,PRM,RRTstar); empty: no peer",
    )  # fmt: skip
    ap.add_argument("--runs", type=int, default=20, help="seeded runs per planner per problem")
    ap.add_argument("--seed", type=int, default=0, help="first run seed")
    ap.add_argument("--time-limit", type=float, default=1.0, help="time limit, s")
    ap.add_argument(
        "--optimizing-time-limit", type=float, default=1.0,
        help="time limit of RRTstar/PRM/PRMstar/... (the reference used 10), s",
    )  # fmt: skip
    ap.add_argument("--collision", default="fast", choices=("fast", "exact"))
    ap.add_argument(
        "--timing", default="spline", choices=("spline", "linear"),
        help="execution timing of solved paths: the executive's (a spline where it is faster "
        "and its samples are collision-free, else the polyline) or always the polyline (stop "
        "at every waypoint)",
    )  # fmt: skip
    ap.add_argument("--peer-collision", default="broadphase", choices=("broadphase", "pairs"))
    ap.add_argument(
        "--peer-motion-step", type=float, default=None,
        help="Euclidean joint step of the peer's motion checks, rad (default: the core's step)",
    )  # fmt: skip
    ap.add_argument(
        "--params", default="{}", help='JSON: {"TRRT": {"range": 0.5}, "py-RRT": {...}}'
    )
    ap.add_argument("--executor", default="process", choices=("process", "ray"))
    ap.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2) - 1))
    ap.add_argument("--ray-address", default=None, help="running Ray cluster (default: local)")
    ap.add_argument("--out", type=Path, default=Path("bench_out"), help="output folder")
    ap.add_argument("--no-db", action="store_true", help="skip ompl_benchmark_statistics")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark command line; prints the table and where the files are."""
    ns = build_parser().parse_args(argv)
    try:
        params = json.loads(ns.params)
    except json.JSONDecodeError as e:
        raise SystemExit(f"--params is not JSON: {e}") from e
    if ns.runs < 1:
        raise SystemExit("--runs must be >= 1")
    config = SweepConfig(
        planners=_split(ns.planners),
        peer_planners=_split(ns.peer_planners),
        seeds=tuple(range(ns.seed, ns.seed + ns.runs)),
        time_limit_s=ns.time_limit,
        optimizing_time_limit_s=ns.optimizing_time_limit,
        collision=ns.collision,
        timing=ns.timing,
        planner_params=params,
        peer_motion_step_rad=ns.peer_motion_step,
        peer_collision=ns.peer_collision,
    )
    if config.backend == DEFAULT_BACKEND:  # fail before planning, not with 1000 error rows
        from harvest_plan.planning.options import check_planner

        for p in config.planners:
            check_planner(p)
    problems = _load_problem_sources(
        ns.problems or ["reference", "standard"],
        ns.n_problems,
        ns.problem_seed,
        ns.out,
        urdf=ns.urdf,
        srdf=ns.srdf,
    )
    result = run_sweep(
        problems,
        config,
        ns.out,
        executor=ns.executor,
        workers=ns.workers,
        ray_address=ns.ray_address,
        progress=not ns.quiet,
        write_db=not ns.no_db,
        plots=not ns.no_plots,
    )
    print(result.table)
    print(
        f"\n{len(result.records)} runs ({result.n_new_runs} new in {result.wall_time_s:.1f} s, "
        f"{ns.workers} {ns.executor} workers); files in {ns.out}/"
    )
    return 0


if __name__ == "__main__":
    # Run the imported module's main, so every object pickled to workers comes from
    # ``harvest_plan.bench.runner`` and not from ``__main__``.
    from harvest_plan.bench.runner import main as _main

    sys.exit(_main())
