"""plan() / Planner: every planner, walls, impossible problems, 12-D dual-arm, errors, seeds."""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest
from planning_support import at_pan, crude_capsules

from harvest_plan.exceptions import (
    InvalidGoalError,
    InvalidInputError,
    InvalidStartError,
    PlannerError,
)
from harvest_plan.planning.options import REQUIRED_PLANNERS, UNREPEATABLE_PLANNERS, PlanOptions
from harvest_plan.planning.planner import Planner, PlanStatus, plan
from harvest_plan.scene.scene import Scene


def _assert_valid_path(planner: Planner, joints, res, start, goal, scene=None, step_rad=0.005):
    """Solved, validated, from start to goal, and free at ``step_rad`` (default: half the
    joint step of the validation)."""
    assert res.success, res.message
    assert res.validated
    np.testing.assert_allclose(res.path[0], start, atol=1e-9)
    np.testing.assert_allclose(res.path[-1], goal, atol=1e-6)
    ok, msg, _ = planner.validate_path(joints, res.path, step_rad=step_rad, scene=scene)
    assert ok, msg
    assert not res.path.flags.writeable


@pytest.mark.parametrize("name", REQUIRED_PLANNERS)
def test_every_required_planner_solves_an_easy_problem(ur5_planner, name):
    start, goal = at_pan(-0.5), at_pan(0.5)
    res = ur5_planner.plan(
        "arm", start, goal, planner=name, time_limit_s=0.3, seed=1, scene=Scene(())
    )
    _assert_valid_path(ur5_planner, "arm", res, start, goal)
    assert res.planner == name and res.n_checks > 0 and np.isfinite(res.cost)


@pytest.mark.parametrize("name", ["BiTRRT", "RRTConnect"])
def test_a_wall_between_start_and_goal_is_planned_around(ur5_planner, wall, name):
    start, goal = at_pan(-1.0), at_pan(1.0)
    direct, _, _ = ur5_planner.validate_path("arm", np.stack([start, goal]), scene=wall)
    assert not direct  # the straight joint-space motion goes through the wall
    res = ur5_planner.plan("arm", start, goal, planner=name, time_limit_s=2.0, seed=2, scene=wall)
    _assert_valid_path(ur5_planner, "arm", res, start, goal, scene=wall)
    assert len(res.path) > 2


def plan_pan_past_the_wall(planner: Planner, wall: Scene, time_limit_s: float, **kw):
    """An impossible query: only the pan joint moves (-1 → 1 rad), the wall is in the way and
    the joint limits forbid going round."""
    return planner.plan(
        ["shoulder_pan_joint"],
        [-1.0],
        [1.0],
        planner="TRRT",
        time_limit_s=time_limit_s,
        seed=3,
        q_fixed=at_pan(-1.0),
        scene=wall,
        **kw,
    )


def test_an_impossible_problem_returns_no_solution(ur5_planner, wall):
    res = plan_pan_past_the_wall(ur5_planner, wall, 0.2)
    assert not res.success
    assert res.status in (PlanStatus.TIMEOUT, PlanStatus.APPROXIMATE_SOLUTION)
    if len(res.path):  # an approximate path still never enters the wall (pan 0)
        assert res.validated
        assert res.path[:, 0].max() < 0.0 or res.path[:, 0].min() > 0.0


def test_same_seed_same_path(ur5_planner, wall):
    start, goal = at_pan(-1.0), at_pan(1.0)
    problems = [
        ("BiTRRT", start, goal, wall),
        ("RRTConnect", start, goal, wall),
        ("TRRT", at_pan(-0.5), at_pan(0.5), Scene(())),
    ]
    for name, s, g, scene in problems:
        a = ur5_planner.plan("arm", s, g, planner=name, time_limit_s=2.0, seed=2, scene=scene)
        b = ur5_planner.plan("arm", s, g, planner=name, time_limit_s=2.0, seed=2, scene=scene)
        assert a.success and b.success, (name, a.message)
        np.testing.assert_array_equal(a.path, b.path)
        assert a.seed == b.seed == 2


# Planners that grow their trees on a grid over a projection of the state (STRIDE is one,
# but unrepeatable for another reason).
PROJECTION_PLANNERS = ["KPIECE1", "BKPIECE1", "LBKPIECE1", "SBL"]


