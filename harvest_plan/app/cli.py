"""``harvest-plan`` command line: ``demo`` (simulated harvest), ``plan`` (one problem), ``bench``.

Examples::

    harvest-plan demo                          # a 2.7 m row, perception targets, out/
    harvest-plan demo --row-length 5.4 --stops 6 --seed 2 --out out/row2
    harvest-plan demo --single-stop --targets ground-truth --seed 3 --n-fruits 60
    harvest-plan plan problem.yaml --planner TRRT --out result.json
    harvest-plan plan --urdf ur5.urdf --srdf ur5.srdf --scene scene0001.yaml \
        --request request0001.yaml --planner RRTConnect --out path.json
    harvest-plan bench --help                  # the planner benchmark (harvest_plan.bench)
    harvest-plan -v bench ...                  # INFO logs (-v also after the command)
    harvest-plan --version

A ``plan`` problem file (YAML or JSON) holds ``group`` (``upper``/``lower``/``both`` or joint
names), ``start`` and ``goal`` (joint values, rad) and the scene: either ``scene`` (a MoveIt
planning-scene mapping, see :func:`harvest_plan.scene.moveit_io.scene_from_moveit_dict`), or
``scene_file`` (a MoveIt planning-scene file, YAML or ``.scene``, relative to the problem file),
or ``orchard`` (keyword arguments of :func:`harvest_plan.scene.orchard.generate_orchard`, e.g.
``{seed: 1, n_fruits: 40}``).
A problem *set* (the benchmark's JSON format, :mod:`harvest_plan.harvest.problems`) is refused
with a pointer to ``harvest-plan bench --problems FILE``.

``demo`` runs in row mode unless ``--single-stop`` (or an option of one stop: ``--n-fruits``,
``--x-range``, ``--max-targets``) selects single-stop mode, where the row options
(``--row-length``, ``--stops``, ``--occupancy``) are refused. An earlier run's
``report.json`` and ``preview.html`` in ``--out`` become ``report.previous.json`` and
``preview.previous.html``.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from harvest_plan._argparse import HelpFormatter, OneLineErrorParser
from harvest_plan._io import write_json_atomic
from harvest_plan._validation import (
    MAX_TIME_LIMIT_S,
    as_array,
    as_choice,
    as_float,
    as_int,
    as_time_limit,
    ensure_output_dir,
    path_argument,
    plural,
)
from harvest_plan.exceptions import HarvestPlanError, InvalidInputError

__all__ = ["main"]

logger = logging.getLogger(__name__)


def _parser() -> argparse.ArgumentParser:
    p = OneLineErrorParser(
        prog="harvest-plan",
        description="harvest-plan command line: demo (simulated harvest), plan (one problem), "
        "bench (the planner benchmark).",
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "-v", "--verbose", action="store_true",
        help="log at INFO level (also after the command: harvest-plan bench -v ...)",
    )  # fmt: skip
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineErrorParser)
    fmt = HelpFormatter

    d = sub.add_parser(
        "demo",
        help="simulate the harvest of a short row (or of one orchard stop: --single-stop)",
        formatter_class=fmt,
    )
    _verbose_option(d)
    d.add_argument("--seed", type=int, default=0, help="row/orchard seed (default 0)")
    d.add_argument(
        "--row-length",
        type=float,
        default=None,
        help="row mode: row length, m, at most "
        f"{MAX_ROW_LENGTH_M:g} (bays of about 1.8 m, 25 fruit per metre) (default: "
        f"{DEFAULT_ROW_LENGTH_M})",
    )
    d.add_argument(
        "--stops",
        type=int,
        default=None,
        help="row mode: stop after this many platform stops (default: until the row's end)",
    )
    d.add_argument(
        "--single-stop",
        action="store_true",
        help="harvest one orchard stop instead of a row (the previous demo); also selected "
        "by --n-fruits, --x-range or --max-targets, which only apply to one stop (the row "
        "options --row-length, --stops and --occupancy are then refused)",
    )
    d.add_argument(
        "--occupancy",
        choices=("fruit-coloured", "all", "off"),
        default=None,
        help="row mode: the occupancy layer from the depth images, voxel boxes of what the "
        "map does not explain (default: fruit-coloured, pixels of fruit colour only, so a "
        "fruit the detector missed is an obstacle and foliage is not; all: every pixel, "
        "leaves too)",
    )
    d.add_argument(
        "--n-fruits",
        type=int,
        default=None,
        help="single stop: fruits in the stop, 30-120 (default: 60)",
    )
    d.add_argument("--kind", choices=("pear", "apple", "mixed"), default="pear", help="fruit kind")
    d.add_argument(
        "--x-range",
        type=float,
        nargs=2,
        metavar=("LOW", "HIGH"),
        default=None,
        help="single stop: extent of the stop along the alley, m (default: -0.8 0.8)",
    )
    d.add_argument(
        "--targets",
        choices=("perception", "ground-truth"),
        default="perception",
        help="where the targets come from (perception needs the perception package: "
        "harvest_plan[perception]; without it the run is refused)",
    )
    d.add_argument(
        "--out", type=path_argument, default=Path("out"),
        help="output folder (an earlier run's report.json and preview.html there are renamed "
        "report.previous.json and preview.previous.html)",
    )  # fmt: skip
    d.add_argument("--planner", default="TRRT", help="planner for approach/drop")
    d.add_argument("--time-limit", type=float, default=1.0, help="planner time limit, s")
    d.add_argument("--give-up", type=float, default=10.0, help="per-fruit give-up time, s")
    d.add_argument("--single-arm", action="store_true", help="one arm moves at a time")
    d.add_argument(
        "--twist-acceleration",
        type=float,
        default=None,
        help="wrist_3 acceleration of the twist, rad/s^2 (default: None, the model's joint "
        "default)",
    )
    d.add_argument(
        "--planning-time",
        type=float,
        default=None,
        help="simulated seconds per planner call, at least one per planning job (default: "
        "None, measured wall time); makes the whole run reproducible (planner calls bounded by "
        "collision checks, not the clock)",
    )
    d.add_argument(
        "--uncertain-threshold",
        type=float,
        default=None,
        help="--targets perception only: fruit found only by detections scoring at least this "
        "(below the detector's threshold) are avoided, not picked (default: None, "
        "DemoConfig's 0.1; 1 turns it off)",
    )
    d.add_argument(
        "--max-targets",
        type=int,
        default=None,
        help="single stop: harvest only the first N targets some arm can grasp (default: all)",
    )
    d.add_argument("--no-preview", action="store_true", help="skip the HTML preview")
    d.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    pl = sub.add_parser(
        "plan",
        formatter_class=fmt,
        help="solve one planning problem: a YAML/JSON problem file (dual-arm robot), or "
        "--urdf ROBOT --scene SCENE.yaml --request REQUEST.yaml (MoveIt files, any robot)",
    )
    _verbose_option(pl)
    pl.add_argument(
        "problem", type=path_argument, nargs="?", help="problem file (see the module docs)"
    )
    pl.add_argument("--urdf", type=path_argument, default=None, help="robot URDF (MoveIt form)")
    pl.add_argument("--srdf", type=path_argument, default=None, help="its SRDF (disabled pairs)")
    pl.add_argument(
        "--scene", type=path_argument, default=None,
        help="MoveIt planning scene (YAML, or .scene text)",
    )  # fmt: skip
    pl.add_argument(
        "--request", type=path_argument, default=None, help="MoveIt MotionPlanRequest YAML"
    )
    pl.add_argument("--planner", default="TRRT", help="planner name")
    pl.add_argument(
        "--time-limit", type=float, default=None,
        help="planner time limit, s (default: the request's allowed_planning_time, else 1)",
    )  # fmt: skip
    pl.add_argument("--seed", type=int, default=0, help="planner seed")
    pl.add_argument(
        "--collision", choices=("fast", "exact"), default="fast", help="collision model"
    )
    pl.add_argument(
        "--out", type=path_argument, default=None,
        help="write the result as JSON here (default: none)",
    )  # fmt: skip

    sub.add_parser(
        "bench",
        help="planner benchmark (harvest_plan/bench/runner.py); args passed on",
        add_help=False,
    )
    return p


def _verbose_option(parser: argparse.ArgumentParser) -> None:
    """``-v`` after the command too; SUPPRESS keeps a ``-v`` given before it."""
    parser.add_argument(
        "-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
        help="log at INFO level, as before the command (default: off)",
    )  # fmt: skip


def _version() -> str:
    """The installed distribution's version, else the package's ``__version__``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("harvest_plan")
    except PackageNotFoundError:
        from harvest_plan import __version__

        return __version__


