"""A resumable sweep: problems × planners × seeds in batches, results appended to ``runs.jsonl``."""

from __future__ import annotations

import datetime as _dt
import hashlib
import importlib
import importlib.util
import json
import logging
import os
import pickle
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from harvest_plan._io import write_text_atomic
from harvest_plan._validation import short
from harvest_plan.bench.config import Batch, SweepConfig, SweepResult, WorkerSpec
from harvest_plan.bench.executors import execute_local, execute_ray
from harvest_plan.bench.problem import (
    PEER_PREFIX,
    BenchProblem,
)
from harvest_plan.bench.records import RunKey, RunRecord, RunStore, write_csv, write_json
from harvest_plan.exceptions import InvalidInputError

__all__ = ["check_settings", "plan_batches", "run_sweep"]

logger = logging.getLogger(__name__)


def _progress(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="run", disable=not enabled, dynamic_ncols=True, smoothing=0.05)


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


def check_settings(out_dir: Path, config: SweepConfig) -> dict[str, Any] | None:
    """The sweep record of ``out_dir`` (None if new), refusing one made with other settings.

    Raises:
        InvalidInputError: ``sweep.json`` is unreadable or was written with other settings.
    """
    meta = out_dir / "sweep.json"
    if not meta.exists():
        return None
    try:
        old_meta = json.loads(meta.read_text(encoding="utf-8"))
        if not isinstance(old_meta, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as e:
        raise InvalidInputError(
            f"{meta} is unreadable ({e}); use another output folder or delete it"
        ) from e
    old = old_meta.get("fingerprint")
    new = json.loads(json.dumps(config.fingerprint()))
    if old is not None and old != new:
        changed = sorted(k for k in {*old, *new} if old.get(k) != new.get(k))
        raise InvalidInputError(
            f"{out_dir} holds runs made with other settings (differing: "
            f"{', '.join(changed)}; there {short({k: old.get(k) for k in changed})}, now "
            f"{short({k: new.get(k) for k in changed})}). Use another output folder, or delete "
            f"{out_dir / 'runs.jsonl'} and {meta} to restart"
        )
    return old_meta


def _check_resume(out_dir: Path, problems: Sequence[BenchProblem], config: SweepConfig) -> None:
    meta = out_dir / "sweep.json"
    old_meta = check_settings(out_dir, config)
    if old_meta is not None:
        if old_meta.get("core_sha256") not in (None, _core_fingerprint()):
            logger.warning(
                "%s holds runs of another harvest_plan._core build (%s, now %s); resumed and "
                "new runs will mix builds", out_dir, old_meta.get("core_sha256"),
                _core_fingerprint(),
            )  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [p.name for p in problems]
    if len(set(names)) != len(names):
        raise InvalidInputError("problem names must be unique within a sweep")
    write_text_atomic(
        meta,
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
        ),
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
            execute_ray(spec, batches, workers, sink, ray_address)
        else:
            execute_local(spec, batches, workers, sink)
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
    write_text_atomic(out / "table.md", table + "\n")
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
