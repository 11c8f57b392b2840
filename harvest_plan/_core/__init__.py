"""Compiled planning core (private): Pinocchio/Coal collision world and OMPL planners.

Built from ``src/cpp`` by ``pip install`` (scikit-build-core + nanobind). Use
``harvest_plan.planning.planner`` instead of this module directly.
"""

from harvest_plan._core._ext import (
    Contact,
    PathCheck,
    PlanOutcome,
    PlanSettings,
    SceneHandle,
    World,
    capsule_box_apart,
    clear_sphere_tree_memory,
    ompl_version,
    planner_names,
    planner_params,
    segment_distance,
    set_ompl_log_level,
    set_sphere_tree_cache_dir,
    sphere_tree_cache_dir,
)

__all__ = [
    "Contact",
    "PathCheck",
    "PlanOutcome",
    "PlanSettings",
    "SceneHandle",
    "World",
    "capsule_box_apart",
    "clear_sphere_tree_memory",
    "ompl_version",
    "planner_names",
    "planner_params",
    "segment_distance",
    "set_ompl_log_level",
    "set_sphere_tree_cache_dir",
    "sphere_tree_cache_dir",
]
