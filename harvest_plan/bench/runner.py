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
import json
import logging
import os
import pickle
import sys
from collections.abc import Sequence
from pathlib import Path

from harvest_plan.bench.config import SweepConfig
from harvest_plan.bench.problem import (
    DEFAULT_BACKEND,
    DEFAULT_PLANNERS,
    BenchProblem,
)
from harvest_plan.bench.sweep import run_sweep

__all__ = ["build_parser", "main"]

logger = logging.getLogger(__name__)


def _load_problem_sources(
    sources: Sequence[str], n_standard: int, seed: int, cache_dir: Path | None = None
) -> list[BenchProblem]:
    """Problems of every source; cached in ``cache_dir/problems.pkl`` for resumed sweeps.

    The standard set takes about a minute to generate; a re-run with the same sources, size
    and seed reads the cache instead (any other arguments regenerate it).
    """
    from harvest_plan.bench.harvest_backend import load_problem_source

    key = {"sources": list(sources), "n_standard": n_standard, "seed": seed}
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
        problems.extend(load_problem_source(src, n_standard=n_standard, seed=seed))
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
        help="'reference' (the 4 reference-like targets), 'standard' (the standard set) or a "
        "JSON problem file; repeatable (default: reference and standard)",
    )  # fmt: skip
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
        ns.problems or ["reference", "standard"], ns.n_problems, ns.problem_seed, ns.out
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
