"""A short ground-truth row run: the report adds up, and the bound is below every real cycle."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from harvest_plan.exceptions import HarvestPlanError
from harvest_plan.executive.arm_configuration import configurations_at, full_configuration
from harvest_plan.executive.executive import ExecutiveParams, PlannerBackend
from harvest_plan.executive.fruit_map import Observation
from harvest_plan.executive.platform_audit import audit_platform_move
from harvest_plan.executive.row_executive import RowHarvester
from harvest_plan.executive.row_params import ARM_REACH_X_M, RowHarvestParams, StopObservation
from harvest_plan.executive.row_report import ROW_OUTCOMES
from harvest_plan.executive.stop_planner import cycle_lower_bound_s
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.row import generate_row


@pytest.fixture(scope="module")
def done():
    row = generate_row(seed=2, length_m=1.8)
    robot = DualArmRobot.default()
    params = ExecutiveParams(planning_time_s=0.5)
    h = RowHarvester(robot, row, PlannerBackend(robot), params, RowHarvestParams(max_stops=2))
    g = row.geometry

    # A fruit only the map has (a false detection, say), uncertain, 20 cm ahead (+x) of the
    # parked lower elbow at the first stop: the parked arm would sweep through it.
    q = full_configuration(robot, "upper", h.q_drop["upper"], h.q_drop["lower"])
    elbow = robot.frame_pose("lower_forearm_link", q)[:3, 3]
    ghost = Observation(elbow + [0.2, 0.0, 0.0], 0.03, 0.1)

    def perceive(x: float, picked: frozenset[int]) -> StopObservation:
        return StopObservation(
            [
                Observation(c - np.array([x, 0.0, 0.0]), float(r), 1.0)
                for i, (c, r) in enumerate(zip(g.fruit_centre, g.fruit_radius, strict=True))
                if i not in picked and abs(c[0] - x) <= 0.8
            ],
            uncertain=[ghost] if x == 0.0 else [],
        )

    stages: list[str] = []
    run = h.run(perceive, progress=lambda s, a, k: stages.append(s))
    return h, run, h.report(run, "ground-truth"), stages


def test_one_record_per_real_fruit_and_every_counter_is_a_count(done) -> None:
    h, run, rep, _ = done
    assert [f.ground_truth for f in rep.fruits] == [f"fruit_{i}" for i in range(h.row.n_fruits)]
    assert rep.n_fruits == h.row.n_fruits
    assert rep.n_harvested == sum(f.outcome == "harvested" for f in rep.fruits) > 0
    assert rep.n_reachable == sum(f.reachable for f in rep.fruits)
    assert rep.n_harvested <= rep.n_reachable
    assert rep.n_contacts == len(rep.contacts)
    assert set(rep.n_by_outcome) == set(ROW_OUTCOMES)
    assert sum(rep.n_by_outcome.values()) == rep.n_fruits
    assert sum(s.n_harvested for s in rep.stops) == rep.n_harvested
    rep.check()
    for f in rep.fruits:
        assert (f.outcome == "harvested") == (f.stop is not None and f.picked_at_s is not None) or (
            f.outcome == "given_up"
        )
        assert f.outcome == "harvested" or f.reason
    # A counter that does not add up is caught.
    with pytest.raises(HarvestPlanError, match="n_harvested"):
        replace(rep, n_harvested=rep.n_harvested + 1).check()
    with pytest.raises(HarvestPlanError, match="n_reachable"):
        replace(rep, n_reachable=rep.n_reachable - 1).check()
    # Every harvested record is reachable: one that is not is caught.
    k = next(i for i, f in enumerate(rep.fruits) if f.outcome == "harvested")
    bad = list(rep.fruits)
    bad[k] = replace(bad[k], reachable=False)
    with pytest.raises(HarvestPlanError, match="harvested record is not reachable"):
        replace(rep, fruits=tuple(bad), n_reachable=rep.n_reachable - 1).check()


def test_the_makespan_adds_up_and_is_above_its_bound(done) -> None:
    _, run, rep, stages = done
    assert rep.makespan_s == pytest.approx(run.stops[-1].leave_s)
    platform = sum(s.travel_in_s + s.perceive_s for s in rep.stops)
    assert rep.lower_bound_parts_s["platform"] == pytest.approx(platform)
    assert rep.makespan_lower_bound_s <= rep.makespan_s
    assert rep.time_per_fruit_s == pytest.approx(rep.makespan_s / rep.n_harvested)
    for a in rep.arms:
        assert a.busy_s + a.parked_s + a.idle_s == pytest.approx(rep.makespan_s)
    assert stages[0] == "perceive" and {"plan", "execute"} <= set(stages)
    assert len(rep.stops) == 2 and rep.stops[1].x_m > rep.stops[0].x_m


def test_every_executed_cycle_lasts_at_least_its_lower_bound(done) -> None:
    h, run, rep, _ = done
    options = h.bound_options(run)
    targets = h.picked_targets(run)
    assert set(targets) == set(run.picked)
    n = 0
    for st in run.stops:
        for _, res in st.runs:
            for f in res.report.fruits:
                if f.outcome != "harvested" or f.target not in run.truth_of:
                    continue
                i = run.truth_of[f.target]
                # The executed (stop, arm) is one of the bound's options, and no faster.
                mine = [o for o in options[f"fruit_{i}"] if o.stop == st.index and o.arm == f.arm]
                assert len(mine) == 1, (f.target, options[f"fruit_{i}"])
                assert f.cycle_s >= mine[0].cycle_s - 1e-6, (f.target, f.cycle_s, mine[0])
                # The same bound from the function itself, at the picked target's pose.
                c, r = targets[i]
                lb = cycle_lower_bound_s(
                    h.robot.arm(str(f.arm)),
                    c - np.array([st.x_m, 0.0, 0.0]),
                    r,
                    h.q_drop[str(f.arm)],
                    h.limits[str(f.arm)],
                    h.params.motion,
                )
                assert lb <= mine[0].cycle_s + 1e-9  # the trellis only removes candidates
                n += 1
    assert n >= 3
    # The run's own assignment, at the bound's cycles, is above the assignment bound.
    load: dict[tuple[int, str], float] = {}
    for i, (k, arm, _, _) in run.picked.items():
        o = next(o for o in options[f"fruit_{i}"] if o.stop == k and o.arm == arm)
        load[(k, arm)] = load.get((k, arm), 0.0) + o.cycle_s
    executed = sum(
        max(load.get((k, a), 0.0) for a in ("upper", "lower")) for k in range(len(run.stops))
    )
    assert rep.lower_bound_parts_s["arms_lp"] <= executed + 1e-6


def test_a_fruit_is_picked_at_most_once_and_the_map_keeps_its_history(done) -> None:
    _, run, rep, _ = done
    names = [v[3] for v in run.picked.values()]
    assert len(names) == len(set(names))
    harvested = [f for f in rep.fruits if f.outcome == "harvested"]
    assert all(any("picked" in h for h in f.history) for f in harvested)
    assert all(f.seen_at for f in harvested)


def test_an_arm_that_would_sweep_through_a_map_fruit_travels_in_a_travel_pose(done) -> None:
    h, run, rep, _ = done
    first, second = run.stops[0], run.stops[1]
    assert first.stow_s > 0.0 and rep.stops[0].stow_s == first.stow_s
    stows = [s for s in run.timelines["lower"].segments if s.kind == "stow"]
    assert stows and stows[-1].t1_s == pytest.approx(first.leave_s)
    assert run.timelines["upper"].q_at(first.leave_s) == pytest.approx(h.q_drop["upper"][None])
    # The pose it travels in is free for the whole move in the planning scene.
    t0, _, x0, x1 = run.platform[0]
    q = configurations_at(h.robot, run.timelines, np.array([t0]))[0]
    known = h._known_scene(run.fruit_map)(x0)
    assert audit_platform_move(h.robot, h.backend, known, q, x1 - x0, float, 0.005) == []
    h._probe.forget_scene()
    # Back to the drop pose before the next stop's work, counted as that stop's work.
    if second.runs:
        back = [s for s in run.timelines["lower"].segments if s.kind == "unstow"]
        assert back and second.work_start_s <= back[0].t0_s <= second.runs[0][0]
        assert back[0].trajectory.end == pytest.approx(h.q_drop["lower"])
    assert rep.breakdown_mean_s["stow"] == pytest.approx(
        sum(s.stow_s for s in run.stops) / rep.n_harvested
    )
    assert [c for c in rep.contacts if c.phase == "travel"] == []


@pytest.mark.parametrize("which", ["robot", "row", "params", "row_params"])
def test_the_row_harvester_names_an_argument_of_the_wrong_type(dual_arm, which) -> None:
    from harvest_plan.exceptions import InvalidInputError

    args = {"robot": dual_arm, "row": generate_row(seed=0), "params": None, "row_params": None}
    args[which] = "x"
    with pytest.raises(InvalidInputError, match=f"RowHarvester: {which} must be"):
        RowHarvester(args["robot"], args["row"], PlannerBackend(dual_arm), args["params"],
                     args["row_params"])  # fmt: skip


def test_fruit_no_stop_came_near_are_not_reached_not_missed_by_the_cameras(done) -> None:
    h, run, rep, _ = done
    xs = [s.x_m for s in rep.stops]
    far = {
        f.ground_truth
        for f in rep.fruits
        if all(abs(f.centre_row[0] - x) > ARM_REACH_X_M for x in xs)
    }
    # The run stops after two stops of a 1.8 m row, so the far end is never visited.
    assert far
    for f in rep.fruits:
        if f.outcome == "not_reached":
            assert f.ground_truth in far and f.reachable and "no stop of the run" in f.reason
        elif f.ground_truth in far:
            assert f.outcome == "unreachable" or f.outcome == "harvested"
    assert (
        rep.n_by_outcome["not_reached"] == sum(f.outcome == "not_reached" for f in rep.fruits) > 0
    )
