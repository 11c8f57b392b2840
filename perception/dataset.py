"""Training data for the detector: rendered synthetic frames and COCO-style labelled images.

Both sources produce :class:`LabelledImage` items: an RGB image, the boxes to detect and
"ignore" boxes (barely visible fruit that are neither positives nor negatives).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.camera import Camera, CameraIntrinsics
from perception.errors import PerceptionInputError
from perception.io import load_rgb
from perception.synthetic.canopy import Canopy, sample_canopy
from perception.synthetic.poses import default_camera_poses, jitter_pose
from perception.synthetic.render import LIGHTINGS, RenderedFrame, render_rgbd

logger = logging.getLogger(__name__)

#: A fruit is a detection target when at least this fraction of it is visible.
MIN_VISIBLE_FRACTION = 0.3


@dataclass(frozen=True, eq=False)
class LabelledImage:
    """One training image.

    Attributes:
        rgb: (H, W, 3) uint8 RGB image.
        boxes_xyxy: (g, 4) target boxes, px.
        ignore_xyxy: (k, 4) boxes neither positive nor negative, px.
    """

    rgb: np.ndarray
    boxes_xyxy: np.ndarray
    ignore_xyxy: np.ndarray


def frame_target_indices(
    frame: RenderedFrame, min_visible: float = MIN_VISIBLE_FRACTION, min_side_px: float = 4.0
) -> tuple[np.ndarray, np.ndarray]:
    """Fruit indices that are detection targets and those that are ignore regions.

    A target is at least ``min_visible`` visible with a visible-pixel box whose smaller side
    is at least ``min_side_px``; any other fruit with a visible pixel is ignored.
    """
    g = frame.gt
    has = g.visible_px > 0
    b = np.nan_to_num(g.boxes_xyxy)
    sides = np.minimum(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1])
    target = has & (g.visible_fraction >= min_visible) & (sides >= min_side_px)
    return np.flatnonzero(target), np.flatnonzero(has & ~target)


def frame_targets(
    frame: RenderedFrame, min_visible: float = MIN_VISIBLE_FRACTION, min_side_px: float = 4.0
) -> tuple[np.ndarray, np.ndarray]:
    """Target and ignore boxes (visible-pixel boxes, px) of a rendered frame's fruit."""
    t, i = frame_target_indices(frame, min_visible, min_side_px)
    return frame.gt.boxes_xyxy[t].reshape(-1, 4), frame.gt.boxes_xyxy[i].reshape(-1, 4)


def render_training_frames(
    n: int,
    rng: np.random.Generator,
    next_canopy: Callable[[np.random.Generator], Canopy],
    poses: Sequence[np.ndarray],
    width: int = 320,
    height: int = 240,
) -> Iterator[RenderedFrame]:
    """Render ``n`` frames for training: each canopy seen from every pose, each jittered.

    Args:
        n: Number of frames.
        rng: Random generator of every choice (canopies, jitter, lighting, appearance).
        next_canopy: Draws the next canopy (its seed from ``rng``); called once per
            ``len(poses)`` frames.
        poses: ``T_arm_cam`` (4, 4) camera poses in the canopy's frame, m.
        width: Image width, px (rendered at this size directly).
        height: Image height, px.

    Yields:
        Frames without depth noise, in a random lighting each.
    """
    intr = CameraIntrinsics().scaled(width, height)
    canopy = next_canopy(rng)
    for i in range(n):
        if i and i % len(poses) == 0:
            canopy = next_canopy(rng)
        T = jitter_pose(poses[i % len(poses)], rng)
        light = LIGHTINGS[int(rng.integers(0, len(LIGHTINGS)))]
        yield render_rgbd(
            canopy,
            Camera(intr, T),
            lighting=light,
            seed=int(rng.integers(0, 2**31 - 1)),
            depth_noise=False,
        )


def synthetic_images(
    n: int, seed: int, width: int = 320, height: int = 240
) -> Iterable[LabelledImage]:
    """Render ``n`` labelled frames of random canopies from jittered robot camera poses.

    Each canopy (seed-derived) is seen from the four default poses, each jittered, in a
    random lighting condition (:func:`render_training_frames`).
    """
    frames = render_training_frames(
        n,
        np.random.default_rng(seed),
        lambda rng: sample_canopy(int(rng.integers(0, 2**31 - 1))),
        list(default_camera_poses().values()),
        width,
        height,
    )
    for frame in frames:
        boxes, ignore = frame_targets(frame)
        yield LabelledImage(frame.rgb, boxes, ignore)


def load_coco(
    annotations: str | Path,
    image_dir: str | Path | None = None,
    category_ids: Iterable[int] | None = None,
) -> list[LabelledImage]:
    """Load COCO-style labelled images (``images``, ``annotations`` with ``bbox`` = x, y, w, h).

    Args:
        annotations: Path of the COCO JSON file.
        image_dir: Folder the ``file_name`` entries are relative to (default: the JSON's folder).
        category_ids: Categories that count as fruit (default: all). Annotations with
            ``iscrowd`` = 1 or ``ignore`` = 1 become ignore boxes.

    Returns:
        One :class:`LabelledImage` per image entry (images without boxes are kept as negatives).

    Raises:
        PerceptionInputError: Malformed JSON or a missing image file.
    """
    ann_path = Path(annotations)
    try:
        data = json.loads(ann_path.read_text())
        images = {int(im["id"]): im for im in data["images"]}
        anns = data.get("annotations", [])
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise PerceptionInputError(
            f"cannot read COCO annotations {ann_path}: {e}; expected keys 'images' (id, file_name) "
            "and 'annotations' (image_id, bbox [x, y, w, h], category_id)"
        ) from e
    root = Path(image_dir) if image_dir is not None else ann_path.parent
    cats = None if category_ids is None else {int(c) for c in category_ids}
    boxes: dict[int, list[list[float]]] = {i: [] for i in images}
    ignore: dict[int, list[list[float]]] = {i: [] for i in images}
    for a in anns:
        try:
            iid = int(a["image_id"])
            x, y, w, h = (float(v) for v in a["bbox"])
        except (KeyError, ValueError, TypeError) as e:
            raise PerceptionInputError(f"bad COCO annotation {a!r} in {ann_path}: {e}") from e
        if iid not in images:
            raise PerceptionInputError(f"COCO annotation refers to unknown image_id {iid}")
        if cats is not None and int(a.get("category_id", -1)) not in cats:
            continue
        box = [x, y, x + w, y + h]
        (ignore if a.get("iscrowd", 0) or a.get("ignore", 0) else boxes)[iid].append(box)
    out = []
    for iid, im in images.items():
        rgb = load_rgb(root / str(im["file_name"]))
        out.append(
            LabelledImage(
                rgb,
                np.array(boxes[iid], dtype=np.float64).reshape(-1, 4),
                np.array(ignore[iid], dtype=np.float64).reshape(-1, 4),
            )
        )
    logger.info("loaded %d COCO images from %s", len(out), ann_path)
    return out
