"""Per-fruit cycle-time estimates for the stop planner: a proven floor plus a learned excess.

The stop planner (:func:`~harvest_plan.executive.stop_planner.plan_stops`) balances the two
arms at each stop by the cycle time of each (fruit, stop, arm) option. One constant per arm
cannot do that: a UR5 cycle of a fruit far from its drop pose lasts seconds longer than one
near it, and the UR3's twist is 2.8 s shorter than the UR5's. So an option's estimate is

    estimate = cycle_lower_bound_s(fruit, stop, arm) + excess[arm, kind]

where the first term is the shortest possible cycle
(:func:`~harvest_plan.executive.stop_planner.cycle_lower_bound_s`, the same floor the row's
makespan bound is made of) and ``excess[arm, kind]`` is what the arm's executed cycles of
that kind have taken over their floors so far in the row, averaged with a prior worth
``prior_weight`` cycles. The kind is ``direct`` when a straight joint motion from the drop
pose reaches a free pre-grasp in the stop's known scene
(:meth:`~harvest_plan.executive.reachability.Reachability.straight_approach`), else
``planned``: a planned approach detours (on a 2.7 m row the UR3's planned cycles exceed
their floors by about 2.2 s, its straight ones by about 0.6 s). Floors are cached by (arm,
fruit centre in the stop's ``world`` frame rounded to 0.1 mm, radius): the same fruit seen
from the same candidate stop is priced once per row.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from harvest_plan.executive.stop_planner import cycle_lower_bound_s
from harvest_plan.harvest.motion import HarvestMotionParams, twist_duration_s
from harvest_plan.planning.timing import JointLimits
from harvest_plan.robot.dual_arm import DualArmRobot

__all__ = ["CycleCostModel", "CycleCostParams"]


@dataclass(frozen=True)
class CycleCostParams:
    """Prior of the cycle excess over its floor.

    Attributes:
        prior_excess_s: Per arm and kind, the expected excess of an executed cycle over its
            floor before any cycle of that kind is done, s. The defaults are each arm's mean
            over a 2.7 m row (seeds 1 and 2, perception, ``--planning-time 0.5``), the same
            for both kinds: what sets the kinds apart is learnt from the row's own cycles.
            Priors measured per kind did worse (``docs/tuning.md``).
        prior_weight: How many executed cycles the prior counts as in the running mean.
    """

    prior_excess_s: Mapping[str, Mapping[str, float]] = field(
        default_factory=lambda: {
            "upper": {"direct": 0.45, "planned": 0.45},
            "lower": {"direct": 1.5, "planned": 1.5},
        }
    )
    prior_weight: float = 4.0


class CycleCostModel:
    """Cycle-time estimates of (fruit, arm) pairs at a stop (see the module docs)."""

    def __init__(
        self,
        robot: DualArmRobot,
        q_drop: Mapping[str, np.ndarray],
        limits: Mapping[str, JointLimits],
        motion: HarvestMotionParams,
        params: CycleCostParams | None = None,
    ) -> None:
        """Price cycles of ``robot``'s arms from their drop poses ``q_drop`` (rad)."""
        self.robot = robot
        self.q_drop = {a: np.asarray(q, dtype=float) for a, q in q_drop.items()}
        self.limits = dict(limits)
        self.motion = motion
        self.params = params or CycleCostParams()
        self._twist = {
            a: twist_duration_s(robot.arm(a), self.limits[a], motion) for a in self.q_drop
        }
        self._floors: dict[tuple[str, tuple[int, ...], int], float] = {}
        self._excess: dict[tuple[str, str], list[float]] = {}

    def floor_s(self, arm: str, centre_world: np.ndarray, radius_m: float) -> float:
        """Shortest possible cycle of a fruit (centre ``world`` m, radius m), s (``inf``: none)."""
        c = np.asarray(centre_world, dtype=float)
        key = (arm, tuple(int(v) for v in np.round(c * 1e4)), int(round(radius_m * 1e4)))
        if key not in self._floors:
            self._floors[key] = cycle_lower_bound_s(
                self.robot.arm(arm),
                c,
                float(radius_m),
                self.q_drop[arm],
                self.limits[arm],
                self.motion,
                twist_s=self._twist[arm],
            )
        return self._floors[key]

    def excess_s(self, arm: str, kind: str) -> float:
        """Expected cycle excess over the floor of ``arm``'s cycles of ``kind``, s."""
        p = self.params
        done = self._excess.get((arm, kind), [])
        prior = p.prior_excess_s[arm][kind] * p.prior_weight
        return (prior + sum(done)) / (p.prior_weight + len(done))

    def estimate_s(
        self, arm: str, centre_world: np.ndarray, radius_m: float, kind: str = "planned"
    ) -> float:
        """Estimated cycle time of a fruit by ``arm``, s (``inf``: no cycle exists).

        ``kind``: ``"direct"`` (a straight approach is expected) or ``"planned"``.
        """
        floor = self.floor_s(arm, centre_world, radius_m)
        return floor + self.excess_s(arm, kind) if math.isfinite(floor) else math.inf

    def learn(
        self, arm: str, centre_world: np.ndarray, radius_m: float, cycle_s: float, kind: str
    ) -> None:
        """Count one executed cycle of ``arm`` of ``kind`` (fruit as targeted, ``world`` m; s)."""
        floor = self.floor_s(arm, centre_world, radius_m)
        if math.isfinite(floor):
            self._excess.setdefault((arm, kind), []).append(max(0.0, float(cycle_s) - floor))

    def reset(self) -> None:
        """Forget the executed cycles (a new row); floors stay cached."""
        self._excess = {}
