"""Fast (capsule) vs exact (mesh) collision model, from Python, on random configurations.

For each arm, ``--n`` uniform random configurations within the joint limits (the other arm
at its home configuration of the standard problems) are checked against a seeded orchard's
fruit spheres (with ``--trellis`` also its branches, wires and posts), with the exact meshes
and with the capsule model at 1 and 3 capsules per link (``--per-link``). Printed per arm and
model: free rate, the gap to the exact free rate (percentage points), false-free count (fast
says free where exact says collision; must be 0) and µs per check of each model, measured in
the same run (Python-side ``CollisionChecker``; the compiled core has its own benchmark).

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_capsules.py --n 20000 --seed 0``
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from harvest_plan.bench.output import write_json
from harvest_plan.collision.capsules import fit_capsules
from harvest_plan.collision.checker import CollisionChecker
from harvest_plan.harvest.problems import HOME_TIP_WORLD, arm_configuration_tool_up
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.orchard import generate_orchard


def check_all(checker: CollisionChecker, qs: np.ndarray) -> tuple[np.ndarray, float]:
    """Collision verdict per configuration (True = collision) and µs per check."""
    out = np.zeros(len(qs), dtype=bool)
    t0 = time.perf_counter()
    for k, q in enumerate(qs):
        out[k] = checker.in_collision(q)
    return out, (time.perf_counter() - t0) / len(qs) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=20000, help="configurations per arm")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fruits", type=int, default=30)
    parser.add_argument("--trellis", action="store_true", help="add branches, wires and posts")
    parser.add_argument("--per-link", type=int, nargs="+", default=[1, 3])
    parser.add_argument("--json", help="also write the records to this file")
    args = parser.parse_args()

    robot = DualArmRobot.default()
    orchard = generate_orchard(seed=args.seed, n_fruits=args.fruits)
    include = ("fruits", "branches", "wires", "posts") if args.trellis else ("fruits",)
    scene = orchard.to_scene(include=include)
    models = {"exact": CollisionChecker(robot, scene)}
    for k in args.per_link:
        caps = fit_capsules(robot, per_link=k)
        models[f"capsules_k{k}"] = CollisionChecker(robot, scene, caps)
        print(
            f"k={k}: {len(caps.capsules)} capsules, {len(caps.primitives)} exact primitives, "
            f"mesh-confirmed pairs {[f'{a}-{b}' for a, b in caps.exact_link_pairs]}"
        )
    rng = np.random.default_rng(args.seed)
    records = []
    print(
        f"machine: {platform.processor() or platform.machine()}, seed {args.seed}, "
        f"{len(scene)} obstacles ({', '.join(include)}), {args.n} configurations per arm"
    )
    for arm in ("upper", "lower"):
        group = robot.groups[arm]
        other = "lower" if arm == "upper" else "upper"
        home = arm_configuration_tool_up(robot, other, HOME_TIP_WORLD[other])
        q_base = robot.full_configuration(robot.groups[other], home)
        lo, hi = group.lower, group.upper
        qs = np.repeat(q_base[None], args.n, axis=0)
        qs[:, group.q_indices] = rng.uniform(lo, hi, size=(args.n, group.dof))
        verdicts, times = {}, {}
        for name, checker in models.items():
            verdicts[name], times[name] = check_all(checker, qs)
        exact_free = ~verdicts["exact"]
        for name in models:
            free = ~verdicts[name]
            rec = {
                "seed": args.seed,
                "arm": arm,
                "model": name,
                "n": args.n,
                "free_rate_pct": 100.0 * free.mean(),
                "gap_pct_points": 100.0 * (exact_free.mean() - free.mean()),
                "false_free": int(np.sum(free & ~exact_free)),
                "us_per_check": times[name],
                "speedup_vs_exact": times["exact"] / times[name],
            }
            records.append(rec)
            print(
                f"{arm:5s} {name:12s} free {rec['free_rate_pct']:5.1f}%  gap "
                f"{rec['gap_pct_points']:5.2f} pts  false-free {rec['false_free']}  "
                f"{rec['us_per_check']:6.1f} us/check  ({rec['speedup_vs_exact']:.1f}x exact)"
            )
    write_json(args.json, records, indent=1)


if __name__ == "__main__":
    main()