@pytest.mark.parametrize("name", PROJECTION_PLANNERS)
def test_a_projection_planner_repeats_its_seeded_path(ur5_planner, wall, name):
    """OMPL's own default projection (a random linear one for > 2 joints) comes from an
    unseeded RNG: the core's projection must be the one the planner uses."""
    if name in UNREPEATABLE_PLANNERS:
        pytest.skip(f"{name} is documented as unrepeatable")
    start, goal = at_pan(-1.0), at_pan(1.0)
    a, b = (
        ur5_planner.plan("arm", start, goal, planner=name, time_limit_s=2.0, seed=4, scene=wall)
        for _ in range(2)
    )
    assert a.success and b.success, (name, a.message, b.message)
    assert len(a.path) > 2  # planned round the wall, not a straight line
    np.testing.assert_array_equal(a.path, b.path)


@pytest.mark.parametrize(
    "joints", [["shoulder_pan_joint"], ["shoulder_pan_joint", "wrist_1_joint"]]
)
def test_every_planner_plans_a_group_of_one_or_two_joints(ur5_planner, joints):
    """OMPL 1.5's identity projection, its default below 3 joints, aborted the process."""
    from harvest_plan.planning.options import available_planners

    q = ur5_planner.robot.neutral()
    idx = [ur5_planner.robot.model.getJointId(j) - 1 for j in joints]
    start = q[idx]
    goal = start + 0.4
    for name in available_planners():
        res = ur5_planner.plan(
            joints, start, goal, planner=name, time_limit_s=0.2, seed=0, q_fixed=q,
            scene=Scene(()),
        )  # fmt: skip
        assert res.success, (name, res.message)
        _assert_valid_path(ur5_planner, joints, res, start, goal)


def test_a_seeded_unrepeatable_planner_is_warned_about_once(ur5_planner, caplog):
    import harvest_plan.planning.planner as planner_module

    planner_module._warned_unrepeatable.discard("STRIDE")
    start, goal = at_pan(-0.5), at_pan(0.5)
    with caplog.at_level("WARNING", logger="harvest_plan.planning.planner"):
        for _ in range(2):
            ur5_planner.plan("arm", start, goal, planner="STRIDE", time_limit_s=0.3, seed=1,
                             scene=Scene(()))  # fmt: skip
    assert [r.getMessage() for r in caplog.records if "does not repeat" in r.getMessage()] == [
        "STRIDE: a seeded run does not repeat (OMPL draws part of its randomness from RNGs a "
        "query cannot seed); the seed is recorded but does not reproduce the path"
    ]
    assert "STRIDE" in UNREPEATABLE_PLANNERS and "TRRT" not in UNREPEATABLE_PLANNERS


# The joint step of the exact re-validation of every returned path, rad.
STEP = PlanOptions().validation_step_rad


def test_the_sweep_bound_catches_a_graze_the_joint_step_misses(ur5_planner, wall):
    """RRTConnect seed 4 round the wall: samples a joint step apart call its path free, but it
    grazes the wall between two of them (so do 3 of 32 seeded RRT / RRTConnect plans of this
    problem); samples a bounded sweep apart find it, and the exact replan avoids it."""
    start, goal = at_pan(-1.0), at_pan(1.0)
    runs = {
        sweep: ur5_planner.plan(
            "arm",
            start,
            goal,
            planner="RRTConnect",
            time_limit_s=2.0,
            seed=4,
            scene=wall,
            options=PlanOptions(max_sweep_m=sweep),
        )  # fmt: skip
        for sweep in (None, 0.005)
    }
    joint_step_only = runs[None]
    assert joint_step_only.validated and not joint_step_only.repaired
    assert not ur5_planner.validate_path("arm", joint_step_only.path, step_rad=STEP / 10,
                                         scene=wall)[0]  # fmt: skip
    ok, msg, _ = ur5_planner.validate_path("arm", joint_step_only.path, scene=wall,
                                           max_sweep_m=0.005)  # fmt: skip
    assert not ok and "between waypoints" in msg and "'wall'" in msg
    bounded = runs[0.005]
    pattern = r"between waypoints \d+ and \d+ \(samples 0.01 rad and 0.005 m of sweep apart\): "
    assert re.search(pattern + r".* vs scene object 'wall'", bounded.message), bounded.message
    assert bounded.repaired
    _assert_valid_path(ur5_planner, "arm", bounded, start, goal, scene=wall, step_rad=STEP / 10)


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def test_more_shortcut_rounds_never_lengthen_a_seeded_path(ur5_planner, wall):
    """Round one is the same for a seed; every later change is an accepted shortcut or a
    removed vertex, so more rounds can only shorten the path."""
    start, goal = at_pan(-1.0), at_pan(1.0)
    one, more = [], []
    for seed in range(6):
        for rounds, out in ((1, one), (4, more)):
            res = ur5_planner.plan(
                "arm",
                start,
                goal,
                planner="RRT",
                time_limit_s=2.0,
                seed=seed,
                scene=wall,
                # no sweep pass: a path it refuses is replanned, not simplified further
                options=PlanOptions(simplify_rounds=rounds, max_sweep_m=None),
            )
            _assert_valid_path(ur5_planner, "arm", res, start, goal, scene=wall)
            out.append(_length(res.path))
    assert all(m <= o + 1e-9 for m, o in zip(more, one, strict=True)), (one, more)
    assert sum(more) < sum(one)  # and here they do


