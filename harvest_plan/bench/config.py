"""Sweep settings, batches of runs, what a worker is built from, and a sweep's result."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from harvest_plan._validation import as_time_limit
from harvest_plan.bench.problem import (
    DEFAULT_BACKEND,
    DEFAULT_PLANNERS,
    OPTIMIZING_PLANNERS,
    PEER_PREFIX,
    BenchProblem,
)
from harvest_plan.bench.records import RunRecord
from harvest_plan.exceptions import InvalidInputError

__all__ = ["SweepConfig", "Batch", "WorkerSpec", "SweepResult"]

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
            raise InvalidInputError("no planners given")
        if not self.seeds:
            raise InvalidInputError("no seeds given (need at least one run per planner)")
        if self.timing not in ("spline", "linear"):
            raise InvalidInputError(f"timing must be 'spline' or 'linear', got {self.timing!r}")
        if self.peer_collision not in ("broadphase", "pairs"):
            raise InvalidInputError(
                f"peer_collision must be 'broadphase' or 'pairs', got {self.peer_collision!r}"
            )
        if len(set(self.seeds)) != len(self.seeds):
            raise InvalidInputError(f"seeds repeat: {self.seeds}")
        for what, names in (("planners", self.planners), ("peer_planners", self.peer_planners)):
            if len(set(names)) != len(names):
                raise InvalidInputError(f"{what} repeat: {list(names)} (each runs once per seed)")
        for name, v in (
            ("time_limit_s", self.time_limit_s),
            ("optimizing_time_limit_s", self.optimizing_time_limit_s),
        ):
            as_time_limit(name, v)
        for p in (*self.planners, *self.peer_planners):
            if not p or any(c in p for c in ";\n ,"):
                raise InvalidInputError(f"planner names hold no spaces, commas or ';': {p!r}")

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
