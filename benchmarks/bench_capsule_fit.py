"""Cold capsule fit of robots not seen before, with and without the polygon pass-through.

For each robot (example-robot-data's, by name), every mesh link is fitted with
``fit_link_capsules`` as shipped and with ``clip_polygons`` sending every polygon through the
Sutherland–Hodgman step (the code before the pass-through), ``--reps`` times each, alternating
which goes first. Prints the fastest seconds of each, their ratio, and whether every capsule
is the same bit for bit (it must be: a polygon wholly inside keeps its corners). The exact-pair
selection of ``fit_capsules`` (400 Pinocchio collision checks) is not included.

Run: ``.venv/bin/python -m benchmarks.bench_capsule_fit --robots kinova,panda,ur10 --per-link 3``
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable

import numpy as np

from harvest_plan.bench.output import emit_jsonl
from harvest_plan.collision import capsule_fit
from harvest_plan.paths import example_robot_data_share
from harvest_plan.robot.robot import Robot

# name -> URDF below example-robot-data's robots folder
URDFS = {
    "kinova": "kinova_description/robots/kinova.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
    "z1": "z1_description/urdf/z1.urdf",
}


def _all_through_step(polys: np.ndarray, counts: np.ndarray, n: np.ndarray, c: float) -> tuple:
    """clip_polygons before the pass-through: every polygon through the clipping step."""
    valid = np.arange(polys.shape[1])[None, :] < counts[:, None]
    out, cnt = capsule_fit._clip_crossed(polys, counts, np.where(valid, polys @ n - c, 0.0))
    return out[cnt > 0], cnt[cnt > 0]


def _fit_all(meshes: dict, per_link: int, clip: Callable) -> tuple[list, float]:
    shipped = capsule_fit.clip_polygons
    capsule_fit.clip_polygons = clip
    try:
        t0 = time.perf_counter()
        fits = [capsule_fit.fit_link_capsules(v, t, per_link, 1e-3) for v, t in meshes.values()]
        return fits, time.perf_counter() - t0
    finally:
        capsule_fit.clip_polygons = shipped


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="kinova,panda,ur10", help=f"of {sorted(URDFS)}")
    ap.add_argument("--per-link", type=int, default=3)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--out", default="", help="append JSON lines here")
    args = ap.parse_args(argv)
    share = example_robot_data_share()
    root = share / "example-robot-data" / "robots"
    for name in args.robots.split(","):
        if name not in URDFS:
            ap.error(f"unknown robot {name!r}; known: {sorted(URDFS)}")
        robot = Robot.from_urdf(root / URDFS[name], package_dirs=[str(share)])
        meshes = capsule_fit.link_mesh_points(robot)
        t_new = t_old = np.inf
        for rep in range(args.reps):
            for which in (0, 1) if rep % 2 == 0 else (1, 0):
                if which == 0:
                    new, t = _fit_all(meshes, args.per_link, capsule_fit.clip_polygons)
                    t_new = min(t_new, t)
                else:
                    old, t = _fit_all(meshes, args.per_link, _all_through_step)
                    t_old = min(t_old, t)
        same = all(
            np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
            for fa, fb in zip(new, old, strict=True)
            for a, b in zip(fa, fb, strict=True)
        )
        rec = {
            "bench": "capsule_fit",
            "robot": name,
            "mesh_links": len(meshes),
            "triangles": int(sum(len(t) for _, t in meshes.values())),
            "per_link": args.per_link,
            "reps": args.reps,
            "seconds": t_new,
            "seconds_all_through_step": t_old,
            "speedup": t_old / t_new,
            "same_bit_for_bit": same,
            "machine": {"node": platform.node()},
            "seed": None,  # deterministic: no random draw
        }
        emit_jsonl(args.out or None, [rec])
        print(
            f"{name:8s} {len(meshes):2d} mesh links, {rec['triangles']:6d} triangles: "
            f"{t_new:6.1f} s, {t_old:6.1f} s with every polygon clipped, {rec['speedup']:.2f}x; "
            f"same capsules bit for bit: {same}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
