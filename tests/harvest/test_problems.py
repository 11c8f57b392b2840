import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from harvest_plan.collision.checker import CollisionChecker
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.harvest.problems import (
    APPROACH_M,
    HOME_TIP_WORLD,
    HarvestProblem,
    arm_configuration_tool_up,
    load_problems,
    save_problems,
    scene_from_json,
    scene_to_json,
    standard_problems,
)
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import Box, Capsule, Cylinder, Mesh, Scene, Sphere

DATA = Path(__file__).resolve().parents[1] / "data"
N = 6


@pytest.fixture(scope="module")
def robot() -> DualArmRobot:
    return DualArmRobot.default()


@pytest.fixture(scope="module")
def problems(robot, tmp_path_factory) -> list[HarvestProblem]:
    return standard_problems(N, seed=0, robot=robot, cache_dir=tmp_path_factory.mktemp("p"))


def test_count_names_and_scenes(problems):
    assert len(problems) == N
    assert len({p.name for p in problems}) == N
    for p in problems:
        n_fruit = sum(1 for name in p.scene.names if name.startswith("fruit_"))
        assert 30 <= n_fruit <= 60
        assert any(name.startswith("branch_") for name in p.scene.names)
        assert p.fruit in p.scene.names and p.arm in ("upper", "lower") and p.joints == p.arm
        assert p.start_kind in ("home", "drop")
        assert not p.scene.allowed  # the target is an obstacle like every other fruit


def test_start_and_goal_valid_and_collision_free(problems, robot):
    checkers: dict[int, CollisionChecker] = {}
    for p in problems:
        group = robot.groups[p.joints]
        group.check(p.start)
        group.check(p.goal)
        assert not np.allclose(p.start, p.goal)
        checker = checkers.setdefault(id(p.scene), CollisionChecker(robot, p.scene))
        for q in (p.start, p.goal):
            assert not checker.in_collision(robot.full_configuration(group, q, p.q_fixed))


def test_goal_is_the_pregrasp_below_the_target(problems, robot):
    for p in problems:
        fruit = p.scene.get(p.fruit)
        assert isinstance(fruit, Sphere)
        q = robot.full_configuration(robot.groups[p.joints], p.goal, p.q_fixed)
        tip = robot.frame_pose(f"{p.arm}_ee_tip", q)
        np.testing.assert_allclose(tip[:3, 2], [0.0, 0.0, 1.0], atol=1e-6)  # pointing up
        expected = fruit.position - np.array([0.0, 0.0, fruit.radius_m + APPROACH_M])
        np.testing.assert_allclose(tip[:3, 3], expected, atol=1e-6)


def test_other_arm_fixed_at_home(problems, robot):
    for p in problems:
        other = "lower" if p.arm == "upper" else "upper"
        home = arm_configuration_tool_up(robot, other, HOME_TIP_WORLD[other])
        np.testing.assert_allclose(p.q_fixed[robot.groups[other].q_indices], home)
        tip = robot.frame_pose(f"{other}_ee_tip", p.q_fixed)
        np.testing.assert_allclose(tip[:3, 3], HOME_TIP_WORLD[other], atol=1e-6)


def test_deterministic_and_cached(problems, robot, tmp_path):
    again = standard_problems(N, seed=0, robot=robot, cache_dir=tmp_path, use_cache=False)
    assert [p.name for p in again] == [p.name for p in problems]
    for a, b in zip(problems, again, strict=True):
        np.testing.assert_array_equal(a.goal, b.goal)
        np.testing.assert_array_equal(a.start, b.start)
        assert a.scene.objects == b.scene.objects
    assert len(list(tmp_path.glob("problems_*.json"))) == 1
    cached = standard_problems(N, seed=0, robot=robot, cache_dir=tmp_path)
    assert [p.name for p in cached] == [p.name for p in problems]
    # A cache file cut off mid-write (or otherwise damaged) is regenerated, not an error.
    (path,) = tmp_path.glob("problems_*.json")
    path.write_text(path.read_text()[:100])
    healed = standard_problems(N, seed=0, robot=robot, cache_dir=tmp_path)
    assert [p.name for p in healed] == [p.name for p in problems]
    assert len(load_problems(path)) == N


