"""Planner-side throughput on MotionBenchMaker-shaped shelf and cage problems, old and today.

Generates a seeded problem set (:mod:`harvest_plan.bench.moveit_problem_sets`: robowflex
YAML, read back through the ``moveit:`` loader the ``bench`` command uses), then plans every
problem with each planner and run seed on two checker paths, interleaved per problem so that
the machine's load falls on both alike:

* ``old``: the fast model before the learned pair order, the capsule layer, the sphere trees
  and the compiled kinematics (:func:`benchmarks.check_paths.old_path`);
* ``today``: the defaults.

Per scenario, over the shelves and over shelves and cage together, it prints the success
(exact solutions that passed the exact re-validation), median solve and plan (solve +
simplification) times, and the two ratios of :mod:`benchmarks.planner_side`: every check over
solve + simplification time, and the solve's checks over its time (``--time-checker``: also
the checker's share of the solve, whose timer costs a little). Run::

    .venv/bin/python -m benchmarks.bench_planner_side --seed 7 --n 10 --runs 2 --time-limit 5
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
from pathlib import Path

from benchmarks.check_paths import CheckPath, old_path
from benchmarks.planner_side import describe, planner_record
from harvest_plan.bench.moveit_problem_sets import ROBOTS, generate_problem_set
from harvest_plan.bench.moveit_problems import load_moveit_folder
from harvest_plan.bench.output import emit_jsonl
from harvest_plan.paths import urdf_dir
from harvest_plan.planning.planner import Planner, PlanResult
from harvest_plan.robot.robot import Robot

PATHS: tuple[CheckPath, ...] = (
    old_path("old", "fast", "culled"),
    CheckPath("today", "fast", "culled"),
)
SCENARIOS = "shelf_small,shelf_tall,shelf_thin,cage"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="ur5_gripper", choices=sorted(ROBOTS))
    ap.add_argument("--seed", type=int, default=7, help="seed of the problem set")
    ap.add_argument("--n", type=int, default=10, help="problems per scenario")
    ap.add_argument("--scenarios", default=SCENARIOS, help="comma-separated")
    ap.add_argument("--planners", default="RRTConnect,TRRT")
    ap.add_argument("--runs", type=int, default=2, help="seeded runs per problem and planner")
    ap.add_argument("--time-limit", type=float, default=5.0, help="s per plan")
    ap.add_argument(
        "--time-checker",
        action="store_true",
        help="time the checker inside the solve (its share and the planner's own floor)",
    )
    ap.add_argument("--out", default="", help="append JSON lines here")
    args = ap.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        generate_problem_set(
            args.robot, folder, n_per_scenario=args.n, seed=args.seed, scenarios=scenarios
        )
        if args.robot == "dual_arm":
            urdf, srdf = urdf_dir() / "dual_arm.urdf", urdf_dir() / "dual_arm.srdf"
        else:
            urdf, srdf = folder / "robot.urdf", folder / "robot.srdf"
        problems = load_moveit_folder(folder, urdf=urdf, srdf=srdf)
        planner = Planner(Robot.from_urdf(urdf, srdf_path=srdf))
    results: dict[tuple[str, str, str], list[PlanResult]] = {}
    for pb in problems:
        planner.set_scene(pb.scene)
        for name in args.planners.split(","):
            for run in range(args.runs):
                for path in PATHS:
                    r = planner.plan(
                        pb.joints,
                        pb.start,
                        pb.goal,
                        planner=name,
                        time_limit_s=args.time_limit,
                        seed=run,
                        q_fixed=pb.q_fixed,
                        options=path.plan_options(time_checker=args.time_checker),
                    )
                    results.setdefault((pb.target, name, path.key), []).append(r)
    groups = {s: [s] for s in scenarios}
    shelves = [s for s in scenarios if s.startswith("shelf")]
    if len(shelves) > 1:
        groups["shelves"] = shelves
    if len(scenarios) > 1:
        groups[" + ".join(scenarios)] = scenarios
    machine = {"node": platform.node(), "cpu_count": os.cpu_count()}
    records = []
    for group, members in groups.items():
        for name in args.planners.split(","):
            for path in PATHS:
                res = [r for s in members for r in results.get((s, name, path.key), [])]
                rec = {
                    "bench": "planner_side",
                    "robot": args.robot,
                    "set": group,
                    "planner": name,
                    "path": path.key,
                    **planner_record(res),
                    "unvalidated_solutions": sum(
                        r.status.name == "EXACT_SOLUTION" and not r.validated for r in res
                    ),
                    "problem_seed": args.seed,
                    "run_seeds": list(range(args.runs)),
                    "time_limit_s": args.time_limit,
                    "machine": machine,
                }
                records.append(rec)
                print(f"{group:45s} {name:10s} {path.key:5s} {describe(rec)}")
        print()
    emit_jsonl(args.out, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
