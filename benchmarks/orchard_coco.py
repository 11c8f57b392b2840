"""Labelled training images of whole trellis stops, seen from the robot's own cameras (COCO).

The committed detector is trained on ``perception.synthetic.sample_canopy`` patches. The
demo's cameras see whole stops of ``harvest_plan.scene.orchard`` instead (wider, further, the
lowest row from the side), where it finds fewer fruit (``bench_perception --scene orchard``).
This writes such views as a COCO dataset that ``python -m perception.train --coco`` reads,
the same route a user takes with their own labelled photos:

    python -m benchmarks.orchard_coco --out /tmp/orchard_coco --frames 2000
    python -m perception.train --coco /tmp/orchard_coco/labels.json --init ... --out ...

Each stop (a seed from ``TRAIN_SEED_BASE`` on, disjoint from the benchmark's held-out
stops and from the demo's seeds 0-99; fruit kind cycling pear/apple/mixed) is seen from the
four URDF camera frames at the home configuration, each pose jittered
(``perception.synthetic.jitter_pose``), in a random lighting, rendered at the detector's
input size without depth noise (like ``perception.dataset.synthetic_images``). Labels follow
the benchmark: fruit ≥ 30 % visible whose visible-pixel box has a side ≥ 4 px are targets
(``bbox`` = that box), every other fruit with a visible pixel is an ``iscrowd`` ignore box.
``perception/`` never imports ``harvest_plan``; this bridge lives in ``benchmarks/``.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from benchmarks.bench_perception import orchard_scene
from perception.dataset import frame_target_indices, render_training_frames

#: First orchard seed of the training stops (the benchmark's start at 7,000,000 and span 2^30).
TRAIN_SEED_BASE = 3_000_000_000


def write_orchard_coco(
    out_dir: str | Path, frames: int, seed: int = 0, width: int = 320, height: int = 240
) -> Path:
    """Render ``frames`` labelled views of training stops and write them as COCO.

    Args:
        out_dir: Folder for ``labels.json`` and ``images/`` (created).
        frames: Number of images (four cameras per stop).
        seed: Seed of the stop order, pose jitter, lighting and appearance.
        width: Image width, px (the detector's input width).
        height: Image height, px.

    Returns:
        Path of the written ``labels.json``.

    Raises:
        ValueError: If ``frames`` < 1.
    """
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    out = Path(out_dir)
    (out / "images").mkdir(parents=True, exist_ok=True)
    scene = orchard_scene()  # the benchmark's URDF camera poses and seed -> stop
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    frames_iter = render_training_frames(
        frames,
        np.random.default_rng(seed),
        lambda rng: scene.canopy(TRAIN_SEED_BASE + int(rng.integers(0, 2**30))),
        list(scene.poses.values()),
        width,
        height,
    )
    for i, frame in enumerate(frames_iter):
        name = f"images/{i:06d}.png"
        cv2.imwrite(str(out / name), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
        images.append({"id": i, "file_name": name, "width": width, "height": height})
        targets, ignore = frame_target_indices(frame)
        for crowd, idx in ((0, targets), (1, ignore)):
            for x0, y0, x1, y1 in frame.gt.boxes_xyxy[idx]:
                annotations.append(
                    {
                        "id": len(annotations),
                        "image_id": i,
                        "category_id": 1,
                        "bbox": [float(x0), float(y0), float(x1 - x0), float(y1 - y0)],
                        "area": float((x1 - x0) * (y1 - y0)),
                        "iscrowd": crowd,
                    }
                )
    labels = out / "labels.json"
    labels.write_text(
        json.dumps(
            {
                "info": {"source": "benchmarks.orchard_coco", "seed": seed, "frames": frames},
                "images": images,
                "annotations": annotations,
                "categories": [{"id": 1, "name": "fruit"}],
            }
        )
    )
    return labels


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m benchmarks.orchard_coco --out DIR --frames N``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--frames", type=int, default=2000, help="images to render")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    labels = write_orchard_coco(args.out, args.frames, args.seed)
    print(f"wrote {args.frames} images and {labels}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
