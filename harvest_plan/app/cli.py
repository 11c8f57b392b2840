"""``harvest-plan`` command line: ``demo`` (simulated harvest), ``plan`` (one problem), ``bench``.

Examples::

    harvest-plan demo                          # a 2.7 m row, perception targets, out/
    harvest-plan demo --row-length 5.4 --stops 6 --seed 2 --out out/row2
    harvest-plan demo --single-stop --targets ground-truth --seed 3 --n-fruits 60
    harvest-plan plan problem.yaml --planner TRRT --out result.json
    harvest-plan bench --help                  # the planner benchmark (harvest_plan.bench)

A ``plan`` problem file (YAML or JSON) holds ``group`` (``upper``/``lower``/``both`` or joint
names), ``start`` and ``goal`` (joint values, rad) and the scene: either ``scene`` (a MoveIt
planning-scene mapping, see :func:`harvest_plan.scene.moveit_io.scene_from_moveit_dict`), or
``scene_file`` (a
MoveIt planning-scene YAML, relative to the problem file), or ``orchard`` (keyword arguments of
:func:`harvest_plan.scene.orchard.generate_orchard`, e.g. ``{seed: 1, n_fruits: 40}``).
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

import numpy as np
import yaml

from harvest_plan.exceptions import HarvestPlanError, InvalidInputError

__all__ = ["main"]

logger = logging.getLogger(__name__)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="harvest-plan", description=__doc__.split("\n")[0])
    p.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser(
        "demo",
        help="simulate the harvest of a short row (or of one orchard stop: --single-stop)",
    )
    d.add_argument("--seed", type=int, default=0, help="row/orchard seed (default 0)")
    d.add_argument(
        "--row-length",
        type=float,
        default=2.7,
        help="row mode: row length, m (bays of about 1.8 m, 25 fruit per metre; default 2.7)",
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
        "by --n-fruits, --x-range or --max-targets, which only apply to one stop",
    )
    d.add_argument(
        "--occupancy",
        action="store_true",
        help="row mode: an occupancy layer from the depth images (voxel boxes of what the map "
        "does not explain become obstacles; off by default: leaves become obstacles too)",
    )
    d.add_argument(
        "--n-fruits", type=int, default=None, help="single stop: fruits in the stop (30-120; 60)"
    )
    d.add_argument("--kind", choices=("pear", "apple", "mixed"), default="pear")
    d.add_argument(
        "--x-range",
        type=float,
        nargs=2,
        metavar=("LOW", "HIGH"),
        default=None,
        help="single stop: extent of the stop along the alley, m (default -0.8 0.8)",
    )
    d.add_argument(
        "--targets",
        choices=("perception", "ground-truth"),
        default="perception",
        help="where the targets come from (perception falls back to ground truth, "
        "stated in the report, when the package is not importable)",
    )
    d.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    d.add_argument("--planner", default="TRRT", help="planner for approach/drop (default TRRT)")
    d.add_argument("--time-limit", type=float, default=1.0, help="planner time limit, s")
    d.add_argument("--give-up", type=float, default=10.0, help="per-fruit give-up time, s")
    d.add_argument("--single-arm", action="store_true", help="one arm moves at a time")
    d.add_argument(
        "--twist-acceleration",
        type=float,
        default=None,
        help="wrist_3 acceleration of the twist, rad/s^2 (default: the model's joint default)",
    )
    d.add_argument(
        "--planning-time",
        type=float,
        default=None,
        help="simulated seconds per planner call, at least one per planning job (default: "
        "measured wall time); makes the whole run reproducible (planner calls bounded by "
        "collision checks, not the clock)",
    )
    d.add_argument(
        "--uncertain-threshold",
        type=float,
        default=None,
        help="perception mode: fruit found only by detections scoring at least this (below "
        "the detector's threshold) are avoided, not picked (default: DemoConfig's, 0.1; 1 "
        "turns it off)",
    )
    d.add_argument(
        "--max-targets", type=int, default=None, help="single stop: harvest only the first N"
    )
    d.add_argument("--no-preview", action="store_true", help="skip the HTML preview")
    d.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    pl = sub.add_parser("plan", help="solve one planning problem from a YAML/JSON file")
    pl.add_argument("problem", type=Path, help="problem file (see the module docs)")
    pl.add_argument("--planner", default="TRRT")
    pl.add_argument("--time-limit", type=float, default=1.0, help="planner time limit, s")
    pl.add_argument("--seed", type=int, default=0)
    pl.add_argument("--collision", choices=("fast", "exact"), default="fast")
    pl.add_argument("--out", type=Path, default=None, help="write the result as JSON here")

    sub.add_parser(
        "bench",
        help="planner benchmark (harvest_plan/bench/runner.py); args passed on",
        add_help=False,
    )
    return p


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
    single = args.single_stop or any(
        v is not None for v in (args.n_fruits, args.x_range, args.max_targets)
    )
    t0 = time.perf_counter()
    if not single:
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
        row_length_m=args.row_length,
        kind=args.kind,
        targets=args.targets,
        executive=params,
        max_stops=args.stops,
    )
    if args.occupancy:
        from harvest_plan.executive.occupancy import OccupancyParams

        cfg = replace(cfg, harvest=replace(cfg.harvest, occupancy=OccupancyParams()))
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
    print(f"{line}; wall {time.perf_counter() - t0:.1f} s")
    print(f"report: {result.report_path}")
    if result.preview_path is not None:
        print(f"preview: {result.preview_path}")
    return 0


def _load_problem(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise InvalidInputError(f"cannot read problem file {path}: {e}") from e
    data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    if not isinstance(data, dict):
        raise InvalidInputError(f"{path}: a problem file is a mapping with group/start/goal/scene")
    missing = [k for k in ("group", "start", "goal") if k not in data]
    if missing:
        raise InvalidInputError(f"{path}: missing keys {missing} (need group, start, goal)")
    return data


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
        return scene_from_moveit_dict(data["scene"])
    if kinds[0] == "scene_file":
        return load_moveit_scene(base / str(data["scene_file"]))
    return generate_orchard(**dict(data["orchard"])).to_scene()


def _plan(args: argparse.Namespace) -> int:
    from harvest_plan.planning.planner import plan
    from harvest_plan.robot.dual_arm import DualArmRobot

    data = _load_problem(args.problem)
    scene = _problem_scene(data, args.problem.parent)
    robot = DualArmRobot.default()
    group = data["group"]
    res = plan(
        robot,
        group,
        scene,
        np.asarray(data["start"], dtype=float),
        np.asarray(data["goal"], dtype=float),
        planner=args.planner,
        time_limit_s=args.time_limit,
        seed=args.seed,
        collision=args.collision,
    )
    out = {
        "status": res.status.name,
        "success": res.success,
        "validated": res.validated,
        "planner": res.planner,
        "planning_time_s": res.planning_time_s,
        "simplify_time_s": res.simplify_time_s,
        "n_checks": res.n_checks,
        "cost": res.cost,
        "seed": res.seed,
        "joint_names": list(res.joint_names),
        "path": res.path.tolist(),
        "message": res.message,
    }
    print(
        f"{res.status.name}: validated={res.validated}, {len(res.path)} waypoints, "
        f"planning {res.planning_time_s * 1e3:.1f} ms"
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, indent=2), encoding="utf-8")
        print(f"result: {args.out}")
    return 0 if res.success else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``harvest-plan`` console script.

    Args:
        argv: Arguments (default: ``sys.argv[1:]``).

    Returns:
        The exit status: 0 on success, 1 when ``plan`` finds no valid path, 2 on an error.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "bench":
        from harvest_plan.bench.runner import main as bench_main

        return int(bench_main(argv[1:]) or 0)
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        if args.command == "demo":
            return _demo(args)
        return _plan(args)
    except HarvestPlanError as e:
        print(f"harvest-plan: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
