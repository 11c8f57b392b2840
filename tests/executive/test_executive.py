from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from harvest_plan.executive.arm_configuration import full_configuration
from harvest_plan.executive.cycle_planner import CyclePlanner
from harvest_plan.executive.executive import (
    ExecutiveParams,
    HarvestExecutive,
    PlannerBackend,
    Target,
)
from harvest_plan.harvest.motion import plan_harvest_motion
from harvest_plan.scene.scene import Box, Scene, Sphere

# Free-space fruit each arm can reach from below, one out of reach, one inside a box.
FRUIT = {
    "fruit_0": ((0.0, 0.70, 1.50), 0.045),
    "fruit_1": ((0.2, 0.72, 1.45), 0.045),
    "fruit_2": ((0.2, 0.75, 0.80), 0.040),
    "fruit_3": ((-0.2, 0.75, 0.85), 0.040),
    "fruit_far": ((0.0, 3.0, 1.0), 0.040),
    "fruit_boxed": ((-0.25, 0.75, 1.40), 0.040),
}


def _scene() -> Scene:
    objs = [Sphere.at(n, c, r) for n, (c, r) in FRUIT.items()]
    T = np.eye(4)
    T[:3, 3] = FRUIT["fruit_boxed"][0]
    objs.append(Box("box_0", (0.3, 0.3, 0.5), T))  # encloses fruit_boxed
    return Scene(tuple(objs))


def _targets() -> list[Target]:
    return [Target(n, np.array(c), r) for n, (c, r) in FRUIT.items()]


@pytest.fixture(scope="module")
def backend(dual_arm) -> PlannerBackend:
    return PlannerBackend(dual_arm)


@pytest.fixture(scope="module")
def dual_run(dual_arm, backend):
    ex = HarvestExecutive(dual_arm, _scene(), backend, ExecutiveParams(seed=1))
    return ex.run(_targets())


def test_outcomes_and_reasons(dual_run) -> None:
    rec = {f.target: f for f in dual_run.report.fruits}
    assert rec["fruit_far"].outcome == "unreachable" and rec["fruit_far"].reason
    assert rec["fruit_boxed"].outcome in ("unreachable", "skipped") and rec["fruit_boxed"].reason
    harvested = {n for n, f in rec.items() if f.outcome == "harvested"}
    assert {"fruit_0", "fruit_1", "fruit_2", "fruit_3"} <= harvested
    assert {rec[n].arm for n in harvested} == {"upper", "lower"}  # both arms work
    for n in harvested:
        f = rec[n]
        assert f.validated and f.ik_branch is not None and f.planning_time_s > 0
        # Four turns, no faster than the wrist_3 velocity limit (UR5 π, UR3 2π rad/s).
        wrist_3_limit = dual_run.robot.groups[f.arm].velocity[-1]
        assert f.twist_s >= 8 * np.pi / wrist_3_limit
        assert f.t_start_s < f.t_picked_s < f.t_end_s


def test_timelines_are_contiguous_cycles(dual_run) -> None:
    for tl in dual_run.timelines.values():
        segs = tl.segments
        for a, b in zip(segs[:-1], segs[1:], strict=True):
            assert b.t0_s == pytest.approx(a.t1_s, abs=1e-9)
            np.testing.assert_allclose(b.trajectory.start, a.trajectory.end, atol=1e-6)
        kinds = [s.kind for s in segs if s.kind != "wait"]
        assert len(kinds) % 5 == 0
        for k in range(0, len(kinds), 5):
            assert kinds[k : k + 5] == ["approach", "insertion", "twist", "retreat", "drop"]
        np.testing.assert_allclose(tl.q_end, tl.q_start, atol=1e-9)  # back at the drop pose


def test_planning_is_on_the_timeline(dual_run) -> None:
    fruits = [f for f in dual_run.report.fruits if f.outcome == "harvested"]
    for arm in ("upper", "lower"):
        mine = sorted((f for f in fruits if f.arm == arm), key=lambda f: f.t_start_s)
        # The first approach waits for its planner; later ones were planned during a twist.
        assert mine[0].t_start_s >= mine[0].planning_time_s - 1e-9
        for prev, nxt in zip(mine[:-1], mine[1:], strict=True):
            twist_start = prev.t_picked_s - prev.twist_s
            assert nxt.t_start_s >= prev.t_end_s - 1e-9
            assert nxt.t_start_s <= max(prev.t_end_s, twist_start + nxt.planning_time_s) + 1e-6


