"""benchmarks/orchard_coco.py: orchard views written as COCO, read back by perception."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("cv2")

_ROOT = Path(__file__).resolve().parents[2]
if importlib.util.find_spec("benchmarks") is None:  # benchmarks/ lives beside the package
    sys.path.insert(0, str(_ROOT))

from benchmarks.orchard_coco import write_orchard_coco  # noqa: E402
from perception.dataset import load_coco  # noqa: E402


def test_orchard_views_round_trip_through_coco(tmp_path: Path) -> None:
    labels = write_orchard_coco(tmp_path / "coco", frames=4, seed=3)
    data = json.loads(labels.read_text())
    assert [im["file_name"] for im in data["images"]] == [f"images/{i:06d}.png" for i in range(4)]
    items = load_coco(labels)
    assert len(items) == 4
    assert all(it.rgb.shape == (240, 320, 3) for it in items)
    # Every camera of a stop sees fruit, and each label lies inside its image.
    assert all(len(it.boxes_xyxy) > 0 for it in items)
    for it in items:
        for boxes in (it.boxes_xyxy, it.ignore_xyxy):
            b = np.asarray(boxes).reshape(-1, 4)
            assert np.all(b[:, :2] >= 0) and np.all(b[:, 2] <= 320) and np.all(b[:, 3] <= 240)
            assert np.all(b[:, 2:] > b[:, :2])
    # Targets and ignore regions come back as written (iscrowd = ignore).
    n_crowd = sum(a["iscrowd"] for a in data["annotations"])
    assert sum(len(it.ignore_xyxy) for it in items) == n_crowd
    assert sum(len(it.boxes_xyxy) for it in items) == len(data["annotations"]) - n_crowd


def test_the_same_seed_writes_the_same_labels(tmp_path: Path) -> None:
    a = json.loads(write_orchard_coco(tmp_path / "a", frames=2, seed=5).read_text())
    b = json.loads(write_orchard_coco(tmp_path / "b", frames=2, seed=5).read_text())
    c = json.loads(write_orchard_coco(tmp_path / "c", frames=2, seed=6).read_text())
    assert a["annotations"] == b["annotations"]
    assert a["annotations"] != c["annotations"]


def test_no_frames_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="frames must be >= 1"):
        write_orchard_coco(tmp_path, frames=0)
