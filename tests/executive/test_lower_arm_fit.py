"""Fitting a lower-arm cycle into the upper arm's timeline: delays, then waiting it out."""

from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.executive.arm_configuration import full_configuration
from harvest_plan.executive.executive import ExecutiveParams, PlannerBackend
from harvest_plan.executive.lower_arm_fit import LowerArmFitter
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.planning.timing import hold
from harvest_plan.scene.scene import Scene


class _HoldCycle:
    """Stands in for a :class:`~harvest_plan.executive.cycle.Cycle`: one still segment."""

    def __init__(self, q: np.ndarray, duration_s: float) -> None:
        self.q, self.duration_s = q, duration_s

    def append_to(self, tl: ArmTimeline, t0_s: float) -> float:
        tl.append(hold(self.q, self.duration_s), "twist", "fruit", t0_s)
        return tl.end_s


def _meeting_pair(dual_arm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded search: upper q that touches a lower q, and a parked upper q that does not."""
    home = dual_arm.home()
    up, low = dual_arm.groups["upper"], dual_arm.groups["lower"]
    q_park_up = home[up.q_indices]
    rng = np.random.default_rng(3)
    for _ in range(20_000):
        q_low = rng.uniform(low.lower, low.upper)
        q_up = rng.uniform(up.lower, up.upper)
        parked = full_configuration(dual_arm, "upper", q_park_up, q_low)
        alone_up = full_configuration(dual_arm, "upper", q_up, home[low.q_indices])
        both = full_configuration(dual_arm, "upper", q_up, q_low)
        if (
            not dual_arm.in_collision(parked)
            and not dual_arm.in_collision(alone_up)
            and dual_arm.in_collision(both)
        ):
            return q_up, q_low, q_park_up
    raise AssertionError("no meeting pair found")


@pytest.fixture(scope="module")
def fitter_parts(dual_arm):
    backend = PlannerBackend(dual_arm)
    backend.set_scene(Scene(()))
    q_up, q_low, q_park = _meeting_pair(dual_arm)
    upper = ArmTimeline("upper", q_park)
    for k in range(6):  # six 2 s segments at the meeting pose, then parked again
        upper.append(hold(q_up, 2.0), "twist", f"fruit_{k}", upper.end_s)
    upper.append(hold(q_park, 0.5), "drop", "fruit_5", upper.end_s)
    return backend, q_low, q_park, upper


def _fitter(dual_arm, backend, q_park, q_low, max_delays: int) -> LowerArmFitter:
    params = ExecutiveParams(max_lower_delays=max_delays)
    q_drop = {"upper": q_park, "lower": q_low}
    return LowerArmFitter(dual_arm, params, q_drop, SceneSwitch(backend), backend)


def test_a_blocked_cycle_waits_for_the_upper_arm_to_finish(dual_arm, fitter_parts) -> None:
    backend, q_low, q_park, upper = fitter_parts
    fit = _fitter(dual_arm, backend, q_park, q_low, max_delays=2).fit(
        _HoldCycle(q_low, 1.0), 0.0, upper
    )
    assert fit.cycle is not None and fit.overlapped and fit.reason == ""
    # Two short delays (to the end of the 2 s segments at the contact), then the end.
    assert fit.n_delays == 3
    assert fit.t0_s == pytest.approx(upper.end_s)


def test_short_delays_suffice_when_the_upper_arm_moves_away(dual_arm, fitter_parts) -> None:
    backend, q_low, q_park, upper = fitter_parts
    fitter = _fitter(dual_arm, backend, q_park, q_low, max_delays=8)
    fit = fitter.fit(_HoldCycle(q_low, 1.0), 0.0, upper)
    assert fit.cycle is not None
    assert fit.t0_s >= 12.0 - 1e-9  # not before the last meeting segment ends
    assert fit.t0_s <= upper.end_s + 1e-9


def test_a_cycle_that_meets_the_parked_upper_arm_is_skipped(dual_arm, fitter_parts) -> None:
    backend, q_low, q_park, upper = fitter_parts
    q_up_meeting = upper.segments[0].trajectory.end
    parked_in_the_way = ArmTimeline("upper", q_up_meeting)
    parked_in_the_way.append(hold(q_up_meeting, 1.0), "drop", "fruit_0", 0.0)
    fit = _fitter(dual_arm, backend, q_up_meeting, q_low, max_delays=1).fit(
        _HoldCycle(q_low, 1.0), 0.0, parked_in_the_way
    )
    assert fit.cycle is None
    assert "after the upper arm has finished" in fit.reason
