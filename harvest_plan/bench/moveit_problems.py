"""Benchmark problems from folders of MoveIt files (``moveit:DIR`` sources), for any URDF.

A folder holds ``sceneNNNN.yaml``/``requestNNNN.yaml`` pairs (MotionBenchMaker's layout, either
YAML dialect; a scene may also be MoveIt's text geometry, ``sceneNNNN.scene``); a folder without
pairs whose sub-folders hold them is read as one scenario per sub-folder (the scenario name is
the report group). Pose goals are turned into joint goals once, at load time
(:func:`harvest_plan.planning.pose_goal.goal_from_pose`, the collision-free IK solution nearest
the start), so every planner gets the same goal.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan.bench.problem import BenchProblem
from harvest_plan.exceptions import InvalidInputError

__all__ = ["load_moveit_folder", "moveit_pairs"]

_PAIR = re.compile(r"^scene(\d+)\.(?:ya?ml|scene)$")


def moveit_pairs(folder: Path) -> list[tuple[str, Path, Path]]:
    """``(number, scene file, request file)`` of a folder, sorted by number.

    Raises:
        InvalidInputError: a scene without its request file, or two scene files of one number.
    """
    out = []
    seen: dict[str, Path] = {}
    for p in sorted(folder.iterdir()):
        m = _PAIR.match(p.name)
        if not m:
            continue
        if m.group(1) in seen:
            raise InvalidInputError(
                f"{folder}: two scene files for problem {m.group(1)} ({seen[m.group(1)].name} and "
                f"{p.name}); keep one"
            )
        seen[m.group(1)] = p
        req = next(
            (q for q in (folder / f"request{m.group(1)}.yaml", folder / f"request{m.group(1)}.yml")
             if q.is_file()),
            None,
        )  # fmt: skip
        if req is None:
            raise InvalidInputError(f"{p}: no request{m.group(1)}.yaml beside it")
        out.append((m.group(1), p, req))
    return out


def load_moveit_folder(
    folder: str | Path, *, urdf: str | Path | None, srdf: str | Path | None = None
) -> list[BenchProblem]:
    """Every problem of a ``moveit:`` folder (layout: module docstring) for one robot.

    Raises:
        InvalidInputError: no robot given, no folder, or no pairs in it.
        SceneError: a file it cannot read (the message names file and key path).
    """
    from harvest_plan.planning.moveit_query import moveit_driver_values, query_from_moveit
    from harvest_plan.robot.robot import Robot

    root = Path(folder)
    if urdf is None:
        raise InvalidInputError(f"moveit:{root}: give the robot with --urdf (and --srdf)")
    if not root.is_dir():
        raise InvalidInputError(f"moveit:{root} is not a folder")
    groups = [(root.name, moveit_pairs(root))]
    if not groups[0][1]:
        groups = [(d.name, moveit_pairs(d)) for d in sorted(root.iterdir()) if d.is_dir()]
        groups = [g for g in groups if g[1]]
    if not groups:
        raise InvalidInputError(f"moveit:{root}: no sceneNNNN.yaml/requestNNNN.yaml pairs")
    robots: dict[str, Any] = {}  # one robot per mimic-driver setting (a gripper's opening)
    ik_planners: dict[str, Any] = {}
    problems: list[BenchProblem] = []
    for target, pairs in groups:
        for number, scene_path, request_path in pairs:
            held = moveit_driver_values(urdf, scene_path, request_path)
            key = repr(sorted(held.items()))
            if key not in robots:
                robots[key] = Robot.from_urdf(
                    urdf, srdf_path=srdf, mimic_driver_values=held or None
                )
            robot = robots[key]
            q = query_from_moveit(robot, scene_path, request_path, srdf_path=srdf)
            goal = q.goal
            if goal is None:
                from harvest_plan.planning.planner import Planner
                from harvest_plan.planning.pose_goal import goal_from_pose

                if key not in ik_planners:
                    ik_planners[key] = Planner(robot, fast=False)
                ik_planner = ik_planners[key]
                goal = goal_from_pose(
                    ik_planner, list(q.joints), np.asarray(q.goal_pose), str(q.goal_link), q.start,
                    q_fixed=q.q_fixed, scene=q.scene,
                )  # fmt: skip
            problems.append(
                BenchProblem(
                    name=f"{target}_{number}",
                    target=target,
                    joints=q.joints,
                    scene=q.scene,
                    start=np.asarray(q.start, dtype=float),
                    goal=np.asarray(goal, dtype=float),
                    q_fixed=np.asarray(q.q_fixed, dtype=float),
                    extra={
                        "urdf": str(Path(urdf).resolve()),
                        "srdf": str(Path(srdf).resolve()) if srdf else "",
                        "mimic_driver_values": held,
                        "n_obstacles": len(q.scene),
                        "kind": target,
                    },
                )
            )
    return problems
