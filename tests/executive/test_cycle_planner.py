"""Cycle planning: the alternative pre-grasp goals tried when an approach is not found."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from harvest_plan.executive.cycle_planner import CyclePlanner
from harvest_plan.executive.executive import ExecutiveParams, PlannerBackend
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.harvest.motion import plan_harvest_motion
from harvest_plan.planning.timing import JointLimits
from harvest_plan.robot.ik import ur_fk
from harvest_plan.scene.scene import Scene


def test_windings_are_the_same_pose_one_joint_two_pi_away(dual_arm) -> None:
    arm = dual_arm.arm("upper")
    group = arm.group
    limits = {a: JointLimits.from_group(dual_arm.groups[a]) for a in ("upper", "lower")}
    q_drop = {a: dual_arm.home()[dual_arm.groups[a].q_indices] for a in ("upper", "lower")}
    planner = CyclePlanner(
        dual_arm,
        Scene(()),
        ExecutiveParams(),
        limits,
        SceneSwitch(PlannerBackend(dual_arm)),
        q_drop,
    )

    def motion_for(q_ref, exclude):
        return plan_harvest_motion(
            arm, (0.0, 0.7, 1.5), 0.045, q_ref, lambda p, t: (True, ""), exclude_branches=exclude
        )

    first, why = motion_for(q_drop["upper"], [])
    assert first is not None, why
    alts = list(planner._windings(first, q_drop["upper"], motion_for))
    assert alts[0] is first and len(alts) > 1
    pose = ur_fk(arm.ur_model, first.q_pregrasp)
    joints = []
    for alt in alts[1:]:
        assert alt.ik_branch == first.ik_branch
        diff = alt.q_pregrasp - first.q_pregrasp
        moved = np.nonzero(np.abs(diff) > 1e-6)[0]
        assert len(moved) == 1 and moved[0] < 5  # one joint, never wrist_3
        assert abs(diff[moved[0]]) == pytest.approx(2 * math.pi)
        assert np.all(alt.q_pregrasp >= group.lower) and np.all(alt.q_pregrasp <= group.upper)
        np.testing.assert_allclose(ur_fk(arm.ur_model, alt.q_pregrasp), pose, atol=1e-9)
        j = moved[0]
        joints.append(j)
        # the other way round from the start: the joint's motion changes sign
        way, alt_way = (x[j] - q_drop["upper"][j] for x in (first.q_pregrasp, alt.q_pregrasp))
        assert way * alt_way < 0
    assert joints == sorted(set(joints))  # proximal joints first, one winding each
    # All goals: this branch and its windings, then the next valid branches.
    goals = list(planner._approach_goals(first, q_drop["upper"], motion_for))
    assert [g.ik_branch for g in goals[: len(alts)]] == [first.ik_branch] * len(alts)
    later = {g.ik_branch for g in goals[len(alts) :]}
    assert later and first.ik_branch not in later


def test_validation_bounds_the_sweep_so_a_thin_wire_is_not_stepped_over(dual_arm) -> None:
    from harvest_plan.scene.scene import Capsule

    limits = {a: JointLimits.from_group(dual_arm.groups[a]) for a in ("upper", "lower")}
    q_drop = {a: dual_arm.home()[dual_arm.groups[a].q_indices] for a in ("upper", "lower")}
    q_fixed = dual_arm.home()
    group = dual_arm.groups["upper"]
    a = q_drop["upper"].copy()
    b = a.copy()
    b[0] += 0.5  # the tool moves ~22 cm, more than its own width
    tip = "upper_ee"
    qa, qb = q_fixed.copy(), q_fixed.copy()
    qa[group.q_indices], qb[group.q_indices] = a, b
    pa, pb = dual_arm.frame_pose(tip, qa)[:3, 3], dual_arm.frame_pose(tip, qb)[:3, 3]
    # A 1 mm vertical wire halfway between the two positions of the tool: clear of the arm
    # at both ends but on the way.
    mid = 0.5 * (pa + pb)
    wire = Capsule.between("wire", mid - [0, 0, 0.02], mid + [0, 0, 0.02], 0.001)
    backend = PlannerBackend(dual_arm)
    switch = SceneSwitch(backend)
    switch.use(Scene((wire,)), frozenset(), ())
    assert bool(np.all(backend.is_free(np.stack([qa, qb]))))  # both ends clear the wire
    assert not bool(np.all(backend.is_free(np.linspace(qa, qb, 200))))  # the way does not
    # Ends only, sampled: the wire is stepped over.
    coarse = ExecutiveParams(validation_step_rad=0.5, max_sweep_m=10.0, certify_clearance=False)
    fine = replace(coarse, max_sweep_m=0.005)  # the same joint step, 5 mm of sweep
    # Ends only, but the clearance there does not prove the way: bisected onto the wire.
    proven = replace(coarse, certify_clearance=True)
    path = np.stack([a, b])
    for params, free in ((coarse, True), (fine, False), (proven, False)):
        planner = CyclePlanner(dual_arm, Scene((wire,)), params, limits, switch, q_drop)
        assert planner.validate("upper", path, q_fixed)[0] is free
