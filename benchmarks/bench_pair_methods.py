"""The exact model's two pair methods side by side, by the robot's number of active pairs.

``culled`` tests every active pair behind an axis-aligned box test; ``broad`` lets Coal's
dynamic AABB trees find the pairs whose boxes overlap. Which is faster depends on how many
pairs there are, and the core's default for the exact model follows it (``culled`` up to
``kCulledExactPairs`` = 200 active pairs, ``broad`` above: ``src/cpp/bindings.cpp``).

Robots: generated chains of ``N`` revolute links, each link a cylinder and a box (primitive
geometry, no SRDF; the dual arm's 122 pairs are timed by ``benchmarks.bench_collision``).
States: small random motions about the neutral
configuration (mostly free: every pair must be shown free), ``--n`` per robot, in a scene of
30 spheres and boxes. ``--reps`` interleaved runs, the fastest kept; the verdicts of the two
methods must agree. Run::

    .venv/bin/python -m benchmarks.bench_pair_methods --links 6 8 10 12 15 20 30
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.check_paths import time_pair_methods
from harvest_plan.bench.output import emit_jsonl
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.scene import Box, Scene, Sphere


def chain_urdf(n: int) -> str:
    """A chain of n revolute links (axes z, y, x in turn), each a cylinder and a box, m."""
    links = ['<link name="l0"><collision><geometry><box size="0.1 0.1 0.1"/></geometry>'
             "</collision></link>"]  # fmt: skip
    joints = []
    for i in range(1, n + 1):
        links.append(
            f'<link name="l{i}"><collision><origin xyz="0 0 0.05"/><geometry>'
            '<cylinder radius="0.01" length="0.07"/></geometry></collision><collision>'
            '<origin xyz="0.025 0 0.05"/><geometry><box size="0.01 0.01 0.05"/></geometry>'
            "</collision></link>"
        )
        axis = ("0 0 1", "0 1 0", "1 0 0")[i % 3]
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="{axis}"/>'
            '<limit lower="-2" upper="2" effort="1" velocity="1"/></joint>'
        )
    return '<robot name="chain">' + "".join(links) + "".join(joints) + "</robot>"


def random_scene(rng: np.random.Generator) -> Scene:
    """30 spheres and boxes of 0.05 m in a 2 m x 2 m x 2 m box above the base."""
    objs = []
    for k in range(30):
        T = np.eye(4)
        T[:3, 3] = rng.uniform([-1, -1, 0], [1, 1, 2])
        objs.append(Sphere(f"s{k}", 0.05, T) if k % 2 else Box(f"b{k}", (0.1, 0.1, 0.1), T))
    return Scene(tuple(objs))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", type=int, nargs="+", default=[6, 8, 10, 12, 15, 20, 30])
    ap.add_argument("--n", type=int, default=5000, help="states per robot")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--out", default="", help="append JSON lines here")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    scene = random_scene(rng)
    records = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.links:
            path = Path(tmp) / f"chain{n}.urdf"
            path.write_text(chain_urdf(n))
            planner = Planner(Robot.from_urdf(path), fast=False)
            Q = np.ascontiguousarray(rng.uniform(-0.1, 0.1, size=(args.n, n)))
            handle = planner._make_handle(scene)
            records.append(
                {
                    "robot": f"chain of {n}",
                    "pairs": planner.world.n_self_pairs("exact"),
                    **time_pair_methods(planner, Q, handle, args.reps),
                }
            )
    for rec in records:
        rec["seed"] = args.seed
        cps = rec["checks_per_s"]
        print(
            f"{rec['robot']:12s} {rec['pairs']:5d} pairs  broad {cps['broad'] / 1e3:7.1f}k/s  "
            f"culled {cps['culled'] / 1e3:7.1f}k/s  culled/broad {rec['culled_vs_broad']:.2f}x  "
            f"free {100 * rec['free_rate']:5.1f}%  mismatches {rec['mismatch']}"
        )
    emit_jsonl(args.out, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