def test_report_totals_and_audit(dual_run) -> None:
    rep = dual_run.report
    assert rep.n_contacts == 0, rep.contacts
    assert rep.all_paths_validated and rep.n_audit_samples > 100
    assert rep.makespan_s == pytest.approx(max(a.end_s for a in rep.arms))
    assert rep.single_arm_makespan_s >= rep.makespan_s - 1e-9
    assert rep.n_harvested == sum(a.n_harvested for a in rep.arms)
    assert rep.harvest_rate_reachable == pytest.approx(rep.n_harvested / rep.n_reachable)
    assert set(dual_run.picked_at_s) == {f.target for f in rep.fruits if f.outcome == "harvested"}


def test_single_arm_mode_never_moves_both(dual_arm, backend) -> None:
    params = ExecutiveParams(seed=1, dual_arm=False, audit=False)
    ex = HarvestExecutive(dual_arm, _scene(), backend, params)
    run = ex.run([t for t in _targets() if t.name in ("fruit_0", "fruit_2")])
    assert run.report.mode == "single-arm" and run.report.n_harvested == 2
    moving = {
        arm: [(s.t0_s, s.t1_s) for s in tl.segments if s.kind != "wait"]
        for arm, tl in run.timelines.items()
    }
    for a0, a1 in moving["upper"]:
        for b0, b1 in moving["lower"]:
            assert a1 <= b0 + 1e-9 or b1 <= a0 + 1e-9


def test_drop_pose_moves_away_from_an_obstacle(dual_arm, backend) -> None:
    params = ExecutiveParams()
    nominal = HarvestExecutive(dual_arm, Scene(()), backend, params).q_drop["upper"]
    q = dual_arm.neutral()
    q[dual_arm.groups["upper"].q_indices] = nominal
    tip = dual_arm.frame_pose("upper_ee_tip", q)[:3, 3]
    blocked = Scene((Sphere.at("fruit_in_the_way", tip, 0.05),))
    ex = HarvestExecutive(dual_arm, blocked, backend, params)
    assert not np.allclose(ex.q_drop["upper"], nominal)
    q[dual_arm.groups["upper"].q_indices] = ex.q_drop["upper"]
    q[dual_arm.groups["lower"].q_indices] = ex.q_drop["lower"]
    backend.set_scene(blocked)
    assert backend.is_free(q[None])[0]


def test_no_drop_pose_raises(dual_arm, backend) -> None:
    from harvest_plan.exceptions import InvalidInputError

    T = np.eye(4)
    T[:3, 3] = (0.0, 0.45, 1.0)
    wall = Scene((Box("wall", (1.5, 0.5, 1.5), T),))  # fills the space in front of the body
    with pytest.raises(InvalidInputError, match="drop_tip_world"):
        HarvestExecutive(dual_arm, wall, backend, ExecutiveParams())


def test_reachability_definitions(dual_arm, backend) -> None:
    centre = np.array(FRUIT["fruit_0"][0])
    # A neighbour touching the target from the side sits inside the 6 cm end-effector cup.
    neighbour = Sphere.at("fruit_n", centre + (0.085, 0.0, 0.0), 0.04)
    alone = Scene((Sphere.at("fruit_0", centre, 0.045),))
    crowded = alone.with_objects([neighbour])
    ex = HarvestExecutive(dual_arm, alone, backend, ExecutiveParams())
    assert "upper" in ex.ee_reachable_by(centre, 0.045, "fruit_0", alone)
    assert "upper" in ex.reachable_by(centre, 0.045, "fruit_0", alone)
    assert "upper" not in ex.ee_reachable_by(centre, 0.045, "fruit_0", crowded)
    assert "upper" not in ex.reachable_by(centre, 0.045, "fruit_0", crowded)
    assert ex.ee_reachable_by(np.array(FRUIT["fruit_far"][0]), 0.04, None, alone) == ()


