"""Full-robot configurations of the dual-arm robot composed from per-arm ones.

The full Pinocchio ``q`` (nq,) is in the model's own joint order; each arm's 6 joints go
through ``robot.groups[arm].q_indices``. Everything else stays at ``robot.neutral()``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.robot.dual_arm import DualArmRobot

__all__ = ["ARMS", "configurations_at", "full_configuration", "other_arm"]

ARMS = ("upper", "lower")
"""The arms, in priority order (the upper arm's timeline is built first)."""


def other_arm(arm: str) -> str:
    """The arm that is not ``arm`` (``"upper"`` ↔ ``"lower"``)."""
    return "lower" if arm == "upper" else "upper"


def full_configuration(
    robot: DualArmRobot, arm: str, q_arm: np.ndarray, q_other: np.ndarray
) -> np.ndarray:
    """Full ``(nq,)`` configuration with ``arm`` at ``q_arm`` and the other at ``q_other``, rad."""
    q = robot.neutral()
    q[robot.groups[arm].q_indices] = q_arm
    q[robot.groups[other_arm(arm)].q_indices] = q_other
    return q


def configurations_at(
    robot: DualArmRobot, timelines: Mapping[str, ArmTimeline], t_s: np.ndarray
) -> np.ndarray:
    """``(m, nq)`` full configurations at times ``t_s`` (m,), s, of the given arms' timelines.

    Arms without a timeline stay at ``robot.neutral()``.
    """
    q = np.tile(robot.neutral(), (t_s.size, 1))
    for arm, tl in timelines.items():
        q[:, robot.groups[arm].q_indices] = tl.q_at(t_s)
    return q
