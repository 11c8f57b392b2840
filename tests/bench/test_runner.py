"""``harvest-plan bench`` (harvest_plan/bench/runner.py): exit status and error summary."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from records_support import make_record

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
