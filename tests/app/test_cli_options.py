"""``harvest-plan`` options around the runs: -v in either place, --version, old outputs, modes."""

from __future__ import annotations

import importlib.metadata
import logging
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

import harvest_plan
from harvest_plan.app import cli
from harvest_plan.app import demo as demo_mod
from harvest_plan.bench import runner


class _Report:
    wall_time_s = 0.5

    def __init__(self, name: str) -> None:
        self.name = name

    def summary(self) -> str:
        return f"run {self.name}; wall 0.5 s"

    def to_json(self, path: Path) -> Path:
        path.write_text(f'{{"run": "{self.name}"}}')
        return path


@pytest.fixture
def fake_demos(monkeypatch: pytest.MonkeyPatch) -> dict[str, list[Any]]:
    """Replace both demo runs by ones that write report.json (and preview.html) at once."""
    calls: dict[str, list[Any]] = {"row": [], "single": []}

    def write(cfg: Any, out_dir: Path, write_preview: bool, name: str) -> SimpleNamespace:
        report = _Report(name)
        preview = None
        if write_preview:
            preview = out_dir / "preview.html"
            preview.write_text(f"<html>{name}</html>")
        return SimpleNamespace(
            report=report,
            run=SimpleNamespace(report=report),
            report_path=report.to_json(out_dir / "report.json"),
            preview_path=preview,
        )

    def row(cfg: Any, *, out_dir: Path, progress: Any, write_preview: bool) -> SimpleNamespace:
        calls["row"].append(cfg)
        return write(cfg, out_dir, write_preview, f"row{len(calls['row'])}")

    def single(cfg: Any, *, out_dir: Path, progress: Any, write_preview: bool) -> SimpleNamespace:
        calls["single"].append(cfg)
        return write(cfg, out_dir, write_preview, f"single{len(calls['single'])}")

    monkeypatch.setattr(demo_mod, "run_row_demo", row)
    monkeypatch.setattr(demo_mod, "run_demo", single)
    return calls


def test_a_new_report_without_preview_sets_the_old_preview_aside(
    tmp_path: Path, fake_demos: dict[str, list[Any]]
) -> None:
    out = tmp_path / "out"
    assert cli.main(["demo", "--out", str(out), "--no-progress"]) == 0
    assert (out / "preview.html").read_text() == "<html>row1</html>"
    assert cli.main(["demo", "--out", str(out), "--no-progress", "--no-preview"]) == 0
    assert (out / "report.json").read_text() == '{"run": "row2"}'
    assert (out / "report.previous.json").read_text() == '{"run": "row1"}'
    assert not (out / "preview.html").exists()  # no preview of another run beside the report
    assert (out / "preview.previous.html").read_text() == "<html>row1</html>"
    # a third run: row1's preview would no longer match report.previous.json (row2's): removed
    assert cli.main(["demo", "--out", str(out), "--no-progress", "--no-preview"]) == 0
    assert (out / "report.previous.json").read_text() == '{"run": "row2"}'
    assert not (out / "preview.previous.html").exists()
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "report.previous.json"]


def test_a_new_preview_replaces_the_old_and_sets_it_aside_with_its_report(
    tmp_path: Path, fake_demos: dict[str, list[Any]]
) -> None:
    out = tmp_path / "out"
    for _ in range(2):
        assert cli.main(["demo", "--out", str(out), "--no-progress"]) == 0
    assert (out / "preview.html").read_text() == "<html>row2</html>"
    assert (out / "preview.previous.html").read_text() == "<html>row1</html>"
    assert (out / "report.previous.json").read_text() == '{"run": "row1"}'


