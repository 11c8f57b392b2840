"""First plan vs reused planner, on problems of any robot (issue 16's "the first plan is cheap").

For each problem of a generated UR5 + gripper set (robowflex dialect, seeded), in one process:

1. *reused*: ``Planner.plan`` on a planner that already planned (the compiled world kept);
2. *one-shot*: ``harvest_plan.plan(robot, ...)`` with a robot object it has never seen, the
   same problem and seed: the compiled world is built inside the call, with the robot-only
   parts (capsule fit, mesh-checked pair choice) read from the on-disk cache, which step 0
   warms ("once the robot has been seen").

It prints per problem the two wall times, their ratio, the time of ``Robot.from_urdf`` (not
part of either: the caller loads the robot once), ``Planner.set_scene`` on 100 objects, and
the share of path simplification in PathPlan (planning + simplification + validation).

Run::

    .venv/bin/python benchmarks/bench_first_plan.py --n 3 --planner RRTConnect
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> int:
    """Run the comparison and print the table."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=3, help="problems per scenario")
    ap.add_argument("--planner", default="RRTConnect")
    ap.add_argument("--time-limit", type=float, default=2.0)
    ap.add_argument("--scenarios", default="shelf_small,box,table_pick")
    ns = ap.parse_args()

    from harvest_plan.bench.moveit_problem_sets import generate_problem_set
    from harvest_plan.bench.moveit_problems import moveit_pairs
    from harvest_plan.planning.moveit_query import query_from_moveit
    from harvest_plan.planning.planner import Planner, plan
    from harvest_plan.robot.robot import Robot
    from harvest_plan.scene.scene import Box, Scene

    out = Path(tempfile.mkdtemp(prefix="first_plan_"))
    generate_problem_set("ur5_gripper", out, n_per_scenario=ns.n, seed=0,
                         scenarios=ns.scenarios.split(","))  # fmt: skip
    urdf, srdf = out / "robot.urdf", out / "robot.srdf"
    t0 = time.perf_counter()
    robot = Robot.from_urdf(urdf, srdf_path=srdf)
    t_robot = time.perf_counter() - t0
    t0 = time.perf_counter()
    reused = Planner(robot)  # step 0: warms the disk cache (capsules, mesh-checked pairs)
    print(f"robot load {t_robot:.2f} s; first Planner (warm-up) {time.perf_counter() - t0:.2f} s")
    boxes = Scene(tuple(Box(f"b{i}", (0.1, 0.1, 0.1), np.eye(4)) for i in range(100)))
    t0 = time.perf_counter()
    reused.set_scene(boxes)
    print(f"Planner.set_scene, 100 objects: {(time.perf_counter() - t0) * 1e3:.2f} ms")

    rows = []
    for scen in ns.scenarios.split(","):
        for number, scene_path, req_path in moveit_pairs(out / scen):
            q = query_from_moveit(robot, scene_path, req_path)
            kw = dict(planner=ns.planner, time_limit_s=ns.time_limit, seed=7, q_fixed=q.q_fixed)
            reused.set_scene(q.scene)
            assert q.goal is not None
            reused.plan(list(q.joints), q.start, q.goal, **kw)  # warm
            t0 = time.perf_counter()
            r1 = reused.plan(list(q.joints), q.start, q.goal, **kw)
            t_reused = time.perf_counter() - t0
            fresh = Robot.from_urdf(urdf, srdf_path=srdf)
            t0 = time.perf_counter()
            r2 = plan(fresh, list(q.joints), q.scene, q.start, q.goal, **kw)
            t_one = time.perf_counter() - t0
            pp = r1.planning_time_s + r1.simplify_time_s + r1.validation_time_s
            rows.append((f"{scen}/{number}", t_reused, t_one, r1, r2, r1.simplify_time_s / pp))
    print(f"\n{'problem':22s} {'reused ms':>10s} {'one-shot ms':>12s} {'ratio':>6s} "
          f"{'same path':>9s} {'simplify share':>14s}")  # fmt: skip
    for name, a, b, r1, r2, share in rows:
        same = bool(np.array_equal(r1.path, r2.path))
        print(f"{name:22s} {a * 1e3:10.1f} {b * 1e3:12.1f} {b / a:6.2f} {str(same):>9s} "
              f"{share:14.0%}   {r1.status.name}")  # fmt: skip
    ratios = [b / a for _, a, b, *_ in rows]
    shares = [s for *_, s in rows]
    print(f"\nmedian ratio one-shot / reused: {statistics.median(ratios):.2f} "
          f"(max {max(ratios):.2f}); median simplification share of PathPlan "
          f"{statistics.median(shares):.0%}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
