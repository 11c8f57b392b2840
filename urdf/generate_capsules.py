"""Write the committed capsule-model caches of the shipped dual-arm robot to ``urdf/capsules/``.

Run after every change of ``urdf/dual_arm.urdf``/``.srdf`` (the cache key hashes the URDF text,
the mesh vertices and the active collision pairs, so stale files are simply ignored):
``.venv/bin/python urdf/generate_capsules.py``.
"""

from __future__ import annotations

import logging
from pathlib import Path

from harvest_plan.collision.capsules import fit_capsules
from harvest_plan.robot.dual_arm import DualArmRobot


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    folder = Path(__file__).resolve().parent / "capsules"  # this checkout's urdf/
    folder.mkdir(exist_ok=True)
    for old in folder.glob("capsules_*.json"):
        old.unlink()
    robot = DualArmRobot.default()
    for per_link in (1, 3):
        model = fit_capsules(robot, per_link=per_link, cache_dir=folder, use_cache=False)
        logging.info(
            "per_link=%d: %d capsules, mesh-confirmed pairs: %s",
            per_link,
            len(model.capsules),
            ", ".join(f"{a}-{b}" for a, b in model.exact_link_pairs),
        )


if __name__ == "__main__":
    main()
