"""OMPL benchmark log files, and the SQLite database ``ompl_benchmark_statistics`` makes of them.

The log is the text format that ``ompl::tools::Benchmark::saveResultsToStream`` writes (OMPL
1.5+): a header for one experiment (here: one problem), then per planner its common properties,
the names and types of the per-run properties, and one ``; ``-separated line per run. The
``ompl_benchmark_statistics`` script shipped with the PyPI ``ompl`` wheel parses it into the
database Planner Arena (plannerarena.org) reads: tables ``experiments``, ``plannerConfigs`` and
``runs`` (one column per run property, spaces turned into ``_``).

Run properties follow OMPL's names where one exists (``time`` = solve time, ``simplification
time``, ``solved``, ``approximate solution``, ``status``, ``solution length``, ``correct
solution``), so Planner Arena's default plots work; harvest-specific ones are added (``execution
time``, ``path plan time``, ``sum time``, ``cost``, ``seed``).
"""

from __future__ import annotations

import datetime as _dt
import importlib.machinery
import importlib.util
import math
import os
import platform
import shutil
import socket
import subprocess
import sys
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from harvest_plan._io import write_text_atomic
from harvest_plan.bench.records import RunRecord

__all__ = [
    "PLANNER_STATUS_NAMES",
    "STATISTICS_INSTALL_HINT",
    "run_benchmark_statistics",
    "statistics_command",
    "write_ompl_logs",
]

PLANNER_STATUS_NAMES = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
    "Validation failed",
    "Invalid input",
)
"""``ompl::base::PlannerStatus::asString()`` for each ``StatusType`` value, in enum order, plus
harvest_plan's own last two values: a path the exact-mesh re-validation rejected, and a run
whose query the planner refused as bad input (a joint value out of limits, a wrong joint
count: :class:`~harvest_plan.exceptions.InvalidInputError` and kin)."""

_STATUS_FALLBACK = {"solved": 6, "approximate": 5, "failed": 4, "error": 7}

# (log property name with OMPL type, how to get it from a record)
_RUN_PROPERTIES: tuple[tuple[str, str], ...] = (
    ("approximate solution BOOLEAN", "approximate"),
    ("collision checks INTEGER", "n_checks"),
    ("correct solution BOOLEAN", "validated"),
    ("cost REAL", "cost"),
    ("execution time REAL", "execution_time_s"),
    ("first solution time REAL", "first_solution_time_s"),
    ("path plan time REAL", "path_plan_s"),
    ("seed INTEGER", "seed"),
    ("simplification time REAL", "simplify_time_s"),
    ("solution clearance REAL", "min_clearance_m"),
    ("solution length REAL", "path_length_rad"),
    ("solution segments INTEGER", "segments"),
    ("solved BOOLEAN", "solved"),
    ("status ENUM", "status_enum"),
    ("sum time REAL", "sum_s"),
    ("time REAL", "planning_time_s"),
)


def _status_enum(rec: RunRecord) -> int:
    if rec.planner_status in PLANNER_STATUS_NAMES:
        return PLANNER_STATUS_NAMES.index(rec.planner_status)
    return _STATUS_FALLBACK[rec.status]


