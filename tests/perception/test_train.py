import json

import cv2
import numpy as np
import torch

from perception import SSDDetector
from perception.dataset import LabelledImage, load_coco, synthetic_images
from perception.ssd.anchors import AnchorConfig, make_anchors, match
from perception.ssd.model import SSDNet, ssd_loss
from perception.train import augment, main, pick_threshold, random_zoom, train


def test_anchor_matching_and_encoding_roundtrip():
    cfg = AnchorConfig()
    a = make_anchors(cfg)
    assert a.shape[0] == sum(r * c for r, c in cfg.feature_shapes()) * cfg.per_location
    gt = np.array([[50.0, 40.0, 90.0, 85.0], [200.0, 100.0, 215.0, 112.0]])
    labels, targets = match(a, gt, np.array([[0.0, 0.0, 30.0, 30.0]]))
    assert (labels == 1).sum() >= 2 and (labels == -1).any()
    from perception.ssd.anchors import decode

    dec = decode(torch.from_numpy(targets), torch.from_numpy(a)).numpy()[labels == 1]
    # every positive decodes back to one of the ground-truth boxes
    err = np.abs(dec[:, None, :] - gt[None]).max(2).min(1)
    assert err.max() < 1e-3


def test_augment_flips_keep_boxes_on_the_object():
    img = np.zeros((240, 320, 3), np.uint8)
    img[40:80, 60:100] = 255
    item = LabelledImage(img, np.array([[60.0, 40.0, 100.0, 80.0]]), np.zeros((0, 4)))
    rng = np.random.default_rng(0)
    for _ in range(6):
        out = augment(item, rng, zoom_prob=0.0)
        x0, y0, x1, y1 = out.boxes_xyxy[0].astype(int)
        inside = out.rgb[y0:y1, x0:x1].mean()
        assert inside > out.rgb.mean() + 60


def test_random_zoom_moves_boxes_with_the_object_and_ignores_cut_ones():
    img = np.zeros((240, 320, 3), np.uint8)
    img[40:80, 60:100] = 255
    item = LabelledImage(img, np.array([[60.0, 40.0, 100.0, 80.0]]), np.zeros((0, 4)))
    rng = np.random.default_rng(1)
    n_target = n_cut = 0
    for _ in range(40):
        out = random_zoom(item, rng)
        assert out.rgb.shape == img.shape
        assert out.boxes_xyxy.shape[0] + out.ignore_xyxy.shape[0] <= 1
        for b in out.boxes_xyxy:
            n_target += 1
            x0, y0, x1, y1 = np.round(b).astype(int)
            side = min(x1 - x0, y1 - y0)
            assert side >= 4
            # the zoomed square fills its box (edges blurred by resampling only)
            assert out.rgb[y0 + 1 : y1 - 1, x0 + 1 : x1 - 1].mean() > 200
            # and nothing bright lies outside the box
            mask = np.ones(img.shape[:2], bool)
            mask[max(y0 - 1, 0) : y1 + 1, max(x0 - 1, 0) : x1 + 1] = False
            assert out.rgb[mask].max() < 60
        n_cut += out.ignore_xyxy.shape[0]
    assert n_target > 20  # most draws keep the square a target
    assert n_cut > 0  # some crops cut it: it becomes an ignore box


def test_pick_threshold_rules(monkeypatch):
    import perception.train as tr

    res = [(0.2, 0.90, 0.97), (0.25, 0.95, 0.95), (0.3, 0.97, 0.90), (0.35, 0.99, 0.70)]
    monkeypatch.setattr(tr, "evaluate", lambda det, val, ths: res)
    item = LabelledImage(np.zeros((240, 320, 3), np.uint8), np.zeros((0, 4)), np.zeros((0, 4)))
    net = SSDNet(width_mult=0.5)
    assert pick_threshold(net, [item], None) == 0.25  # F1 optimum
    assert pick_threshold(net, [item], 0.96) == 0.3  # highest recall with P >= 0.96
    assert pick_threshold(net, [item], 0.999) == 0.25  # unreachable: F1 optimum
    assert pick_threshold(net, [], 0.95) == 0.5


def test_rethreshold_rewrites_only_the_threshold(monkeypatch, tmp_path):
    import perception.train as tr

    items = list(synthetic_images(2, seed=4))
    path = tmp_path / "w.pt"
    train(items, [], path, steps=1, batch_size=2, width_mult=0.5)  # no val: threshold 0.5
    before = torch.load(path, weights_only=True)
    res = [(0.2, 0.90, 0.97), (0.25, 0.95, 0.95), (0.3, 0.97, 0.90)]
    monkeypatch.setattr(tr, "evaluate", lambda det, val, ths: res)
    assert tr.rethreshold(path, items, 0.95) == (0.5, 0.25)
    after = torch.load(path, weights_only=True)
    assert after["score_threshold"] == 0.25 and SSDDetector(path).score_threshold == 0.25
    assert after["meta"]["threshold_history"] == [0.5]
    assert all(torch.equal(before["state_dict"][k], v) for k, v in after["state_dict"].items())