def _planner_choice(name: str, value: Any) -> str:
    from harvest_plan.planning.options import available_planners

    return as_choice(name, value, available_planners())


#: Largest accepted seed (numpy and OMPL seeds are unsigned 32/64-bit; 2**32 - 1 fits both).
MAX_SEED = 2**32 - 1


MAX_ROW_LENGTH_M = 100.0
"""Longest row ``demo --row-length`` takes, m (a simulated row; longer ones take hours)."""

DEFAULT_ROW_LENGTH_M = 2.7
"""``demo --row-length`` when it is not given, m."""

DEFAULT_OCCUPANCY = "fruit-coloured"
"""``demo --occupancy`` when it is not given."""

_ROW_OPTIONS = (("--row-length", "row_length"), ("--stops", "stops"), ("--occupancy", "occupancy"))
"""Options of row mode only (refused in single-stop mode), with their argparse names."""

_SINGLE_STOP_OPTIONS = (
    ("--n-fruits", "n_fruits"),
    ("--x-range", "x_range"),
    ("--max-targets", "max_targets"),
)
"""Options of one stop only; each selects single-stop mode."""


def _single_stop_reason(args: argparse.Namespace) -> str | None:
    """The option that selects single-stop mode (``--single-stop`` first), or None: row mode."""
    if args.single_stop:
        return "--single-stop"
    return next(
        (flag for flag, dest in _SINGLE_STOP_OPTIONS if getattr(args, dest) is not None), None
    )


