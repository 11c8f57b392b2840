"""``harvest-plan bench`` (harvest_plan/bench/runner.py): exit status and error summary."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest
from records_support import make_record

from harvest_plan.bench import ompl_log, runner
from harvest_plan.bench.runner import error_summary, main
from harvest_plan.bench.worker import error_planner_status
from harvest_plan.exceptions import (
    InvalidGoalError,
    InvalidStartError,
    JointLimitError,
    PlannerError,
)
from tests.moveit_support import TWO_JOINT_URDF, two_joint_request


def _moveit_folder(tmp_path: Path, goals: list[tuple[float, float]]) -> tuple[Path, Path]:
    urdf = tmp_path / "two.urdf"
    urdf.write_text(TWO_JOINT_URDF)
    folder = tmp_path / "set"
    folder.mkdir()
    for i, goal in enumerate(goals, 1):
        (folder / f"scene{i:04d}.yaml").write_text("world: {collision_objects: []}\n")
        (folder / f"request{i:04d}.yaml").write_text(two_joint_request(goal=goal))
    return urdf, folder


def _bench(urdf: Path, folder: Path, out: Path) -> int:
    return main([
        "--problems", f"moveit:{folder}", "--urdf", str(urdf), "--planners", "RRTConnect",
        "--runs", "2", "--workers", "1", "--time-limit", "0.5", "--out", str(out),
        "--no-db", "--no-plots", "--quiet",
    ])  # fmt: skip


def test_every_run_refused_as_input_exits_1_and_records_an_invalid_goal(tmp_path, capsys):
    urdf, folder = _moveit_folder(tmp_path, [(5.0, 0.0)])  # j0 goal outside [-1, 1]
    assert _bench(urdf, folder, tmp_path / "out") == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert err[-1].startswith("harvest-plan bench: error: 2 of 2 runs failed with errors: ")
    assert "set_0001 RRTConnect seed 0" in err[-1] and "j0" in err[-1]
    runs = json.loads((tmp_path / "out" / "runs.json").read_text())
    assert [(r["status"], r["planner_status"]) for r in runs] == [("error", "Invalid goal")] * 2
    assert all("outside its limits" in r["error"] for r in runs)


def test_some_runs_raising_is_a_warning_and_exit_0(tmp_path, capsys):
    urdf, folder = _moveit_folder(tmp_path, [(0.5, 0.5), (5.0, 0.0)])
    assert _bench(urdf, folder, tmp_path / "out") == 0
    err = capsys.readouterr().err
    assert "harvest-plan bench: warning: 2 of 4 runs failed with errors: set_0002" in err


def test_bad_planner_params_are_refused_before_any_run(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["--problems", "reference", "--planners", "TRRT", "--out", str(out)]
    assert main([*args, "--params", '{"TRRT": {"nope": 1}}']) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("harvest-plan bench: error: unknown parameter 'nope' for planner TRRT")
    assert "goal_bias" in err  # the valid names
    assert main([*args, "--params", '{"TRRT": {"goal_bias": 2}}']) == 2
    assert "TRRT parameter goal_bias" in capsys.readouterr().err
    assert not (out / "runs.jsonl").exists()


def test_error_summary_counts_and_quotes_the_first_error():
    ok = make_record()
    bad = make_record(problem="p1", planner="B", seed=3, status="error", error="Boom: x\n y")
    assert error_summary([ok, ok]) is None
    assert error_summary([ok, bad, bad]) == (
        2,
        "2 of 3 runs failed with errors: p1 B seed 3: Boom: x y",
    )


@pytest.mark.parametrize(
    ("error", "status"),
    [
        (InvalidStartError("start in collision"), "Invalid start"),
        (InvalidGoalError("goal in collision"), "Invalid goal"),
        (JointLimitError("goal joint j0 = 5 is outside its limits"), "Invalid input"),
        (PlannerError("unknown parameter"), "Invalid input"),
        (RuntimeError("segfault-ish"), "Crash"),
    ],
)
def test_a_raised_input_error_is_not_a_crash(error, status):
    assert error_planner_status(error) == status


@pytest.mark.parametrize(
    ("planners", "match"),
    [("RRT,RRT", r"planners repeat: \['RRT', 'RRT'\]"), ("RRTConnect,,RRT", "empty name")],
)
def test_a_planner_list_with_repeats_or_empty_names_is_refused(tmp_path, capsys, planners, match):
    args = ["--problems", "reference", "--planners", planners, "--out", str(tmp_path / "out")]
    assert main(args) == 2
    assert re.search(match, capsys.readouterr().err)


def _reference_args(out: Path) -> list[str]:
    return ["--problems", "reference", "--planners", "RRTConnect", "--runs", "1", "--out", str(out)]


def _error_line(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert err[0].startswith("harvest-plan bench: error: "), err
    return err[0]


def test_a_missing_ompl_benchmark_statistics_is_refused_before_any_run(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(ompl_log, "statistics_command", lambda: None)
    monkeypatch.setattr(runner, "_load_problem_sources", _no_work)
    out = tmp_path / "out"
    assert main(_reference_args(out)) == 2
    line = _error_line(capsys)
    assert "ompl_benchmark_statistics" in line and "is not installed" in line
    assert "pip install 'harvest_plan[bench]'" in line and line.endswith("or pass --no-db")
    assert not (out / "runs.jsonl").exists()
    # --no-db needs no statistics script: the checks pass
    ns = runner.build_parser().parse_args([*_reference_args(out), "--no-db"])
    assert runner._check_bench_args(ns).planners == ("RRTConnect",)


@pytest.mark.parametrize(
    ("missing", "args", "needles"),
    [
        ("ray", ["--executor", "ray"], ("--executor ray needs Ray", "harvest_plan[ray]")),
        ("matplotlib", ["--no-db"], ("box plots need matplotlib", "or pass --no-plots")),
    ],
)
def test_a_missing_optional_package_is_refused_before_any_run(
    tmp_path, capsys, monkeypatch, missing, args, needles
):
    found = runner._module_found
    monkeypatch.setattr(runner, "_module_found", lambda name: name != missing and found(name))
    monkeypatch.setattr(runner, "_load_problem_sources", _no_work)
    assert main([*_reference_args(tmp_path / "out"), *args]) == 2
    line = _error_line(capsys)
    for n in needles:
        assert n in line, (n, line)


def _no_work(*args, **kwargs):
    raise AssertionError("the sweep started")


def test_module_found_does_not_import(monkeypatch):
    assert runner._module_found("json") is True
    assert runner._module_found("no_such_module_xyz") is False


def test_statistics_command_needs_the_ompl_module_or_a_script_on_path(monkeypatch, tmp_path):
    real_find_spec = ompl_log.importlib.util.find_spec
    here = ompl_log.statistics_command()
    assert here is not None  # the test environment has the bench extra
    assert here[-1].endswith("ompl_benchmark_statistics") or here[-2:] == [
        "-m",
        "ompl.ompl_benchmark_statistics",
    ]
    monkeypatch.setattr(
        ompl_log.importlib.util,
        "find_spec",
        lambda name, *a: None if name == "ompl" else real_find_spec(name, *a),
    )
    monkeypatch.setattr(ompl_log.shutil, "which", lambda name: None)
    assert ompl_log.statistics_command() is None
    # the script beside this interpreter imports the missing module: it does not count
    beside = Path(sys.executable).with_name("ompl_benchmark_statistics")
    monkeypatch.setattr(ompl_log.shutil, "which", lambda name: str(beside))
    assert ompl_log.statistics_command() is None
    with pytest.raises(RuntimeError, match="is not installed: pip install 'harvest_plan"):
        ompl_log.run_benchmark_statistics([tmp_path / "x.log"], tmp_path / "x.db")
    other = tmp_path / "ompl_benchmark_statistics"  # another install's script, on PATH
    monkeypatch.setattr(ompl_log.shutil, "which", lambda name: str(other))
    assert ompl_log.statistics_command() == [str(other)]


def test_one_run_on_one_worker_is_said_in_the_singular(tmp_path, capsys):
    urdf, folder = _moveit_folder(tmp_path, [(0.5, 0.5)])
    rc = main([
        "--problems", f"moveit:{folder}", "--urdf", str(urdf), "--planners", "RRTConnect",
        "--runs", "1", "--workers", "1", "--time-limit", "0.5", "--out", str(tmp_path / "out"),
        "--no-db", "--no-plots", "--quiet",
    ])  # fmt: skip
    assert rc == 0
    out = capsys.readouterr().out
    assert re.search(r"\n1 run \(1 new in [0-9.]+ s, 1 process worker\); files in ", out), out


def test_error_summary_of_one_run_is_singular():
    bad = make_record(problem="p1", planner="B", seed=3, status="error", error="Boom")
    assert error_summary([bad]) == (1, "1 of 1 run failed with errors: p1 B seed 3: Boom")
