"""Benchmark problems, what a backend returns for one run, and the backend protocol."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

__all__ = [
    "DEFAULT_BACKEND",
    "DEFAULT_PLANNERS",
    "OPTIMIZING_PLANNERS",
    "PEER_PREFIX",
    "REFERENCE_PLANNERS",
    "Backend",
    "BenchProblem",
    "PlanOutcome",
]

REFERENCE_PLANNERS = ("RRT", "TRRT", "RRTstar", "PRM", "PRMstar")
"""The planners of the reference paper's Table 3."""

DEFAULT_PLANNERS = (*REFERENCE_PLANNERS, "BiTRRT", "RRTConnect")
"""The reference planners plus BiTRRT and RRTConnect."""

OPTIMIZING_PLANNERS = frozenset(
    {"RRTstar", "PRM", "PRMstar", "LazyPRMstar", "BITstar", "InformedRRTstar", "SORRTstar"}
)
"""Planners that keep improving until their time limit; they get ``optimizing_time_limit_s``."""

PEER_PREFIX = "py-"
"""Label prefix of the peer's planners (``py-RRTConnect``)."""

DEFAULT_BACKEND = "harvest_plan.bench.harvest_backend:HarvestPlanBackend"


@dataclass(frozen=True)
class BenchProblem:
    """One benchmark problem.

    Attributes:
        name: Unique name (part of every run's key).
        target: Report group (``"target1"`` … for the reference-like targets, ``"standard"``).
        joints: Planned joint group name (``"upper"``, ``"lower"``, ``"both"``) or joint names.
        scene: The obstacles (a ``harvest_plan.Scene``).
        start: (dof,) start configuration, rad.
        goal: (dof,) goal configuration, rad.
        q_fixed: Full (nq,) configuration for the joints not planned, rad (``None``: neutral).
        extra: Free-form facts recorded with the problem (fruit id, number of obstacles, …).
    """

    name: str
    target: str
    joints: str | tuple[str, ...]
    scene: Any
    start: np.ndarray
    goal: np.ndarray
    q_fixed: np.ndarray | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PlanOutcome:
    """What a backend returns for one run.

    Attributes:
        status: ``"solved"``, ``"approximate"`` or ``"failed"``.
        planner_status: The planner's status string (OMPL ``PlannerStatus``).
        path: (n, dof) path, rad, or ``None``.
        planning_time_s: Solve time, s.
        simplify_time_s: Simplification time, s.
        first_solution_time_s: Time to the first solution, s (NaN where unknown).
        cost: Path cost under the planner objective (NaN where unknown).
        n_checks: State validity checks (-1 where unknown).
        validated: Exact-model verdict on the path (``None`` where not checked).
    """

    status: str
    planner_status: str
    path: np.ndarray | None
    planning_time_s: float
    simplify_time_s: float = 0.0
    first_solution_time_s: float = math.nan
    cost: float = math.nan
    n_checks: int = -1
    validated: bool | None = None


class Backend(Protocol):
    """What a worker needs to plan: built once per worker process by a zero-argument factory."""

    name: str

    def plan(
        self,
        problem: BenchProblem,
        planner: str,
        seed: int,
        time_limit_s: float,
        params: Mapping[str, Any],
        collision: str,
    ) -> PlanOutcome:
        """Plan one run."""
        ...

    def joint_limits(self, problem: BenchProblem) -> tuple[np.ndarray, np.ndarray]:
        """(dof,) velocity limits in rad/s and (dof,) acceleration limits in rad/s²."""
        ...

    def peer_problem(self, problem: BenchProblem) -> Any:
        """The problem as a :class:`harvest_plan.bench.peer_python_ompl.PeerProblem`."""
        ...

    def simplify_time_limit_s(self) -> float:
        """The backend's path-simplification budget, s (the peer gets the same)."""
        ...

    def path_clearance_m(self, problem: BenchProblem, path: np.ndarray) -> float:
        """Smallest robot–obstacle distance along ``path`` ((n, dof), rad), m (NaN: unknown)."""
        ...

    def position_limits(self, problem: BenchProblem) -> tuple[np.ndarray, np.ndarray]:
        """(dof,) lower and upper joint position limits of the planned joints, rad."""
        ...

    def samples_free(self, problem: BenchProblem, qs: np.ndarray) -> bool:
        """Whether every row of ``qs`` ((m, dof), rad) is collision-free (exact model)."""
        ...
