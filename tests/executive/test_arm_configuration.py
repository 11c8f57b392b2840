from __future__ import annotations

import numpy as np

from harvest_plan.executive.arm_configuration import (
    ARMS,
    configurations_at,
    full_configuration,
    other_arm,
)
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.planning.timing import hold


def test_other_arm() -> None:
    assert ARMS == ("upper", "lower")
    assert other_arm("upper") == "lower" and other_arm("lower") == "upper"


def test_full_configuration_places_each_arm(dual_arm) -> None:
    qu, ql = np.full(6, 0.1), np.full(6, -0.2)
    q = full_configuration(dual_arm, "upper", qu, ql)
    np.testing.assert_allclose(q[dual_arm.groups["upper"].q_indices], qu)
    np.testing.assert_allclose(q[dual_arm.groups["lower"].q_indices], ql)
    np.testing.assert_allclose(full_configuration(dual_arm, "lower", ql, qu), q)


def test_configurations_at_follows_the_timelines(dual_arm) -> None:
    tl = ArmTimeline("lower", np.zeros(6))
    tl.append(hold(np.full(6, 0.3), 1.0), "wait", None, 0.5)
    t = np.array([0.0, 1.0])
    q = configurations_at(dual_arm, {"lower": tl}, t)
    assert q.shape == (2, dual_arm.model.nq)
    np.testing.assert_allclose(q[:, dual_arm.groups["lower"].q_indices], tl.q_at(t))
    neutral = dual_arm.neutral()[dual_arm.groups["upper"].q_indices]
    np.testing.assert_allclose(q[:, dual_arm.groups["upper"].q_indices], [neutral, neutral])
