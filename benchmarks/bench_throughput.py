"""Collision-check throughput, side by side in one run, per scene kind; planner-side throughput.

Checks/s of the core's collision models on the same configurations, in one C++ loop each
(``World.time_checks``), interleaved ``--reps`` times (fastest kept):

* UR5 + generated mesh gripper (``benchmarks.throughput_scenes``) in cage-like scenes, on
  configurations near the goals (goal + N(0, ``--sigma``) rad: the tool among the bars) and on
  uniform random ones;
* the dual-arm robot in one orchard stop (30 fruit spheres, trellis), whole-robot checks.

Models: ``fast`` (capsules; conservative), ``hybrid`` (fast, exact meshes where fast collides),
``exact`` (meshes, broad phase; its mesh pairs decided on the meshes' sphere trees first).
``old``: the fixed pair order without the capsule layer, the sphere trees and the compiled
kinematics (the path before all four; ``exact old``: Coal's mesh tests alone, Pinocchio's
kinematics); ``fast pinocchio fk``: today's fast model with Pinocchio's forward kinematics;
``fast no spheres``: the learned order and
the capsule layer without the sphere trees of the mesh-checked pairs. Every record carries
the false-free count of each model against ``exact old`` (must be 0), its free-rate gap
(points) and its mismatches against the old path (must be 0).

Planner side: seeded cage and shelf problems, RRTConnect and TRRT (``--time-limit``): the
success rate, Σ n_checks / Σ (solve + simplification time) and Σ solve checks / Σ solve time
(:mod:`benchmarks.planner_side`) and, with the checker timed inside the planner
(``PlanOptions.time_checker``), the checker's share of the solve and the floor: Σ solve_checks
/ Σ (solve time − time in checks and clearance calls), the checks/s that zero-cost checks
would give. Run::

    .venv/bin/python -m benchmarks.bench_throughput --n 20000 --problems 6 --seed 0
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from benchmarks.check_paths import CheckPath, old_path, time_path
from benchmarks.planner_side import describe, planner_record
from benchmarks.throughput_scenes import make_problems, ur5_gripper_robot
from harvest_plan.bench.output import append_jsonl
from harvest_plan.collision.capsules import fit_capsules
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.orchard import generate_orchard

# "old": the path before the learned order, the capsule layer, the sphere trees and the
# compiled kinematics (all four off).
VARIANTS: tuple[CheckPath, ...] = (
    old_path("fast old", "fast", "culled"),
    CheckPath("fast no spheres", "fast", "culled", spheres=False),
    CheckPath("fast pinocchio fk", "fast", "culled", compiled=False),
    CheckPath("fast", "fast", "culled"),
    old_path("hybrid old", "hybrid", ""),
    CheckPath("hybrid", "hybrid", ""),
    CheckPath("exact old", "exact", "broad", ordering=False, spheres=False, compiled=False),
    CheckPath("exact", "exact", "broad"),
)


def time_variants(planner: Planner, Q: np.ndarray, handle: object, reps: int) -> dict:
    """µs per check, free-rate and false-free count of every variant on the rows of Q."""
    best = {v.key: np.inf for v in VARIANTS}
    verdicts: dict[str, np.ndarray] = {}
    for _ in range(reps):
        for path in VARIANTS:
            verdicts[path.key], secs = time_path(planner, Q, handle, path)
            best[path.key] = min(best[path.key], secs)
    exact = verdicts["exact old"]
    return {
        "n": len(Q),
        "checks_per_s": {k: len(Q) / best[k] for k in best},
        "us_per_check": {k: 1e6 * best[k] / len(Q) for k in best},
        "free_rate": {k: float(v.mean()) for k, v in verdicts.items()},
        "false_free": {k: int(np.sum(v & ~exact)) for k, v in verdicts.items()},
        "gap_points": {k: 100 * float(exact.mean() - v.mean()) for k, v in verdicts.items()},
        "mismatch_vs_old": {
            k: int(np.sum(verdicts[k] != verdicts[f"{k.split()[0]} old"]))
            for k in verdicts
            if "old" not in k
        },
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="configurations per check set")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sigma", type=float, default=0.25, help="noise around the goals, rad")
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--problems", type=int, default=6, help="planning problems per kind")
    ap.add_argument("--time-limit", type=float, default=2.0)
    ap.add_argument("--planners", default="RRTConnect,TRRT")
    ap.add_argument("--skip-planning", action="store_true")
    ap.add_argument("--out", default="", help="append JSON lines here")
    args = ap.parse_args(argv)
    machine = {"node": platform.node(), "cpu_count": os.cpu_count()}
    records = []
    rng = np.random.default_rng(args.seed)

    # --- UR5 + gripper in cages -------------------------------------------------------------
    ur5 = ur5_gripper_robot()
    p5 = Planner(ur5, capsules=fit_capsules(ur5))
    grp = ur5.groups["arm"]
    cages = make_problems(ur5, "cage", 4, args.seed)
    near = []
    for k in range(args.n):
        pb = cages[k % len(cages)]
        near.append(np.clip(pb.goal + rng.normal(0, args.sigma, 6), grp.lower, grp.upper))
    Qn = np.ascontiguousarray(near)
    Qu = np.ascontiguousarray(rng.uniform(grp.lower, grp.upper, size=(args.n, 6)))
    for name, Q in (("near goals", Qn), ("uniform", Qu)):
        # one cage scene per quarter of the rows, as in the problems
        per = []
        for i, pb in enumerate(cages):
            part = np.ascontiguousarray(Q[i :: len(cages)])
            per.append(time_variants(p5, part, p5._make_handle(pb.scene), args.reps))
        rec = {
            "bench": "throughput",
            "robot": "ur5+gripper",
            "scene": "cage",
            "set": name,
            "parts": per,
            "machine": machine,
            "seed": args.seed,
        }
        rec["checks_per_s"] = {
            k: sum(p["n"] for p in per) / sum(p["n"] / p["checks_per_s"][k] for p in per)
            for k in per[0]["checks_per_s"]
        }
        rec["false_free"] = {k: sum(p["false_free"][k] for p in per) for k in per[0]["false_free"]}
        rec["mismatch_vs_old"] = {
            k: sum(p["mismatch_vs_old"][k] for p in per) for k in per[0]["mismatch_vs_old"]
        }
        rec["gap_points"] = {
            k: float(np.mean([p["gap_points"][k] for p in per])) for k in per[0]["gap_points"]
        }
        records.append(rec)

    # --- dual-arm orchard, whole robot -------------------------------------------------------
    robot = DualArmRobot.default()
    pd = Planner(robot)
    scene = generate_orchard(n_fruits=30, seed=args.seed).to_scene()
    lo, hi = pd._limits()
    Q = np.ascontiguousarray(rng.uniform(lo, hi, size=(args.n, robot.model.nq)))
    rec = {
        "bench": "throughput",
        "robot": "dual_arm",
        "scene": "orchard",
        "set": "uniform",
        "machine": machine,
        "seed": args.seed,
        **time_variants(pd, Q, pd._make_handle(scene), args.reps),
    }
    records.append(rec)

    # --- planner side -------------------------------------------------------------------------
    if not args.skip_planning:
        for kind in ("cage", "shelf"):
            probs = make_problems(ur5, kind, args.problems, args.seed + 1)
            # interleaved per problem so that the machine's load falls on every path alike
            configs = (
                old_path("old", "fast", "culled"),
                CheckPath("no spheres", "fast", "culled", spheres=False),
                CheckPath("", "fast", "culled"),
            )
            for name in args.planners.split(","):
                got: dict[str, list] = {c.key: [] for c in configs}
                for pb in probs:
                    for path in configs:
                        t0 = time.perf_counter()
                        r = p5.plan(
                            "arm",
                            pb.start,
                            pb.goal,
                            planner=name,
                            time_limit_s=args.time_limit,
                            seed=pb.seed,
                            scene=pb.scene,
                            options=path.plan_options(time_checker=True),
                        )
                        got[path.key].append((r, time.perf_counter() - t0))
                for suffix, res in got.items():
                    records.append(_planner_record(kind, f"{name} {suffix}".strip(), res))
                    records[-1].update(machine=machine, seed=args.seed)
    for rec in records:
        print(json.dumps({k: v for k, v in rec.items() if k != "parts"}))
    print()
    for rec in records:
        if "checks_per_s" in rec:
            cps = " ".join(f"{k} {v / 1e3:.1f}k/s" for k, v in rec["checks_per_s"].items())
            print(
                f"{rec['robot']:12s} {rec['scene']:8s} {rec['set']:11s} {cps}; false-free "
                f"{sum(rec['false_free'].values())}, mismatches vs old "
                f"{sum(rec['mismatch_vs_old'].values())}"
            )
        else:
            print(f"{rec['robot']:12s} {rec['scene']:8s} {rec['planner']:20s} {describe(rec)}")
    append_jsonl(args.out, records)
    return 0


def _planner_record(kind: str, planner: str, res: list) -> dict:
    """One planner configuration over its problems (``planner_side.planner_record``)."""
    return {
        "bench": "throughput",
        "robot": "ur5+gripper",
        "scene": kind,
        "planner": planner,
        "problems": len(res),
        **planner_record([r for r, _ in res]),
        "wall_s": float(sum(w for _, w in res)),
    }


if __name__ == "__main__":
    raise SystemExit(main())
