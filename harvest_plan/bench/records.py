"""One benchmark run as a flat record, and the files that hold runs (JSONL, JSON, CSV).

A sweep appends each finished run to ``runs.jsonl`` at once, so a killed sweep loses at most the
runs in flight; :class:`RunStore` reads that file back (a truncated last line is dropped) and a
re-run skips every key it already holds. A run's key is ``(problem, planner, seed)``.

Times are seconds of wall-clock time, path lengths radians (the Euclidean length of the path in
joint space, summed over its segments), costs in the planner objective's own unit.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import logging
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harvest_plan._io import write_text_atomic

__all__ = [
    "RECORD_FIELDS",
    "STATUSES",
    "RunKey",
    "RunRecord",
    "RunStore",
    "read_csv",
    "write_csv",
    "write_json",
]

logger = logging.getLogger(__name__)

STATUSES = ("solved", "approximate", "failed", "error")
"""Run outcomes: an exact path; a path that stops short of the goal; no path within the time
limit (or an invalid start/goal); an exception in the planner call (``RunRecord.error`` says)."""

RunKey = tuple[str, str, int]
"""``(problem, planner, seed)``: what makes a run unique in a sweep."""


@dataclass(frozen=True)
class RunRecord:
    """The measurements of one planner run on one problem with one seed.

    Attributes:
        problem: Problem name, unique within a sweep.
        target: Label the report groups problems by (``"target1"`` … or ``"standard"``).
        planner: Planner label as given to the sweep (``"TRRT"``, ``"py-RRTConnect"``).
        backend: Who planned: ``"harvest_plan"`` (compiled core) or ``"ompl_py"`` (the peer).
        seed: The run's seed.
        status: One of :data:`STATUSES`.
        planner_status: The planner's own status string (OMPL's ``PlannerStatus``), e.g.
            ``"Exact solution"``, ``"Timeout"``, ``"Invalid start"``; for status ``"error"``
            what raised: ``"Invalid start"``/``"Invalid goal"``/``"Invalid input"`` (the query
            was refused as bad input) or ``"Crash"`` (anything else).
        time_limit_s: Planning time limit of the run, s.
        planning_time_s: Wall-clock time of the planner's solve call, s (for planners that stop
            at the first solution this is the time to the first solution).
        first_solution_time_s: Time to the first solution where the planner reports it, else
            NaN, s.
        simplify_time_s: Path simplification time, s.
        path_plan_s: ``planning_time_s + simplify_time_s``: the reference's "PathPlan", s.
        execution_time_s: Duration of the path after time-parameterisation under the joint
            velocity and acceleration limits: the reference's "Harvest", s (NaN without a path).
            The timing is the harvest executive's (``timing`` says which was used).
        sum_s: ``path_plan_s + execution_time_s``: the reference's "Sum", s (NaN without a path).
        path_length_rad: Joint-space length of the returned path, rad (NaN without a path).
        cost: Cost of the returned path under the planner's objective (T-RRT's clearance cost
            for harvest_plan), NaN where unknown.
        n_waypoints: Number of waypoints of the returned path (0 without a path).
        n_checks: Number of state validity checks, -1 where unknown.
        validated: Exact-model verdict on the returned path; ``None`` where not checked.
        error: Exception text for status ``"error"``, else empty.
        wall_time_s: Wall-clock time the worker spent on the run (planning, simplification,
            validation, time-parameterisation; for the peer also its Python-side re-check), s:
            what a sweep's duration is made of.
        min_clearance_m: Smallest distance from the robot to a scene object it may not touch
            along the returned path (sampled every ``0.02`` rad per joint, conservative capsule
            model, so a lower bound), m; NaN without a solved path. Comparable across planners,
            peer included.
        timing: How ``execution_time_s`` was timed: ``"spline"`` (one cubic spline through the
            waypoints, faster than the polyline and its dense samples checked with the exact
            model), ``"linear"`` (the polyline, rest to rest at every waypoint) or empty
            without a timed path.
    """

    problem: str
    target: str
    planner: str
    backend: str
    seed: int
    status: str
    planner_status: str
    time_limit_s: float
    planning_time_s: float
    first_solution_time_s: float
    simplify_time_s: float
    path_plan_s: float
    execution_time_s: float
    sum_s: float
    path_length_rad: float
    cost: float
    n_waypoints: int
    n_checks: int
    validated: bool | None
    error: str = ""
    wall_time_s: float = math.nan
    min_clearance_m: float = math.nan
    timing: str = ""

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    @property
    def key(self) -> RunKey:
        """``(problem, planner, seed)``."""
        return (self.problem, self.planner, int(self.seed))

    @property
    def has_path(self) -> bool:
        """True when the run returned a path that reaches the goal (status ``"solved"``)."""
        return self.status == "solved"

    def to_json_dict(self) -> dict[str, Any]:
        """A JSON-safe dict (NaN becomes ``None``)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunRecord:
        """Build from a dict read from JSON or CSV (strings are converted by field type).

        Raises:
            ValueError: A field is missing or cannot be converted.
        """
        kwargs: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name not in d:
                if f.name in ("error", "wall_time_s", "min_clearance_m", "timing"):
                    kwargs[f.name] = "" if f.name in ("error", "timing") else math.nan
                    continue
                raise ValueError(f"run record lacks field {f.name!r}: {dict(d)}")
            kwargs[f.name] = _convert(f.name, d[f.name])
        return cls(**kwargs)


