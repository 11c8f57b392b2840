"""The harvesting robot of ``urdf/``: a UR5 (upper canopy) and a UR3 (lower canopy) on one body.

:class:`DualArmRobot` is a :class:`~harvest_plan.robot.robot.Robot` with groups ``upper``,
``lower`` and ``both`` and per-arm metadata (:class:`ArmInfo`): the DH model for the
closed-form IK, the DH ``base`` frame, ``tool0`` and the end-effector tip frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from harvest_plan.exceptions import RobotModelError
from harvest_plan.paths import urdf_dir
from harvest_plan.robot.robot import JointGroup, Robot
from harvest_plan.robot.urdf_builder import ARM_JOINTS

__all__ = ["ARM_JOINTS", "HOME_RAD", "ArmInfo", "DualArmRobot"]


_ARMS = {"upper": "ur5", "lower": "ur3"}

#: Home configuration of each arm of the default layout, rad: the end-effectors point up, the
#: UR5's tip under the canopy at ≈ (0, 0.50, 1.16) m and the UR3 folded low beside its pedestal
#: (tip ≈ (0.2, 0.60, 0.61) m in ``world``), clear of the robot and of the default orchard
#: stops' canopy (checked by tests/test_dual_arm.py).
HOME_RAD = {
    "upper": (1.326, -0.433, 2.116, -3.254, 1.571, 0.245),
    "lower": (-0.596, 1.155, -1.93, -3.938, 4.712, 0.073),
}


@dataclass(frozen=True)
class ArmInfo:
    """What the planner and IK need to know about one arm.

    Attributes:
        name: Arm/group name (``"upper"`` or ``"lower"``).
        ur_model: DH model for :func:`harvest_plan.robot.ik.ur_ik` (``"ur5"``/``"ur3"``).
        base_frame: The arm's DH base frame (IK frame).
        tool_frame: The ``tool0`` flange frame.
        tip_frame: End-effector tip frame (the cylinder's far end on tool z).
        ee_length_m: Distance tool0 → tip along tool z, m.
        T_world_base: (4, 4) pose of the DH base frame in ``world``.
        group: The arm's joint group.
    """

    name: str
    ur_model: str
    base_frame: str
    tool_frame: str
    tip_frame: str
    ee_length_m: float
    T_world_base: np.ndarray
    group: JointGroup


class DualArmRobot(Robot):
    """The dual-arm robot: a :class:`Robot` plus :attr:`arms` metadata."""

    arms: dict[str, ArmInfo]

    @classmethod
    def default(cls) -> DualArmRobot:
        """The robot of ``urdf/dual_arm.urdf`` with its SRDF of disabled pairs."""
        d = urdf_dir()
        return cls.load(d / "dual_arm.urdf", d / "dual_arm.srdf")

    @classmethod
    def load(cls, urdf_path: str | Path, srdf_path: str | Path | None = None) -> DualArmRobot:
        """Load a dual-arm URDF laid out like ours (``upper_``/``lower_`` prefixed UR arms)."""
        groups = {arm: [f"{arm}_{j}" for j in ARM_JOINTS] for arm in _ARMS}
        groups["both"] = groups["upper"] + groups["lower"]
        robot = cast(DualArmRobot, cls.from_urdf(urdf_path, srdf_path=srdf_path, groups=groups))
        robot._init_arms()
        return robot

    def _init_arms(self) -> None:
        q0 = self.neutral()
        self.arms = {}
        for arm, ur_model in _ARMS.items():
            for f in (f"{arm}_base", f"{arm}_tool0", f"{arm}_ee_tip"):
                if not self.model.existFrame(f):
                    raise RobotModelError(f"dual-arm URDF lacks frame {f!r}")
            T_tool = self.frame_pose(f"{arm}_tool0", q0)
            T_tip = self.frame_pose(f"{arm}_ee_tip", q0)
            self.arms[arm] = ArmInfo(
                name=arm,
                ur_model=ur_model,
                base_frame=f"{arm}_base",
                tool_frame=f"{arm}_tool0",
                tip_frame=f"{arm}_ee_tip",
                ee_length_m=float(np.linalg.norm(T_tip[:3, 3] - T_tool[:3, 3])),
                T_world_base=self.frame_pose(f"{arm}_base", q0),
                group=self.groups[arm],
            )

    def home(self) -> np.ndarray:
        """Full (12,) home configuration: both arms at :data:`HOME_RAD`, rad."""
        q = self.neutral()
        for arm, q_arm in HOME_RAD.items():
            q[self.groups[arm].q_indices] = q_arm
        return q

    def arm(self, name: str) -> ArmInfo:
        """Metadata of one arm (``"upper"`` or ``"lower"``)."""
        try:
            return self.arms[name]
        except KeyError:
            raise RobotModelError(f"unknown arm {name!r}; arms are {sorted(self.arms)}") from None
