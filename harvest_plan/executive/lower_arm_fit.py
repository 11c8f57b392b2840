"""Fitting a lower-arm cycle into the upper arm's timeline (the upper arm has priority).

Each lower-arm cycle was planned with the upper arm parked at its drop pose. If the swept
volumes of the two arms over the cycle's time window (axis-aligned boxes around the link
frame origins, ``world``, inflated by ``swept_margin_m``) overlap, the two arms are checked
against each other in time (exact meshes, at every time sample of either arm); on contact
the lower arm waits until the upper arm's segment at the contact ends. Times in s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from harvest_plan.executive.arm_configuration import configurations_at
from harvest_plan.executive.backend import PlanningBackend
from harvest_plan.executive.cycle import Cycle
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.planning.timing import hold
from harvest_plan.robot.dual_arm import DualArmRobot

__all__ = ["LowerArmFit", "LowerArmFitter"]


@dataclass(frozen=True)
class LowerArmFit:
    """Where a lower-arm cycle fits.

    Attributes:
        cycle: The cycle, or ``None`` when it never fits (skipped).
        t0_s: Its start time, s (after any delays).
        n_delays: Times it was delayed.
        overlapped: The swept volumes of the two arms overlapped at least once.
        reason: Why it was skipped (empty when it fits).
    """

    cycle: Cycle | None
    t0_s: float
    n_delays: int
    overlapped: bool
    reason: str


class LowerArmFitter:
    """Delays lower-arm cycles until they never meet the upper arm."""

    def __init__(
        self,
        robot: DualArmRobot,
        params: ExecutiveParams,
        q_drop: Mapping[str, np.ndarray],
        switch: SceneSwitch,
        robot_backend: PlanningBackend | None = None,
    ) -> None:
        """Set up the fitter.

        Args:
            robot: The dual-arm robot.
            params: Executive parameters (margins, steps, delays).
            q_drop: Per arm, its drop pose (6,), rad (where the lower arm waits).
            switch: The shared backend (switched to an empty scene for the arm–arm checks
                when ``robot_backend`` is ``None``).
            robot_backend: Checker with an empty scene for the arm–arm checks.
        """
        self.robot = robot
        self.params = params
        self.q_drop = q_drop
        self.switch = switch
        self.robot_backend = robot_backend

    def fit(self, cycle: Cycle, t0_s: float, upper: ArmTimeline) -> LowerArmFit:
        """Delay a lower-arm cycle, ready at ``t0_s``, s, until it never meets ``upper``.

        The cycle was planned with the upper arm parked, so only the arm–arm contacts in
        time can invalidate it: the lower arm (waiting at its drop pose, where the upper arm
        planned around it) starts when the upper arm's segment at the first contact ends
        (at least 0.25 s later), at most ``max_lower_delays`` times; after that it waits
        until the upper arm's timeline ends (the upper arm is then parked at its drop pose,
        the situation the cycle was planned in), and is checked once more there.
        """
        p = self.params
        overlapped = False
        t0 = t0_s
        n_delay = 0
        while True:
            cand = self.cycle_timeline("lower", cycle, t0)
            t1 = cand.end_s
            t_hit = None
            if self.swept_overlap(cand, upper, t0, t1):
                overlapped = True
                t_hit = self.first_arm_contact(cand, upper, t0, t1)
            if t_hit is None:
                return LowerArmFit(cycle, t0, n_delay, overlapped, "")
            if t0 >= upper.end_s:
                break
            if n_delay < p.max_lower_delays:
                seg_end = [s.t1_s for s in upper.segments if s.t0_s <= t_hit <= s.t1_s]
                t0 = max(max(seg_end) if seg_end else t_hit, t0 + 0.25)
            else:
                t0 = max(t0, upper.end_s)
            n_delay += 1
        reason = "meets the upper arm even after the upper arm has finished and parked"
        return LowerArmFit(None, t0, n_delay, overlapped, reason)

    def cycle_timeline(self, arm: str, cycle: Cycle, t0_s: float) -> ArmTimeline:
        """A timeline of ``arm`` at its drop pose until ``t0_s``, s, then ``cycle``."""
        tl = ArmTimeline(arm, self.q_drop[arm])
        tl.append(hold(self.q_drop[arm], 0.0), "wait", None, t0_s)
        cycle.append_to(tl, t0_s)
        return tl

    def link_boxes(self, tl: ArmTimeline, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Box ``(lo (3,), hi (3,))`` around the arm's link origins over times ``t`` (world, m)."""
        import pinocchio as pin

        model = self.robot.model
        data = model.createData()
        q = configurations_at(self.robot, {tl.arm: tl}, t)
        pts: list[np.ndarray] = []
        frames = [f for f in range(model.nframes) if model.frames[f].name.startswith(f"{tl.arm}_")]
        for qk in q:
            pin.framesForwardKinematics(model, data, qk)
            oMf = data.oMf
            pts.append(np.array([oMf[f].translation for f in frames]))  # copied before the next q
        arr = np.vstack(pts)
        return arr.min(axis=0), arr.max(axis=0)

    def swept_overlap(self, a: ArmTimeline, b: ArmTimeline, t0: float, t1: float) -> bool:
        """Whether the inflated link boxes of two arms over ``[t0, t1]``, s, overlap."""
        t = np.linspace(t0, t1, max(2, int((t1 - t0) / 0.05)))
        lo_a, hi_a = self.link_boxes(a, t)
        lo_b, hi_b = self.link_boxes(b, t)
        m = self.params.swept_margin_m
        return bool(np.all(lo_a - m <= hi_b + m) and np.all(lo_b - m <= hi_a + m))

    def _robot_checker(self) -> PlanningBackend:
        """The checker of the robot alone (no scene objects)."""
        if self.robot_backend is not None:
            if self.robot_backend is self.switch.backend:
                self.switch.forget()
            return self.robot_backend
        self.switch.use_robot_only()
        return self.switch.backend

    def first_arm_contact(
        self, lower: ArmTimeline, upper: ArmTimeline, t0: float, t1: float
    ) -> float | None:
        """First time in ``[t0, t1]``, s, at which the two arms touch (exact), or ``None``."""
        p = self.params
        t = np.union1d(
            lower.sample_times(t0, t1, p.validation_step_rad, p.twist_audit_step_rad),
            upper.sample_times(t0, t1, p.validation_step_rad, p.twist_audit_step_rad),
        )
        q = configurations_at(self.robot, {"lower": lower, "upper": upper}, t)
        free = self._robot_checker().is_free(q)
        bad = np.nonzero(~free)[0]
        return float(t[bad[0]]) if bad.size else None