def test_seeded_training_is_deterministic(tmp_path):
    items = list(synthetic_images(2, seed=6))
    kw = dict(steps=2, batch_size=2, width_mult=0.5, seed=3, warmup_steps=1)
    a = train(items, [], tmp_path / "a.pt", **kw)
    b = train(items, [], tmp_path / "b.pt", **kw)
    c = train(items, [], tmp_path / "c.pt", **{**kw, "seed": 4})
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)
    meta = torch.load(tmp_path / "a.pt", weights_only=True)["meta"]
    assert meta["steps_done"] == 2 and meta["truncated"] is False


def test_one_training_step_reduces_loss():
    torch.manual_seed(0)
    net = SSDNet(width_mult=0.5)
    items = list(synthetic_images(2, seed=3))
    a = make_anchors(net.cfg)
    x = torch.from_numpy(np.stack([i.rgb for i in items])).permute(0, 3, 1, 2).float() / 255
    lab, tgt = zip(*(match(a, i.boxes_xyxy, i.ignore_xyxy) for i in items), strict=True)
    labels, targets = torch.from_numpy(np.stack(lab)), torch.from_numpy(np.stack(tgt))
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    losses = []
    for _ in range(4):
        cls, loc = ssd_loss(*net(x), labels, targets)
        losses.append(float((cls + loc).detach()))
        opt.zero_grad()
        (cls + loc).backward()
        opt.step()
    assert losses[-1] < losses[0]


def test_train_writes_loadable_checkpoint(tmp_path):
    items = list(synthetic_images(2, seed=4))
    out = tmp_path / "w.pt"
    train(items, items[:1], out, epochs=1, batch_size=2, width_mult=0.5, time_budget_s=60)
    assert torch.load(out, weights_only=True)["meta"]["steps_done"] == 1
    det = SSDDetector(out)
    assert 0.0 < det.score_threshold < 1.0
    assert isinstance(det.detect(items[0].rgb), list)


def test_coco_retraining_cli(tmp_path):
    images, anns = [], []
    for i in range(2):
        img = np.full((120, 160, 3), (40, 110, 30), np.uint8)
        cv2.circle(img, (50 + 30 * i, 60), 20, (200, 30, 30), -1)
        cv2.imwrite(str(tmp_path / f"im{i}.jpg"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        images.append({"id": i, "file_name": f"im{i}.jpg", "width": 160, "height": 120})
        anns.append({"id": i, "image_id": i, "category_id": 1, "bbox": [30 + 30 * i, 40, 40, 40]})
    anns.append({"id": 9, "image_id": 0, "category_id": 1, "bbox": [0, 0, 5, 5], "iscrowd": 1})
    (tmp_path / "ann.json").write_text(json.dumps({"images": images, "annotations": anns}))
    data = load_coco(tmp_path / "ann.json")
    assert data[0].boxes_xyxy.tolist() == [[30.0, 40.0, 70.0, 80.0]]
    assert data[0].ignore_xyxy.shape == (1, 4)
    out = tmp_path / "coco.pt"
    rc = main(
        [
            "--coco",
            str(tmp_path / "ann.json"),
            "--synthetic",
            "0",
            "--init",
            "none",
            "--steps",
            "2",
            "--batch-size",
            "2",
            "--width-mult",
            "0.5",
            "--out",
            str(out),
        ]
    )
    assert rc == 0 and out.is_file()
    assert SSDDetector(out).net.cfg.width == 320


def test_rendered_frame_cache_roundtrip(tmp_path):
    from perception.train import _load_cache, _save_cache

    items = list(synthetic_images(3, seed=5))
    _save_cache(tmp_path / "c.npz", items, items[:1], key="k1")
    assert _load_cache(tmp_path / "c.npz", "other frames") is None
    loaded = _load_cache(tmp_path / "c.npz", "k1")
    assert loaded is not None
    train_items, val = loaded
    assert len(train_items) == 3 and len(val) == 1
    for a, b in zip(train_items, items, strict=True):
        np.testing.assert_array_equal(a.rgb, b.rgb)
        np.testing.assert_array_equal(a.boxes_xyxy, b.boxes_xyxy)
        np.testing.assert_array_equal(a.ignore_xyxy, b.ignore_xyxy)


def test_committed_weights_come_from_a_complete_run_of_the_default_recipe():
    from perception.ssd_detector import DEFAULT_WEIGHTS
    from perception.train import BASE_WEIGHTS

    assert BASE_WEIGHTS.is_file() and BASE_WEIGHTS.stat().st_size < 20e6
    ckpt = torch.load(DEFAULT_WEIGHTS, weights_only=True)
    meta = ckpt["meta"]
    # the step schedule ran to its end (not cut by a wall-clock stop), so it is reproducible
    assert meta["truncated"] is False and meta["steps_done"] == meta["steps"] == 2000
    assert meta["init"] == BASE_WEIGHTS.name == "ssd_fruit_r5.pt" and meta["seed"] == 2
    assert meta["synthetic"] == 6000 and meta["lr"] == 5e-4
    assert meta["coco"].endswith("labels.json")  # the orchard views of benchmarks.orchard_coco