def test_the_robot_alone_rules_out_only_picks_that_cannot_happen(dual_arm, backend) -> None:
    # Low fruit just above and ahead of the UR3's base: where the pre-grasp folds the
    # forearm into its own pedestal, no pick exists; a little further along x, one does.
    empty = Scene(())
    ex = HarvestExecutive(dual_arm, empty, backend, ExecutiveParams())
    info = dual_arm.arm("lower")
    q_fixed = full_configuration(dual_arm, "lower", ex.q_drop["lower"], ex.q_drop["upper"])

    def validate(path: np.ndarray, _allowed: bool) -> tuple[bool, str]:
        ex._switch.use(empty, frozenset(), ())
        return ex._cycles.validate("lower", path, q_fixed)

    allowed, picks = [], []
    for dx in np.linspace(-0.3, 0.3, 13):
        centre = np.array([dx, 0.765, 0.636])
        allowed.append(ex.robot_allows("lower", centre, 0.04))
        motion, _ = plan_harvest_motion(
            info, centre, 0.04, ex.q_drop["lower"], validate, ex.params.motion, ex.limits["lower"]
        )
        picks.append(motion is not None)
    assert all(a for a, p in zip(allowed, picks, strict=True) if p)  # necessary: no pick lost
    assert allowed == picks  # and here exact: these picks fail on the robot alone
    assert any(allowed) and not all(allowed)


def test_a_neighbour_under_the_fruit_rules_out_its_picks_in_that_scene(dual_arm, backend) -> None:
    centre = np.array(FRUIT["fruit_0"][0])
    ex = HarvestExecutive(dual_arm, Scene(()), backend, ExecutiveParams())
    assert ex.robot_allows("upper", centre, 0.045)
    assert ex.scene_allows("upper", centre, 0.045, Scene(()))
    # A large fruit right below: every pre-grasp gap puts the end-effector in it.
    below = Scene((Sphere.at("fruit_n", centre - [0.0, 0.0, 0.16], 0.07),))
    assert not ex.scene_allows("upper", centre, 0.045, below)
    assert ex.robot_allows("upper", centre, 0.045)  # the robot alone still allows it
    # The executive, in the same scene, finds no pick either.
    planner = CyclePlanner(dual_arm, below, ex.params, ex.limits, ex._switch, ex.q_drop)
    target = Target("fruit_0", centre, 0.045)
    solved, why, _, _ = planner.solve("upper", target, ex.q_drop["lower"], frozenset(), 0)
    assert solved is None and "pre-grasp" in why


def test_a_reproducible_run_repeats_exactly(dual_arm, backend) -> None:
    # Simulated planning time + a checks budget per planner call: nothing reads the clock.
    params = ExecutiveParams(seed=3, planning_time_s=0.4, reproducible_max_checks=20_000)
    assert params.call_max_checks == 20_000 and params.call_time_limit_s >= 10.0
    runs = [HarvestExecutive(dual_arm, _scene(), backend, params).run(_targets()) for _ in "ab"]
    a, b = (r.report.to_dict() for r in runs)
    for key in ("makespan_s", "n_harvested", "breakdown_mean_s", "n_contacts"):
        assert a[key] == b[key], key  # the breakdown's planning is the booked time
    assert any(f["plan_attempts"] > 0 for f in a["fruits"])  # a planner call was made
    for f in a["fruits"]:  # 0.4 s booked per planner call, at least one per planning job
        if f["outcome"] != "unreachable":
            assert f["planning_booked_s"] == pytest.approx(0.4 * max(1, f["plan_attempts"]))
    keep = ("outcome", "arm", "reason", "planner", "q_grasp", "t_start_s", "t_end_s")
    keep += ("planning_booked_s",)
    assert [{k: f[k] for k in keep} for f in a["fruits"]] == [
        {k: f[k] for k in keep} for f in b["fruits"]
    ]
    assert ExecutiveParams().call_max_checks is None  # wall-clock runs keep the clock


def test_shared_fruit_are_split_by_estimated_work(dual_arm, backend, dual_run) -> None:
    ex = HarvestExecutive(dual_arm, _scene(), backend, ExecutiveParams(seed=1))
    overhead = ex.params.cycle_overhead_estimate_s
    for f in dual_run.report.fruits:  # the estimate's twist is the executed one
        if f.outcome == "harvested":
            twist = ex.cycle_estimate_s(f.arm) - overhead[f.arm]
            assert twist == pytest.approx(f.twist_s, rel=1e-6)
    # A lower arm with less to do besides its (twice as fast) twist takes more of them.
    ex.params = replace(ex.params, cycle_overhead_estimate_s={"upper": 4.0, "lower": 4.0})
    cost = {arm: ex.cycle_estimate_s(arm) for arm in ("upper", "lower")}
    assert cost["lower"] < cost["upper"]
    targets = [Target(f"fruit_{k}", np.array([0.0, 0.7, 1.0 + 0.01 * k]), 0.04) for k in range(9)]
    ex.reachable_by = lambda *args: ("upper", "lower")  # type: ignore[method-assign]
    per_arm, _ = ex.assign(targets)
    k = len(per_arm["upper"])
    assert k + len(per_arm["lower"]) == len(targets)
    best = min(max(j * cost["upper"], (9 - j) * cost["lower"]) for j in range(10))
    assert max(k * cost["upper"], (9 - k) * cost["lower"]) == pytest.approx(best)
    assert k < len(per_arm["lower"])  # the faster arm takes more
    highest = sorted(targets, key=lambda t: -t.centre_world[2])[:k]
    assert {t.name for t in per_arm["upper"]} == {t.name for t in highest}