def test_partial_shortcuts_cut_needless_joint_travel(ur5_planner, wall):
    """Around the wall the pan joint and the others must move together; OMPL's shortcuts keep
    every joint's swing that a shortcut of all joints would hit the wall without. One-joint
    shortcuts take those swings out, so the joints travel less in all."""
    start, goal = at_pan(-1.0), at_pan(1.0)
    travel = {}
    for attempts in (0, 20):
        travel[attempts] = []
        for seed in range(6):
            res = ur5_planner.plan(
                "arm", start, goal, planner="RRT", time_limit_s=2.0, seed=seed, scene=wall,
                options=PlanOptions(partial_shortcut_attempts=attempts),
            )  # fmt: skip
            _assert_valid_path(ur5_planner, "arm", res, start, goal, scene=wall)
            travel[attempts].append(float(np.abs(np.diff(res.path, axis=0)).sum()))
    shorter = sum(p < o - 1e-6 for p, o in zip(travel[20], travel[0], strict=True))
    assert shorter >= 3 and sum(travel[20]) < sum(travel[0]), travel


@pytest.mark.parametrize(
    "bad",
    [
        {"partial_shortcut_attempts": -1},
        {"partial_shortcut_attempts": 2.0},
        {"simplify_rounds": 0},
        {"simplify_rounds": 1.5},
        {"shortcut_attempts": 0},
        {"shortcut_range_ratio": 0.0},
        {"shortcut_range_ratio": 1.5},
    ],
)
def test_simplification_options_are_checked(bad):
    with pytest.raises(InvalidInputError, match=next(iter(bad))):
        PlanOptions(**bad)


def test_a_checks_budget_ends_a_seeded_run_at_the_same_point(ur5_planner, wall):
    # Impossible: only the budget can end it before 30 s.
    runs = [
        plan_pan_past_the_wall(ur5_planner, wall, 30.0, options=PlanOptions(max_checks=3000))
        for _ in range(2)
    ]
    for res in runs:
        assert not res.success and res.planning_time_s < 10.0
        assert 3000 <= res.n_checks <= 3000 + 200  # + the last motion check's states
    np.testing.assert_array_equal(runs[0].path, runs[1].path)
    assert runs[0].n_checks == runs[1].n_checks


def test_a_budget_it_never_reaches_changes_nothing(ur5_planner, wall):
    start, goal = at_pan(-1.0), at_pan(1.0)
    kw = {"planner": "RRTConnect", "seed": 4, "scene": wall, "time_limit_s": 10.0}
    free = ur5_planner.plan("arm", start, goal, **kw)
    capped = ur5_planner.plan("arm", start, goal, options=PlanOptions(max_checks=10**9), **kw)
    assert free.success and capped.success
    np.testing.assert_array_equal(free.path, capped.path)
    with pytest.raises(InvalidInputError, match="max_checks"):
        PlanOptions(max_checks=0)


def test_planning_releases_the_gil_and_threads_are_independent(ur5_planner, wall):
    start, goal = at_pan(-1.0), at_pan(1.0)
    # The result must not depend on the clock: simplification ends by its rounds, not by a
    # time budget that a loaded machine could exhaust.
    opts = PlanOptions(simplify_time_limit_s=120.0)

    def plan(s: int) -> np.ndarray:
        res = ur5_planner.plan(
            "arm", start, goal, planner="RRTConnect", seed=s, scene=wall, options=opts,
            time_limit_s=60.0,
        )  # fmt: skip
        return res.path

    serial = [plan(s) for s in (11, 12)]
    results: dict[int, np.ndarray] = {}
    ticks = []

    def work(s: int) -> None:
        results[s] = plan(s)

    threads = [threading.Thread(target=work, args=(s,)) for s in (11, 12)]
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        ticks.append(1)  # Python code runs while both threads plan
        time.sleep(0.001)
    for t in threads:
        t.join()
    np.testing.assert_array_equal(results[11], serial[0])
    np.testing.assert_array_equal(results[12], serial[1])
    assert len(ticks) > 0