def test_row_defaults_apply_when_the_row_options_are_not_given(
    tmp_path: Path, fake_demos: dict[str, list[Any]]
) -> None:
    assert cli.main(["demo", "--out", str(tmp_path), "--no-progress", "--no-preview"]) == 0
    (cfg,) = fake_demos["row"]
    assert cfg.row_length_m == cli.DEFAULT_ROW_LENGTH_M == 2.7
    assert cfg.max_stops is None
    assert cfg.harvest.occupancy.points == "fruit-coloured"
    argv = ["demo", "--out", str(tmp_path), "--no-progress", "--no-preview"]
    assert cli.main([*argv, "--row-length", "3.6", "--stops", "2", "--occupancy", "off"]) == 0
    cfg = fake_demos["row"][1]
    assert (cfg.row_length_m, cfg.max_stops, cfg.harvest.occupancy) == (3.6, 2, None)
    assert fake_demos["single"] == []


@pytest.mark.parametrize(
    "option", [["--n-fruits", "40"], ["--x-range", "-0.5", "0.5"], ["--max-targets", "3"]]
)
def test_single_stop_options_select_single_stop_mode(
    tmp_path: Path, fake_demos: dict[str, list[Any]], option: list[str]
) -> None:
    argv = ["demo", "--out", str(tmp_path), "--no-progress", "--no-preview", *option]
    assert cli.main(argv) == 0
    assert fake_demos["row"] == [] and len(fake_demos["single"]) == 1


@pytest.mark.parametrize(
    "argv",
    [
        ["-v", "bench", "--problems", "reference"],
        ["bench", "-v", "--problems", "reference"],
        ["--verbose", "bench", "--verbose", "--problems", "reference"],
    ],
)
def test_verbose_works_before_and_after_bench(
    argv: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[Any] = []
    levels: list[int] = []
    monkeypatch.setattr(runner, "_run", lambda ns: seen.append(ns) or 0)
    monkeypatch.setattr(logging, "basicConfig", lambda **kw: levels.append(kw["level"]))
    assert cli.main(argv) == 0
    assert seen[0].verbose is True and seen[0].problems == ["reference"]
    assert levels == [logging.INFO]


def test_bench_logs_warnings_only_without_verbose(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[Any] = []
    levels: list[int] = []
    monkeypatch.setattr(runner, "_run", lambda ns: seen.append(ns) or 0)
    monkeypatch.setattr(logging, "basicConfig", lambda **kw: levels.append(kw["level"]))
    assert cli.main(["bench", "--problems", "reference"]) == 0
    assert seen[0].verbose is False and levels == [logging.WARNING]


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_works_before_and_after_demo(
    where: str,
    tmp_path: Path,
    fake_demos: dict[str, list[Any]],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    levels: list[int] = []
    monkeypatch.setattr(logging, "basicConfig", lambda **kw: levels.append(kw["level"]))
    demo = ["demo", "--out", str(tmp_path), "--no-progress", "--no-preview"]
    argv = ["-v", *demo] if where == "before" else [*demo, "-v"]
    assert cli.main(argv) == 0
    assert levels == [logging.INFO]
    assert cli.main(demo) == 0
    assert levels == [logging.INFO, logging.WARNING]


def test_version_prints_the_installed_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    expected = importlib.metadata.version("harvest_plan")
    assert capsys.readouterr().out == f"harvest-plan {expected}\n"


def test_version_falls_back_to_the_package_attribute(monkeypatch: pytest.MonkeyPatch) -> None:
    def missing(name: str) -> str:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    monkeypatch.setattr(harvest_plan, "__version__", "9.8.7")
    assert cli._version() == "9.8.7"


def test_plural_is_singular_for_one_only() -> None:
    from harvest_plan._validation import plural

    assert [plural(n, "stop") for n in (0, 1, 2)] == ["0 stops", "1 stop", "2 stops"]
    assert plural(1, "process worker") == "1 process worker"
    assert plural(3, "process worker") == "3 process workers"
    assert plural(2, "body", "bodies") == "2 bodies"


def test_a_refused_perception_run_leaves_the_earlier_outputs_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "report.json").write_text('{"run": "old"}')
    (tmp_path / "preview.html").write_text("old")
    monkeypatch.setattr(demo_mod, "perception_available", lambda: False)
    assert cli.main(["demo", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "install 'harvest_plan[perception]'" in capsys.readouterr().err
    assert (tmp_path / "report.json").read_text() == '{"run": "old"}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["preview.html", "report.json"]
