"""Perception benchmark on held-out synthetic canopies seen by the robot's four cameras.

Reports, per lighting condition (front-lit, back-lit): detection precision/recall for the
trained SSD and the colour baseline. Targets are fruit ≥ 30 % visible whose visible-pixel box
has a side ≥ 8 px; other fruit with a visible pixel are "ignore" regions. A detection is a true
positive at IoU ≥ 0.5 with a target's visible-pixel box or its full-circle box (labellers draw
either for a partly hidden fruit), ignored when it matches an ignore region the same way, else
a false positive. Then the 3-D localisation errors of the SSD detections matched to a target,
the 4-camera merge (duplicate rate; recall of fruit ≥ 30 % visible in ≥ 1 camera, a merged
fruit matching the nearest true centre within max(50 mm, radius)) and timings on one CPU
thread. Every record carries the seed.

    python benchmarks/bench_perception.py            # 200 frames per lighting (50 stops x 4)
    python benchmarks/bench_perception.py --frames 40   # quick run
    python benchmarks/bench_perception.py --scene orchard   # real robot geometry

Scenes: ``synthetic`` (default) renders ``perception.synthetic.sample_canopy`` patches from
``perception.synthetic.default_camera_poses``; ``orchard`` renders whole trellis stops of
``harvest_plan.scene.orchard.generate_orchard`` (``Orchard.to_dict()`` read by
``Canopy.from_dict``) from the four camera frames of the dual-arm URDF at the home
configuration (``DualArmRobot.default().frame_pose(name, robot.home())``). Both use the
``world`` frame as the "arm" frame of the metrics (``T_arm_cam = T_world_cam``); errors are
distances, so they are the same in either arm's base frame. ``perception/`` itself never
imports ``harvest_plan``: only this benchmark does.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
import torch

from perception import (
    Camera,
    ColorDetector,
    Detection,
    SSDDetector,
    localise,
    merge_observations,
)
from perception.dataset import frame_target_indices
from perception.metrics import match_detections
from perception.synthetic import (
    LIGHTINGS,
    Canopy,
    default_camera_poses,
    render_rgbd,
    sample_canopy,
)

BARS = {
    "precision": 0.95,
    "recall": 0.95,
    "centre_err_median_mm": 10.0,
    "centre_err_p95_mm": 25.0,
    "radius_err_median_mm": 5.0,
    "merge_duplicate_rate": 0.01,
    "merge_recall": 0.98,
    "detect_localise_ms": 100.0,
    "merge_ms": 1.0,
}
#: Canopy seeds of the benchmark start here (training draws its canopies from another stream).
HELD_OUT_BASE = 7_000_000


@dataclass(frozen=True)
class Scene:
    """Where the benchmark's canopies and cameras come from.

    Attributes:
        name: ``"synthetic"`` or ``"orchard"``.
        poses: Camera name -> ``T_arm_cam`` (4, 4), metres, in the canopy's frame.
        canopy: Stop seed -> canopy (same frame as ``poses``).
    """

    name: str
    poses: dict[str, np.ndarray]
    canopy: Callable[[int], Canopy]


def synthetic_scene() -> Scene:
    """Random ``sample_canopy`` patches seen from ``default_camera_poses`` (perception only)."""
    return Scene("synthetic", default_camera_poses(), sample_canopy)


def orchard_scene() -> Scene:
    """Trellis stops of ``harvest_plan.scene.orchard`` seen from the URDF cameras at home."""
    from harvest_plan.robot.dual_arm import DualArmRobot
    from harvest_plan.robot.urdf_builder import DEFAULT_CAMERA_FRAMES
    from harvest_plan.scene.orchard import OrchardParams, generate_orchard

    robot = DualArmRobot.default()
    q = robot.home()
    poses = {
        name: np.asarray(robot.frame_pose(name, q), dtype=np.float64)
        for name in DEFAULT_CAMERA_FRAMES
    }

    def canopy(seed: int) -> Canopy:
        kinds: tuple[Literal["pear", "apple", "mixed"], ...] = ("pear", "apple", "mixed")
        params = OrchardParams(seed=seed, kind=kinds[seed % 3])
        return Canopy.from_dict(generate_orchard(params).to_dict())

    return Scene("orchard", poses, canopy)


SCENES: dict[str, Callable[[], Scene]] = {"synthetic": synthetic_scene, "orchard": orchard_scene}


def _pr(tp: int, fp: int, fn: int) -> tuple[float, float]:
    return tp / max(tp + fp, 1), tp / max(tp + fn, 1)


def run(
    frames: int,
    seed: int,
    weights: str | None,
    pipeline_threshold: float | None,
    scene: Scene | None = None,
    save_png: str | None = None,
) -> list[dict[str, object]]:
    """Run the benchmark; one record per (lighting, metric[, detector]).

    Args:
        frames: Frames per lighting condition (``frames // 4`` stops of four cameras).
        seed: Seed of the stops, camera noise and everything else.
        weights: SSD checkpoint (None: the committed one).
        pipeline_threshold: SSD score threshold of the 3-D chain (None: the checkpoint's).
        scene: Canopies and camera poses (default: :func:`synthetic_scene`).
        save_png: If set, a folder where the first stop's frames are written with their
            target boxes (yellow) and SSD detections (cyan), for a look at what the cameras see.
    """
    scene = scene or synthetic_scene()
    torch.set_num_threads(1)
    cv2.setNumThreads(1)
    ssd = SSDDetector(weights)
    # The 3-D chain may run the detector at a lower score threshold: the sphere fit rejects
    # boxes without a fruit-sized sphere in the depth, and the merge removes repeats.
    ssd_3d = SSDDetector(weights, score_threshold=pipeline_threshold)
    colour = ColorDetector()
    poses = scene.poses
    stops = max(1, frames // len(poses))
    rng = np.random.default_rng(seed)
    records: list[dict[str, object]] = []
    for light in LIGHTINGS:
        det_counts = {"ssd": [0, 0, 0], "colour": [0, 0, 0]}
        centre_err, radius_err = [], []
        t_det, t_loc, t_col, t_merge = [], [], [], []
        n_merged = n_dup = n_false = n_vis = n_found = 0
        for stop in range(stops):
            canopy = scene.canopy(HELD_OUT_BASE + int(rng.integers(0, 2**30)))
            per_cam = []
            visible_any = np.zeros(canopy.n_fruits, dtype=bool)
            for name, T in poses.items():
                cam = Camera(T_arm_cam=T, name=name)
                f = render_rgbd(canopy, cam, lighting=light, seed=int(rng.integers(0, 2**31)))
                target_idx, ignore_idx = frame_target_indices(f, min_side_px=8.0)
                boxes, ignore = f.gt.boxes_xyxy[target_idx], f.gt.boxes_xyxy[ignore_idx]
                alt = {
                    "gt_alt_xyxy": f.gt.full_boxes_xyxy[target_idx],
                    "ignore_alt_xyxy": f.gt.full_boxes_xyxy[ignore_idx],
                }
                visible_any |= f.gt.visible_fraction >= 0.3
                dets = ssd.detect(f.rgb)
                if save_png is not None and stop == 0:
                    _save_png(save_png, f"{scene.name}_{light}_{name}.png", f.rgb, boxes, dets)
                t0 = time.perf_counter()
                dets3 = ssd_3d.detect(f.rgb)
                t1 = time.perf_counter()
                obs = localise(f.rgb, f.depth_m, dets3, cam)
                t2 = time.perf_counter()
                cdets = colour.detect(f.rgb)
                t3 = time.perf_counter()
                t_det.append(t1 - t0)
                t_loc.append(t2 - t1)
                t_col.append(t3 - t2)
                per_cam.append(obs)
                for key, ds in (("ssd", dets), ("colour", cdets)):
                    m = match_detections(
                        np.array([d.box_xyxy for d in ds]).reshape(-1, 4),
                        np.array([d.score for d in ds]),
                        boxes,
                        ignore,
                        **alt,
                    )
                    c = det_counts[key]
                    c[0], c[1], c[2] = c[0] + m.tp, c[1] + m.fp, c[2] + m.fn
                # localisation error of SSD detections matched to a target fruit
                m = match_detections(
                    np.array([d.box_xyxy for d in dets3]).reshape(-1, 4),
                    np.array([d.score for d in dets3]),
                    boxes,
                    ignore,
                    **alt,
                )
                by_box = {o.box_xyxy: o for o in obs}
                for di, gi in enumerate(m.det_to_gt):
                    if gi < 0:
                        continue
                    o = by_box.get(dets3[di].box_xyxy)
                    if o is None:
                        continue
                    fi = target_idx[gi]
                    centre_err.append(np.linalg.norm(o.centre_m - canopy.fruit_centres[fi]))
                    radius_err.append(abs(o.radius_m - canopy.fruit_radii[fi]))
            reps = 50
            t0 = time.perf_counter()
            for _ in range(reps):
                merged = merge_observations(per_cam)
            t_merge.append((time.perf_counter() - t0) / reps)
            # match merged fruit to the ground truth
            claimed = np.zeros(canopy.n_fruits, dtype=bool)
            for o in merged:
                d = np.linalg.norm(canopy.fruit_centres - o.centre_m, axis=1)
                j = int(np.argmin(d))
                if d[j] > max(0.05, canopy.fruit_radii[j]):
                    n_false += 1
                elif claimed[j]:
                    n_dup += 1
                else:
                    claimed[j] = True
            n_merged += len(merged)
            n_vis += int(visible_any.sum())
            n_found += int((claimed & visible_any).sum())
        ce = np.array(centre_err) * 1000
        re = np.array(radius_err) * 1000
        for key, (tp, fp, fn) in det_counts.items():
            p, r = _pr(tp, fp, fn)
            records.append(
                {
                    "seed": seed,
                    "scene": scene.name,
                    "lighting": light,
                    "metric": "detection",
                    "detector": key,
                    "threshold": ssd.score_threshold if key == "ssd" else None,
                    "frames": stops * len(poses),
                    "tp": tp,
                    "fp": fp,
                    "fn": fn,
                    "precision": round(p, 4),
                    "recall": round(r, 4),
                }
            )
        records.append(
            {
                "seed": seed,
                "scene": scene.name,
                "lighting": light,
                "metric": "localisation",
                "pipeline_threshold": ssd_3d.score_threshold,
                "n": int(ce.size),
                "centre_err_median_mm": round(float(np.median(ce)), 2) if ce.size else None,
                "centre_err_p95_mm": round(float(np.percentile(ce, 95)), 2) if ce.size else None,
                "radius_err_median_mm": round(float(np.median(re)), 2) if re.size else None,
            }
        )
        records.append(
            {
                "seed": seed,
                "scene": scene.name,
                "lighting": light,
                "metric": "merge",
                "pipeline_threshold": ssd_3d.score_threshold,
                "stops": stops,
                "merged": n_merged,
                "duplicates": n_dup,
                "false": n_false,
                "merge_duplicate_rate": round(n_dup / max(n_merged, 1), 4),
                "visible_in_any_camera": n_vis,
                "found": n_found,
                "merge_recall": round(n_found / max(n_vis, 1), 4),
            }
        )
        td, tl, tc = (np.array(t) * 1000 for t in (t_det, t_loc, t_col))
        records.append(
            {
                "seed": seed,
                "scene": scene.name,
                "lighting": light,
                "metric": "speed",
                "threads": 1,
                "ssd_detect_ms_median": round(float(np.median(td)), 2),
                "localise_ms_median": round(float(np.median(tl)), 2),
                "detect_localise_ms": round(float(np.median(td + tl)), 2),
                "detect_localise_ms_p95": round(float(np.percentile(td + tl, 95)), 2),
                "colour_detect_ms_median": round(float(np.median(tc)), 2),
                "merge_ms": round(float(np.median(t_merge)) * 1000, 4),
            }
        )
    return records


def _save_png(
    folder: str, name: str, rgb: np.ndarray, boxes: np.ndarray, dets: list[Detection]
) -> None:
    Path(folder).mkdir(parents=True, exist_ok=True)
    img = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    for b in boxes:
        cv2.rectangle(img, (int(b[0]), int(b[1])), (int(b[2]), int(b[3])), (0, 255, 255), 1)
    for d in dets:
        b = d.box_xyxy
        cv2.rectangle(img, (int(b[0]), int(b[1])), (int(b[2]), int(b[3])), (255, 255, 0), 1)
    cv2.imwrite(f"{folder}/{name}", img)


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--frames", type=int, default=200, help="frames per lighting condition")
    ap.add_argument("--seed", type=int, default=20261214)
    ap.add_argument("--scene", choices=sorted(SCENES), default="synthetic", help="see above")
    ap.add_argument("--save-png", default=None, help="folder for the first stop's frames")
    ap.add_argument("--weights", default=None, help="SSD checkpoint (default: committed)")
    ap.add_argument("--json", default=None, help="also write the records to this file")
    ap.add_argument(
        "--pipeline-threshold",
        type=float,
        default=None,
        help="SSD score threshold of the detect-localise-merge chain (default: checkpoint's)",
    )
    args = ap.parse_args()
    print(
        f"# bench_perception scene={args.scene} seed={args.seed} frames/lighting={args.frames} "
        f"machine={platform.machine()} {platform.processor() or ''} torch={torch.__version__}"
    )
    t0 = time.perf_counter()
    records = run(
        args.frames,
        args.seed,
        args.weights,
        args.pipeline_threshold,
        SCENES[args.scene](),
        args.save_png,
    )
    failed = []
    for rec in records:
        print(json.dumps(rec))
        for k, bar in BARS.items():
            if k in rec and rec[k] is not None and not (rec.get("detector") == "colour"):
                v = float(rec[k])  # type: ignore[arg-type]
                ok = v >= bar if k in ("precision", "recall", "merge_recall") else v <= bar
                if not ok:
                    failed.append(f"{rec['lighting']} {k}={v} (bar {bar})")
    print(f"# total {time.perf_counter() - t0:.0f} s; bars missed: {failed or 'none'}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(records, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
