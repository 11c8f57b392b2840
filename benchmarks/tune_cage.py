"""Narrow-passage planner settings on generated cage problems (not any benchmark's instances).

Each setting plans the same seeded UR5 + mesh-gripper cage problems (``--problems``, seed
``--seed``) with ``--time-limit``; prints success, median planning time of all runs and of
the solved ones, and planner-side checks/s. Run::

    .venv/bin/python -m benchmarks.tune_cage --problems 8 --seed 11 --time-limit 2
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from benchmarks.throughput_scenes import make_problems, ur5_gripper_robot
from harvest_plan.bench.output import append_jsonl
from harvest_plan.collision.capsules import fit_capsules
from harvest_plan.planning.options import PlanOptions
from harvest_plan.planning.planner import Planner

SETTINGS: tuple[tuple[str, str, dict, dict], ...] = (
    ("TRRT", "defaults", {}, {}),
    ("TRRT", "range 0.5", {"range": 0.5}, {}),
    ("TRRT", "range 2.0", {"range": 2.0}, {}),
    ("TRRT", "goal_bias 0.2", {"goal_bias": 0.2}, {}),
    ("TRRT", "grow_from start", {}, {"grow_from": "start"}),
    ("TRRT", "joint_window 0.5", {}, {"joint_window_rad": 0.5}),
    ("TRRT", "joint_window none", {}, {"joint_window_rad": None}),
    ("RRTConnect", "defaults", {}, {}),
    ("RRTConnect", "range 0.5", {"range": 0.5}, {}),
    ("RRTConnect", "range 2.0", {"range": 2.0}, {}),
    ("RRTConnect", "joint_window none", {}, {"joint_window_rad": None}),
    ("LazyRRT", "defaults", {}, {}),
    ("LBKPIECE1", "defaults", {}, {}),
    ("LazyPRM", "defaults", {}, {}),
    ("BiTRRT", "defaults", {}, {}),
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=8)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--time-limit", type=float, default=2.0)
    ap.add_argument("--out", default="")
    args = ap.parse_args(argv)
    ur5 = ur5_gripper_robot()
    planner = Planner(ur5, capsules=fit_capsules(ur5))
    probs = make_problems(ur5, "cage", args.problems, args.seed)
    records = []
    for name, label, params, opts in SETTINGS:
        rows = []
        for pb in probs:
            r = planner.plan(
                "arm",
                pb.start,
                pb.goal,
                planner=name,
                time_limit_s=args.time_limit,
                seed=pb.seed,
                scene=pb.scene,
                options=PlanOptions(**opts),
                **params,
            )
            rows.append((r.success, r.planning_time_s, r.n_checks))
        ok = np.array([x[0] for x in rows])
        t = np.array([x[1] for x in rows])
        rec = {
            "bench": "tune_cage",
            "planner": name,
            "setting": label,
            "problems": len(rows),
            "seed": args.seed,
            "time_limit_s": args.time_limit,
            "success": float(ok.mean()),
            "median_planning_time_s": float(np.median(t)),
            "median_solved_time_s": float(np.median(t[ok])) if ok.any() else None,
            "planner_checks_per_s": float(sum(x[2] for x in rows) / t.sum()),
        }
        records.append(rec)
        print(json.dumps(rec), flush=True)
    append_jsonl(args.out, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
