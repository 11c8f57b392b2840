import cv2
import numpy as np
import pytest
import torch

from perception import (
    DEFAULT_WEIGHTS,
    Camera,
    ColorDetector,
    ColorThresholds,
    Detection,
    Detector,
    PerceptionInputError,
    SSDDetector,
    WeightsNotFoundError,
)
from perception.dataset import frame_targets
from perception.metrics import match_detections
from perception.synthetic import default_camera_poses, render_rgbd, sample_canopy


def _synthetic_rgb():
    img = np.zeros((480, 640, 3), np.uint8)
    img[:] = (40, 110, 30)  # leaf green
    cv2.circle(img, (200, 240), 40, (200, 30, 30), -1)  # red apple
    cv2.circle(img, (450, 150), 30, (205, 160, 75), -1)  # pear
    return img


def test_color_detector_finds_fruit_discs():
    dets = ColorDetector().detect(_synthetic_rgb())
    assert len(dets) == 2
    boxes = np.array(sorted(d.box_xyxy for d in dets))
    np.testing.assert_allclose(boxes[0], (160, 200, 241, 281), atol=3)
    np.testing.assert_allclose(boxes[1], (420, 120, 481, 181), atol=3)
    assert all(0 <= d.score <= 1 for d in dets)


def test_color_detector_empty_scene():
    assert ColorDetector().detect(np.full((48, 64, 3), (40, 110, 30), np.uint8)) == []


@pytest.mark.parametrize(
    "img, match",
    [
        (np.zeros((0, 10, 3), np.uint8), "empty"),
        (np.zeros((10, 10), np.uint8), "shape"),
        (np.zeros((10, 10, 3), np.float64), "uint8"),
        ([[1, 2, 3]], "numpy"),
    ],
)
@pytest.mark.parametrize("make", [ColorDetector, SSDDetector])
def test_detectors_reject_bad_images(make, img, match):
    with pytest.raises(PerceptionInputError, match=match):
        make().detect(img)


def test_both_implement_protocol():
    assert isinstance(ColorDetector(), Detector)
    assert isinstance(SSDDetector(), Detector)


def test_missing_weights_raise(tmp_path):
    with pytest.raises(WeightsNotFoundError, match="perception.train"):
        SSDDetector(tmp_path / "none.pt")


def test_default_weights_small_and_detect_rendered_fruit():
    assert DEFAULT_WEIGHTS.is_file() and DEFAULT_WEIGHTS.stat().st_size < 20e6
    det = SSDDetector()
    cam = Camera(T_arm_cam=default_camera_poses()["cam_diagonal_optical"])
    tp = fn = fp = 0
    for seed in (7, 8):
        f = render_rgbd(sample_canopy(900_000 + seed), cam, lighting="front", seed=seed)
        boxes, ignore = frame_targets(f)
        dets = det.detect(f.rgb)
        assert all(isinstance(d, Detection) and 0 <= d.score <= 1 for d in dets)
        m = match_detections(
            np.array([d.box_xyxy for d in dets]).reshape(-1, 4),
            np.array([d.score for d in dets]),
            boxes,
            ignore,
        )
        tp, fn, fp = tp + m.tp, fn + m.fn, fp + m.fp
    assert tp / (tp + fn) > 0.7 and tp / max(tp + fp, 1) > 0.7


def test_ssd_any_image_size_and_blank():
    det = SSDDetector()
    assert det.detect(np.full((100, 130, 3), 128, np.uint8)) == []
    out = det.detect(_synthetic_rgb()[:, :500])
    for d in out:
        x0, y0, x1, y1 = d.box_xyxy
        assert 0 <= x0 < x1 <= 500 and 0 <= y0 < y1 <= 480