def _check_demo_args(args: argparse.Namespace) -> None:
    """Check every ``demo`` option before any work starts; create (or refuse) ``--out``.

    An older run's ``report.json`` and ``preview.html`` in ``--out`` are renamed
    ``report.previous.json`` and ``preview.previous.html`` first (see :func:`_set_aside`), so
    a run that dies, or writes no preview, leaves no file that looks like its own.

    Raises:
        InvalidInputError: the first bad option, named as on the command line; a row-mode
            option in single-stop mode; ``--uncertain-threshold`` with ground-truth targets;
            perception targets without the perception package.
    """
    single = _single_stop_reason(args)
    if single is not None:
        given = [flag for flag, dest in _ROW_OPTIONS if getattr(args, dest) is not None]
        if given:
            raise InvalidInputError(
                f"{given[0]} is a row-mode option, but {single} selects single-stop mode "
                "(one orchard stop); drop one of them"
            )
    if args.uncertain_threshold is not None and args.targets != "perception":
        raise InvalidInputError(
            f"--uncertain-threshold applies to --targets perception only, not {args.targets}"
        )
    as_int("--seed", args.seed, low=0, high=MAX_SEED)
    if args.n_fruits is not None:
        as_int("--n-fruits", args.n_fruits, low=30, high=120)
    if args.row_length is not None:
        as_float("--row-length", args.row_length, low=0.0, low_open=True, high=MAX_ROW_LENGTH_M)
    if args.stops is not None:
        as_int("--stops", args.stops, low=1)
    _planner_choice("--planner", args.planner)
    as_time_limit("--time-limit", args.time_limit)
    as_float("--give-up", args.give_up, low=0.0, low_open=True, high=MAX_TIME_LIMIT_S)
    if args.x_range is not None:
        lo = as_float("--x-range LOW", args.x_range[0])
        hi = as_float("--x-range HIGH", args.x_range[1])
        if not lo < hi:
            raise InvalidInputError(f"--x-range must have LOW < HIGH, got {lo} {hi}")
    if args.twist_acceleration is not None:
        as_float("--twist-acceleration", args.twist_acceleration, low=0.0, low_open=True)
    if args.planning_time is not None:
        as_time_limit("--planning-time", args.planning_time)
    if args.uncertain_threshold is not None:
        as_float("--uncertain-threshold", args.uncertain_threshold, low=0.0, high=1.0)
    if args.max_targets is not None:
        as_int("--max-targets", args.max_targets, low=1)
    from harvest_plan.app.demo import check_targets

    check_targets(args.targets)  # before anything in --out is renamed
    _set_aside(ensure_output_dir("--out", args.out))


