"""Types and ranges of plan()'s arguments and of the OMPL planner parameters (issue 20, item 11).

Every bad value must be refused before the core sees it, with a HarvestPlanError subclass that
names the field; valid values must reach the core unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest
from planning_support import REACH, at_pan

from harvest_plan import _core
from harvest_plan._validation import MAX_TIME_LIMIT_S
from harvest_plan.exceptions import (
    HarvestPlanError,
    InvalidGoalError,
    InvalidInputError,
    InvalidStartError,
    JointLimitError,
    PlannerError,
)
from harvest_plan.planning.options import (
    DEFAULT_TIME_LIMIT_S,
    PlanOptions,
    check_planner_params,
)
from harvest_plan.planning.planner import PlanStatus, plan


# ------------------------------------------------------------------ planner parameters
@pytest.mark.parametrize(
    ("planner", "params", "field"),
    [
        ("RRT", {"range": float("nan")}, "range"),  # was a RuntimeError from the core
        ("RRT", {"range": float("inf")}, "range"),
        ("RRT", {"range": -1.0}, "range"),
        ("PRM", {"max_nearest_neighbors": -1}, "max_nearest_neighbors"),  # was std::bad_alloc
        ("PRM", {"max_nearest_neighbors": 10.5}, "max_nearest_neighbors"),  # never truncated
        ("TRRT", {"goal_bias": -0.5}, "goal_bias"),
        ("TRRT", {"goal_bias": 2}, "goal_bias"),
        ("TRRT", {"temp_change_factor": -5}, "temp_change_factor"),
        ("TRRT", {"init_temperature": -1.0}, "init_temperature"),  # no declared range: >= 0
        ("TRRT", {"range": "abc"}, "range"),
        ("TRRT", {"range": True}, "range"),
        ("TRRT", {"range": [1.0]}, "range"),
        ("RRT", {"intermediate_states": 2}, "intermediate_states"),
        ("RRT", {"intermediate_states": "yes"}, "intermediate_states"),
    ],
)
def test_bad_planner_parameters_are_refused_naming_them(planner, params, field):
    with pytest.raises(InvalidInputError, match=field):
        check_planner_params(planner, params)


def test_unknown_parameters_list_the_valid_ones():
    with pytest.raises(PlannerError, match="valid parameters:.*goal_bias"):
        check_planner_params("RRT", {"not_a_param": 1})
    with pytest.raises(PlannerError, match="valid planners"):
        check_planner_params("NoSuchPlanner", {})


def test_valid_parameters_become_the_strings_ompl_takes():
    out = check_planner_params(
        "TRRT",
        {
            "range": 0.5,
            "goal_bias": np.float64(0.25),
            "temp_change_factor": 1,  # an integer is a valid float
            "init_temperature": "100",
            "cost_threshold": float("inf"),  # its default
        },
    )
    assert out == {
        "range": "0.5",
        "goal_bias": "0.25",
        "temp_change_factor": "1.0",
        "init_temperature": "100.0",
        "cost_threshold": "inf",
    }
    assert check_planner_params("PRM", {"max_nearest_neighbors": np.int64(12)}) == {
        "max_nearest_neighbors": "12"
    }
    assert check_planner_params("RRT", {"intermediate_states": True}) == {
        "intermediate_states": "1"
    }
    assert check_planner_params("RRT", {"intermediate_states": 0}) == {"intermediate_states": "0"}


def test_a_planner_parameter_error_comes_before_planning(ur5_planner):
    with pytest.raises(InvalidInputError, match="max_nearest_neighbors"):
        ur5_planner.plan("arm", at_pan(-1.0), at_pan(1.0), planner="PRM", max_nearest_neighbors=-1)
    with pytest.raises(InvalidInputError, match="range"):
        ur5_planner.plan("arm", at_pan(-1.0), at_pan(1.0), planner="RRT", range=float("nan"))


# ------------------------------------------------------------------ plan() arguments
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"seed": 1.5}, "seed"),  # float seeds were truncated
        ({"seed": "abc"}, "seed"),
        ({"seed": float("nan")}, "seed"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**32}, "seed"),
        ({"simplify": "no"}, "simplify"),  # 'no' left simplification on
        ({"simplify": 0}, "simplify"),
        ({"time_limit_s": None}, "time_limit_s"),
        ({"time_limit_s": 1e10}, "time_limit_s"),  # overflowed the planner's clock
        ({"time_limit_s": float("nan")}, "time_limit_s"),
        ({"time_limit_s": 0.0}, "time_limit_s"),
        ({"options": "x"}, "options"),
        ({"options": {"max_checks": 5}}, "options"),
    ],
)
def test_bad_plan_arguments_are_refused_naming_them(ur5_planner, kwargs, field):
    with pytest.raises(InvalidInputError, match=field):
        ur5_planner.plan("arm", at_pan(-1.0), at_pan(1.0), **kwargs)


@pytest.mark.parametrize(
    "bad",
    ["0 0 0 0 0 0", {"a": 1}, [0.0, [1.0, 2.0], 0.0, 0.0, 0.0, 0.0], None, b"\x00" * 6],
)
@pytest.mark.parametrize("which", ["start", "goal"])
def test_start_and_goal_must_be_arrays_of_numbers(ur5_planner, bad, which):
    args = {"start": at_pan(-1.0), "goal": at_pan(1.0)}
    args[which] = bad
    with pytest.raises(HarvestPlanError, match=which):
        ur5_planner.plan("arm", args["start"], args["goal"])


def test_the_plan_function_refuses_a_missing_robot():
    with pytest.raises(InvalidInputError, match="robot"):
        plan(None, "arm", None, at_pan(-1.0), at_pan(1.0))  # type: ignore[arg-type]


def test_the_largest_time_limit_is_accepted(ur5_planner):
    res = ur5_planner.plan(
        "arm", at_pan(-1.0), at_pan(-0.5), time_limit_s=MAX_TIME_LIMIT_S, seed=1, planner="RRT"
    )
    assert res.success


def test_numpy_integers_are_valid_counts_and_seeds(ur5_planner):
    opts = PlanOptions(max_checks=np.int64(100000), simplify_rounds=np.int32(2))
    assert opts.max_checks == 100000 and type(opts.max_checks) is int
    assert type(opts.simplify_rounds) is int
    a = ur5_planner.plan("arm", at_pan(-1.0), at_pan(-0.5), seed=np.uint32(3), options=opts)
    b = ur5_planner.plan("arm", at_pan(-1.0), at_pan(-0.5), seed=3, options=opts)
    assert a.success and a.seed == 3
    np.testing.assert_array_equal(a.path, b.path)


@pytest.mark.parametrize(
    ("bad", "field"),
    [
        ({"max_checks": 1.0}, "max_checks"),
        ({"max_checks": True}, "max_checks"),
        ({"repair": "yes"}, "repair"),
        ({"objective": 1}, "objective"),
        ({"grow_from": "middle"}, "grow_from"),
        ({"motion_step_rad": float("nan")}, "motion_step_rad"),
        ({"validation_step_rad": 0.02}, "validation_step_rad"),
        ({"simplify_time_limit_s": 1e10}, "simplify_time_limit_s"),
        ({"joint_window_rad": 0.0}, "joint_window_rad"),
        ({"clearance_weight": -1.0}, "clearance_weight"),
    ],
)
def test_plan_options_name_a_bad_field(bad, field):
    with pytest.raises(InvalidInputError, match=field):
        PlanOptions(**bad)


# ------------------------------------------------------------------ one set of defaults
def test_plan_options_defaults_are_the_cores():
    core, opts = _core.PlanSettings(), PlanOptions()
    for name in (
        "objective",
        "clearance_safe_m",
        "clearance_weight",
        "path_length_weight",
        "motion_step_rad",
        "validation_step_rad",
        "simplify_time_limit_s",
        "simplify_rounds",
        "shortcut_attempts",
        "shortcut_range_ratio",
        "partial_shortcut_attempts",
    ):
        assert getattr(opts, name) == getattr(core, name), name
    # The values Python ran with before the defaults moved into the core.
    assert opts.simplify_time_limit_s == 1.0 and opts.path_length_weight == 1e-5
    assert DEFAULT_TIME_LIMIT_S == core.time_limit_s == 1.0
    assert core.max_checks == 0 and opts.max_checks is None and core.seed is None


def test_core_settings_carry_every_option():
    opts = PlanOptions(
        objective="path_length",
        clearance_safe_m=0.07,
        clearance_weight=2.0,
        path_length_weight=1e-3,
        motion_step_rad=0.015,
        validation_step_rad=0.005,
        simplify_time_limit_s=0.5,
        simplify_rounds=2,
        shortcut_attempts=7,
        shortcut_range_ratio=0.3,
        partial_shortcut_attempts=4,
        max_checks=123,
    )
    s = opts.core_settings(
        planner="RRT",
        params={"range": "0.5"},
        time_limit_s=2.0,
        seed=9,
        simplify=False,
        collision="exact",
    )
    for name in (
        "objective",
        "clearance_safe_m",
        "clearance_weight",
        "path_length_weight",
        "motion_step_rad",
        "validation_step_rad",
        "simplify_time_limit_s",
        "simplify_rounds",
        "shortcut_attempts",
        "shortcut_range_ratio",
        "partial_shortcut_attempts",
        "max_checks",
    ):
        assert getattr(s, name) == getattr(opts, name), name
    assert (s.planner, s.params, s.time_limit_s, s.seed, s.simplify, s.collision) == (
        "RRT",
        {"range": "0.5"},
        2.0,
        9,
        False,
        "exact",
    )
    assert opts.core_settings(
        planner="RRT", params={}, time_limit_s=1.0, seed=1, simplify=True, collision="fast",
        motion_step_rad=0.01,
    ).motion_step_rad == 0.01  # fmt: skip


# ------------------------------------------------------------------ errors keep their values
def test_a_colliding_goal_names_the_pair(ur5_planner, wall):
    with pytest.raises(InvalidGoalError) as e:
        ur5_planner.plan("arm", at_pan(-1.0), at_pan(0.0), scene=wall)
    err = e.value
    assert err.kind == "robot-scene" and err.other == "wall"
    assert err.link in {f.name for f in ur5_planner.robot.model.frames}
    assert err.joint is None
    assert f"(link {err.link})" in str(err) and "wall" in str(err)


def test_a_start_outside_the_limits_names_the_joint(ur5_planner):
    with pytest.raises(InvalidStartError, match="outside its limits") as e:
        ur5_planner.plan("arm", np.r_[7.0, REACH[1:]], at_pan(1.0))
    err = e.value
    assert err.joint == "shoulder_pan_joint"
    assert err.link is None and err.other is None and err.kind is None
    cause = err.__cause__
    assert isinstance(cause, JointLimitError)
    assert cause.joint == "shoulder_pan_joint" and cause.value == 7.0
    assert cause.lower < cause.upper < 7.0


def test_errors_can_be_built_from_a_message_alone():
    for cls in (InvalidStartError, InvalidGoalError, JointLimitError):
        err = cls("plain message")
        assert str(err) == "plain message"
    assert InvalidStartError("m").link is None and JointLimitError("m").joint is None
    assert issubclass(JointLimitError, InvalidInputError) and issubclass(
        JointLimitError, ValueError
    )
    assert issubclass(InvalidStartError, HarvestPlanError)
    assert issubclass(InvalidGoalError, HarvestPlanError)


def test_plan_status_prints_its_name():
    assert str(PlanStatus.EXACT_SOLUTION) == "EXACT_SOLUTION"
    assert f"{PlanStatus.VALIDATION_FAILED}" == "VALIDATION_FAILED"
    assert PlanStatus.TIMEOUT == 4 and PlanStatus(6) is PlanStatus.EXACT_SOLUTION


Q6 = np.zeros(6)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda p: p.is_free("q"), "q"),
        (lambda p: p.is_free(Q6 + 0j), "q"),
        (lambda p: p.is_free(Q6, scene="foo"), "scene"),
        (lambda p: p.first_collision(np.zeros((2, 6))), "q"),
        (lambda p: p.first_collision(np.zeros((0, 6))), "q"),
        (lambda p: p.clearance(Q6, cap_m=-1.0), "cap_m"),
        (lambda p: p.clearance(Q6, cap_m=float("nan")), "cap_m"),
        (lambda p: p.validate_path("arm", [Q6, Q6[:3]]), "path"),
        (lambda p: p.validate_path("arm", "ab"), "path"),
        (lambda p: p.validate_path("arm", [Q6, Q6 + 100.0]), "path waypoint 1"),
        (lambda p: p.validate_path("arm", [Q6, Q6 + 0.1], step_rad=0.0), "step_rad"),
        (lambda p: p.validate_path("arm", [Q6, Q6 + 0.1], step_rad=1e-12), "step_rad"),
        (lambda p: p.validate_path("arm", [Q6, Q6 + 0.1], scene=42), "scene"),
        (lambda p: p.robot.frame_pose("tool0", Q6[:3]), "q"),
        (lambda p: p.robot.frame_pose("tool0", Q6 * np.nan), "q"),
    ],
)
def test_checks_and_queries_refuse_bad_arguments_naming_them(ur5_planner, call, field):
    with pytest.raises(InvalidInputError, match=field):
        call(ur5_planner)


@pytest.mark.parametrize("bad", [{"max_sweep_m": 1e-9}, {"validation_step_rad": 1e-12}])
def test_steps_too_small_to_finish_are_refused(bad):
    with pytest.raises(InvalidInputError, match=next(iter(bad))):
        PlanOptions(**bad)


# ------------------------------------------------------------------ Planner construction
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"scene": "x"}, "scene must be a Scene"),
        ({"capsules": object()}, "capsules must be a capsule model"),
        ({"pair_samples": -5}, "pair_samples"),
        ({"pair_samples": 2.5}, "pair_samples"),
        ({"pair_samples": "abc"}, "pair_samples"),
        ({"pair_seed": -1}, "pair_seed"),
        ({"pair_seed": "x"}, "pair_seed"),
        ({"mesh_pair_excess": float("nan")}, "mesh_pair_excess"),
        ({"mesh_pair_excess": -3}, "mesh_pair_excess"),
        ({"fast": "no"}, "fast"),
    ],
)
def test_planner_construction_names_a_bad_argument(dual_arm, kwargs, match):
    from harvest_plan.planning.planner import Planner

    with pytest.raises(InvalidInputError, match=match):
        Planner(dual_arm, **kwargs)


def test_planner_needs_a_robot_and_set_scene_a_scene(ur5_planner):
    from harvest_plan.planning.planner import Planner

    with pytest.raises(InvalidInputError, match="Planner needs a harvest_plan.Robot"):
        Planner(None)  # type: ignore[arg-type]
    for bad in (None, "x", []):
        with pytest.raises(InvalidInputError, match="set_scene takes a Scene"):
            ur5_planner.set_scene(bad)


@pytest.mark.parametrize(("seed", "link"), [("abc", "upper_ee_tip"), ([1], "upper_ee_tip"), (0, 5)])
def test_a_pose_goal_checks_its_seed_and_link_first(dual_arm, seed, link):
    from harvest_plan.scene.scene import Scene

    q0 = dual_arm.home()[dual_arm.groups["upper"].q_indices]
    with pytest.raises(InvalidInputError, match="seed|goal_link"):
        plan(dual_arm, "upper", Scene(()), q0, None, goal_pose=np.eye(4), goal_link=link, seed=seed)


def test_harvest_options_name_an_unknown_field():
    with pytest.raises(InvalidInputError, match=r"PlanOptions has no field\(s\) \['foo'\]"):
        PlanOptions.harvest(foo=1)
