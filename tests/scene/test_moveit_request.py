"""MotionPlanRequest input: joint goals, pose goals, clear errors for the rest."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

import harvest_plan
from harvest_plan.exceptions import SceneError
from harvest_plan.scene.moveit_request import load_moveit_request, request_from_moveit_dict
from harvest_plan.scene.yaml_input import load_yaml

DATA = Path(__file__).resolve().parents[1] / "data"


def test_joint_request_reproduces_start_and_goal_exactly():
    req = harvest_plan.load_moveit_request(DATA / "robowflex_request.yaml")
    assert isinstance(req, harvest_plan.PlanRequest)
    assert req.joint_names == (
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    )
    assert req.start.tolist() == [0.1, -1.2, 1.3, -0.4, 1.5, 0.0]
    assert req.goal is not None and req.goal.tolist() == [0.8, -0.9, 1.1, -0.2, 1.4, 0.3]
    assert req.goal_pose is None and req.goal_link is None
    assert req.group == "manipulator" and req.time_limit_s == 5.0
    assert req.start_state["finger_joint"] == 0.02
    with pytest.raises(ValueError):
        req.start[0] = 1.0  # read-only


def _pose_goal(link="tool0", offset=(0.0, 0.0, 0.0)) -> dict:
    return {
        "start_state": {"joint_state": {"name": ["a", "b"], "position": [0.0, 0.5]}},
        "goal_constraints": [
            {
                "position_constraints": [
                    {
                        "link_name": link,
                        "target_point_offset": list(offset),
                        "constraint_region": {
                            "primitives": [{"type": "sphere", "dimensions": [0.01]}],
                            "primitive_poses": [{"position": [0.5, 0.1, 0.4]}],
                        },
                    }
                ],
                "orientation_constraints": [
                    {
                        "link_name": "tool0",
                        "orientation": [0.0, 0.0, 0.7071067811865476, 0.7071067811865476],
                        "absolute_x_axis_tolerance": 0.01,
                        "absolute_y_axis_tolerance": 0.01,
                        "absolute_z_axis_tolerance": 0.01,
                    }
                ],
            }
        ],
    }


def test_pose_goal_places_the_link_so_the_offset_point_hits_the_target():
    req = request_from_moveit_dict(_pose_goal(offset=(0.1, 0.0, 0.0)))
    assert req.goal is None and req.goal_link == "tool0"
    T = req.goal_pose
    assert T is not None
    np.testing.assert_allclose(T[:3, :3] @ [0.1, 0, 0] + T[:3, 3], [0.5, 0.1, 0.4], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0.5, 0.0, 0.4], atol=1e-12)  # rotated 90 deg about z
    assert req.joint_names == ("a", "b")


def _without_orientation(d):
    del d["goal_constraints"][0]["orientation_constraints"]


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (_without_orientation, "exactly one position and one orientation"),
        (
            lambda d: d["goal_constraints"][0].update(gravity_constraints=[{}]),
            r"goal_constraints\[0\]: unknown constraint kinds \['gravity_constraints'\]",
        ),
        (
            lambda d: d["goal_constraints"][0].update(visibility_constraints=[{}]),
            "visibility_constraints are not supported",
        ),
        (lambda d: d["goal_constraints"].append({}), "exactly one goal"),
        (
            lambda d: d.update(path_constraints={"joint_constraints": [{"joint_name": "a"}]}),
            "path_constraints are not supported",
        ),
        (
            lambda d: d["goal_constraints"][0]["position_constraints"][0].update(
                header={"frame_id": "base_link"}
            ),
            r"position_constraints\[0\]\.header\.frame_id: unknown frame 'base_link'",
        ),
        (
            lambda d: d["start_state"]["joint_state"].update(position=[0.0]),
            "2 names but 1 positions",
        ),
        (
            lambda d: d["start_state"]["joint_state"].update(position=[0.0, "0.5"]),
            r"start_state\.joint_state\.position\[1\] must be a number",
        ),
        (
            lambda d: d["goal_constraints"][0]["orientation_constraints"][0].update(
                orientation=[0, 0, 0, 2]
            ),
            r"orientation_constraints\[0\]\.orientation: quaternion",
        ),
    ],
)
def test_bad_requests_raise_naming_the_key(mutate, match):
    d = copy.deepcopy(_pose_goal())
    mutate(d)
    with pytest.raises(SceneError, match=match):
        request_from_moveit_dict(d)


def test_joint_goal_needs_start_values_for_its_joints():
    d = load_yaml(DATA / "robowflex_request.yaml")
    d["start_state"]["joint_state"]["name"][0] = "other"
    with pytest.raises(SceneError, match="no position for the goal's joints"):
        request_from_moveit_dict(d)


def test_file_errors_name_the_file(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text("goal_constraints: []\n")
    with pytest.raises(SceneError, match=r"r\.yaml: goal_constraints: exactly one goal"):
        load_moveit_request(p)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joint_names": 5, "start": [0.0], "goal": [0.0]}, "joint_names must be a tuple"),
        ({"joint_names": ("a", ""), "start": [0, 0], "goal": [0, 0]}, "non-empty strings"),
        ({"joint_names": ("a",), "start": "x", "goal": [0.0]}, "start must be an array"),
        ({"joint_names": ("a",), "start": [0.0, 1.0], "goal": [0.0]}, r"start must have shape"),
        ({"joint_names": ("a",), "start": [0.0]}, "exactly one of goal"),
        ({"joint_names": ("a",), "start": [0.0], "goal_pose": np.eye(4)}, "both goal_pose and"),
    ],
)
def test_a_plan_request_checks_its_fields(kwargs, match):
    from harvest_plan.exceptions import InvalidInputError
    from harvest_plan.scene.moveit_request import PlanRequest

    with pytest.raises(InvalidInputError, match=match):
        PlanRequest(**kwargs)


@pytest.mark.parametrize("bad", [5, None])
def test_a_request_path_must_be_a_path(bad):
    with pytest.raises(SceneError, match="path must be a str or pathlib.Path"):
        load_moveit_request(bad)


def test_a_misspelt_constraint_field_is_refused_not_dropped():
    d = _pose_goal(offset=(0.1, 0.0, 0.0))
    pc = d["goal_constraints"][0]["position_constraints"][0]
    pc["target_point_ofset"] = pc.pop("target_point_offset")
    with pytest.raises(
        SceneError, match=r"position_constraints\[0\]: unknown keys \['target_point_ofset'\]"
    ):
        request_from_moveit_dict(d)
    d = _pose_goal()
    d["goal_constraints"][0]["orientation_constraints"][0]["absolute_x_axis_tolerence"] = 0.1
    with pytest.raises(SceneError, match="in an orientation constraint message"):
        request_from_moveit_dict(d)


def test_a_constraint_header_in_a_given_frame_moves_the_goal():
    d = _pose_goal()
    for c in ("position_constraints", "orientation_constraints"):
        d["goal_constraints"][0][c][0]["header"] = {"frame_id": "base"}
    T_base = np.eye(4)
    T_base[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90 degrees about z
    T_base[:3, 3] = [1.0, 2.0, 3.0]
    req = request_from_moveit_dict(d, frames={"base": T_base})
    world = request_from_moveit_dict(_pose_goal())
    np.testing.assert_allclose(req.goal_pose, T_base @ world.goal_pose, atol=1e-12)