def _set_aside(out: Path) -> None:
    """Rename an earlier run's ``report.json`` and ``preview.html`` to ``*.previous.*``.

    The two stay a pair: when a report is set aside without a preview, an older
    ``preview.previous.html`` (of the report just replaced) is removed; a ``preview.html``
    without a report is set aside too (it shows some earlier run, never the next one).
    """
    report, preview = out / "report.json", out / "preview.html"
    old_preview = out / "preview.previous.html"
    had_report = report.is_file()
    if had_report:
        report.replace(out / "report.previous.json")
        logger.info("moved the previous run's %s to report.previous.json", report)
    if preview.is_file():
        preview.replace(old_preview)
        logger.info("moved the previous run's %s to preview.previous.html", preview)
    elif had_report and old_preview.is_file():
        old_preview.unlink()
        logger.info("removed %s: its report.previous.json was replaced", old_preview)


def _demo(args: argparse.Namespace) -> int:
    from harvest_plan.app.demo import DemoConfig, RowDemoConfig, run_demo, run_row_demo
    from harvest_plan.executive.executive import ExecutiveParams
    from harvest_plan.harvest.motion import HarvestMotionParams

    params = ExecutiveParams(
        planner=args.planner,
        plan_time_limit_s=args.time_limit,
        give_up_s=args.give_up,
        dual_arm=not args.single_arm,
        motion=HarvestMotionParams(twist_acceleration_rad_s2=args.twist_acceleration),
        planning_time_s=args.planning_time,
    )
    t0 = time.perf_counter()
    if _single_stop_reason(args) is None:
        return _demo_row(args, params, RowDemoConfig, run_row_demo, t0)
    cfg = DemoConfig(
        seed=args.seed,
        n_fruits=60 if args.n_fruits is None else args.n_fruits,
        kind=args.kind,
        targets=args.targets,
        executive=params,
        max_targets=args.max_targets,
    )
    if args.uncertain_threshold is not None:
        cfg = replace(cfg, uncertain_score_threshold=args.uncertain_threshold)
    if args.x_range is not None:
        cfg = replace(cfg, x_range_m=(float(args.x_range[0]), float(args.x_range[1])))
    bar: Any = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if args.no_progress:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, desc="harvest", unit="fruit", file=sys.stderr)
        bar.n = done
        bar.refresh()

    result = run_demo(cfg, out_dir=args.out, progress=progress, write_preview=not args.no_preview)
    if bar is not None:
        bar.close()
    rep = result.run.report
    print(rep.summary())
    print(f"report: {result.report_path}")
    if result.preview_path is not None:
        print(f"preview: {result.preview_path}")
    print(f"demo wall time: {time.perf_counter() - t0:.1f} s")
    return 0


