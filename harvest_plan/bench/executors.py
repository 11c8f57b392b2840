"""Where a sweep's batches run: this process, a pool of spawned processes, or Ray tasks."""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from harvest_plan.bench.config import Batch, WorkerSpec
from harvest_plan.bench.problem import (
    PEER_PREFIX,
)
from harvest_plan.bench.records import RunRecord
from harvest_plan.bench.worker import record_run, run_batch

__all__ = ["execute_local", "run_pool", "execute_ray"]

logger = logging.getLogger(__name__)


_POOL_SPEC: WorkerSpec | None = None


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


def execute_local(
    spec: WorkerSpec,
    batches: Sequence[Batch],
    workers: int,
    sink: Callable[[list[RunRecord]], None],
) -> None:
    """Run ``batches`` on ``workers`` spawned processes (0: here); each result goes to ``sink``."""
    if workers <= 0:  # in this process (debugging; loads the backend here)
        for b in batches:
            sink(run_batch(spec, b))
        return
    crashed = run_pool(spec, batches, workers, sink)
    if crashed:
        # A worker died (a crash in native code, or the OOM killer) and took the pool with
        # it; the batches in flight are retried one by one, each in a fresh process, so a
        # batch that crashes again is identified and recorded as crashed (retried on resume).
        logger.warning("a worker died; retrying %d batches one by one", len(crashed))
        for b in crashed:
            if run_pool(spec, [b], 1, sink):
                sink(_crash_records(spec, b))


def run_pool(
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
        record_run(problem, (PEER_PREFIX if peer else "") + p,
                "ompl_py" if peer else spec.config.backend, s,
                spec.config.time_limit_for(p), None, None,
                error="the worker process died while planning this batch (native crash or "
                "out of memory)")
        for p in batch.planners
        for s in batch.seeds
    ]  # fmt: skip


def execute_ray(
    spec: WorkerSpec,
    batches: Sequence[Batch],
    workers: int,
    sink: Callable[[list[RunRecord]], None],
    address: str | None,
) -> None:
    """Run ``batches`` as Ray tasks (one CPU each) on ``address`` or a local instance."""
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
