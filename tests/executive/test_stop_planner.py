from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.stop_planner import (
    Option,
    assignment_lower_bound_s,
    brute_force_assignment_s,
    cycle_lower_bound_s,
    grasp_ik_solutions,
    plan_stops,
    trapezoid_time_s,
)
from harvest_plan.harvest.motion import plan_harvest_motion, twist_duration_s, with_twist_start
from harvest_plan.planning.timing import JointLimits, time_parameterize
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.ik import nearest_equivalent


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
def test_the_bound_is_the_integral_optimum_and_never_above_it(seed) -> None:
    rng = np.random.default_rng(seed)
    opts = _random_options(rng, int(rng.integers(1, 6)), int(rng.integers(1, 4)))
    n_stops = 1 + max(o.stop for v in opts.values() for o in v)
    bound = assignment_lower_bound_s(opts, n_stops)
    best = brute_force_assignment_s(opts, n_stops)
    assert bound <= best + 1e-9
    # HiGHS proves the integral optimum on these (the LP relaxation alone is often lower).
    assert bound >= best * (1.0 - 1e-4) - 1e-6


def test_the_integral_bound_beats_the_lp_relaxation() -> None:
    # Three equal fruit, both arms, one stop: the LP splits them 1.5/1.5 (15 s), the
    # integral optimum puts two on one arm (20 s).
    opts = {f"f{i}": [Option(0, "upper", 10.0), Option(0, "lower", 10.0)] for i in range(3)}
    assert assignment_lower_bound_s(opts, 1) == pytest.approx(20.0, rel=1e-5)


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


def _merged_bound(info, centre, radius, q_drop, lim, mp) -> float:
    """The previous, looser bound: twist + 2 × the straight move drop → grasp (joints 1-5)."""
    best = math.inf
    for q in grasp_ik_solutions(info, centre, radius, mp):
        q = nearest_equivalent(
            with_twist_start(q, info, mp.twist_joint_margin_rad),
            q_drop,
            info.group.lower,
            info.group.upper,
        )
        if np.isnan(q).any():
            continue
        d = (q - q_drop)[:5]
        t = trapezoid_time_s(d, lim.velocity_rad_s[:5], lim.acceleration_rad_s2[:5])
        best = min(best, float(t.max()))
    return twist_duration_s(info, lim, mp) + 2.0 * best


@pytest.mark.parametrize("arm", ["upper", "lower"])
def test_the_cycle_bound_is_below_the_task_s_timed_cycle_and_tighter_than_merging(arm) -> None:
    robot = DualArmRobot.default()
    p = ExecutiveParams()
    info = robot.arm(arm)
    lim = JointLimits.from_group(robot.groups[arm], p.acceleration_rad_s2)
    q_drop = with_twist_start(robot.home()[info.group.q_indices], info)
    fruit = [(0.0, 0.6, 1.5), (0.2, 0.7, 1.4), (-0.2, 0.65, 1.3)]
    if arm == "lower":
        fruit = [(0.2, 0.75, 0.8), (-0.2, 0.75, 0.85), (0.0, 0.8, 0.7)]
    n = 0
    for c in fruit:
        centre, r = np.array(c), 0.04
        lb = cycle_lower_bound_s(info, centre, r, q_drop, lim, p.motion)
        assert math.isfinite(lb)
        # The cycle the executive would run with straight approach and drop moves (toppra).
        motion, why = plan_harvest_motion(
            info, centre, r, q_drop, lambda path, allowed: (True, ""), p.motion, lim
        )
        assert motion is not None, why
        approach = time_parameterize(np.stack([q_drop, motion.q_pregrasp]), lim, "linear")
        drop = time_parameterize(np.stack([motion.q_retreat, q_drop]), lim, "linear")
        cycle = (
            approach.duration_s
            + motion.insertion.duration_s
            + motion.twist.duration_s
            + motion.retreat.duration_s
            + drop.duration_s
        )
        assert lb <= cycle + 1e-3, (c, lb, cycle)
        assert lb > _merged_bound(info, centre, r, q_drop, lim, p.motion) + 0.05
        n += 1
    assert n == 3


def test_a_rejected_grasp_is_no_candidate() -> None:
    robot = DualArmRobot.default()
    p = ExecutiveParams()
    info = robot.arm("upper")
    lim = JointLimits.from_group(robot.groups["upper"], p.acceleration_rad_s2)
    q_drop = with_twist_start(robot.home()[info.group.q_indices], info)
    c = np.array([0.0, 0.6, 1.5])
    free_lb = cycle_lower_bound_s(info, c, 0.04, q_drop, lim, p.motion)
    assert math.isinf(cycle_lower_bound_s(info, c, 0.04, q_drop, lim, p.motion, lambda q: False))
    assert cycle_lower_bound_s(info, c, 0.04, q_drop, lim, p.motion, lambda q: True) == free_lb
    # Rejecting the grasps with a positive shoulder pan leaves only worse candidates.
    some = cycle_lower_bound_s(info, c, 0.04, q_drop, lim, p.motion, lambda q: np.sin(q[0]) < 0)
    assert some >= free_lb


def test_a_node_limited_search_is_reproducible_and_its_bound_stays_below() -> None:
    rng = np.random.default_rng(3)
    opts = _random_options(rng, 14, 4)
    plans = [plan_stops(opts, 4, 0.0, forced_open=range(4), node_limit=3) for _ in range(2)]
    assert plans[0].assignment == plans[1].assignment
    assert plans[0].objective_s == plans[1].objective_s
    cut = assignment_lower_bound_s(opts, 4, node_limit=1)
    full = assignment_lower_bound_s(opts, 4)
    assert cut <= full + 1e-9
    assert full <= plans[0].objective_s + 1e-6  # every assignment lasts at least the bound
    for bad in (0, -2, 1.5, True):
        with pytest.raises(InvalidInputError, match="node_limit"):
            plan_stops(opts, 4, 0.0, node_limit=bad)