def _demo_row(args: argparse.Namespace, params: Any, config_cls: Any, run: Any, t0: float) -> int:
    """The row demo: a progress bar per named stage, then one summary line."""
    cfg = config_cls(
        seed=args.seed,
        row_length_m=DEFAULT_ROW_LENGTH_M if args.row_length is None else args.row_length,
        kind=args.kind,
        targets=args.targets,
        executive=params,
        max_stops=args.stops,
    )
    points = DEFAULT_OCCUPANCY if args.occupancy is None else args.occupancy
    if points == "off":
        cfg = replace(cfg, harvest=replace(cfg.harvest, occupancy=None))
    else:
        from harvest_plan.executive.occupancy import OccupancyParams

        occupancy = OccupancyParams(points=points)
        cfg = replace(cfg, harvest=replace(cfg.harvest, occupancy=occupancy))
    if args.uncertain_threshold is not None:
        cfg = replace(cfg, uncertain_score_threshold=args.uncertain_threshold)
    bar: Any = None

    def progress(stage: str, attempted: int, known: int) -> None:
        nonlocal bar
        if args.no_progress:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=max(known, 1), unit="fruit", file=sys.stderr)
        bar.set_description(stage)
        bar.total = max(known, attempted, 1)
        bar.n = attempted
        bar.refresh()

    result = run(cfg, out_dir=args.out, progress=progress, write_preview=not args.no_preview)
    if bar is not None:
        bar.close()
    rep = result.report
    line = rep.summary().rsplit("; wall", 1)[0]
    wall = time.perf_counter() - t0
    if result.preview_path is None:
        print(f"{line}; wall {wall:.1f} s")
    else:  # the report's wall_time_s stops before the preview is written
        print(f"{line}; wall {wall:.1f} s ({rep.wall_time_s:.1f} s before the preview)")
    print(f"report: {result.report_path}")
    if result.preview_path is not None:
        print(f"preview: {result.preview_path}")
    return 0


def _load_problem(path: Path) -> dict[str, Any]:
    from harvest_plan.scene.yaml_input import load_yaml

    if path.suffix == ".json":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise InvalidInputError(f"cannot read problem file {path}: {e}") from e
    else:
        data = load_yaml(path, what="problem file", error=InvalidInputError)
    if not isinstance(data, dict):
        raise InvalidInputError(f"{path}: a problem file is a mapping with group/start/goal/scene")
    _refuse_problem_set(path, data)
    missing = [k for k in ("group", "start", "goal") if k not in data]
    if missing:
        raise InvalidInputError(f"{path}: missing keys {missing} (need group, start, goal)")
    unknown = sorted(str(k) for k in data if k not in _PROBLEM_KEYS)
    if unknown:
        raise InvalidInputError(
            f"{path}: unknown keys {unknown}; a problem file holds {sorted(_PROBLEM_KEYS)} "
            "(the planner, seed and time limit are command-line options)"
        )
    return data


_PROBLEM_KEYS = frozenset({"group", "start", "goal", "scene", "scene_file", "orchard"})


def _refuse_problem_set(path: Path, data: dict[str, Any]) -> None:
    """Refuse a file in the benchmark's problem-set format, saying which command reads it."""
    from harvest_plan.harvest.problems import FORMAT

    if data.get("format") != FORMAT and not isinstance(data.get("problems"), list):
        return
    problems = data.get("problems")
    n = f", {plural(len(problems), 'problem')}" if isinstance(problems, list) else ""
    raise InvalidInputError(
        f"{path} is a problem set (format {FORMAT!r}{n}), not one problem: benchmark it with "
        f"'harvest-plan bench --problems {path}', or give plan a file with group, start, goal"
    )


def _problem_scene(data: dict[str, Any], base: Path) -> Any:
    from harvest_plan.scene.moveit_io import load_moveit_scene, scene_from_moveit_dict
    from harvest_plan.scene.orchard import generate_orchard
    from harvest_plan.scene.scene import Scene

    kinds = [k for k in ("scene", "scene_file", "orchard") if k in data]
    if len(kinds) > 1:
        raise InvalidInputError(f"give one of scene, scene_file, orchard; got {kinds}")
    if not kinds:
        return Scene(())
    if kinds[0] == "scene":
        return scene_from_moveit_dict(data["scene"], base_dir=base)
    if kinds[0] == "scene_file":
        return load_moveit_scene(base / str(data["scene_file"]))
    orchard = data["orchard"]
    if not isinstance(orchard, dict):
        raise InvalidInputError(
            f"orchard must be a mapping of generate_orchard arguments, got {orchard!r:.80}"
        )
    try:
        return generate_orchard(**orchard).to_scene()
    except TypeError as e:  # an unknown or missing keyword
        raise InvalidInputError(f"orchard: {e}") from e


