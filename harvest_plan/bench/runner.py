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
import importlib.util
import json
import logging
import os
import pickle
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from harvest_plan._argparse import HelpFormatter, OneLineErrorParser
from harvest_plan._io import write_bytes_atomic
from harvest_plan._validation import (
    as_float,
    as_int,
    as_time_limit,
    ensure_output_dir,
    path_argument,
    plural,
    short,
)
from harvest_plan.bench.config import SweepConfig
from harvest_plan.bench.problem import (
    DEFAULT_BACKEND,
    DEFAULT_PLANNERS,
    BenchProblem,
)
from harvest_plan.bench.records import RunRecord
from harvest_plan.bench.sweep import check_settings, run_sweep
from harvest_plan.exceptions import HarvestPlanError, InvalidInputError

__all__ = [
    "MAX_RUNS",
    "MAX_STANDARD_PROBLEMS",
    "MAX_WORKERS",
    "build_parser",
    "error_summary",
    "main",
]

logger = logging.getLogger(__name__)

MAX_STANDARD_PROBLEMS = 300
"""Largest ``--n-problems``: the standard set draws at most 40 orchard stops, which hold 325 to
386 valid problems for ``--problem-seed`` 0 to 3 (generating all 40 takes about 100 s); a larger
set would fail after that long (or hang, generating, for a huge count)."""

MAX_RUNS = 10_000
"""Largest ``--runs`` (seeded runs per planner per problem)."""

MAX_WORKERS = 1024
"""Largest ``--workers`` (each a process, or a Ray task slot)."""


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
        write_bytes_atomic(cache, pickle.dumps((key, problems), protocol=4))
    return problems


def _split(text: str) -> tuple[str, ...]:
    """The names of a comma-separated list ("" is none); an empty name between commas raises."""
    if not text.strip():
        return ()
    names = tuple(x.strip() for x in text.split(","))
    if not all(names):
        raise InvalidInputError(f"empty name in the list {text!r} (a stray comma?)")
    return names


