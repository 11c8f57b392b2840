from __future__ import annotations

import math

import numpy as np
import pytest

from harvest_plan.executive.arm_configuration import ARMS
from harvest_plan.executive.cycle_cost import CycleCostModel, CycleCostParams
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.stop_planner import cycle_lower_bound_s
from harvest_plan.harvest.motion import with_twist_start
from harvest_plan.planning.timing import JointLimits
from harvest_plan.robot.dual_arm import DualArmRobot

NEAR = np.array([0.0, 0.6, 1.5])  # a UR5 fruit near its drop pose
FAR = np.array([0.35, 0.75, 1.25])  # a UR5 fruit farther from it


@pytest.fixture(scope="module")
def model(dual_arm: DualArmRobot) -> CycleCostModel:
    p = ExecutiveParams()
    limits = {a: JointLimits.from_group(dual_arm.groups[a], p.acceleration_rad_s2) for a in ARMS}
    q_drop = {
        a: with_twist_start(dual_arm.home()[dual_arm.arm(a).group.q_indices], dual_arm.arm(a))
        for a in ARMS
    }
    prior = CycleCostParams(
        prior_excess_s={
            "upper": {"direct": 0.25, "planned": 0.5},
            "lower": {"direct": 0.5, "planned": 1.5},
        },
        prior_weight=2.0,
    )
    return CycleCostModel(dual_arm, q_drop, limits, p.motion, prior)


def test_an_estimate_is_the_cycle_floor_plus_the_arm_s_prior_excess(model) -> None:
    model.reset()
    floor = cycle_lower_bound_s(
        model.robot.arm("upper"),
        NEAR,
        0.04,
        model.q_drop["upper"],
        model.limits["upper"],
        model.motion,
    )
    assert model.floor_s("upper", NEAR, 0.04) == pytest.approx(floor, abs=1e-9)
    assert model.estimate_s("upper", NEAR, 0.04) == pytest.approx(floor + 0.5, abs=1e-9)
    assert model.estimate_s("upper", NEAR, 0.04, "direct") == pytest.approx(floor + 0.25)
    # Fruit differ: a farther fruit costs more, which one constant per arm cannot say.
    assert model.estimate_s("upper", FAR, 0.04) > model.estimate_s("upper", NEAR, 0.04) + 0.1
    # No grasp at all: no estimate either.
    assert math.isinf(model.estimate_s("upper", np.array([0.0, 5.0, 1.5]), 0.04))


def test_executed_cycles_move_the_excess_from_the_prior(model) -> None:
    model.reset()
    floor = model.floor_s("lower", np.array([0.2, 0.75, 0.8]), 0.04)
    assert math.isfinite(floor)
    for _ in range(2):
        model.learn("lower", np.array([0.2, 0.75, 0.8]), 0.04, floor + 3.5, "planned")
    # (1.5 × 2 prior cycles + 3.5 × 2 executed) / 4
    assert model.excess_s("lower", "planned") == pytest.approx(2.5)
    # The other kind and the other arm keep their own.
    assert model.excess_s("lower", "direct") == pytest.approx(0.5)
    assert model.excess_s("upper", "planned") == pytest.approx(0.5)
    model.reset()
    assert model.excess_s("lower", "planned") == pytest.approx(1.5)