def test_save_load_round_trip(problems, tmp_path):
    path = tmp_path / "p.json"
    save_problems(path, problems)
    loaded = load_problems(path)
    doc = json.loads(path.read_text())
    assert len(doc["scenes"]) == len({id(p.scene) for p in problems})  # scenes stored once
    for a, b in zip(problems, loaded, strict=True):
        assert (a.name, a.joints, a.arm, a.fruit, a.fruit_index, a.kind, a.seed) == (
            b.name,
            b.joints,
            b.arm,
            b.fruit,
            b.fruit_index,
            b.kind,
            b.seed,
        )
        np.testing.assert_array_equal(a.start, b.start)
        np.testing.assert_array_equal(a.q_fixed, b.q_fixed)
        assert a.scene.objects == b.scene.objects and a.scene.allowed == b.scene.allowed


def test_scene_json_is_lossless():
    T = np.eye(4)
    T[:3, 3] = (0.1, 0.2, 0.3)
    scene = Scene(
        (
            Sphere("s", 0.04, T),
            Box("b", (0.1, 0.2, 0.3)),
            Cylinder.between("c", [0, 0, 0], [0.3, 0.1, 1.0], 0.02),
            Capsule.between("k", [0, 1, 0], [1, 1, 0.5], 0.01),
            Mesh("m", [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]], T),
        ),
        frozenset({("s", "upper_ee")}),
    )
    again = scene_from_json(json.loads(json.dumps(scene_to_json(scene))))
    assert again.objects == scene.objects and again.allowed == scene.allowed


def test_user_problem_file(robot, tmp_path):
    for name in ("problems_user.json", "moveit_scene.yaml"):
        shutil.copy(DATA / name, tmp_path / name)
    problems = load_problems(tmp_path / "problems_user.json", robot=robot)
    assert [p.name for p in problems] == ["shared_scene", "moveit_yaml_scene", "inline_scene"]
    assert problems[0].fruit == "fruit_0" and len(problems[0].scene) == 2
    assert "crate/0" in problems[1].scene.names  # read from the MoveIt YAML beside it
    assert isinstance(problems[1].joints, tuple) and problems[1].q_fixed.shape == (12,)
    assert isinstance(problems[2].scene.get("box"), Box)


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d["problems"][0].pop("goal"), "lacks"),
        (lambda d: d["problems"][0].update(scene="nowhere"), "neither a key"),
        (lambda d: d["problems"][0].update(start=[0.0, "x"]), "list of numbers"),
        (lambda d: d["problems"][0].update(goal=[0.0] * 5), "start has 6 values"),
        (lambda d: d["problems"].append(dict(d["problems"][0])), "duplicate"),
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d["problems"][0].update(fruit="fruit_9"), "not in its scene"),
        (lambda d: d["problems"][0].update(joints=5), "joints must be a group name or a list"),
        (lambda d: d["problems"][0].update(joints=[]), "joints must be a group name or a list"),
    ],
)
def test_malformed_problem_files_raise(tmp_path, mutate, match):
    doc = json.loads((DATA / "problems_user.json").read_text())
    doc["problems"] = doc["problems"][:1]
    mutate(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InvalidInputError, match=match):
        load_problems(path)


def test_robot_checks_joint_limits(robot, tmp_path):
    doc = json.loads((DATA / "problems_user.json").read_text())
    doc["problems"] = doc["problems"][:1]
    doc["problems"][0]["goal"] = [10.0, 0, 0, 0, 0, 0]
    path = tmp_path / "limits.json"
    path.write_text(json.dumps(doc))
    load_problems(path)  # fine without a robot
    with pytest.raises(InvalidInputError, match="outside its limits"):
        load_problems(path, robot=robot)


def test_inline_moveit_scenes_read_mesh_files_beside_the_problem_file(robot, tmp_path, monkeypatch):
    import trimesh

    from harvest_plan.scene.scene import Mesh

    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(tmp_path / "crate.stl")
    doc = json.loads((DATA / "problems_user.json").read_text())
    doc["problems"] = doc["problems"][2:]  # the inline native scene
    doc["problems"][0]["scene"] = {
        "moveit": {"collision_objects": [{"id": "crate", "meshes": [{"resource": "crate.stl"}]}]}
    }
    doc["problems"][0].pop("fruit", None)
    (tmp_path / "p.json").write_text(json.dumps(doc))
    monkeypatch.chdir("/")
    (problem,) = load_problems(tmp_path / "p.json", robot=robot)
    assert isinstance(problem.scene.get("crate"), Mesh)
