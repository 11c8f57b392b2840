"""Train the SSD fruit detector on synthetic canopy images and/or COCO-labelled images.

Run ``python -m perception.train --help``. Defaults reproduce the committed weights
(``perception/weights/ssd_fruit.pt``): 3000 synthetic 320×240 frames, one CPU thread, a
wall-clock budget. To retrain on your own labelled photos::

    python -m perception.train --coco labels.json --images photos/ --synthetic 0 \
        --init perception/weights/ssd_fruit.pt --out my_weights.pt

The score threshold stored in the checkpoint maximises F1 on held-out validation images
(synthetic, or a split of the COCO images when ``--synthetic 0``).
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import torch

from perception.dataset import LabelledImage, load_coco, synthetic_images
from perception.metrics import match_detections
from perception.ssd.anchors import AnchorConfig, make_anchors, match
from perception.ssd.model import SSDNet, ssd_loss
from perception.ssd_detector import DEFAULT_WEIGHTS, SSDDetector, load_net, save_weights

logger = logging.getLogger("perception.train")


def _resize_item(item: LabelledImage, width: int, height: int) -> LabelledImage:
    h, w = item.rgb.shape[:2]
    if (w, h) == (width, height):
        return item
    sx, sy = width / w, height / h
    interp = cv2.INTER_AREA if w > width else cv2.INTER_LINEAR
    rgb = cv2.resize(item.rgb, (width, height), interpolation=interp)
    s = np.array([sx, sy, sx, sy])
    return LabelledImage(rgb, item.boxes_xyxy * s, item.ignore_xyxy * s)


def augment(item: LabelledImage, rng: np.random.Generator) -> LabelledImage:
    """Random flips, colour/brightness/contrast jitter, blur and noise (boxes follow flips)."""
    img = item.rgb.astype(np.float32) / 255.0
    h, w = img.shape[:2]
    b, ig = item.boxes_xyxy.copy(), item.ignore_xyxy.copy()
    if rng.random() < 0.5:
        img = img[:, ::-1]
        b[:, [0, 2]] = w - b[:, [2, 0]]
        ig[:, [0, 2]] = w - ig[:, [2, 0]]
    if rng.random() < 0.5:
        img = img[::-1]
        b[:, [1, 3]] = h - b[:, [3, 1]]
        ig[:, [1, 3]] = h - ig[:, [3, 1]]
    img = np.ascontiguousarray(img)
    mean = img.mean()
    img = (img - mean) * rng.uniform(0.7, 1.3) + mean * rng.uniform(0.7, 1.3)
    img = img * rng.uniform(0.9, 1.1, 3).astype(np.float32)
    if rng.random() < 0.5:
        grey = img.mean(axis=2, keepdims=True)
        img = grey + (img - grey) * rng.uniform(0.6, 1.3)
    if rng.random() < 0.3:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.3, 1.0))
    img = img + rng.normal(0, rng.uniform(0, 0.03), img.shape).astype(np.float32)
    out = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    return LabelledImage(out, b, ig)


def evaluate(
    detector: SSDDetector, items: Sequence[LabelledImage], thresholds: Sequence[float]
) -> list[tuple[float, float, float]]:
    """(threshold, precision, recall) on labelled images for each score threshold."""
    saved = detector.score_threshold
    detector.score_threshold = min(thresholds)
    dets = [detector.detect(it.rgb) for it in items]
    detector.score_threshold = saved
    out = []
    for t in thresholds:
        tp = fp = fn = 0
        for it, ds in zip(items, dets, strict=True):
            keep = [d for d in ds if d.score >= t]
            m = match_detections(
                np.array([d.box_xyxy for d in keep]).reshape(-1, 4),
                np.array([d.score for d in keep]),
                it.boxes_xyxy,
                it.ignore_xyxy,
            )
            tp, fp, fn = tp + m.tp, fp + m.fp, fn + m.fn
        out.append((float(t), tp / max(tp + fp, 1), tp / max(tp + fn, 1)))
    return out


def train(
    items: Sequence[LabelledImage],
    val: Sequence[LabelledImage],
    out: Path,
    *,
    epochs: int = 16,
    batch_size: int = 32,
    lr: float = 3e-3,
    time_budget_s: float = 1500.0,
    seed: int = 0,
    init: Path | None = None,
    width_mult: float = 1.0,
    meta: dict[str, object] | None = None,
) -> SSDNet:
    """Train an :class:`SSDNet` and write a checkpoint after every epoch and at the end.

    Args:
        items: Training images (resized to the network input inside).
        val: Validation images for the score threshold.
        out: Checkpoint path to write.
        epochs: Passes over ``items`` (the cosine schedule spans them).
        batch_size: Images per step.
        lr: Peak AdamW learning rate.
        time_budget_s: Wall-clock limit; training stops early (and saves) when exceeded.
        seed: Seed of shuffling, augmentation and initialisation.
        init: Checkpoint to start from (fine-tuning); otherwise random initialisation.
        width_mult: Backbone channel multiplier (ignored with ``init``).
        meta: Extra metadata stored in the checkpoint.

    Returns:
        The trained network (eval mode).
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    if init is not None:
        net, _ = load_net(init)
    else:
        net = SSDNet(AnchorConfig(), width_mult=width_mult)
    cfg = net.cfg
    items = [_resize_item(it, cfg.width, cfg.height) for it in items]
    val = [_resize_item(it, cfg.width, cfg.height) for it in val]
    anchors = make_anchors(cfg)
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    steps_per_epoch = max(1, math.ceil(len(items) / batch_size))
    total = epochs * steps_per_epoch
    warm = min(200, total // 10)

    def progress(step: int) -> float:
        # Fraction of the run done: by steps or by the wall-clock budget, whichever is ahead,
        # so the cosine schedule always anneals to zero before the budget runs out.
        return max(step / total, (time.perf_counter() - t0) / time_budget_s)

    def lr_at(step: int) -> float:
        if step < warm:
            return lr * (step + 1) / warm
        return lr * 0.5 * (1 + math.cos(math.pi * min(1.0, progress(step))))

    t0 = time.perf_counter()
    step = 0
    threshold = 0.5
    stop = False
    for epoch in range(epochs):
        net.train()
        perm = rng.permutation(len(items))
        run_cls = run_loc = 0.0
        for s in range(steps_per_epoch):
            idx = perm[s * batch_size : (s + 1) * batch_size]
            batch = [augment(items[i], rng) for i in idx]
            x = torch.from_numpy(np.stack([b.rgb for b in batch])).permute(0, 3, 1, 2).float() / 255
            lab, tgt = zip(
                *(match(anchors, b.boxes_xyxy, b.ignore_xyxy) for b in batch), strict=True
            )
            labels = torch.from_numpy(np.stack(lab))
            targets = torch.from_numpy(np.stack(tgt))
            for g in opt.param_groups:
                g["lr"] = lr_at(step)
            logits, offsets = net(x)
            cls, loc = ssd_loss(logits, offsets, labels, targets)
            loss = cls + loc
            opt.zero_grad()
            loss.backward()
            opt.step()
            step += 1
            run_cls += cls.item()
            run_loc += loc.item()
            if step % 20 == 0:
                logger.info(
                    "epoch %d step %d/%d cls %.3f loc %.3f lr %.2e %.0fs",
                    epoch,
                    step,
                    total,
                    run_cls / (s + 1),
                    run_loc / (s + 1),
                    lr_at(step),
                    time.perf_counter() - t0,
                )
            if progress(step) >= 1.0:
                logger.info("schedule done at step %d (%.0f s)", step, time.perf_counter() - t0)
                stop = True
                break
        net.eval()
        threshold = _pick_threshold(net, val)
        save_weights(
            out, net, score_threshold=threshold, meta={**(meta or {}), "epochs_done": epoch + 1}
        )
        logger.info("epoch %d done, saved %s (threshold %.2f)", epoch, out, threshold)
        if stop:
            break
    return net


def _pick_threshold(net: SSDNet, val: Sequence[LabelledImage]) -> float:
    if not val:
        return 0.5
    det = SSDDetector.from_net(net, 0.5)
    ths = [round(t, 2) for t in np.arange(0.2, 0.96, 0.05)]
    res = evaluate(det, val, ths)
    best = max(res, key=lambda r: 2 * r[1] * r[2] / max(r[1] + r[2], 1e-9))
    logger.info("validation: %s", " ".join(f"t{t:.2f}:P{p:.3f}/R{r:.3f}" for t, p, r in res))
    logger.info("chosen threshold %.2f: precision %.3f recall %.3f", *best)
    return best[0]


def _save_cache(path: Path, items: Sequence[LabelledImage], val: Sequence[LabelledImage]) -> None:
    arrays: dict[str, np.ndarray] = {}
    for prefix, group in (("train", items), ("val", val)):
        arrays[f"{prefix}_rgb"] = np.stack([it.rgb for it in group])
        for key in ("boxes", "ignore"):
            lists = [it.boxes_xyxy if key == "boxes" else it.ignore_xyxy for it in group]
            arrays[f"{prefix}_{key}"] = np.concatenate(lists).reshape(-1, 4)
            arrays[f"{prefix}_{key}_n"] = np.array([len(b) for b in lists])
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]