def test_trrt_clearance_objective_is_configurable(ur5_planner, wall):
    start, goal = at_pan(-1.0), at_pan(1.0)
    res = ur5_planner.plan(
        "arm",
        start,
        goal,
        planner="BiTRRT",
        seed=5,
        scene=wall,
        time_limit_s=10.0,  # about the objective, not speed: room for a loaded machine
        options=PlanOptions(clearance_safe_m=0.1, clearance_weight=2.0),
        init_temperature=50.0,
        range=0.5,
    )
    assert res.success and res.objective == "clearance"
    length = ur5_planner.plan(
        "arm",
        start,
        goal,
        planner="BiTRRT",
        seed=5,
        scene=wall,
        time_limit_s=10.0,
        options=PlanOptions(objective="path_length"),
    )
    assert length.success and length.objective == "path_length"


def test_errors_say_what_to_change(ur5_planner, ur5, wall):
    good = at_pan(-1.0)
    with pytest.raises(InvalidInputError, match="6 values"):
        ur5_planner.plan("arm", good[:5], good)
    with pytest.raises(InvalidInputError, match="NaN"):
        ur5_planner.plan("arm", good, np.full(6, np.nan))
    with pytest.raises(InvalidStartError, match="outside its limits"):
        ur5_planner.plan("arm", np.r_[7.0, good[1:]], good)
    blocked = at_pan(0.0)
    with pytest.raises(InvalidGoalError, match="collision.*wall"):
        ur5_planner.plan("arm", good, blocked, scene=wall)
    with pytest.raises(InvalidStartError, match="collision"):
        ur5_planner.plan("arm", blocked, good, scene=wall)
    with pytest.raises(PlannerError, match="valid planners:.*TRRT"):
        ur5_planner.plan("arm", good, at_pan(1.0), planner="NoSuchPlanner")
    with pytest.raises(PlannerError, match="valid parameters:.*goal_bias"):
        ur5_planner.plan("arm", good, at_pan(1.0), planner="RRT", not_a_param=1)
    with pytest.raises(InvalidInputError, match="collision must be"):
        ur5_planner.plan("arm", good, at_pan(1.0), collision="meshes")


def test_plan_function_works_for_a_plain_urdf_robot(ur5):
    res = plan(ur5, "arm", None, at_pan(-0.5), at_pan(0.5), seed=1, collision="exact")
    assert res.success and res.collision == "exact"


def test_fast_path_that_fails_exact_validation_is_replanned(ur5, ur5_planner, wall):
    # A "fast" model that misses the wrist entirely: tiny capsules, so its paths cut corners.
    from planning_support import Capsule, CrudeCapsules

    tiny = CrudeCapsules(
        tuple(
            Capsule(c.link_name, c.T_link_capsule, 1e-3, 1e-3) for c in crude_capsules(ur5).capsules
        )
    )
    sloppy = Planner(ur5, capsules=tiny)
    start, goal = at_pan(-1.0), at_pan(1.0)
    res = sloppy.plan("arm", start, goal, planner="RRTConnect", seed=3, scene=wall)
    assert res.validated == res.success
    if res.repaired:
        assert "failed exact validation" in res.message
    if res.success:
        ok, msg, _ = ur5_planner.validate_path("arm", res.path, scene=wall)
        assert ok, msg


# ----------------------------------------------------------------------------- dual arm, 12-D
@pytest.fixture(scope="module")
def dual_planner(dual_arm):
    return Planner(dual_arm, capsules=crude_capsules(dual_arm))


def _free_12d(planner: Planner, rng: np.random.Generator) -> np.ndarray:
    both = planner.robot.groups["both"]
    lo, hi = np.maximum(both.lower, -np.pi), np.minimum(both.upper, np.pi)
    for _ in range(2000):
        q = rng.uniform(lo, hi)
        if planner.is_free(planner.robot.full_configuration(both, q)):
            return q
    pytest.fail("no free 12-D configuration in 2000 samples")


