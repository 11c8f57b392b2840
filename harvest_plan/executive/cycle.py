"""One solved harvest cycle and how it goes onto an arm's timeline.

A cycle is approach → insertion → twist → retreat → drop, each a timed trajectory of the
arm's 6 joints (rad, s); it starts and ends at the arm's drop pose.
"""

from __future__ import annotations

from dataclasses import dataclass

from harvest_plan.executive.params import Target
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.harvest.motion import HarvestMotion
from harvest_plan.planning.timing import Trajectory

__all__ = ["Cycle"]


@dataclass
class Cycle:
    """A solved cycle of one target.

    Attributes:
        target: The target.
        motion: Insertion, twist and retreat (and the grasp it is built on).
        approach: Drop pose → pre-grasp.
        drop: Retreat end → drop pose.
        planning_time_s: Measured wall time of solving it, s.
        attempts: Planner calls.
        planners: Planners that produced the approach and drop, ``/``-joined.
    """

    target: Target
    motion: HarvestMotion
    approach: Trajectory
    drop: Trajectory
    planning_time_s: float
    attempts: int
    planners: str = ""

    @property
    def duration_s(self) -> float:
        """Approach start to drop end, s."""
        return (
            self.approach.duration_s
            + self.motion.insertion.duration_s
            + self.motion.twist.duration_s
            + self.motion.retreat.duration_s
            + self.drop.duration_s
        )

    def append_to(self, tl: ArmTimeline, t0_s: float) -> float:
        """Append the five segments to ``tl`` from ``t0_s``, s; return the pick time, s.

        The fruit counts as picked when the twist ends.
        """
        name = self.target.name
        m = self.motion
        tl.append(self.approach, "approach", name, t0_s)
        tl.append(m.insertion, "insertion", name, tl.end_s)
        tw = tl.append(m.twist, "twist", name, tl.end_s)
        tl.append(m.retreat, "retreat", name, tl.end_s)
        tl.append(self.drop, "drop", name, tl.end_s)
        return tw.t1_s