def test_a_lower_cycle_that_would_wait_long_is_put_back_once(dual_arm, backend) -> None:
    params = ExecutiveParams(seed=1, planning_time_s=0.4, lower_defer_wait_s=3.0)
    ex = HarvestExecutive(dual_arm, _scene(), backend, params)
    lower = [Target(n, np.array(FRUIT[n][0]), FRUIT[n][1]) for n in ("fruit_2", "fruit_3")]
    solves: list[str] = []
    real_solve, real_schedule = ex._cycles.solve, ex._schedule

    def solve(arm, target, *args):
        solves.append(target.name)
        return real_solve(arm, target, *args)

    def schedule(state, arm, cycle, arm_free, plan_clock):
        c, why, t0, w_plan, w_other = real_schedule(state, arm, cycle, arm_free, plan_clock)
        if cycle.target.name == "fruit_2" and arm_free == 0.0:  # pretend the UR5 is in the way
            return c, why, t0 + 10.0, w_plan, w_other + 10.0
        return c, why, t0, w_plan, w_other

    ex._cycles.solve = solve  # type: ignore[method-assign]
    ex._schedule = schedule  # type: ignore[method-assign]
    run = ex.run(lower, preferred_arm={"fruit_2": "lower", "fruit_3": "lower"})
    picked = [f for f in run.report.fruits if f.outcome == "harvested"]
    assert {f.target for f in picked} == {"fruit_2", "fruit_3"}
    order = sorted(picked, key=lambda f: f.t_start_s)
    assert [f.target for f in order] == ["fruit_3", "fruit_2"]  # fruit_2 went after fruit_3
    assert solves.count("fruit_2") == 1  # its solved cycle was kept, not planned again
    assert run.report.n_contacts == 0
    # With the order kept, fruit_2 goes first and waits.
    ex.params = replace(params, lower_defer_wait_s=float("inf"))
    ex._fitter.params = ex.params
    solves.clear()
    run = ex.run(lower, preferred_arm={"fruit_2": "lower", "fruit_3": "lower"})
    order = sorted(
        (f for f in run.report.fruits if f.outcome == "harvested"), key=lambda f: f.t_start_s
    )
    assert [f.target for f in order] == ["fruit_2", "fruit_3"]


def test_the_busier_arm_hands_its_last_fruit_over_when_that_ends_the_stop_earlier(
    dual_arm, backend
) -> None:
    # Four fruit both arms reach, all given to the UR3 by the caller's plan.
    shared = [(-0.2, 0.75, 1.0), (0.0, 0.75, 1.0), (0.2, 0.75, 1.1), (-0.2, 0.65, 1.1)]
    targets = [Target(f"fruit_{k}", np.array(c), 0.04) for k, c in enumerate(shared)]
    scene = Scene(tuple(Sphere.at(t.name, t.centre_world, t.radius_m) for t in targets))
    plan = {t.name: "lower" for t in targets}
    params = ExecutiveParams(seed=2, planning_time_s=0.4, rebalance_moves=0)
    kept = HarvestExecutive(dual_arm, scene, backend, params).run(targets, preferred_arm=plan)
    ex = HarvestExecutive(dual_arm, scene, backend, replace(params, rebalance_moves=3))
    moved = ex.run(targets, preferred_arm=plan)
    a, b = kept.report, moved.report
    assert a.n_rebalanced == 0 and {f.arm for f in a.fruits} == {"lower"}
    assert b.n_rebalanced >= 1
    assert sum(f.arm == "upper" for f in b.fruits) == b.n_rebalanced
    assert b.n_harvested == a.n_harvested == 4
    assert b.makespan_s < a.makespan_s - 1.0
    assert b.n_contacts == 0 and b.all_paths_validated


