"""Travel poses: where the arms wait while the platform moves, if their drop poses would hit.

The arms wait at their drop poses while the platform travels. Where the planning scene (the
trellis, the map's fruit, the stop's occupied boxes) says that a parked arm would sweep through
an obstacle on the way (a low fruit hanging towards the robot, say), that arm first moves to a
*travel pose* and comes back to its drop pose at the next stop. Travel poses are chosen among
the drop candidates (:func:`~harvest_plan.executive.drop_poses.drop_candidates`: tool-up tips
near the drop tip, every IK branch) that stay free for the whole move (exact meshes against
:func:`~harvest_plan.executive.platform_audit.swept_scene`), fewest seconds of motion first,
one arm moved before two. Joint values in rad, times in s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from harvest_plan.executive.arm_configuration import ARMS, full_configuration, other_arm
from harvest_plan.executive.backend import PlanningBackend
from harvest_plan.executive.platform_audit import swept_scene
from harvest_plan.executive.stop_planner import trapezoid_time_s
from harvest_plan.planning.timing import JointLimits
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import Scene

__all__ = ["TravelPose", "travel_poses"]


@dataclass(frozen=True)
class TravelPose:
    """Both arms' configurations during one platform move.

    Attributes:
        q: Per arm, its (6,) configuration during the move, rad.
        moved: The arms that leave their parked pose for it, in the order they move out
            (they come back in the reverse order).
        motion_s: Least rest-to-rest time of those moves out (trapezoid per joint), s.
    """

    q: dict[str, np.ndarray]
    moved: tuple[str, ...]
    motion_s: float


def _motion_s(dq: np.ndarray, limits: JointLimits) -> np.ndarray:
    """``(m,)`` least rest-to-rest times of ``(m, 6)`` joint displacements, s."""
    t = trapezoid_time_s(dq, limits.velocity_rad_s, limits.acceleration_rad_s2)
    return np.asarray(t.max(axis=-1), dtype=float)


def travel_poses(
    robot: DualArmRobot,
    backend: PlanningBackend,
    scene: Scene,
    q_park: Mapping[str, np.ndarray],
    distance_m: float,
    max_sweep_m: float,
    candidates: Mapping[str, Sequence[np.ndarray]],
    limits: Mapping[str, JointLimits],
    max_per_arm: int = 16,
) -> list[TravelPose]:
    """Travel poses free for a move of ``distance_m`` along +x in ``scene``, best first.

    Args:
        robot: The robot.
        backend: A checker; its scene is replaced (callers must forget what it held).
        scene: The planning scene at the start of the move, ``world``.
        q_park: Per arm, where it is parked now (6,), rad.
        distance_m: Platform travel, m (>= 0).
        max_sweep_m: Largest travel between two checked platform positions, m.
        candidates: Per arm, its candidate travel configurations (6,), rad.
        limits: Per arm, its joint limits (for the motion time).
        max_per_arm: Candidates per arm combined when both arms must move.

    Returns:
        ``[TravelPose(q_park, (), 0.0)]`` when the parked pose is free for the move;
        otherwise every free pose with one arm moved (fewest seconds first), then, only if
        there is none, free poses with both moved (the upper arm moves out first); ``[]`` when
        none is free.
    """
    park = {a: np.asarray(q_park[a], dtype=float) for a in ARMS}
    here = full_configuration(robot, "upper", park["upper"], park["lower"])
    rows: list[tuple[dict[str, np.ndarray], tuple[str, ...], float]] = [(park, (), 0.0)]
    cand = {a: np.array(candidates[a], dtype=float).reshape(-1, 6) for a in ARMS}
    times = {a: _motion_s(cand[a] - park[a], limits[a]) for a in ARMS}
    order = {a: np.argsort(times[a], kind="stable") for a in ARMS}
    for a in ARMS:
        for j in order[a]:
            rows.append(({a: cand[a][j], other_arm(a): park[other_arm(a)]}, (a,), times[a][j]))
    n_single = len(rows)
    for i in order["upper"][:max_per_arm]:
        for j in order["lower"][:max_per_arm]:
            t = float(times["upper"][i] + times["lower"][j])
            rows.append(({"upper": cand["upper"][i], "lower": cand["lower"][j]}, ARMS, t))
    qs = np.array([full_configuration(robot, "upper", r[0]["upper"], r[0]["lower"]) for r in rows])
    swept, _ = swept_scene(robot, scene, qs, distance_m, max_sweep_m)
    backend.set_scene(swept)
    if bool(backend.is_free(here[None])[0]):
        return [TravelPose(park, (), 0.0)]
    free = np.concatenate([[False], backend.is_free(qs[1:])])
    single = [k for k in range(1, n_single) if free[k]]
    both = [k for k in range(n_single, len(rows)) if free[k]]
    picked = sorted(single, key=lambda k: rows[k][2]) or sorted(both, key=lambda k: rows[k][2])
    return [TravelPose(dict(rows[k][0]), rows[k][1], float(rows[k][2])) for k in picked]
