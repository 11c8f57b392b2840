"""Each arm's drop pose: where it lets go of a fruit and waits between cycles.

The drop pose is a tool-up configuration whose end-effector tip is near
``ExecutiveParams.drop_tip_world[arm]`` (``world``, m), with wrist_3 at the twist start, chosen
so that both arms parked there are collision-free in every given scene.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.executive.arm_configuration import ARMS, full_configuration, other_arm
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.harvest.grasp import grasp_poses_from_below
from harvest_plan.harvest.motion import with_twist_start
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import Scene

__all__ = ["drop_candidates", "drop_configurations"]

_TIP_STEPS_M = (0.0, -0.05, 0.05, -0.1, 0.1, -0.15, 0.15)
"""Tip offsets tried along y and z around the configured drop tip, m."""


def drop_candidates(robot: DualArmRobot, params: ExecutiveParams, arm: str) -> list[np.ndarray]:
    """IK solutions (6,) rad (tool up, wrist_3 at the twist start) of tips near the drop tip.

    Ordered by the tip's distance to ``params.drop_tip_world[arm]``, then by joint distance
    to an elbow-up, wrist_2 = +π/2 reference (the branch most grasps from below use).
    """
    from harvest_plan.robot.ik import nearest_equivalent, ur_ik

    info = robot.arm(arm)
    tip0 = np.asarray(params.drop_tip_world[arm], dtype=float)
    offsets = sorted(
        ((0.0, dy, dz) for dy in _TIP_STEPS_M for dz in _TIP_STEPS_M),
        key=lambda o: float(np.linalg.norm(o)),
    )
    q_ref = np.array([math.pi / 2, -math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2, 0.0])
    out: list[np.ndarray] = []
    for off in offsets:
        T = grasp_poses_from_below(tip0 + off, 0.01, info.ee_length_m, [0.0], 0.0)[0]
        sols = ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, T))
        sols = nearest_equivalent(sols, q_ref, info.group.lower, info.group.upper)
        sols = sols[~np.isnan(sols).any(axis=1)]
        sols = sols[np.argsort(np.abs(sols - q_ref).sum(axis=1), kind="stable")]
        margin = params.motion.twist_joint_margin_rad
        out.extend(with_twist_start(q, info, margin) for q in sols)
    return out


def drop_configurations(
    robot: DualArmRobot, params: ExecutiveParams, scenes: Sequence[Scene], switch: SceneSwitch
) -> dict[str, np.ndarray]:
    """Per arm, the first drop candidate (6,) rad free in every scene with the other parked.

    The upper arm is chosen first, the lower around it, then the upper again.

    Raises:
        InvalidInputError: If an arm has no candidate, or no free pair is found.
    """
    cands = {arm: drop_candidates(robot, params, arm) for arm in ARMS}
    for arm in ARMS:
        if not cands[arm]:
            raise InvalidInputError(
                f"no drop pose of the {arm} arm near {params.drop_tip_world[arm]} is "
                "reachable; change ExecutiveParams.drop_tip_world"
            )
    chosen = {arm: cands[arm][0] for arm in ARMS}

    def free(q: np.ndarray) -> bool:
        for sc in scenes:
            switch.use(sc, frozenset(), ())
            if not bool(switch.backend.is_free(q[None])[0]):
                return False
        return True

    for _ in range(2):
        for arm in ARMS:
            for q in cands[arm]:
                if free(full_configuration(robot, arm, q, chosen[other_arm(arm)])):
                    chosen[arm] = q
                    break
    qf = full_configuration(robot, "upper", chosen["upper"], chosen["lower"])
    if not free(qf):
        raise InvalidInputError(
            "no collision-free pair of drop poses within 0.15 m of "
            f"{dict(params.drop_tip_world)} ({switch.backend.contacts(qf)}); change "
            "ExecutiveParams.drop_tip_world"
        )
    return chosen
