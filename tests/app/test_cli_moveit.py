"""``harvest-plan plan --urdf --scene --request`` and ``bench --problems moveit:DIR``."""

from __future__ import annotations

import json

import pytest

from harvest_plan.app.cli import main
from harvest_plan.bench.moveit_problem_sets import generate_problem_set
from harvest_plan.paths import urdf_dir
from harvest_plan.scene.moveit_io import load_moveit_scene, save_moveit_scene


@pytest.fixture(scope="module")
def dual_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("dual_set")
    generate_problem_set("dual_arm", out, n_per_scenario=1, seed=0, scenarios=["box"])
    return out


@pytest.mark.parametrize("scene_kind", ["yaml", "scene"])
def test_plan_moveit_form_writes_the_result(dual_set, tmp_path, capsys, scene_kind):
    scene = dual_set / "box" / "scene0001.yaml"
    if scene_kind == "scene":  # the same scene as MoveIt's text geometry
        scene = tmp_path / "scene0001.scene"
        save_moveit_scene(load_moveit_scene(dual_set / "box" / "scene0001.yaml"), scene)
    out = tmp_path / "r" / "path.json"
    rc = main([
        "plan", "--urdf", str(urdf_dir() / "dual_arm.urdf"), "--srdf",
        str(urdf_dir() / "dual_arm.srdf"), "--scene", str(scene),
        "--request", str(dual_set / "box" / "request0001.yaml"), "--planner", "RRTConnect",
        "--time-limit", "2", "--out", str(out),
    ])  # fmt: skip
    data = json.loads(out.read_text())
    assert rc == (0 if data["success"] else 1)
    assert data["validated"] == data["success"]
    assert {"planning_time_s", "simplify_time_s", "validation_time_s", "wall_time_s"} <= set(data)
    assert len(data["joint_names"]) == 6 and data["time_limit_s"] == 2.0


def test_plan_moveit_form_errors_are_clear(dual_set, capsys):
    rc = main(["plan", "--urdf", str(urdf_dir() / "dual_arm.urdf"), "--scene", "x.yaml"])
    assert rc == 2 and "--request" in capsys.readouterr().err
    bad = dual_set / "bad.yaml"
    bad.write_text(
        "goal_constraints: [{joint_constraints: "
        "[{joint_name: upper_shoulder_pan_joint, position: '1'}]}]\n"
    )
    rc = main([
        "plan", "--urdf", str(urdf_dir() / "dual_arm.urdf"),
        "--scene", str(dual_set / "box" / "scene0001.yaml"), "--request", str(bad),
    ])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "goal_constraints[0].joint_constraints[0].position" in err


def test_bench_runs_a_moveit_folder(dual_set, tmp_path, capsys):
    rc = main([
        "bench", "--problems", f"moveit:{dual_set}", "--urdf", str(urdf_dir() / "dual_arm.urdf"),
        "--srdf", str(urdf_dir() / "dual_arm.srdf"), "--planners", "RRTConnect", "--runs", "1",
        "--workers", "1", "--no-db", "--no-plots", "--quiet", "--out", str(tmp_path / "b"),
    ])  # fmt: skip
    assert rc == 0
    runs = [json.loads(line) for line in (tmp_path / "b" / "runs.jsonl").read_text().splitlines()]
    assert len(runs) == 1 and runs[0]["problem"] == "box_0001"


def test_plan_moveit_form_with_a_pose_goal(dual_set, tmp_path):
    import pinocchio as pin
    import yaml

    from harvest_plan.robot.dual_arm import DualArmRobot
    from harvest_plan.scene.moveit_request import load_moveit_request

    robot = DualArmRobot.default()
    req_path = dual_set / "box" / "request0001.yaml"
    req = load_moveit_request(req_path)
    q = robot.home()
    for name, v in req.start_state.items():
        q[robot.group([name]).q_indices[0]] = v
    assert req.goal is not None
    q[robot.group(list(req.joint_names)).q_indices] = req.goal
    T = robot.frame_pose("upper_tool0", q)
    v = pin.SE3ToXYZQUAT(pin.SE3(T[:3, :3], T[:3, 3]))
    data = yaml.safe_load(req_path.read_text())
    data["goal_constraints"] = [
        {
            "position_constraints": [
                {
                    "link_name": "upper_tool0",
                    "constraint_region": {"primitive_poses": [{"position": v[:3].tolist()}]},
                }
            ],
            "orientation_constraints": [
                {"link_name": "upper_tool0", "orientation": v[3:].tolist()}
            ],
        }
    ]
    pose_req = tmp_path / "pose.yaml"
    pose_req.write_text(yaml.safe_dump(data))
    out = tmp_path / "pose.json"
    main([
        "plan", "--urdf", str(urdf_dir() / "dual_arm.urdf"), "--srdf",
        str(urdf_dir() / "dual_arm.srdf"), "--scene", str(dual_set / "box" / "scene0001.yaml"),
        "--request", str(pose_req), "--planner", "RRTConnect", "--time-limit", "2",
        "--out", str(out), "--collision", "exact",
    ])  # fmt: skip
    res = json.loads(out.read_text())
    assert res["goal_link"] == "upper_tool0" and res["path"]
    q_end = q.copy()
    q_end[robot.group(res["joint_names"]).q_indices] = res["path"][-1]
    T_end = robot.frame_pose("upper_tool0", q_end)
    assert res["success"], res["message"]
    assert abs(T_end - T).max() < 1e-6