def build_parser() -> argparse.ArgumentParser:
    """The ``harvest-plan bench`` / ``python -m harvest_plan.bench.runner`` argument parser."""
    ap = OneLineErrorParser(
        prog="harvest-plan bench",
        description="Benchmark planners on harvest problems: seeded runs with time limits, "
        "OMPL logs + Planner Arena database, the reference's Table 3, box plots.",
        epilog="Exit status: 0 when the sweep ran (runs whose planner call raised are recorded "
        "with status error and counted in a warning line on stderr); 1 when every run raised "
        "(the line 'N of M runs failed with errors: ...' quotes the first); 2 for a bad option "
        "or input, checked before any run.",
        formatter_class=HelpFormatter,
    )
    ap.add_argument(
        "-v", "--verbose", action="store_true",
        help="log at INFO level (also 'harvest-plan -v bench ...')",
    )  # fmt: skip
    ap.add_argument(
        "--problems", action="append", default=None, metavar="SOURCE",
        help="'reference' (the 4 reference-like targets), 'standard' (the standard set), "
        "'moveit:DIR' (sceneNNNN.yaml/requestNNNN.yaml pairs for --urdf) or a JSON problem "
        "file; repeatable (default: reference and standard)",
    )  # fmt: skip
    ap.add_argument("--urdf", default=None, help="robot of moveit: sources")
    ap.add_argument("--srdf", default=None, help="its SRDF (disabled collision pairs)")
    ap.add_argument(
        "--n-problems", type=int, default=50,
        help=f"size of the standard set, 1 to {MAX_STANDARD_PROBLEMS}",
    )  # fmt: skip
    ap.add_argument("--problem-seed", type=int, default=0, help="seed of the standard set")
    ap.add_argument(
        "--planners", default=",".join(DEFAULT_PLANNERS), help="comma-separated planner names"
    )
    ap.add_argument(
        "--peer-planners", default="",
        help="PyPI-ompl planners for the peer column, comma-separated "
        "(e.g. RRT,RRTConnect,PRM,RRTstar); empty: no peer",
    )  # fmt: skip
    ap.add_argument(
        "--runs", type=int, default=20,
        help=f"seeded runs per planner per problem, 1 to {MAX_RUNS}",
    )  # fmt: skip
    ap.add_argument("--seed", type=int, default=0, help="first run seed")
    ap.add_argument("--time-limit", type=float, default=1.0, help="time limit, s")
    ap.add_argument(
        "--optimizing-time-limit", type=float, default=1.0,
        help="time limit of RRTstar/PRM/PRMstar/... (the reference used 10), s",
    )  # fmt: skip
    ap.add_argument(
        "--collision", default="fast", choices=("fast", "exact"), help="collision model"
    )
    ap.add_argument(
        "--timing", default="spline", choices=("spline", "linear"),
        help="execution timing of solved paths: the executive's (a spline where it is faster "
        "and its samples are collision-free, else the polyline) or always the polyline (stop "
        "at every waypoint)",
    )  # fmt: skip
    ap.add_argument(
        "--peer-collision", default="broadphase", choices=("broadphase", "pairs"),
        help="the peer's collision callback: Pinocchio's broad phase or every pair in turn",
    )  # fmt: skip
    ap.add_argument(
        "--peer-motion-step", type=float, default=None,
        help="Euclidean joint step of the peer's motion checks, rad (default: None, the core's "
        "step)",
    )  # fmt: skip
    ap.add_argument(
        "--params", default="{}", help='JSON: {"TRRT": {"range": 0.5}, "py-RRT": {...}}'
    )
    ap.add_argument(
        "--executor", default="process", choices=("process", "ray"),
        help="where runs execute (ray needs the 'ray' extra: pip install 'harvest_plan[ray]')",
    )  # fmt: skip
    ap.add_argument(
        "--workers", type=int, default=max(1, (os.cpu_count() or 2) - 1),
        help=f"parallel workers, 1 to {MAX_WORKERS} (default: CPUs - 1)",
    )  # fmt: skip
    ap.add_argument(
        "--ray-address", default=None,
        help="running Ray cluster, with --executor ray (default: None, local)",
    )  # fmt: skip
    ap.add_argument("--out", type=path_argument, default=Path("bench_out"), help="output folder")
    ap.add_argument(
        "--no-db", action="store_true",
        help="skip ompl_benchmark_statistics (the Planner Arena database benchmark.db needs "
        "the 'bench' extra)",
    )  # fmt: skip
    ap.add_argument(
        "--no-plots", action="store_true",
        help="skip the box plots (they need matplotlib, in the 'bench' extra)",
    )  # fmt: skip
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def _check_bench_args(ns: argparse.Namespace) -> SweepConfig:
    """Check every ``bench`` option before any work starts and build the sweep's settings.

    Creates (or refuses) ``--out`` and refuses a resume into a folder made with other settings.

    Raises:
        InvalidInputError: the first bad option, named as on the command line.
        PlannerError: an unknown planner name (the message lists the valid ones).
    """
    as_int("--n-problems", ns.n_problems, low=1, high=MAX_STANDARD_PROBLEMS)
    as_int("--problem-seed", ns.problem_seed, low=0, high=2**32 - 1)
    as_int("--runs", ns.runs, low=1, high=MAX_RUNS)
    as_int("--seed", ns.seed, low=0, high=2**32 - 1 - ns.runs)
    as_int("--workers", ns.workers, low=1, high=MAX_WORKERS)
    _check_dependencies(ns)
    for flag, value in (("--urdf", ns.urdf), ("--srdf", ns.srdf)):
        if value is not None and not value.strip():
            raise InvalidInputError(f"{flag}: empty path {value!r}; give a file name")
    as_time_limit("--time-limit", ns.time_limit)
    as_time_limit("--optimizing-time-limit", ns.optimizing_time_limit)
    if ns.peer_motion_step is not None:
        as_float("--peer-motion-step", ns.peer_motion_step, low=0.0, low_open=True, high=1.0)
    for src in ns.problems or ():
        if src.startswith("moveit:"):
            if not Path(src[len("moveit:") :]).is_dir():
                raise InvalidInputError(
                    f"--problems {src!r}: {src[len('moveit:') :]!r} is no folder"
                )
            if getattr(ns, "urdf", None) is None:
                raise InvalidInputError(f"--problems {src!r} needs the robot: --urdf (and --srdf)")
            continue
        if src not in ("reference", "standard") and Path(src).is_dir():
            raise InvalidInputError(
                f"--problems {src!r} is a folder, not a JSON file (a folder of MoveIt files is "
                f"'moveit:{src}')"
            )
        if src not in ("reference", "standard") and not Path(src).is_file():
            raise InvalidInputError(
                f"--problems {src!r} is neither 'reference', 'standard', 'moveit:DIR' nor an "
                "existing JSON file"
            )
    try:
        params = json.loads(ns.params)
    except json.JSONDecodeError as e:
        raise InvalidInputError(f"--params is not JSON: {e}") from e
    if not isinstance(params, dict) or not all(isinstance(v, dict) for v in params.values()):
        raise InvalidInputError(
            f'--params must be a JSON object of objects, e.g. {{"TRRT": {{"range": 0.5}}}}, '
            f"got {short(params)}"
        )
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
        from harvest_plan.planning.options import check_planner, check_planner_params

        for p in config.planners:
            check_planner(p)
            # the check plan() makes (names and ranges do not depend on the joint count)
            check_planner_params(p, params.get(p, {}))
    if config.peer_planners:
        _check_peer_planners(config.peer_planners)
    unknown = sorted(set(params) - set(config.labels()))
    if unknown:
        raise InvalidInputError(
            f"--params names planners not in the sweep: {unknown}; planners: {config.labels()}"
        )
    ensure_output_dir("--out", ns.out)
    check_settings(ns.out, config)
    return config