def _check_plan_args(args: argparse.Namespace) -> None:
    """Check every ``plan`` option before any work starts; create (or refuse) ``--out``'s folder.

    Raises:
        InvalidInputError: the first bad option, named as on the command line.
    """
    moveit = {k: getattr(args, k) for k in ("urdf", "srdf", "scene", "request")}
    if args.problem is None:
        missing = [f"--{k}" for k in ("urdf", "scene", "request") if moveit[k] is None]
        if missing:
            raise InvalidInputError(
                "plan needs a problem file, or the MoveIt form --urdf U --scene X --request R "
                f"(missing {', '.join(missing)})"
            )
    elif any(v is not None for v in moveit.values()):
        raise InvalidInputError("plan takes a problem file or --urdf/--scene/--request, not both")
    for name, path in (("problem file", args.problem), *((f"--{k}", v) for k, v in moveit.items())):
        if path is not None and path.is_dir():
            raise InvalidInputError(f"{name} {str(path)!r} is a folder, not a file")
        if path is not None and not path.is_file():
            raise InvalidInputError(f"{name} {str(path)!r} does not exist")
    _planner_choice("--planner", args.planner)
    if args.time_limit is not None:
        as_time_limit("--time-limit", args.time_limit)
    as_int("--seed", args.seed, low=0, high=MAX_SEED)
    if args.out is not None:
        if args.out.is_dir():
            raise InvalidInputError(f"--out {str(args.out)!r} is a folder; give a file name")
        ensure_output_dir("--out", args.out.parent)


def _result_json(res: Any, wall_s: float, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    import math

    return {
        "status": res.status.name,
        "success": res.success,
        "validated": res.validated,
        "planner": res.planner,
        "planning_time_s": res.planning_time_s,
        "simplify_time_s": res.simplify_time_s,
        "validation_time_s": res.validation_time_s,
        "n_validation_checks": res.n_validation_checks,
        "wall_time_s": wall_s,
        "n_checks": res.n_checks,
        "cost": res.cost if math.isfinite(res.cost) else None,
        "seed": res.seed,
        "collision": res.collision,
        "repaired": res.repaired,
        "joint_names": list(res.joint_names),
        "path": res.path.tolist(),
        "message": res.message,
        **(extra or {}),
    }


def _write_result(path: Path | None, out: dict[str, Any]) -> None:
    if path is None:
        return

    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, out, indent=2)
    print(f"result: {path}")


def _plan_moveit(args: argparse.Namespace) -> int:
    """``plan --urdf U [--srdf S] --scene X --request R``: any robot, MoveIt files."""
    from harvest_plan._validation import as_time_limit
    from harvest_plan.planning.moveit_query import moveit_driver_values, query_from_moveit
    from harvest_plan.planning.planner import plan
    from harvest_plan.robot.robot import Robot

    missing = [f"--{k}" for k in ("urdf", "scene", "request") if getattr(args, k) is None]
    if missing:
        raise InvalidInputError(f"plan: the MoveIt form needs {', '.join(missing)}")
    t0 = time.perf_counter()
    held = moveit_driver_values(args.urdf, args.scene, args.request)
    robot = Robot.from_urdf(args.urdf, srdf_path=args.srdf, mimic_driver_values=held or None)
    q = query_from_moveit(robot, args.scene, args.request, srdf_path=args.srdf)
    if args.time_limit is not None:
        limit = as_time_limit("--time-limit", args.time_limit)
    else:
        limit = as_time_limit(
            f"{args.request}: allowed_planning_time", q.request.time_limit_s or 1.0
        )
    res = plan(
        robot,
        list(q.joints),
        q.scene,
        q.start,
        q.goal,
        planner=args.planner,
        time_limit_s=limit,
        seed=args.seed,
        collision=args.collision,
        q_fixed=q.q_fixed,
        goal_pose=q.goal_pose,
        goal_link=q.goal_link,
    )
    wall = time.perf_counter() - t0
    print(
        f"{res.status.name}: validated={res.validated}, {plural(len(res.path), 'waypoint')}, "
        f"planning {res.planning_time_s * 1e3:.1f} ms, simplification "
        f"{res.simplify_time_s * 1e3:.1f} ms, wall {wall:.2f} s"
    )
    goal = res.path[-1].tolist() if len(res.path) else (None if q.goal is None else q.goal.tolist())
    _write_result(
        args.out,
        _result_json(
            res,
            wall,
            {
                "urdf": str(args.urdf),
                "scene": str(args.scene),
                "request": str(args.request),
                "time_limit_s": limit,
                "start": q.start.tolist(),
                "goal": goal,
                "goal_link": q.goal_link,
            },
        ),
    )
    return 0 if res.success else 1


