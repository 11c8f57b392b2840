"""Generated MotionBenchMaker-like sets: robowflex files, valid endpoints, loadable by bench."""

from __future__ import annotations

import logging
import shutil

import numpy as np
import pytest

from harvest_plan.bench import moveit_problem_sets
from harvest_plan.bench.moveit_problem_sets import SCENARIOS, generate_problem_set
from harvest_plan.bench.moveit_problems import load_moveit_folder
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.moveit_io import load_moveit_scene, save_moveit_scene
from harvest_plan.scene.moveit_request import load_moveit_request


@pytest.fixture(scope="module")
def ur5_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("ur5_set")
    counts = generate_problem_set("ur5_gripper", out, n_per_scenario=1, seed=3)
    return out, counts


def test_every_scenario_is_written_in_the_robowflex_dialect(ur5_set):
    out, counts = ur5_set
    assert set(counts) == set(SCENARIOS) and sum(counts.values()) >= len(SCENARIOS) - 1
    text = (out / "cage" / "scene0001.yaml").read_text()
    assert "position: [" in text and "type: box" in text and "header" not in text


def test_loaded_problems_have_free_endpoints_and_exact_requests(ur5_set):
    out, _ = ur5_set
    problems = load_moveit_folder(out, urdf=out / "robot.urdf", srdf=out / "robot.srdf")
    assert {p.target for p in problems} <= set(SCENARIOS) and len(problems) >= 6
    robot = Robot.from_urdf(out / "robot.urdf", srdf_path=out / "robot.srdf")
    planner = Planner(robot, fast=False)
    for p in problems:
        scen, number = p.name.rsplit("_", 1)
        req = load_moveit_request(out / scen / f"request{number}.yaml")
        assert req.goal is not None
        np.testing.assert_array_equal(p.goal, req.goal)
        np.testing.assert_array_equal(p.start, req.start)
        for q in (p.start, p.goal):
            full = p.q_fixed.copy()
            full[robot.group(list(p.joints)).q_indices] = q
            assert planner.is_free(full, "exact", scene=p.scene), p.name


def test_same_seed_same_files(tmp_path, ur5_set):
    out, _ = ur5_set
    generate_problem_set("ur5_gripper", tmp_path, n_per_scenario=1, seed=3, scenarios=["box"])
    assert (tmp_path / "box" / "scene0001.yaml").read_text() == (
        out / "box" / "scene0001.yaml"
    ).read_text()


def test_moveit_folder_needs_a_robot(ur5_set):
    with pytest.raises(InvalidInputError, match="--urdf"):
        load_moveit_folder(ur5_set[0], urdf=None)


def test_the_mesh_gripper_set_is_relocatable_and_its_gripper_is_meshes(tmp_path, monkeypatch):
    import shutil

    import coal

    made = tmp_path / "made"
    counts = generate_problem_set(
        "ur5_mesh_gripper", made, n_per_scenario=1, seed=3, scenarios=["cage"]
    )
    assert counts == {"cage": 1}
    moved = tmp_path / "moved"
    shutil.move(made, moved)  # the URDF names its meshes relative to itself
    monkeypatch.chdir(tmp_path)
    robot = Robot.from_urdf(moved / "robot.urdf", srdf_path=moved / "robot.srdf")
    geoms = {g.name.rsplit("_", 1)[0]: g for g in robot.collision_model.geometryObjects}
    for link in ("gripper_palm", "gripper_finger_left", "gripper_finger_right"):
        g = geoms[link]
        assert isinstance(g.geometry, coal.BVHModelBase), link
        assert g.geometry.num_tris >= 256 and str(moved / "meshes") in g.meshPath
    (p,) = load_moveit_folder(moved, urdf=moved / "robot.urdf", srdf=moved / "robot.srdf")
    full = p.q_fixed.copy()
    full[robot.group(list(p.joints)).q_indices] = p.goal
    assert Planner(robot, fast=False).is_free(full, "exact", scene=p.scene)


def test_a_folder_of_text_scenes_gives_the_same_problems(tmp_path, ur5_set):
    out, _ = ur5_set
    src, dst = out / "cage", tmp_path / "cage"
    dst.mkdir()
    for yaml_scene in sorted(src.glob("scene*.yaml")):
        number = yaml_scene.stem.removeprefix("scene")
        save_moveit_scene(load_moveit_scene(yaml_scene), dst / f"scene{number}.scene")
        shutil.copy(src / f"request{number}.yaml", dst)
    urdf, srdf = out / "robot.urdf", out / "robot.srdf"
    (want,) = load_moveit_folder(src, urdf=urdf, srdf=srdf)
    (got,) = load_moveit_folder(dst, urdf=urdf, srdf=srdf)
    assert got.name == want.name and got.scene.names == want.scene.names
    np.testing.assert_array_equal(got.goal, want.goal)
    for a, b in zip(got.scene.objects, want.scene.objects, strict=True):
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)
    shutil.copy(src / "scene0001.yaml", dst)
    with pytest.raises(InvalidInputError, match="two scene files for problem 0001"):
        load_moveit_folder(dst, urdf=urdf, srdf=srdf)


def test_command_line_help_has_a_description_and_every_default(capsys):
    with pytest.raises(SystemExit) as e:
        moveit_problem_sets.main(["--help"])
    assert e.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "Write seeded MotionBenchMaker-like problem sets" in out
    for text in (
        "--n N problems per scenario, 1 to 1000 (default: 10)",
        "--seed SEED seed of the whole set (default: 0)",
        "the arm (default: ur5_gripper)",
        "-v, --verbose log at INFO level (default: False)",
    ):
        assert text in out, text


@pytest.mark.parametrize(("flag", "level"), [([], logging.WARNING), (["-v"], logging.INFO)])
def test_command_line_logs_info_only_with_verbose(tmp_path, monkeypatch, capsys, flag, level):
    levels: list[int] = []
    monkeypatch.setattr(logging, "basicConfig", lambda **kw: levels.append(kw["level"]))
    monkeypatch.setattr(
        moveit_problem_sets, "generate_problem_set", lambda *a, **kw: {"cage": 1, "box": 2}
    )
    assert moveit_problem_sets.main([*flag, "--out", str(tmp_path / "set")]) == 0
    assert levels == [level]
    out = capsys.readouterr().out.splitlines()
    assert out[:2] == ["cage: 1 problem", "box: 2 problems"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--n", "0"], "--n must be >= 1, got 0"),
        (["--seed", "-1"], "--seed must be >= 0"),
        (["--verify", "nan"], "--verify must be finite"),
        (["--scenarios", "nope"], "unknown scenarios ['nope']"),
    ],
)
def test_command_line_bad_options_are_one_error_line(tmp_path, capsys, args, needle):
    assert moveit_problem_sets.main([*args, "--out", str(tmp_path / "set")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    prog = "python -m harvest_plan.bench.moveit_problem_sets"
    assert len(err) == 1 and err[0].startswith(f"{prog}: error: ") and needle in err[0], err