def _load_cache(path: Path) -> tuple[list[LabelledImage], list[LabelledImage]]:
    data = np.load(path)
    out = []
    for prefix in ("train", "val"):
        split = {}
        for key in ("boxes", "ignore"):
            n = data[f"{prefix}_{key}_n"]
            split[key] = np.split(data[f"{prefix}_{key}"], np.cumsum(n)[:-1])
        rgb = data[f"{prefix}_rgb"]
        out.append(
            [
                LabelledImage(rgb[i], split["boxes"][i], split["ignore"][i])
                for i in range(rgb.shape[0])
            ]
        )
    logger.info("loaded %d + %d cached frames from %s", len(out[0]), len(out[1]), path)
    return out[0], out[1]


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (``python -m perception.train``)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", type=Path, default=DEFAULT_WEIGHTS, help="checkpoint to write")
    ap.add_argument("--synthetic", type=int, default=3000, help="synthetic training frames")
    ap.add_argument("--val", type=int, default=200, help="synthetic validation frames")
    ap.add_argument("--coco", type=Path, default=None, help="COCO-style annotation JSON")
    ap.add_argument("--images", type=Path, default=None, help="folder of the COCO images")
    ap.add_argument("--category-ids", type=int, nargs="*", default=None, help="fruit categories")
    ap.add_argument("--init", type=Path, default=None, help="checkpoint to fine-tune")
    ap.add_argument("--epochs", type=int, default=16)
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--width-mult", type=float, default=1.0)
    ap.add_argument("--time-budget-min", type=float, default=25.0, help="training wall limit")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--cache", type=Path, default=None, help="npz file to save/reuse the rendered frames"
    )
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    t0 = time.perf_counter()
    items: list[LabelledImage] = []
    val: list[LabelledImage] = []
    if args.synthetic > 0:
        if args.cache is not None and args.cache.is_file():
            items, val = _load_cache(args.cache)
        else:
            items += list(synthetic_images(args.synthetic, seed=args.seed))
            val += list(synthetic_images(args.val, seed=args.seed + 1_000_003))
            if args.cache is not None:
                _save_cache(args.cache, items, val)
        logger.info(
            "rendered %d + %d synthetic frames in %.0f s",
            len(items),
            len(val),
            time.perf_counter() - t0,
        )
    if args.coco is not None:
        coco = load_coco(args.coco, args.images, args.category_ids)
        rng = np.random.default_rng(args.seed)
        order = rng.permutation(len(coco))
        n_val = max(1, len(coco) // 10) if args.synthetic <= 0 and len(coco) > 1 else 0
        val += [coco[i] for i in order[:n_val]]
        items += [coco[i] for i in order[n_val:]]
    if not items:
        ap.error("no training images: use --synthetic N and/or --coco FILE")
    train(
        items,
        val,
        args.out,
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        time_budget_s=args.time_budget_min * 60.0,
        seed=args.seed,
        init=args.init,
        width_mult=args.width_mult,
        meta={
            "synthetic": args.synthetic,
            "coco": str(args.coco) if args.coco else "",
            "seed": args.seed,
        },
    )
    logger.info("total %.0f s", time.perf_counter() - t0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
