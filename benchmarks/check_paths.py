"""The collision-check paths the throughput benchmarks compare, and one call that times a path.

A path is a collision model with the verdict-preserving parts of the fast checker switched on
or off: the online pair ordering, the capsule layer, the sphere trees of the mesh-checked pairs
and the compiled forward kinematics. Shared by ``benchmarks.bench_throughput`` and
``benchmarks.verify_verdicts`` so both name and run the same paths; the exact model's two pair
methods are timed side by side for ``benchmarks.bench_collision`` and
``benchmarks.bench_pair_methods``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from harvest_plan.planning.options import PlanOptions
from harvest_plan.planning.planner import Planner


class CheckPath(NamedTuple):
    """One checker of ``World.time_checks``: a model, its pair method and its parts."""

    key: str
    model: str  # "fast", "hybrid" or "exact"
    method: str  # pair method: "culled" or "broad" ("" for hybrid)
    ordering: bool = True  # online pair ordering
    prefilter: bool = True  # capsule layer
    spheres: bool = True  # sphere trees
    compiled: bool = True  # compiled forward kinematics (False: Pinocchio's)

    def plan_options(self, time_checker: bool = False) -> PlanOptions:
        """The same parts as planner options (``time_checker``: time the checker in plans)."""
        return PlanOptions(
            pair_ordering=self.ordering,
            capsule_prefilter=self.prefilter,
            sphere_trees=self.spheres,
            compiled_kinematics=self.compiled,
            time_checker=time_checker,
        )


def old_path(key: str, model: str, method: str) -> CheckPath:
    """The path before the four parts (fixed order, no layer, no trees, Pinocchio's kinematics)."""
    return CheckPath(key, model, method, False, False, False, False)


def time_path(
    planner: Planner, Q: np.ndarray, handle: object, path: CheckPath
) -> tuple[np.ndarray, float]:
    """Verdicts (True: free) of the rows of Q (rad, C-contiguous) and the seconds they took."""
    free, secs = planner.world.time_checks(
        Q,
        path.model,
        path.method,
        handle,
        ordering=path.ordering,
        prefilter=path.prefilter,
        spheres=path.spheres,
        compiled_kinematics=path.compiled,
    )
    return np.asarray(free, dtype=bool), secs


def time_pair_methods(planner: Planner, Q: np.ndarray, handle: object, reps: int) -> dict:
    """The exact model's two pair methods on the rows of Q, interleaved ``reps`` times.

    Returns checks/s of each (fastest run), culled's speed-up over broad, culled's free rate
    and the verdict mismatches between the two (must be 0).
    """
    best = {"broad": np.inf, "culled": np.inf}
    free: dict[str, np.ndarray] = {}
    for _ in range(reps):
        for m in best:
            f, secs = planner.world.time_checks(Q, "exact", m, handle)
            best[m] = min(best[m], secs)
            free[m] = np.asarray(f, dtype=bool)
    return {
        "checks_per_s": {m: len(Q) / t for m, t in best.items()},
        "culled_vs_broad": best["broad"] / best["culled"],
        "free_rate": float(free["culled"].mean()),
        "mismatch": int(np.sum(free["broad"] != free["culled"])),
    }
