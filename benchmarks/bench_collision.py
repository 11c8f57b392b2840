"""Collision-check cost and fast-model conservativeness, measured inside the compiled core.

For each arm of the dual-arm robot (the other arm at its home configuration) it draws ``--n``
random arm configurations uniformly within the joint limits and checks every one, in one C++
loop per method, with:

* ``exact brute``: every active pair of the exact meshes (no culling);
* ``exact broad``: the exact meshes with Coal dynamic AABB trees (robot vs robot, robot vs scene);
* ``exact culled``: the exact meshes, each pair behind an AABB test (the exact model's default
  for up to 200 active pairs: ``benchmarks.bench_pair_methods``);
* ``fast``: the conservative capsule model (plus exact primitives and mesh-checked loose pairs),
  each pair behind an AABB test;
* ``hybrid``: fast first, the exact meshes where fast reports a collision;
* ``fast restricted``: the fast model as planning uses it, restricted to the arm's joints
  (the other arm's objects placed once, their pairs culled as a group).

Every fast variant also runs with the core's verdict-preserving shortcuts off (capsule and
convex-hull guards of mesh-checked pairs, bounding capsules of cylinders, still objects
placed once and culled as a group), interleaved with the shortcuts on, ``--reps`` times each
(the fastest kept): the ratio is measured side by side in one run, and the verdicts must agree.

Then, per arm, the exact model's two pair methods (broad and culled, ``--reps`` times
interleaved) on every ``validation_step_rad`` state of ``--paths`` planned paths, the load of
the exact re-validation of a returned path.

Scene: one orchard stop (``--fruits`` fruit spheres; ``--trellis`` adds posts, wires, branches).
Prints one JSON record per arm (seed, machine, µs per check, free rates, false-free count) and a
table. Run::

    .venv/bin/python -m benchmarks.bench_collision --n 20000 --seed 0
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from benchmarks.check_paths import time_pair_methods
from harvest_plan.bench.output import append_jsonl
from harvest_plan.collision.capsules import fit_capsules
from harvest_plan.harvest.problems import arm_configuration_tool_up
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.orchard import generate_orchard

# The fast model is timed apart, with and without the core's shortcuts (below).
METHODS = (("exact", "brute"), ("exact", "broad"), ("exact", "culled"), ("hybrid", ""))


def home_configuration(robot: DualArmRobot) -> np.ndarray:
    """Both arms at their home configuration (tool up), as in the standard problems."""
    from harvest_plan.harvest.problems import HOME_TIP_WORLD

    q = robot.neutral()
    for arm in ("upper", "lower"):
        grp = robot.groups[arm]
        q[grp.q_indices] = arm_configuration_tool_up(robot, arm, HOME_TIP_WORLD[arm])
    return q


def validation_states(
    planner: Planner, arm: str, q_home: np.ndarray, rng: np.random.Generator, n_paths: int
) -> np.ndarray:
    """(m, nq) states of planned arm paths, every validation_step_rad: the re-validation's load.

    Goals: the home configuration plus U(-1, 1) rad per joint, kept when exact-free; paths
    from home, RRTConnect (seeded), the default planning options.
    """
    from harvest_plan.planning.options import PlanOptions

    grp = planner.robot.groups[arm]
    step = PlanOptions().validation_step_rad
    rows: list[np.ndarray] = []
    found = 0
    for k in range(50 * n_paths):  # (at most 50 goals drawn per path)
        if found == n_paths:
            break
        goal = np.clip(q_home[grp.q_indices] + rng.uniform(-1, 1, grp.dof), grp.lower, grp.upper)
        full = q_home.copy()
        full[grp.q_indices] = goal
        if not planner.is_free(full, "exact"):
            continue
        res = planner.plan(arm, q_home[grp.q_indices], goal, planner="RRTConnect", seed=k)
        if not res.success:
            continue
        found += 1
        for a, b in zip(res.path[:-1], res.path[1:], strict=True):
            for t in np.linspace(0.0, 1.0, int(np.ceil(np.max(np.abs(b - a)) / step)) + 1):
                q = q_home.copy()
                q[grp.q_indices] = a + t * (b - a)
                rows.append(q)
    return np.ascontiguousarray(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="random configurations per arm")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fruits", type=int, default=30)
    ap.add_argument("--trellis", action="store_true", help="add posts, wires and branches")
    ap.add_argument("--per-link", type=int, default=3, help="capsules per mesh link")
    ap.add_argument("--mesh-pair-excess", type=float, default=0.05)
    ap.add_argument("--reps", type=int, default=3, help="interleaved repetitions (min kept)")
    ap.add_argument("--paths", type=int, default=8, help="planned paths per arm (validation)")
    ap.add_argument("--out", default="", help="append JSON lines here")
    args = ap.parse_args(argv)

    robot = DualArmRobot.default()
    caps = fit_capsules(robot, per_link=args.per_link)
    t0 = time.perf_counter()
    planner = Planner(robot, capsules=caps, mesh_pair_excess=args.mesh_pair_excess)
    build_s = time.perf_counter() - t0
    include = ("posts", "wires", "branches", "fruits") if args.trellis else ("fruits",)
    orchard = generate_orchard(n_fruits=args.fruits, seed=args.seed)
    scene = orchard.to_scene(include=include)
    handle = planner._make_handle(scene)
    planner.set_scene(scene)
    q_home = home_configuration(robot)
    rng = np.random.default_rng(args.seed)
    records = []
    for arm in ("upper", "lower"):
        grp = robot.groups[arm]
        Q = np.tile(q_home, (args.n, 1))
        Q[:, grp.q_indices] = rng.uniform(grp.lower, grp.upper, size=(args.n, grp.dof))
        Q = np.ascontiguousarray(Q)
        verdicts, us = {}, {}
        for model, method in METHODS:
            free, secs = planner.world.time_checks(Q, model, method, handle)
            key = f"{model} {method}".strip()
            verdicts[key] = np.asarray(free, dtype=bool)
            us[key] = 1e6 * secs / args.n
        moving = [int(i) for i in grp.q_indices]
        for key, mv in (("fast culled", []), ("fast restricted", moving)):
            best = {True: np.inf, False: np.inf}
            for _ in range(args.reps):
                for on in (True, False):
                    free, secs = planner.world.time_checks(
                        Q, "fast", "culled", handle, moving=mv, shortcuts=on
                    )
                    best[on] = min(best[on], secs)
                    verdicts[key if on else f"{key}, no shortcuts"] = np.asarray(free, dtype=bool)
            us[key] = 1e6 * best[True] / args.n
            us[f"{key}, no shortcuts"] = 1e6 * best[False] / args.n
        exact = verdicts["exact broad"]
        rec = {
            "bench": "collision",
            "arm": arm,
            "seed": args.seed,
            "n": args.n,
            "fruits": args.fruits,
            "trellis": args.trellis,
            "scene_objects": len(scene.objects),
            "per_link": args.per_link,
            "fast_mesh_link_pairs": [list(p) for p in planner.fast_mesh_link_pairs],
            "us_per_check": us,
            "free_rate": {k: float(v.mean()) for k, v in verdicts.items()},
            "fast_false_free": int(np.sum(verdicts["fast culled"] & ~exact)),
            "hybrid_mismatch": int(np.sum(verdicts["hybrid"] != exact)),
            "brute_vs_broad_mismatch": int(np.sum(verdicts["exact brute"] != exact)),
            "culled_vs_broad_mismatch": int(np.sum(verdicts["exact culled"] != exact)),
            "speedup_exact_culled_vs_broad": us["exact broad"] / us["exact culled"],
            "fast_variants_mismatch": int(
                sum(np.sum(verdicts[k] != verdicts["fast culled"]) for k in verdicts if "fast" in k)
            ),
            "shortcut_speedup": us["fast culled, no shortcuts"] / us["fast culled"],
            "shortcut_speedup_restricted": us["fast restricted, no shortcuts"]
            / us["fast restricted"],
            "speedup_fast_vs_brute": us["exact brute"] / us["fast culled"],
            "speedup_fast_vs_broad": us["exact broad"] / us["fast culled"],
            "free_rate_gap_points": 100 * float(exact.mean() - verdicts["fast culled"].mean()),
            "world_build_s": build_s,
            "machine": {
                "node": platform.node(),
                "cpu_count": os.cpu_count(),
                "python": platform.python_version(),
            },
        }
        # The exact re-validation's load: every state of planned paths (free), whole robot.
        V = validation_states(planner, arm, q_home, rng, args.paths)
        methods = time_pair_methods(planner, V, handle, args.reps)
        rec.update(
            validation_states=len(V),
            validation_free_rate=methods["free_rate"],
            validation_us_per_check={
                f"exact {m}": 1e6 / c for m, c in methods["checks_per_s"].items()
            },
            validation_culled_vs_broad=methods["culled_vs_broad"],
            validation_mismatch=methods["mismatch"],
        )
        records.append(rec)
        print(json.dumps(rec))
    print()
    print(f"{'arm':6s} {'method':30s} {'us/check':>9s} {'free %':>7s}")
    for rec in records:
        for k in rec["us_per_check"]:
            print(
                f"{rec['arm']:6s} {k:30s} {rec['us_per_check'][k]:9.2f} "
                f"{100 * rec['free_rate'][k]:7.2f}"
            )
        print(
            f"{rec['arm']:6s} fast: {rec['speedup_fast_vs_brute']:.1f}x vs brute, "
            f"{rec['speedup_fast_vs_broad']:.1f}x vs broad, false-free "
            f"{rec['fast_false_free']}, gap {rec['free_rate_gap_points']:.2f} points"
        )
        print(
            f"{rec['arm']:6s} exact culled: {rec['speedup_exact_culled_vs_broad']:.2f}x vs broad, "
            f"verdict mismatches {rec['culled_vs_broad_mismatch']}; on {rec['validation_states']} "
            f"path states ({100 * rec['validation_free_rate']:.0f}% free) "
            f"{rec['validation_culled_vs_broad']:.2f}x, mismatches {rec['validation_mismatch']}"
        )
        print(
            f"{rec['arm']:6s} shortcuts save {rec['shortcut_speedup']:.2f}x (unrestricted), "
            f"{rec['shortcut_speedup_restricted']:.2f}x (restricted, as in planning); "
            f"fast verdict mismatches {rec['fast_variants_mismatch']}"
        )
    append_jsonl(args.out, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