def test_a_straight_approach_is_predicted_only_where_the_line_is_free(dual_arm, backend) -> None:
    ex = HarvestExecutive(dual_arm, Scene(()), backend, ExecutiveParams(seed=1))
    centre, r = np.array([0.0, 0.7, 1.5]), 0.045
    assert ex.straight_approach("upper", centre, r, Scene(()))
    # A ball where the tool waits at its drop pose: every straight line starts in it, but
    # the pre-grasp (under the fruit, 0.3 m away) stays free.
    q = dual_arm.home()
    q[dual_arm.groups["upper"].q_indices] = ex.q_drop["upper"]
    tool = dual_arm.frame_pose("upper_ee", q)[:3, 3]
    assert np.linalg.norm(tool - centre) > 0.25
    ball = Scene((Sphere.at("ball", tool, 0.03),))
    assert ex.scene_allows("upper", centre, r, ball)
    assert not ex.straight_approach("upper", centre, r, ball)


def test_a_straight_approach_is_free_only_after_all_its_samples_are_checked(
    dual_arm, backend, monkeypatch
) -> None:
    """The coarse samples first, then the others: a free verdict has seen every sample."""
    ex = HarvestExecutive(dual_arm, Scene(()), backend, ExecutiveParams(seed=1))
    checked: list[np.ndarray] = []
    real = backend.is_free

    def recording(q: np.ndarray) -> np.ndarray:
        checked.append(np.atleast_2d(q).copy())
        return real(q)

    monkeypatch.setattr(backend, "is_free", recording)
    centre, r = np.array([0.0, 0.7, 1.5]), 0.045
    ex.forget_scene()
    checked.clear()
    assert ex.straight_approach("upper", centre, r, Scene(()))  # 24 samples by default
    rows = np.vstack(checked)
    idx = dual_arm.groups["upper"].q_indices
    drop = np.all(np.abs(rows[:, idx] - ex.q_drop["upper"]) < 1e-12, axis=1)
    # The pre-grasp rows of the scene check, then one line: its 24 samples (one at the drop).
    assert drop.sum() == 1
    line = rows[np.flatnonzero(drop)[0] :]
    assert len(np.unique(line, axis=0)) == 24


def test_a_lower_cycle_that_would_still_wait_long_is_planned_around_the_upper_arm(
    dual_arm, backend
) -> None:
    params = ExecutiveParams(
        seed=1,
        planning_time_s=0.4,
        lower_defer_wait_s=3.0,
        replan_around_upper=True,
        rebalance_moves=0,
    )
    ex = HarvestExecutive(dual_arm, _scene(), backend, params)
    lower = [Target("fruit_2", np.array(FRUIT["fruit_2"][0]), FRUIT["fruit_2"][1])]
    q_up = ex.q_drop["upper"].copy()
    q_up[0] += 0.3  # where the UR5 "is in the way"
    others: list[np.ndarray] = []
    real_solve, real_schedule = ex._cycles.solve, ex._schedule

    def solve(arm, target, q_other, *args):
        others.append(np.asarray(q_other).copy())
        return real_solve(arm, target, q_other, *args)

    def schedule(state, arm, cycle, arm_free, plan_clock):
        c, why, t0, w_plan, w_other = real_schedule(state, arm, cycle, arm_free, plan_clock)
        if len(others) == 1:  # the first solve (UR5 parked) would wait 10 s for it
            return c, why, t0 + 10.0, w_plan, w_other + 10.0
        return c, why, t0, w_plan, w_other

    ex._cycles.solve = solve  # type: ignore[method-assign]
    ex._schedule = schedule  # type: ignore[method-assign]
    ex._upper_in_the_way = lambda state, cycle, t_ready: q_up  # type: ignore[method-assign]
    run = ex.run(lower, preferred_arm={"fruit_2": "lower"})
    f = next(f for f in run.report.fruits if f.target == "fruit_2")
    assert f.outcome == "harvested" and run.report.n_replanned == 1
    assert len(others) == 2
    np.testing.assert_allclose(others[0], ex.q_drop["upper"])  # planned with the UR5 parked
    np.testing.assert_allclose(others[1], q_up)  # then around it
    assert f.t_start_s < 10.0  # it did not wait
    assert f.planning_booked_s >= 0.8 - 1e-9  # both planning jobs are booked
    # Off: it waits.
    ex.params = replace(params, replan_around_upper=False)
    others.clear()
    run = ex.run(lower, preferred_arm={"fruit_2": "lower"})
    f = next(f for f in run.report.fruits if f.target == "fruit_2")
    assert run.report.n_replanned == 0 and f.t_start_s >= 10.0