_FLOAT_FIELDS = {f.name for f in dataclasses.fields(RunRecord) if f.type in ("float", float)}
_INT_FIELDS = {"seed", "n_waypoints", "n_checks"}

RECORD_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunRecord))
"""Column order of the CSV and JSON files."""


def _convert(name: str, value: Any) -> Any:
    if name in _FLOAT_FIELDS:
        if value is None or value == "" or value == "nan":
            return math.nan
        return float(value)
    if name in _INT_FIELDS:
        return int(value)
    if name == "validated":
        if value is None or value == "" or value == "None":
            return None
        if isinstance(value, str):
            if value not in ("True", "False", "true", "false", "1", "0"):
                raise ValueError(f"validated must be a boolean, got {value!r}")
            return value in ("True", "true", "1")
        return bool(value)
    return "" if value is None else str(value)


class RunStore:
    """Append-only JSONL file of finished runs, the sweep's resume point.

    Args:
        path: The ``.jsonl`` file; created (with its folder) on first append.
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)

    def load(self) -> dict[RunKey, RunRecord]:
        """Every run in the file, by key; a later line with the same key replaces an earlier one.

        A last line cut short (a sweep killed mid-write) is dropped with a warning; a malformed
        line anywhere else raises.

        Raises:
            ValueError: A line other than the last is not a run record.
        """
        if not self.path.exists():
            return {}
        lines = self.path.read_text().splitlines()
        runs: dict[RunKey, RunRecord] = {}
        for i, line in enumerate(lines):
            if not line.strip():
                continue
            try:
                rec = RunRecord.from_dict(json.loads(line))
            except (json.JSONDecodeError, ValueError) as e:
                if i == len(lines) - 1:
                    logger.warning("%s: dropping a truncated last line (%s)", self.path, e)
                    continue
                raise ValueError(f"{self.path}:{i + 1} is not a run record: {e}") from e
            runs[rec.key] = rec
        return runs

    def append(self, records: Iterable[RunRecord]) -> None:
        """Append runs and flush, so they survive a killed sweep."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as fh:
            for rec in records:
                fh.write(json.dumps(rec.to_json_dict()) + "\n")
            fh.flush()


def write_json(path: Path | str, records: Iterable[RunRecord]) -> Path:
    """Write runs as a JSON list of objects (NaN as ``null``); returns the path."""
    path = Path(path)
    write_text_atomic(path, json.dumps([r.to_json_dict() for r in records], indent=1) + "\n")
    return path


def write_csv(path: Path | str, records: Iterable[RunRecord]) -> Path:
    """Write runs as CSV with a header of :data:`RECORD_FIELDS` (NaN as empty); returns the path."""
    path = Path(path)
    fh = io.StringIO(newline="")
    w = csv.DictWriter(fh, fieldnames=list(RECORD_FIELDS))
    w.writeheader()
    for r in records:
        w.writerow({k: ("" if v is None else v) for k, v in r.to_json_dict().items()})
    write_text_atomic(path, fh.getvalue())
    return path


def read_csv(path: Path | str) -> list[RunRecord]:
    """Read runs written by :func:`write_csv`."""
    with Path(path).open(newline="") as fh:
        return [RunRecord.from_dict(row) for row in csv.DictReader(fh)]
