r"""Narrow-passage planner settings on generated cage problems (not any benchmark's instances).

Each setting plans the same seeded UR5 + mesh-gripper cage problems (``--problems`` per
problem seed, seeds ``--seed``, comma-separated) with ``--time-limit``, ``--reps`` planner
seeds per problem (the problem's own seed, then + 7919 per repetition); prints success, median
planning time of all runs and of the solved ones, planner-side checks/s and the problems with
a failed run (index over all seeds). ``--settings`` runs only the settings it lists,
comma-separated, each as ``"<planner> <label>"`` (``TRRT joint_window 2.0``) or as a label
alone (``defaults``: every planner's). Run::

    .venv/bin/python -m benchmarks.tune_cage --problems 8 --seed 11 --time-limit 2
    .venv/bin/python -m benchmarks.tune_cage --problems 12 --seed 11,23 --time-limit 5 \
        --reps 2 --settings "TRRT defaults,RRTConnect defaults"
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
    ("TRRT", "joint_window 2.0", {}, {"joint_window_rad": 2.0}),
    ("TRRT", "objective path_length", {}, {"objective": "path_length"}),
    ("TRRT", "clearance_safe 0.02", {}, {"clearance_safe_m": 0.02}),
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
    ap.add_argument("--seed", default="11", help="problem seeds, comma-separated")
    ap.add_argument("--time-limit", type=float, default=2.0)
    ap.add_argument("--reps", type=int, default=1, help="planner seeds per problem")
    ap.add_argument("--settings", default="", help="settings, comma-separated (default: all)")
    ap.add_argument("--out", default="")
    args = ap.parse_args(argv)
    ur5 = ur5_gripper_robot()
    planner = Planner(ur5, capsules=fit_capsules(ur5))
    seeds = [int(x) for x in str(args.seed).split(",")]
    probs = [pb for s in seeds for pb in make_problems(ur5, "cage", args.problems, s)]
    words = [w.strip() for w in args.settings.split(",") if w.strip()]
    records = []
    for name, label, params, opts in SETTINGS:
        if words and not any(w in (f"{name} {label}", label) for w in words):
            continue
        rows = []
        for k, pb in enumerate(probs):
            for rep in range(args.reps):
                r = planner.plan(
                    "arm",
                    pb.start,
                    pb.goal,
                    planner=name,
                    time_limit_s=args.time_limit,
                    seed=(pb.seed + 7919 * rep) % (1 << 32),
                    scene=pb.scene,
                    options=PlanOptions(**opts),
                    **params,
                )
                rows.append((r.success, r.planning_time_s, r.n_checks, k))
        ok = np.array([x[0] for x in rows])
        t = np.array([x[1] for x in rows])
        rec = {
            "bench": "tune_cage",
            "planner": name,
            "setting": label,
            "problems": len(probs),
            "runs": len(rows),
            "seed": args.seed,
            "reps": args.reps,
            "time_limit_s": args.time_limit,
            "success": float(ok.mean()),
            "median_planning_time_s": float(np.median(t)),
            "median_solved_time_s": float(np.median(t[ok])) if ok.any() else None,
            "planner_checks_per_s": float(sum(x[2] for x in rows) / t.sum()),
            "failed_problems": sorted({x[3] for x in rows if not x[0]}),
        }
        records.append(rec)
        print(json.dumps(rec), flush=True)
    append_jsonl(args.out, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
