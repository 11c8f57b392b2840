"""Planners on the standard harvest problem set, and the Python-OMPL peer on the same problems.

For every planner and problem (seed = problem index + ``--seed``), one
``Planner.plan(..., time_limit_s=--time-limit, collision=--collision)`` query; a run counts as
solved when its status is EXACT_SOLUTION and the exact-mesh re-validation (≤ 0.01 rad per
joint step) passed. Planning time is the OMPL solve time (failures count at their full time);
simplification and validation are reported apart.

The peer (``--peer``): the PyPI ``ompl`` wheel's RRTConnect with a Python Pinocchio/Coal
validity callback on the exact meshes (``harvest_plan.bench.peer_python_ompl``), run in child
interpreters (the wheel bundles its own libompl, which must not share a process with
harvest_plan._core). Ratios are medians measured in this one run. Run::

    .venv/bin/python -m benchmarks.bench_planning --problems 50 --peer
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from typing import Any

import numpy as np

from harvest_plan.bench.output import append_jsonl
from harvest_plan.harvest.problems import standard_problems
from harvest_plan.planning.options import REQUIRED_PLANNERS, PlanOptions
from harvest_plan.planning.planner import Planner, PlanStatus
from harvest_plan.robot.dual_arm import DualArmRobot


def summarise(times: list[float], solved: list[bool]) -> dict[str, float]:
    t = np.asarray(times)
    s = np.asarray(solved, dtype=bool)
    return {
        "success_rate": float(s.mean()) if len(s) else 0.0,
        "median_ms": float(np.median(t) * 1e3) if len(t) else float("nan"),
        "p95_ms": float(np.percentile(t, 95) * 1e3) if len(t) else float("nan"),
        "median_solved_ms": float(np.median(t[s]) * 1e3) if s.any() else float("nan"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=50)
    ap.add_argument("--planners", default=",".join(REQUIRED_PLANNERS))
    ap.add_argument("--time-limit", type=float, default=1.0)
    ap.add_argument("--collision", default="fast", choices=("fast", "hybrid", "exact"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--motion-step",
        type=float,
        default=PlanOptions().motion_step_rad,
        help="planning motion-check step, rad (inf-norm)",
    )
    ap.add_argument(
        "--no-repair",
        action="store_true",
        help="do not replan paths that fail the exact validation (count them)",
    )
    ap.add_argument("--peer", action="store_true", help="also run the Python-OMPL peer")
    ap.add_argument("--peer-seeds", type=int, default=1, help="peer runs per problem")
    ap.add_argument("--out", default="", help="append JSON lines here")
    args = ap.parse_args(argv)

    robot = DualArmRobot.default()
    problems = standard_problems(50, robot=robot)[: args.problems]
    t0 = time.perf_counter()
    ctx = Planner(robot)
    build_s = time.perf_counter() - t0
    machine = {"node": platform.node(), "cpu_count": os.cpu_count()}
    options = PlanOptions.harvest(motion_step_rad=args.motion_step, repair=not args.no_repair)
    records: list[dict[str, Any]] = []
    summary: dict[str, Any] = {}
    for name in args.planners.split(","):
        times, solved, simp, val, failures = [], [], [], [], []
        n_invalid = n_repaired = 0
        for i, pr in enumerate(problems):
            res = ctx.plan(
                pr.joints,
                pr.start,
                pr.goal,
                planner=name,
                time_limit_s=args.time_limit,
                seed=args.seed + i,
                collision=args.collision,
                q_fixed=pr.q_fixed,
                scene=pr.scene,
                options=options,
            )
            n_invalid += res.status == PlanStatus.VALIDATION_FAILED
            n_repaired += res.repaired
            times.append(res.planning_time_s)
            solved.append(res.success)
            simp.append(res.simplify_time_s)
            val.append(res.validation_time_s)
            if not res.success:
                failures.append(f"{pr.name}: {res.status.name} {res.message}")
            rec = {
                "bench": "planning",
                "planner": name,
                "problem": pr.name,
                "seed": res.seed,
                "collision": args.collision,
                "model_used": res.collision,
                "status": res.status.name,
                "validated": res.validated,
                "repaired": res.repaired,
                "planning_time_s": res.planning_time_s,
                "simplify_time_s": res.simplify_time_s,
                "validation_time_s": res.validation_time_s,
                "n_checks": res.n_checks,
                "cost": res.cost,
                "n_waypoints": len(res.path),
                "machine": machine,
            }
            records.append(rec)
        s = summarise(times, solved)
        s["median_simplify_ms"] = float(np.median(simp) * 1e3)
        s["median_validation_ms"] = float(np.median(val) * 1e3)
        s["n"] = len(problems)
        s["validation_failed"] = n_invalid
        s["repaired"] = n_repaired
        s["motion_step_rad"] = args.motion_step
        summary[name] = s
        print(json.dumps({"planner": name, **s}), flush=True)
        for line in failures[:5]:
            print("   failed", line[:160], flush=True)
    if args.peer:
        from harvest_plan.bench.peer_python_ompl import PeerProblem, run_peer

        peer_problems = [
            PeerProblem.from_harvest(
                robot,
                pr.joints,
                pr.scene,
                pr.start,
                pr.goal,
                q_fixed=pr.q_fixed,
                name=pr.name,
                motion_step_rad=0.02,
            )
            for pr in problems
        ]
        runs = run_peer(
            peer_problems,
            planners=("RRTConnect",),
            seeds=range(args.peer_seeds),
            time_limit_s=args.time_limit,
        )
        times = [r.planning_time_s for r in runs]
        solved = [r.status == "solved" and bool(r.validated) for r in runs]
        s = summarise(times, solved)
        s["median_simplify_ms"] = float(np.median([r.simplify_time_s for r in runs]) * 1e3)
        s["n"] = len(runs)
        summary["peer RRTConnect (PyPI ompl + Python Pinocchio)"] = s
        print(json.dumps({"planner": "peer RRTConnect", **s}), flush=True)
        for ours in ("TRRT", "BiTRRT", "RRTConnect"):
            if ours in summary:
                for key in ("median_ms", "median_solved_ms"):
                    ratio = s[key] / summary[ours][key]
                    print(f"peer/{ours} {key}: {ratio:.1f}x", flush=True)
                    summary[f"ratio_peer_over_{ours}_{key}"] = ratio
        for r in runs:
            records.append(
                {
                    "bench": "planning_peer",
                    "problem": r.problem,
                    "seed": r.seed,
                    "status": r.status,
                    "validated": r.validated,
                    "planning_time_s": r.planning_time_s,
                    "simplify_time_s": r.simplify_time_s,
                    "n_checks": r.n_checks,
                    "machine": machine,
                }
            )
    print()
    print(f"{'planner':48s} {'success':>8s} {'median ms':>10s} {'p95 ms':>9s} {'simplify ms':>12s}")
    for name, s in summary.items():
        if isinstance(s, dict):
            print(
                f"{name:48s} {100 * s['success_rate']:7.1f}% {s['median_ms']:10.1f} "
                f"{s['p95_ms']:9.1f} {s['median_simplify_ms']:12.1f}"
            )
    print(
        f"(world build {build_s:.2f} s, collision={args.collision}, "
        f"time limit {args.time_limit} s, seed {args.seed})"
    )
    append_jsonl(args.out, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
