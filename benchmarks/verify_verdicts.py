"""Same verdicts on many states: fast (capsule layer, sphere trees, pair orders) against exact.

Per scene kind, ``--n`` states (half near the cage goals, half uniform for the UR5 + gripper;
uniform whole-robot states for the dual arm in an orchard stop) are checked with ``fast`` with
and without the online pair ordering, with and without the capsule layer (``prefilter``),
with and without the sphere trees of the mesh-checked pairs (``spheres``), with Pinocchio's
forward kinematics instead of the compiled one, ``hybrid``, and ``exact`` with and without the
sphere trees of its meshes (the reference is ``exact`` without them: Coal's mesh tests alone).
Reports the false-free count (states fast calls free that the exact meshes call colliding;
must be 0), the mismatches between the two orders, between the layer and the culled loops of
before, between the sphere trees on and off, between the two kinematics and between exact
with and without its trees (all must be 0) and the free-rate gap to exact (points). Run::

    .venv/bin/python -m benchmarks.verify_verdicts --n 100000 --seed 0
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks.check_paths import CheckPath, time_path
from benchmarks.throughput_scenes import make_problems, ur5_gripper_robot
from harvest_plan.bench.output import emit_jsonl
from harvest_plan.collision.capsules import fit_capsules
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.orchard import generate_orchard

PATHS: tuple[CheckPath, ...] = (
    CheckPath("fast no layer", "fast", "culled", prefilter=False),
    CheckPath("fast no spheres", "fast", "culled", spheres=False),
    CheckPath("fast fixed order", "fast", "culled", ordering=False),
    CheckPath("fast pinocchio fk", "fast", "culled", compiled=False),
    CheckPath("fast learned order", "fast", "culled"),
    CheckPath("hybrid", "hybrid", ""),
    # the reference: Coal's mesh tests alone, Pinocchio's kinematics
    CheckPath("exact", "exact", "broad", ordering=False, spheres=False, compiled=False),
    CheckPath("exact trees", "exact", "broad"),
    CheckPath("exact trees culled", "exact", "culled"),
)


def verdicts(planner: Planner, Q: np.ndarray, handle: object) -> dict[str, np.ndarray]:
    """Every path's verdicts (True: free) on the rows of Q."""
    return {path.key: time_path(planner, Q, handle, path)[0] for path in PATHS}


def summary(kind: str, parts: list[dict[str, np.ndarray]]) -> dict:
    v = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    exact = v["exact"]
    return {
        "bench": "verdicts",
        "kind": kind,
        "n": int(len(exact)),
        "free_rate": {k: float(x.mean()) for k, x in v.items()},
        "false_free": {k: int(np.sum(x & ~exact)) for k, x in v.items()},
        "gap_points": {k: 100 * float(exact.mean() - x.mean()) for k, x in v.items()},
        "order_mismatches": int(np.sum(v["fast fixed order"] != v["fast learned order"])),
        "layer_mismatches": int(np.sum(v["fast no layer"] != v["fast learned order"])),
        "sphere_mismatches": int(np.sum(v["fast no spheres"] != v["fast learned order"])),
        "kinematics_mismatches": int(np.sum(v["fast pinocchio fk"] != v["fast learned order"])),
        "hybrid_mismatches": int(np.sum(v["hybrid"] != exact)),
        "exact_tree_mismatches": int(
            np.sum(v["exact trees"] != exact) + np.sum(v["exact trees culled"] != exact)
        ),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed + 100)
    records = []

    ur5 = ur5_gripper_robot()
    p5 = Planner(ur5, capsules=fit_capsules(ur5))
    grp = ur5.groups["arm"]
    parts = []
    for kind in ("cage", "shelf"):
        probs = make_problems(ur5, kind, 4, args.seed + 7)
        per = args.n // (2 * len(probs))
        for pb in probs:
            near = pb.goal + rng.normal(0.0, 0.25, size=(per, 6))
            Q = np.vstack(
                [
                    np.clip(near, grp.lower, grp.upper),
                    rng.uniform(grp.lower, grp.upper, size=(per, 6)),
                ]
            )
            parts.append(verdicts(p5, np.ascontiguousarray(Q), p5._make_handle(pb.scene)))
        records.append(summary(f"ur5+gripper {kind}", parts))
        parts = []

    robot = DualArmRobot.default()
    pd = Planner(robot)
    lo, hi = pd._limits()
    for seed in range(2):
        scene = generate_orchard(n_fruits=30, seed=args.seed + seed).to_scene()
        Q = np.ascontiguousarray(rng.uniform(lo, hi, size=(args.n // 2, robot.model.nq)))
        parts.append(verdicts(pd, Q, pd._make_handle(scene)))
    records.append(summary("dual_arm orchard", parts))
    emit_jsonl(args.out, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