def test_nms_keeps_a_fruit_behind_many_confident_duplicates(monkeypatch):
    # 30 well-separated fruit, each with 8 jittered anchor boxes; the last fruit's boxes
    # score lower than every box of the others. All 240 boxes must enter NMS (a candidate cap
    # of 100 or 200 would drop the weaker fruit), and exactly one box per fruit survive it.
    rng = np.random.default_rng(0)
    boxes, scores = [], []
    for k in range(30):
        x, y = 60 + 90 * (k % 6), 40 + 90 * (k // 6)
        for _ in range(8):
            boxes.append([x, y, x + 50, y + 50] + rng.uniform(-2, 2, 4))
            scores.append(0.6 if k == 29 else rng.uniform(0.9, 1.0))
    det = SSDDetector(score_threshold=0.5)
    monkeypatch.setattr(det, "raw", lambda rgb: (np.array(scores), np.array(boxes)))
    out = det.detect(np.zeros((480, 640, 3), np.uint8))
    assert len(out) == 30
    assert min(d.score for d in out) == pytest.approx(0.6)
    det.max_detections = 10
    assert len(det.detect(np.zeros((480, 640, 3), np.uint8))) == 10


def test_vote_iou_zero_is_refused():
    # IoU >= 0 holds for every pair of boxes: each kept box became the mean of all of them
    with pytest.raises(PerceptionInputError, match="vote_iou"):
        SSDDetector(vote_iou=0.0)
    assert SSDDetector(vote_iou=1.0).vote_iou == 1.0


def _damaged(ckpt, what):
    ck = dict(ckpt)
    anchors = dict(ck["anchors"])
    if what == "strides":
        anchors["strides"] = []
    elif what == "zero size":
        anchors["sizes"] = [[0.0, 20.0]] + [list(s) for s in anchors["sizes"][1:]]
    elif what == "negative size":
        anchors["sizes"] = [[-12.0, 20.0]] + [list(s) for s in anchors["sizes"][1:]]
    elif what == "width 0":
        anchors["width"] = 0
    elif what == "NaN weight":
        sd = dict(ck["state_dict"])
        k = next(k for k, v in sd.items() if k.endswith("weight") and v.is_floating_point())
        sd[k] = sd[k] * float("nan")
        ck["state_dict"] = sd
    ck["anchors"] = anchors
    return ck


@pytest.mark.parametrize(
    "what, match",
    [
        ("strides", "strides"),
        ("zero size", "sizes"),
        ("negative size", "sizes"),
        ("width 0", "input size"),
        ("NaN weight", "NaN"),
    ],
)
def test_damaged_checkpoints_raise_weights_error(tmp_path, what, match):
    ckpt = torch.load(str(DEFAULT_WEIGHTS), map_location="cpu", weights_only=True)
    torch.save(_damaged(ckpt, what), tmp_path / "bad.pt")
    with pytest.raises(WeightsNotFoundError, match=match):
        SSDDetector(tmp_path / "bad.pt")


def test_failed_construction_keeps_the_thread_count(tmp_path):
    before = torch.get_num_threads()
    try:
        with pytest.raises(WeightsNotFoundError):
            SSDDetector(tmp_path / "none.pt", num_threads=before + 1)
        assert torch.get_num_threads() == before
    finally:
        torch.set_num_threads(before)


def test_weights_folder_is_named_a_folder(tmp_path):
    with pytest.raises(WeightsNotFoundError, match="folder"):
        SSDDetector(tmp_path)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"hue_ranges": ((30, 10),)}, r"hue_ranges\[0\]\[1\]"),
        ({"hue_ranges": ((0, 500),)}, r"hue_ranges\[0\]\[1\]"),
        ({"hue_ranges": ((-1, 10),)}, r"hue_ranges\[0\]\[0\]"),
        ({"hue_ranges": ((0, float("nan")),)}, r"hue_ranges\[0\]\[1\]"),
        ({"hue_ranges": ((0, 24, 3),)}, r"hue_ranges\[0\]"),
        ({"hue_ranges": ()}, "at least one"),
        ({"hue_ranges": None}, "hue_ranges"),
        ({"hue_ranges": "ab"}, "hue_ranges"),
        ({"min_saturation": -5}, "min_saturation"),
        ({"min_saturation": 300}, "min_saturation"),
        ({"min_value": float("nan")}, "min_value"),
        ({"min_value": "x"}, "min_value"),
        ({"min_area_px": -1}, "min_area_px"),
        ({"min_area_px": 10**9}, "min_area_px"),
    ],
)
def test_bad_color_thresholds_raise(kw, match):
    with pytest.raises(PerceptionInputError, match=match):
        ColorThresholds(**kw)


def test_color_detector_needs_thresholds_object():
    with pytest.raises(PerceptionInputError, match="ColorThresholds"):
        ColorDetector({"min_value": 3})
    t = ColorThresholds(hue_ranges=[[0, 24]], min_saturation=np.uint8(70))
    assert t.hue_ranges == ((0, 24),) and ColorDetector(t).detect(_synthetic_rgb())