def _fmt(value: float | int | bool | None) -> str:
    """One value as the parser expects it: ``nan`` / empty become SQL NULL, booleans 0/1."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    return str(value)


def _run_values(rec: RunRecord) -> dict[str, float | int | bool | None]:
    return {
        "approximate": rec.status == "approximate",
        "n_checks": rec.n_checks if rec.n_checks >= 0 else None,
        "validated": rec.validated,
        "cost": rec.cost,
        "execution_time_s": rec.execution_time_s,
        "first_solution_time_s": rec.first_solution_time_s,
        "path_plan_s": rec.path_plan_s,
        "seed": rec.seed,
        "simplify_time_s": rec.simplify_time_s,
        "path_length_rad": rec.path_length_rad,
        "min_clearance_m": rec.min_clearance_m,
        "segments": max(rec.n_waypoints - 1, 0) if rec.n_waypoints else None,
        "solved": rec.status in ("solved", "approximate"),
        "status_enum": _status_enum(rec),
        "sum_s": rec.sum_s,
        "planning_time_s": rec.planning_time_s,
    }


def _cpu_info() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"{line.split(':', 1)[1].strip()}, {os.cpu_count()} logical CPUs"
    except OSError:
        pass
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs"


def write_ompl_logs(
    out_dir: Path | str,
    records: Iterable[RunRecord],
    *,
    planner_settings: Mapping[str, Mapping[str, object]] | None = None,
    problem_info: Mapping[str, Mapping[str, object]] | None = None,
    experiment_prefix: str = "harvest",
    total_time_s: float | None = None,
    version: str = "harvest_plan version 0.1.0",
    start_time: _dt.datetime | None = None,
) -> list[Path]:
    """Write one OMPL benchmark log per problem (an OMPL "experiment") under ``out_dir``.

    Args:
        out_dir: Folder for the ``<experiment_prefix>_<problem>.log`` files (created).
        records: Runs of any number of problems and planners.
        planner_settings: Per planner label, its settings (written as the planner's "common
            properties", e.g. time limit, collision model, parameters).
        problem_info: Per problem name, extra experiment properties (``{"dof": 6}``: INTEGER
            for ints, REAL for floats, else VARCHAR(512)).
        experiment_prefix: Experiment names are ``<prefix>_<problem>``.
        total_time_s: Wall-clock time of the whole sweep, s (defaults to the sum of the runs'
            planning and execution times of each experiment).
        version: First line of the log (``"<library> version <x.y.z>"``).
        start_time: Sweep start (UTC now by default).

    Returns:
        The log files written, one per problem, sorted by problem name.

    Raises:
        ValueError: A planner label or problem name holds a newline or a ``;``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    settings = planner_settings or {}
    info = problem_info or {}
    start = (start_time or _dt.datetime.now(_dt.UTC)).replace(tzinfo=None, microsecond=0)
    by_problem: dict[str, dict[str, list[RunRecord]]] = defaultdict(lambda: defaultdict(list))
    for rec in records:
        for text in (rec.problem, rec.planner):
            if "\n" in text or ";" in text or not text.strip():
                raise ValueError(f"names in an OMPL log must be one line without ';': {text!r}")
        by_problem[rec.problem][rec.planner].append(rec)
    host = socket.gethostname() or "UNKNOWN"
    paths: list[Path] = []
    for problem in sorted(by_problem):
        planners = by_problem[problem]
        all_runs = [r for runs in planners.values() for r in runs]
        time_limit = max(r.time_limit_s for r in all_runs)
        run_count = max(len(runs) for runs in planners.values())
        total = total_time_s
        if total is None:
            total = sum(
                r.path_plan_s + (r.execution_time_s if math.isfinite(r.execution_time_s) else 0.0)
                for r in all_runs
            )
        seeds = sorted({r.seed for r in all_runs})
        props = {"target": all_runs[0].target, **dict(info.get(problem, {}))}
        lines = [
            version,
            f"Experiment {experiment_prefix}_{problem}",
            f"{len(props)} experiment properties",
        ]
        for name, value in sorted(props.items()):
            kind = (
                "INTEGER"
                if isinstance(value, int) and not isinstance(value, bool)
                else "REAL"
                if isinstance(value, float)
                else "VARCHAR(512)"
            )
            lines.append(f"{name.replace(' ', '_')} {kind} = {value}")
        lines += [
            f"Running on {host}",
            f"Starting at {start.isoformat()}",
            "<<<|",
            f"harvest_plan sweep: problem {problem}, planners {', '.join(sorted(planners))}, "
            f"seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} seeds)",
            f"python {sys.version.split()[0]} on {platform.platform()}",
            "|>>>",
            "<<<|",
            _cpu_info(),
            "|>>>",
            f"{seeds[0]} is the random seed",
            f"{time_limit!r} seconds per run",
            "0 MB per run",
            f"{run_count} runs per planner",
            f"{total!r} seconds spent to collect the data",
            "1 enum type",
            "status|" + "|".join(PLANNER_STATUS_NAMES),
            f"{len(planners)} planners",
        ]
        for planner in sorted(planners):
            runs = sorted(planners[planner], key=lambda r: r.seed)
            common = {"backend": runs[0].backend, **dict(settings.get(planner, {}))}
            lines.append(planner)
            lines.append(f"{len(common)} common properties")
            lines += [f"{k} = {v}" for k, v in sorted(common.items())]
            lines.append(f"{len(_RUN_PROPERTIES)} properties for each run")
            lines += [name for name, _ in _RUN_PROPERTIES]
            lines.append(f"{len(runs)} runs")
            for r in runs:
                vals = _run_values(r)
                lines.append("".join(_fmt(vals[field]) + "; " for _, field in _RUN_PROPERTIES))
            lines.append(".")
        path = out / f"{experiment_prefix}_{problem}.log"
        write_text_atomic(path, "\n".join(lines) + "\n")
        paths.append(path)
    return paths


_STATISTICS_MODULE = "ompl.ompl_benchmark_statistics"

#: What to install when :func:`statistics_command` finds nothing.
STATISTICS_INSTALL_HINT = (
    "ompl_benchmark_statistics (the PyPI 'ompl' wheel) is not installed: "
    "pip install 'harvest_plan[bench]'"
)


def _statistics_module_found() -> bool:
    """True when this interpreter has ``ompl.ompl_benchmark_statistics``, found without importing.

    Only the ``ompl`` package's folder is searched (``ompl/__init__.py`` loads libompl, which
    must not share a process with ``harvest_plan._core``).
    """
    try:
        spec = importlib.util.find_spec("ompl")
    except (ImportError, ValueError):
        return False
    if spec is None or not spec.submodule_search_locations:
        return False
    found = importlib.machinery.PathFinder.find_spec(
        _STATISTICS_MODULE, list(spec.submodule_search_locations)
    )
    return found is not None


def statistics_command() -> list[str] | None:
    """The command that runs ``ompl_benchmark_statistics``, or None when it is not installed.

    In order: the script beside this interpreter, ``python -m ompl.ompl_benchmark_statistics``
    (both only when this interpreter has the ``ompl`` module they import), then a script on
    ``PATH`` (another install, with its own interpreter). Nothing is imported or run.
    """
    here = _statistics_module_found()
    exe = Path(sys.executable).with_name("ompl_benchmark_statistics")
    if here:
        return [str(exe)] if exe.exists() else [sys.executable, "-m", _STATISTICS_MODULE]
    found = shutil.which("ompl_benchmark_statistics")
    if found and Path(found).resolve() != exe.resolve():
        return [found]
    return None


def run_benchmark_statistics(
    log_paths: Sequence[Path | str], database: Path | str, *, timeout_s: float = 600.0
) -> Path:
    """Turn OMPL benchmark logs into the SQLite database Planner Arena reads.

    Runs the ``ompl_benchmark_statistics`` script of the PyPI ``ompl`` wheel in its own process
    (that wheel bundles its own libompl, which must not share a process with
    ``harvest_plan._core``). An existing database is replaced.

    Args:
        log_paths: Log files from :func:`write_ompl_logs`.
        database: The ``.db`` file to write.
        timeout_s: Give up after this long, s.

    Returns:
        The database path.

    Raises:
        RuntimeError: The script is not installed (``pip install ompl``, the ``bench`` extra) or
            failed; the message holds its output.
    """
    if not log_paths:
        raise ValueError("no log files given; run a sweep first")
    db = Path(database)
    command = statistics_command()
    if command is None:
        raise RuntimeError(STATISTICS_INSTALL_HINT)
    cmd = [*command, "-d", str(db), *[str(p) for p in log_paths]]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)
    except FileNotFoundError as e:
        raise RuntimeError(f"{STATISTICS_INSTALL_HINT} ({e})") from e
    if proc.returncode != 0 or not db.exists():
        raise RuntimeError(
            f"ompl_benchmark_statistics failed (exit {proc.returncode}): "
            f"{proc.stderr.strip()[-2000:] or proc.stdout.strip()[-2000:]}"
        )
    return db
