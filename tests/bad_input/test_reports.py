"""Reports are written atomically; a run that dies leaves no report that looks like its own."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from harvest_plan.app import cli
from harvest_plan.exceptions import PlannerError
from harvest_plan.executive.report import HarvestReport


def _report(monkeypatch: pytest.MonkeyPatch, content: dict[str, object]) -> HarvestReport:
    """A report whose contents are ``content`` (another helper owns the real fields)."""
    monkeypatch.setattr(HarvestReport, "to_dict", lambda self: content)
    return HarvestReport.__new__(HarvestReport)


def test_report_json_round_trips(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _report(monkeypatch, {"n_harvested": 3}).to_json(tmp_path / "sub" / "report.json")
    assert json.loads(path.read_text()) == {"n_harvested": 3}
    assert [p.name for p in path.parent.iterdir()] == ["report.json"]  # no temp file left


def test_a_failed_write_leaves_the_old_report_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "report.json"
    path.write_text('{"old": true}')
    with pytest.raises(ValueError):  # NaN is not JSON: refused before anything is written
        _report(monkeypatch, {"makespan_s": math.nan}).to_json(path)
    assert json.loads(path.read_text()) == {"old": True}

    def disk_full(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError, match="No space"):
        _report(monkeypatch, {"n": 1}).to_json(path)
    assert json.loads(path.read_text()) == {"old": True}
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]


def test_a_demo_that_dies_leaves_no_report_of_its_own(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text('{"run": "older"}')

    def dies(*args: object, **kwargs: object) -> None:
        raise PlannerError("the planning core failed")

    import harvest_plan.app.demo as demo

    monkeypatch.setattr(demo, "run_demo", dies)  # the single-stop run
    monkeypatch.setattr(demo, "run_row_demo", dies)  # the default, a row
    assert cli.main(["demo", "--out", str(out), "--no-progress"]) == 2
    assert "the planning core failed" in capsys.readouterr().err
    assert not (out / "report.json").exists()
    assert json.loads((out / "report.previous.json").read_text()) == {"run": "older"}


def test_demo_time_limit_nan_is_refused_up_front(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """It used to run to the end and then crash while writing the JSON report."""
    assert cli.main(["demo", "--time-limit", "nan", "--out", str(tmp_path / "o")]) == 2
    assert "--time-limit must be finite" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_plan_result_is_written_whole(tmp_path: Path) -> None:
    from harvest_plan.robot.dual_arm import HOME_RAD

    home = list(HOME_RAD["upper"])
    goal = [home[0] + 0.2, *home[1:]]
    problem = tmp_path / "p.json"
    problem.write_text(json.dumps({"group": "upper", "start": home, "goal": goal}))
    out = tmp_path / "res" / "result.json"
    assert cli.main(["plan", str(problem), "--out", str(out), "--planner", "RRTConnect"]) == 0
    assert json.loads(out.read_text())["success"] is True
    assert [p.name for p in out.parent.iterdir()] == ["result.json"]


@pytest.mark.parametrize(
    ("where", "needle"),
    [
        (".", "it is a folder"),
        ("missing/s.yaml", "does not exist"),
        ("f.txt/s.yaml", "not a folder"),
    ],
)
def test_a_scene_written_to_a_bad_path_names_it(tmp_path: Path, where: str, needle: str) -> None:
    from harvest_plan._io import OutputPathError
    from harvest_plan.exceptions import InvalidInputError
    from harvest_plan.scene.moveit_io import save_moveit_scene
    from harvest_plan.scene.scene import Scene, Sphere

    (tmp_path / "f.txt").write_text("a file")
    scene = Scene([Sphere.at("ball", [0.0, 0.0, 0.0], 0.1)])
    target = tmp_path / where
    with pytest.raises(InvalidInputError, match=needle) as exc:
        save_moveit_scene(scene, target)
    assert str(target) in str(exc.value)
    assert isinstance(exc.value, OutputPathError) and isinstance(exc.value, OSError)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]  # no temp file left