def _module_found(name: str) -> bool:
    """True when the top-level module ``name`` is importable (found, not imported)."""
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _check_dependencies(ns: argparse.Namespace) -> None:
    """Refuse, before any run, a sweep whose executor or output needs a package not installed.

    Raises:
        InvalidInputError: ``--executor ray`` without Ray, ``--ray-address`` without it, the
            database (no ``--no-db``) without ``ompl_benchmark_statistics``, or the plots (no
            ``--no-plots``) without matplotlib.
    """
    from harvest_plan.bench.ompl_log import STATISTICS_INSTALL_HINT, statistics_command

    if ns.executor == "ray" and not _module_found("ray"):
        raise InvalidInputError(
            "--executor ray needs Ray, which is not installed: pip install 'harvest_plan[ray]' "
            "(or use --executor process)"
        )
    if ns.ray_address is not None and ns.executor != "ray":
        raise InvalidInputError(
            f"--ray-address {ns.ray_address!r} needs --executor ray (the executor is {ns.executor})"
        )
    if not ns.no_db and statistics_command() is None:
        raise InvalidInputError(
            f"the Planner Arena database needs {STATISTICS_INSTALL_HINT}, or pass --no-db"
        )
    if not ns.no_plots and not _module_found("matplotlib"):
        raise InvalidInputError(
            "the box plots need matplotlib, which is not installed: pip install "
            "'harvest_plan[bench]', or pass --no-plots"
        )


def _check_peer_planners(names: Sequence[str]) -> None:
    """Refuse peer planner names the PyPI ``ompl`` wheel lacks.

    The wheel is asked in a child process, where the peer runs too (its OMPL must not share a
    process with the core's).

    Raises:
        InvalidInputError: the wheel is not importable, or lacks one of ``names``.
    """
    import subprocess

    code = (
        "import json, sys\nfrom ompl import geometric as og\n"
        "print(json.dumps([n for n in json.loads(sys.argv[1]) if not hasattr(og, n)]))"
    )
    try:
        run = subprocess.run(
            [sys.executable, "-c", code, json.dumps(list(names))],
            capture_output=True, text=True, timeout=120, check=False,
        )  # fmt: skip
    except (OSError, subprocess.TimeoutExpired) as e:
        raise InvalidInputError(f"--peer-planners: cannot ask the ompl wheel ({e})") from e
    lines = run.stdout.strip().splitlines()
    if run.returncode != 0 or not lines:
        tail = (run.stderr.strip().splitlines() or ["no output"])[-1]
        raise InvalidInputError(
            f"--peer-planners needs the PyPI ompl wheel (pip install ompl): {tail[:200]}"
        )
    missing = json.loads(lines[-1])
    if missing:
        raise InvalidInputError(
            f"--peer-planners: the ompl wheel has no geometric planner {missing} "
            "(e.g. RRT, RRTConnect, PRM, RRTstar)"
        )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark command line; prints the table and where the files are.

    Returns:
        0 when at least one run did not raise (runs that raised are counted in a warning line
        on stderr); 1 when every run raised (``N of M runs failed with errors: ...`` on
        stderr); 2 after printing one ``harvest-plan bench: error: ...`` line for a bad option
        or input (every option is checked before any work starts).
    """
    ns = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if ns.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return _run(ns)
    except HarvestPlanError as e:
        print(f"harvest-plan bench: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2


def _run(ns: argparse.Namespace) -> int:
    config = _check_bench_args(ns)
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
        f"\n{plural(len(result.records), 'run')} ({result.n_new_runs} new in "
        f"{result.wall_time_s:.1f} s, {plural(ns.workers, f'{ns.executor} worker')}); "
        f"files in {ns.out}/"
    )
    summary = error_summary(result.records)
    if summary is None:
        return 0
    n_errors, line = summary
    if n_errors == len(result.records):
        print(f"harvest-plan bench: error: {line}", file=sys.stderr)
        return 1
    print(
        f"harvest-plan bench: warning: {line} (their rows say status error; a resumed run "
        "plans them again)",
        file=sys.stderr,
    )
    return 0


def error_summary(records: Sequence[RunRecord]) -> tuple[int, str] | None:
    """How many runs raised, and the one-line summary ``N of M runs failed with errors: ...``.

    The line quotes the first such run (problem, planner, seed and its error text).

    Returns:
        ``(N, line)``, or None when no run raised.
    """
    errors = [r for r in records if r.status == "error"]
    if not errors:
        return None
    first = errors[0]
    text = " ".join((first.error or first.planner_status).split())
    return len(errors), (
        f"{len(errors)} of {plural(len(records), 'run')} failed with errors: {first.problem} "
        f"{first.planner} seed {first.seed}: {text}"
    )


if __name__ == "__main__":
    # Run the imported module's main, so every object pickled to workers comes from
    # ``harvest_plan.bench.runner`` and not from ``__main__``.
    from harvest_plan.bench.runner import main as _main

    sys.exit(_main())
