"""Every CLI option is checked before work starts: one error line on stderr, exit 2."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvest_plan.app import cli
from harvest_plan.bench import runner


def _one_error_line(capsys: pytest.CaptureFixture[str], prog: str, *needles: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{prog}: error: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--planner", "FOO"], ("--planner", "FOO", "TRRT")),
        (["--time-limit", "-1"], ("--time-limit", "> 0")),
        (["--time-limit", "nan"], ("--time-limit", "finite")),
        (["--time-limit", "1e10"], ("--time-limit", "<=")),
        (["--max-targets", "-1"], ("--max-targets", ">= 1")),
        (["--max-targets", "0"], ("--max-targets",)),
        (["--give-up", "0"], ("--give-up",)),
        (["--n-fruits", "5"], ("--n-fruits", "30")),
        (["--seed", "-3"], ("--seed", ">= 0")),
        (["--x-range", "1", "-1"], ("--x-range", "LOW < HIGH")),
        (["--x-range", "nan", "1"], ("--x-range LOW",)),
        (["--planning-time", "0"], ("--planning-time",)),
        (["--twist-acceleration", "-2"], ("--twist-acceleration",)),
        (["--uncertain-threshold", "2"], ("--uncertain-threshold",)),
        (["--seed", "abc"], ("--seed", "invalid int")),
        (["--kind", "plum"], ("--kind",)),
    ],
)
def test_bad_demo_options_exit_2_with_one_line(
    args: list[str], needles: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    try:
        rc = cli.main(["demo", "--out", str(out), *args])
    except SystemExit as e:  # argparse's own type/choice errors
        rc = e.code  # type: ignore[assignment]
    assert rc == 2
    prog = (
        "harvest-plan demo" if "invalid" in needles[-1] or args[0] == "--kind" else "harvest-plan"
    )
    _one_error_line(capsys, prog, *needles)
    assert not out.exists()  # refused before any work, the output folder included


def test_unwritable_out_is_refused_up_front(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["demo", "--out", "/proc/x"]) == 2
    _one_error_line(capsys, "harvest-plan", "--out", "/proc/x")


def test_out_that_is_a_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    assert cli.main(["demo", "--out", str(f)]) == 2
    _one_error_line(capsys, "harvest-plan", f"--out {str(f)!r} is a file, not a folder")
    assert cli.main(["demo", "--out", str(f / "sub")]) == 2
    _one_error_line(capsys, "harvest-plan", f"{str(f)!r} is a file, not a folder")
    assert f.read_text() == "x"


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["demo", "--out", ""], "--out"),
        (["demo", "--out", "  "], "--out"),
        (["plan", "p.yaml", "--out", ""], "--out"),
        (["plan", ""], "problem"),
        (["plan", "--urdf", "", "--scene", "s.yaml", "--request", "r.yaml"], "--urdf"),
        (["plan", "--urdf", "u.urdf", "--scene", "", "--request", "r.yaml"], "--scene"),
        (["bench", "--out", ""], "--out"),
    ],
)
def test_an_empty_path_is_refused_not_read_as_the_current_folder(
    argv: list[str],
    flag: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p.yaml").write_text("group: upper\nstart: [0]\ngoal: [0]\n")
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2
    prog = "harvest-plan " + argv[0]
    _one_error_line(capsys, prog, f"argument {flag}: empty path", "give a file or folder name")
    assert [p.name for p in tmp_path.iterdir()] == ["p.yaml"]  # nothing written here


@pytest.mark.parametrize("flag", ["problem file", "--urdf", "--scene", "--request"])
def test_plan_says_a_folder_is_not_a_file(
    flag: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sets").mkdir()
    for name in ("u.urdf", "s.yaml", "r.yaml"):
        (tmp_path / name).write_text("x")
    if flag == "problem file":
        argv = ["plan", "sets"]
    else:
        files = {"--urdf": "u.urdf", "--scene": "s.yaml", "--request": "r.yaml", flag: "sets"}
        argv = ["plan", *(x for kv in files.items() for x in kv)]
    assert cli.main(argv) == 2
    line = _one_error_line(capsys, "harvest-plan", f"{flag} 'sets' is a folder, not a file")
    assert "does not exist" not in line


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--single-stop", "--stops", "2"], ("--stops is a row-mode option", "--single-stop")),
        (["--n-fruits", "40", "--row-length", "3"], ("--row-length", "--n-fruits selects")),
        (["--x-range", "-1", "1", "--occupancy", "off"], ("--occupancy", "--x-range selects")),
        (["--max-targets", "2", "--row-length", "2.7"], ("--row-length", "--max-targets")),
        (["--single-stop", "--occupancy", "all"], ("--occupancy", "single-stop mode")),
        (
            ["--targets", "ground-truth", "--uncertain-threshold", "0.2"],
            ("--uncertain-threshold applies to --targets perception only", "ground-truth"),
        ),
    ],
)
def test_an_option_of_the_other_demo_mode_is_refused(
    args: list[str], needles: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert cli.main(["demo", "--out", str(out), *args]) == 2
    _one_error_line(capsys, "harvest-plan", *needles)
    assert not out.exists()


def test_plan_on_a_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["plan", str(tmp_path / "nope.yaml")]) == 2
    _one_error_line(capsys, "harvest-plan", "nope.yaml", "does not exist")


@pytest.mark.parametrize(
    ("text", "args", "needles"),
    [
        ("group: upper\nstart: [0]\ngoal: [0]\n", ["--planner", "FOO"], ("--planner",)),
        ("group: upper\nstart: [0]\ngoal: [0]\n", ["--time-limit", "0"], ("--time-limit",)),
        ("group: upper\nstart: [0]\ngoal: [0]\n", ["--seed", "-1"], ("--seed",)),
        ("group: [upper\n", [], ("not valid",)),
        ("- 1\n- 2\n", [], ("mapping",)),
        ("group: upper\n", [], ("missing keys",)),
    ],
)
def test_bad_plan_input(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    text: str,
    args: list[str],
    needles: tuple[str, ...],
) -> None:
    problem = tmp_path / "p.yaml"
    problem.write_text(text)
    assert cli.main(["plan", str(problem), *args]) == 2
    _one_error_line(capsys, "harvest-plan", *needles)


def test_plan_out_folder_is_refused_up_front(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    problem = tmp_path / "p.yaml"
    problem.write_text("group: upper\nstart: [0]\ngoal: [0]\n")
    assert cli.main(["plan", str(problem), "--out", "/proc/x/r.json"]) == 2
    _one_error_line(capsys, "harvest-plan", "--out")
    assert cli.main(["plan", str(problem), "--out", str(tmp_path)]) == 2
    _one_error_line(capsys, "harvest-plan", "is a folder")


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--planners", "FOO"], ("unknown planner 'FOO'",)),
        (["--problems", "/no/such/problems.json"], ("--problems", "problems.json")),
        (["--runs", "0"], ("--runs",)),
        (["--n-problems", "0"], ("--n-problems",)),
        (["--n-problems", "100000000"], ("--n-problems must be <= 300", "100000000")),
        (["--runs", "100000"], ("--runs must be <= 10000",)),
        (["--workers", "5000"], ("--workers must be <= 1024",)),
        (["--ray-address", "auto"], ("--ray-address 'auto' needs --executor ray",)),
        (["--urdf", ""], ("--urdf: empty path ''",)),
        (["--srdf", " "], ("--srdf: empty path ' '",)),
        (["--problems", "."], ("--problems '.' is a folder, not a JSON file", "'moveit:.'")),
        (["--workers", "0"], ("--workers",)),
        (["--time-limit", "inf"], ("--time-limit",)),
        (["--optimizing-time-limit", "-1"], ("--optimizing-time-limit",)),
        (["--peer-motion-step", "0"], ("--peer-motion-step",)),
        (["--params", "{not json"], ("--params",)),
        (["--params", '{"TRRT": 3}'], ("--params",)),
        (["--params", '{"NOPE": {}}'], ("--params", "NOPE")),
        (["--params", '{"TRRT": {"nope": 1}}'], ("unknown parameter 'nope'", "TRRT", "range")),
        (
            ["--planners", "RRTConnect", "--params", '{"RRTConnect": {"range": -1}}'],
            ("RRTConnect parameter range",),
        ),
        (["--out", "/proc/x"], ("--out",)),
        (["--peer-planners", "FOO"], ("--peer-planners",)),
    ],
)
def test_bad_bench_options_exit_2_with_one_line(
    args: list[str], needles: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["--problems", "reference", "--out", str(tmp_path / "b")]
    assert cli.main(["bench", *base, *args]) == 2
    _one_error_line(capsys, "harvest-plan bench", *needles)


def test_bench_resume_with_other_settings_is_refused_before_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "b"
    out.mkdir()
    cfg = runner.SweepConfig(planners=("RRTConnect",), seeds=(0,), time_limit_s=1.0)
    (out / "sweep.json").write_text(json.dumps({"fingerprint": cfg.fingerprint()}))
    args = ["bench", "--problems", "reference", "--planners", "RRTConnect", "--runs", "1"]
    assert cli.main([*args, "--time-limit", "2", "--out", str(out)]) == 2
    _one_error_line(capsys, "harvest-plan bench", "other settings", "time_limit_s")
    (out / "sweep.json").write_text("{broken")
    assert cli.main([*args, "--out", str(out)]) == 2
    _one_error_line(capsys, "harvest-plan bench", "sweep.json", "unreadable")


@pytest.mark.parametrize("sub", ["demo", "plan", "bench"])
def test_every_option_help_shows_its_default(sub: str, capsys) -> None:
    with pytest.raises(SystemExit):
        cli.main([sub, "--help"])
    out = capsys.readouterr().out.split("options:", 1)[1]
    blocks: dict[str, str] = {}  # first option string of each entry -> its help text
    for entry in re.split(r"\n(?=  -)", out):
        entry = entry.strip()
        if entry.startswith("-"):
            blocks[entry.split()[0].rstrip(",")] = " ".join(entry.split())
    parser = runner.build_parser() if sub == "bench" else cli._parser()
    if sub != "bench":
        subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = subparsers.choices[sub]
    checked = 0
    for action in parser._actions:
        if action.option_strings and action.dest != "help":
            text = blocks[action.option_strings[0]]
            assert "(default" in text, text
            checked += 1
    assert checked >= 4


def test_top_level_help_has_no_rst_backticks(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    assert "``" not in out and "demo" in out and "bench" in out


def test_console_script_gives_no_traceback(tmp_path: Path) -> None:
    """The installed entry point, as a user runs it."""
    exe = Path(sys.executable).with_name("harvest-plan")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "harvest_plan.app.cli"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    run = subprocess.run(
        [*cmd, "demo", "--planner", "FOO", "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120, env=env, check=False,
    )  # fmt: skip
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr


@pytest.mark.parametrize(
    ("problem", "needles"),
    [
        ({"group": "upper", "start": "abc", "goal": [0] * 6}, ("start",)),
        ({"group": "upper", "start": [0] * 6, "goal": [[1], [2, 3]]}, ("goal",)),
        ({"group": "upper", "start": [0] * 6, "goal": [0] * 6, "orchard": 3}, ("orchard",)),
        (
            {"group": "upper", "start": [0] * 6, "goal": [0] * 6, "orchard": {"nope": 1}},
            ("orchard", "nope"),
        ),
        (
            {"group": "upper", "start": [0] * 6, "goal": [0] * 6, "orchard": {}, "scene": {}},
            ("give one of",),
        ),
        (  # the benchmark's problem-set format: say which command reads it
            {"format": "harvest_plan/problems", "version": 1, "problems": [{}, {}]},
            ("is a problem set", "2 problems", "harvest-plan bench --problems", "p.json"),
        ),
        ({"problems": []}, ("is a problem set", "0 problems", "harvest-plan bench --problems")),
        ({"problems": [{}]}, ("is a problem set", "1 problem)", "harvest-plan bench --problems")),
    ],
)
def test_bad_problem_contents(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], problem: dict, needles: tuple[str, ...]
) -> None:
    path = tmp_path / "p.json"
    path.write_text(json.dumps(problem))
    assert cli.main(["plan", str(path)]) == 2
    _one_error_line(capsys, "harvest-plan", *needles)


@settings(max_examples=40)
@given(
    st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not 0 < x <= 1e6),
        st.text(alphabet="0123456789.-+eE xn", min_size=1, max_size=6),
    )
)
def test_any_bad_time_limit_is_one_error_line(value: float | str) -> None:
    text = repr(value) if isinstance(value, float) else value
    try:
        good = 0 < float(text) <= 1e6
    except ValueError:
        good = False
    if good:
        return
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            rc = cli.main(["demo", "--time-limit", text, "--out", "/proc/never"])
        except SystemExit as e:  # argparse: not a float at all
            rc = e.code  # type: ignore[assignment]
    assert rc == 2
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 1 and "--time-limit" in lines[0], err.getvalue()


def test_ctrl_c_is_one_line_and_status_130(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted(args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_demo", interrupted)
    assert cli.main(["demo", "--out", str(tmp_path / "o")]) == 130
    assert capsys.readouterr().err == "harvest-plan: interrupted\n"


_TWO_JOINTS = (
    '<robot name="two"><link name="l0"/><link name="l1"/><link name="l2"/>'
    '<joint name="j0" type="revolute"><parent link="l0"/><child link="l1"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    '<joint name="j1" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
)


@pytest.mark.parametrize(
    ("start", "extra", "needles"),
    [
        (
            "[0, 0]",
            "group_name: nosuchgroup\n",
            ("r.yaml: group_name 'nosuchgroup' is not a group", "known groups: all"),
        ),
        ("[9, 0]", "", ("r.yaml: start_state joint j0 = 9.0000 is outside its limits",)),
        (
            "[0, 0]",
            "allowed_planning_time: 1.0e+308\n",
            ("r.yaml: allowed_planning_time must be <=",),
        ),
    ],
)
def test_bad_moveit_request_is_one_error_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    start: str,
    extra: str,
    needles: tuple[str, ...],
) -> None:
    (tmp_path / "u.urdf").write_text(_TWO_JOINTS)
    (tmp_path / "s.yaml").write_text("world: {collision_objects: []}\n")
    (tmp_path / "r.yaml").write_text(
        f"start_state:\n  joint_state:\n    name: [j0, j1]\n    position: {start}\n"
        "goal_constraints:\n  - joint_constraints:\n"
        "      - {joint_name: j0, position: 0.5}\n      - {joint_name: j1, position: 0.5}\n" + extra
    )
    files = {"--urdf": "u.urdf", "--scene": "s.yaml", "--request": "r.yaml"}
    assert cli.main(["plan", *(x for k, f in files.items() for x in (k, str(tmp_path / f)))]) == 2
    line = _one_error_line(capsys, "harvest-plan", *needles)
    assert "q_fixed" not in line


def test_ensure_output_dir_refuses_an_empty_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from harvest_plan._validation import ensure_output_dir
    from harvest_plan.exceptions import InvalidInputError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(InvalidInputError, match=r"^--out: empty path ''; give a folder name$"):
        ensure_output_dir("--out", "")
    assert ensure_output_dir("--out", "a/b") == Path("a/b") and (tmp_path / "a" / "b").is_dir()
