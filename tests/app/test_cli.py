from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from harvest_plan.app import cli


def test_demo_writes_report_and_preview(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    rc = cli.main(
        [
            "demo",
            "--targets",
            "ground-truth",
            "--n-fruits",
            "30",
            "--x-range",
            "-0.45",
            "0.45",
            "--seed",
            "2",
            "--max-targets",
            "4",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert rc == 0
    report = json.loads((out / "report.json").read_text())
    assert report["targets_source"] == "ground-truth"
    assert report["mode"] == "dual-arm"
    assert report["n_targets"] == 4 and len(report["fruits"]) == 4
    assert report["n_fruits"] == 30
    assert report["n_harvested"] >= 1 and report["n_contacts"] == 0
    for f in report["fruits"]:
        # --max-targets keeps the first targets some arm can grasp: none is unreachable
        assert f["outcome"] in ("harvested", "skipped")
        if f["outcome"] == "harvested":
            assert f["arm"] in ("upper", "lower") and f["planner"] and f["validated"]
            assert len(f["q_grasp"]) == 6
        else:
            assert f["reason"]
    html = (out / "preview.html").read_text()
    assert "MeshCat.Viewer" in html
    printed = capsys.readouterr().out
    assert "makespan" in printed and str(out / "report.json") in printed


def test_perception_demo_reports_its_false_targets(tmp_path: Path) -> None:
    out = tmp_path / "out"
    argv = ["demo", "--n-fruits", "30", "--x-range", "-0.45", "0.45", "--seed", "1"]
    argv += ["--max-targets", "2", "--out", str(out), "--no-progress", "--no-preview"]
    assert cli.main(argv) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["targets_source"] == "perception"
    unmatched = [f for f in report["fruits"] if f["ground_truth"] is None]
    assert report["n_false_targets"] == len(unmatched)
    for f in report["fruits"]:
        if f["ground_truth"] is not None:
            assert f["localisation_error_m"] < 0.05


def test_plan_solves_a_problem_file(tmp_path: Path) -> None:
    q0 = np.zeros(6)
    q1 = np.array([0.5, -0.3, 0.4, 0.0, 0.0, 0.0])
    scene = {"world": {"collision_objects": []}}
    problem = {"group": "upper", "start": q0.tolist(), "goal": q1.tolist(), "scene": scene}
    path = tmp_path / "problem.yaml"
    path.write_text(yaml.safe_dump(problem))
    out = tmp_path / "result.json"
    rc = cli.main(["plan", str(path), "--planner", "RRTConnect", "--out", str(out)])
    res = json.loads(out.read_text())
    assert rc == 0 and res["success"] and res["validated"], res["message"]
    p = np.array(res["path"])
    np.testing.assert_allclose(p[0], q0, atol=1e-9)
    np.testing.assert_allclose(p[-1], q1, atol=1e-9)


def test_plan_reports_bad_problem_file(tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"group": "upper"}))
    assert cli.main(["plan", str(path)]) == 2
    assert "missing keys" in capsys.readouterr().err


def test_plan_refuses_unknown_problem_keys(tmp_path: Path, capsys) -> None:
    path = tmp_path / "extra.yaml"
    path.write_text(yaml.safe_dump({"group": "upper", "start": [0] * 6, "goal": [0] * 6,
                                    "q_fixed": [1.0]}))  # fmt: skip
    assert cli.main(["plan", str(path)]) == 2
    assert "unknown keys ['q_fixed']" in capsys.readouterr().err


def test_bench_is_forwarded(monkeypatch) -> None:
    seen: list[list[str]] = []
    import harvest_plan.bench.runner as bench

    monkeypatch.setattr(bench, "main", lambda argv: seen.append(list(argv)) or 0)
    assert cli.main(["bench", "--quick", "--seed", "3"]) == 0
    assert seen == [["--quick", "--seed", "3"]]


def test_unknown_command_exits() -> None:
    with pytest.raises(SystemExit):
        cli.main(["fly"])