def _plan(args: argparse.Namespace) -> int:
    from harvest_plan.planning.options import PlanOptions
    from harvest_plan.planning.planner import plan
    from harvest_plan.robot.dual_arm import DualArmRobot

    if args.problem is None or any(
        getattr(args, k) is not None for k in ("urdf", "srdf", "scene", "request")
    ):
        if args.problem is not None:
            raise InvalidInputError(
                "plan: give a problem file, or --urdf/--scene/--request, not both"
            )
        return _plan_moveit(args)
    t0 = time.perf_counter()
    data = _load_problem(args.problem)
    scene = _problem_scene(data, args.problem.parent)
    robot = DualArmRobot.default()
    group = data["group"]
    res = plan(
        robot,
        group,
        scene,
        as_array("start", data["start"]),
        as_array("goal", data["goal"]),
        planner=args.planner,
        time_limit_s=1.0 if args.time_limit is None else args.time_limit,
        seed=args.seed,
        collision=args.collision,
        options=PlanOptions.harvest(),  # problem files are the dual-arm robot's harvest moves
    )
    print(
        f"{res.status.name}: validated={res.validated}, {plural(len(res.path), 'waypoint')}, "
        f"planning {res.planning_time_s * 1e3:.1f} ms"
    )
    _write_result(args.out, _result_json(res, time.perf_counter() - t0))
    return 0 if res.success else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``harvest-plan`` console script.

    Args:
        argv: Arguments (default: ``sys.argv[1:]``).

    Returns:
        The exit status: 0 on success, 1 when ``plan`` finds no valid path or every run of
        ``bench`` raised (see ``harvest-plan bench --help``), 2 on an error
        (one ``harvest-plan: error: ...`` line on stderr, no traceback), 130 when interrupted.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    n_verbose = next((i for i, a in enumerate(argv) if a not in ("-v", "--verbose")), len(argv))
    try:
        if argv[n_verbose : n_verbose + 1] == ["bench"]:  # its own parser: pass -v on
            from harvest_plan.bench.runner import main as bench_main

            bench_argv = ["--verbose"] * bool(n_verbose) + argv[n_verbose + 1 :]
            return int(bench_main(bench_argv) or 0)
        args = _parser().parse_args(argv)
        logging.basicConfig(
            level=logging.INFO if args.verbose else logging.WARNING,
            format="%(levelname)s %(name)s: %(message)s",
        )
        if args.command == "demo":
            _check_demo_args(args)
            return _demo(args)
        _check_plan_args(args)
        return _plan(args)
    except _user_errors() as e:
        print(f"harvest-plan: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("harvest-plan: interrupted", file=sys.stderr)
        return 130  # 128 + SIGINT, as a shell reports it


def _user_errors() -> tuple[type[Exception], ...]:
    """The errors the one handler of :func:`main` reports as an error line.

    harvest_plan's, and perception's when it was loaded (it roots its errors in its own class).
    """
    perception_errors = sys.modules.get("perception.errors")
    if perception_errors is None:
        return (HarvestPlanError,)
    return (HarvestPlanError, perception_errors.PerceptionError)


if __name__ == "__main__":
    raise SystemExit(main())