def _arms_touching_12d(planner: Planner, rng: np.random.Generator) -> np.ndarray:
    """A 12-D configuration whose only contact is between the two arms."""
    both = planner.robot.groups["both"]
    lo, hi = np.maximum(both.lower, -np.pi), np.minimum(both.upper, np.pi)
    for _ in range(5000):
        q = rng.uniform(lo, hi)
        full = planner.robot.full_configuration(both, q)
        pairs = planner.robot.colliding_link_pairs(full)
        if pairs and all(
            {a.split("_")[0], b.split("_")[0]} == {"upper", "lower"} for a, b in pairs
        ):
            return q
    pytest.fail("no arm-arm-only contact in 5000 samples")


def test_12d_planning_refuses_states_where_the_arms_touch(dual_planner, dual_arm):
    rng = np.random.default_rng(0)
    touching = _arms_touching_12d(dual_planner, rng)
    free = _free_12d(dual_planner, rng)
    with pytest.raises(InvalidStartError, match="upper_.*lower_|lower_.*upper_"):
        dual_planner.plan("both", touching, free, collision="exact")
    with pytest.raises(InvalidGoalError, match="upper_.*lower_|lower_.*upper_"):
        dual_planner.plan("both", free, touching, collision="exact")
    # Arm-arm pairs are part of the active pairs the 12-D validity check uses.
    active = dual_planner.exact_link_pairs
    assert any({a.split("_")[0], b.split("_")[0]} == {"upper", "lower"} for a, b in active)


def test_12d_path_is_free_of_arm_contact(dual_planner, dual_arm):
    rng = np.random.default_rng(1)
    start, goal = _free_12d(dual_planner, rng), _free_12d(dual_planner, rng)
    res = dual_planner.plan(
        "both", start, goal, planner="RRTConnect", time_limit_s=3.0, seed=1, collision="exact"
    )
    assert res.path.shape[1] == 12
    assert res.success, res.message
    both = dual_arm.groups["both"]
    # Independent check on the Python side (pinocchio, exact meshes) every 0.01 rad.
    for a, b in zip(res.path[:-1], res.path[1:], strict=True):
        n = int(np.ceil(np.abs(b - a).max() / 0.01))
        for t in np.linspace(0.0, 1.0, n + 1):
            assert not dual_arm.in_collision(dual_arm.full_configuration(both, a + t * (b - a)))


def test_one_arm_plans_with_the_other_arm_fixed(dual_planner, dual_arm):
    up = dual_arm.groups["upper"]
    q_fixed = dual_arm.neutral()
    rng = np.random.default_rng(4)
    pts = []
    while len(pts) < 2:
        q = q_fixed.copy()
        q[up.q_indices] = rng.uniform(np.maximum(up.lower, -np.pi), np.minimum(up.upper, np.pi))
        if dual_planner.is_free(q):
            pts.append(q[up.q_indices].copy())
    res = dual_planner.plan(
        "upper",
        pts[0],
        pts[1],
        planner="TRRT",
        time_limit_s=3.0,
        seed=2,
        collision="exact",
        q_fixed=q_fixed,
    )
    assert res.success, res.message
    assert res.path.shape[1] == 6


def test_goal_pose_is_solved_with_ik(dual_planner, dual_arm):
    up = dual_arm.groups["upper"]
    q_fixed = dual_arm.neutral()
    rng = np.random.default_rng(6)
    pts = []
    while len(pts) < 2:
        q = q_fixed.copy()
        q[up.q_indices] = rng.uniform(np.maximum(up.lower, -np.pi), np.minimum(up.upper, np.pi))
        if dual_planner.is_free(q):
            pts.append(q)
    T_goal = dual_arm.frame_pose("upper_tool0", pts[1])
    res = dual_planner.plan(
        "upper",
        pts[0][up.q_indices],
        T_goal,
        planner="RRTConnect",
        time_limit_s=3.0,
        seed=1,
        collision="exact",
        q_fixed=q_fixed,
    )
    assert res.success, res.message
    reached = dual_arm.full_configuration(up, res.path[-1], q_fixed)
    np.testing.assert_allclose(dual_arm.frame_pose("upper_tool0", reached), T_goal, atol=1e-6)
    with pytest.raises(InvalidInputError, match="arm group"):
        dual_planner.plan("both", np.zeros(12), T_goal)
