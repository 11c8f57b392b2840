"""How much of each canopy band each arm of the default layout can harvest from below.

Usage::

    .venv/bin/python -m benchmarks.bench_reach [--samples 300] [--seed 0]

Fruit centres are drawn uniformly in a band (x in ±0.45 m along the row at one stop, y
0.4–0.8 m in front of the body, z the band's heights); a fruit counts as reachable by an
arm when a pre-grasp (tip 0.10 m below the fruit) and the inserted grasp exist on one IK
branch with the tool pointing up, and both configurations are free of self, arm-arm and
arm-body collisions with the other arm at home (no scene obstacles).
"""

from __future__ import annotations

import argparse

import numpy as np

from harvest_plan.exceptions import UnreachablePoseError
from harvest_plan.harvest.grasp import solve_grasp
from harvest_plan.robot.dual_arm import DualArmRobot

BANDS_M = {"upper band 1.2-1.9 m": (1.2, 1.9), "lower band 0.6-1.3 m": (0.6, 1.3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    robot = DualArmRobot.default()
    rng = np.random.default_rng(args.seed)
    home = robot.home()
    print(f"seed {args.seed}, {args.samples} fruit centres per band, radius 0.045 m")
    for band, (z0, z1) in BANDS_M.items():
        pts = np.stack(
            [
                rng.uniform(-0.45, 0.45, args.samples),
                rng.uniform(0.4, 0.8, args.samples),
                rng.uniform(z0, z1, args.samples),
            ],
            axis=1,
        )
        reach = {}
        for name, info in robot.arms.items():
            g = info.group

            def free(q6: np.ndarray, g=g) -> bool:
                q = home.copy()
                q[g.q_indices] = q6
                return not robot.in_collision(q)

            ok = np.zeros(len(pts), dtype=bool)
            for i, p in enumerate(pts):
                try:
                    solve_grasp(
                        info.ur_model,
                        info.T_world_base,
                        info.ee_length_m,
                        p,
                        0.045,
                        home[g.q_indices],
                        g.lower,
                        g.upper,
                        is_valid=free,
                    )
                    ok[i] = True
                except UnreachablePoseError:
                    pass
            reach[name] = ok
        union = reach["upper"] | reach["lower"]
        print(
            f"{band}: upper arm {100 * reach['upper'].mean():.1f}%  lower arm "
            f"{100 * reach['lower'].mean():.1f}%  either {100 * union.mean():.1f}%"
        )


if __name__ == "__main__":
    main()
