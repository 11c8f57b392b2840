from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.stop_planner import (
    Option,
    assignment_lower_bound_s,
    brute_force_assignment_s,
    cycle_lower_bound_s,
    plan_stops,
    trapezoid_time_s,
)
from harvest_plan.harvest.motion import twist_duration_s
from harvest_plan.planning.timing import JointLimits, time_parameterize
from harvest_plan.robot.dual_arm import DualArmRobot


def _random_options(rng: np.random.Generator, n_fruit: int, n_stops: int):
    out = {}
    for f in range(n_fruit):
        pairs = [(s, a) for s in range(n_stops) for a in ("upper", "lower")]
        k = int(rng.integers(1, len(pairs) + 1))
        chosen = rng.choice(len(pairs), size=k, replace=False)
        out[f"f{f}"] = [
            Option(pairs[i][0], pairs[i][1], float(rng.uniform(5.0, 15.0))) for i in chosen
        ]
    return out


@pytest.mark.parametrize("seed", range(25))
def test_the_lp_bound_never_exceeds_the_brute_force_optimum(seed) -> None:
    rng = np.random.default_rng(seed)
    opts = _random_options(rng, int(rng.integers(1, 6)), int(rng.integers(1, 4)))
    n_stops = 1 + max(o.stop for v in opts.values() for o in v)
    lp = assignment_lower_bound_s(opts, n_stops)
    best = brute_force_assignment_s(opts, n_stops)
    assert lp <= best + 1e-9
    assert lp >= 0.5 * best - 1e-9  # and it is not trivially weak (two arms)


def test_the_milp_covers_every_fruit_and_balances_the_arms() -> None:
    # Four fruit all reachable by both arms from stop 0; stop 1 reaches nothing new.
    opts = {f"f{i}": [Option(0, "upper", 10.0), Option(0, "lower", 10.0)] for i in range(4)}
    opts["g"] = [Option(1, "upper", 10.0)]
    plan = plan_stops(opts, 2, 3.0, forced_open=[0])
    assert set(plan.assignment) == set(opts)
    assert plan.open_stops == (0, 1)
    arms0 = [a for k, (s, a) in plan.assignment.items() if s == 0]
    assert arms0.count("upper") == arms0.count("lower") == 2  # balanced: 20 s, not 40 s
    assert plan.objective_s == pytest.approx(20.0 + 10.0 + 2 * 3.0)


def test_the_milp_prefers_fewer_stops_when_the_arms_balance_anyway() -> None:
    opts = {
        "a": [Option(0, "upper", 10.0), Option(1, "upper", 10.0)],
        "b": [Option(1, "lower", 10.0), Option(2, "lower", 10.0)],
    }
    plan = plan_stops(opts, 3, 5.0)
    assert plan.open_stops == (1,)


def test_trapezoid_time_is_the_rest_to_rest_minimum_and_subadditive() -> None:
    v, a = 1.0, 2.0
    assert trapezoid_time_s(np.array(0.0), v, a) == 0.0
    assert trapezoid_time_s(np.array(2.0), v, a) == pytest.approx(2.0 + 0.5)
    assert trapezoid_time_s(np.array(0.125), v, a) == pytest.approx(0.5)
    for d1, d2 in itertools.product([0.05, 0.3, 1.0, 3.0], repeat=2):
        both = trapezoid_time_s(np.array(d1 + d2), v, a)
        assert trapezoid_time_s(np.array(d1), v, a) + trapezoid_time_s(np.array(d2), v, a) >= both
    # toppra's time-optimal rest-to-rest line is never faster than the bound.
    lim = JointLimits(np.full(6, v), np.full(6, a))
    for d in (0.1, 0.5, 2.0):
        traj = time_parameterize(np.array([np.zeros(6), np.full(6, d)]), lim, "linear")
        assert traj.duration_s >= float(trapezoid_time_s(np.array(d), v, a)) - 1e-3


def test_a_cycle_bound_is_the_twist_plus_the_joint_moves() -> None:
    robot = DualArmRobot.default()
    p = ExecutiveParams()
    info = robot.arm("upper")
    lim = JointLimits.from_group(robot.groups["upper"], p.acceleration_rad_s2)
    q_drop = robot.home()[info.group.q_indices]
    lb = cycle_lower_bound_s(info, np.array([0.0, 0.6, 1.5]), 0.045, q_drop, lim, p.motion)
    twist = twist_duration_s(info, lim, p.motion)
    assert twist < lb < twist + 10.0
    far = cycle_lower_bound_s(info, np.array([0.0, 5.0, 1.5]), 0.045, q_drop, lim, p.motion)
    assert math.isinf(far)
