"""Train the SSD fruit detector on synthetic canopy images and/or COCO-labelled images.

Run ``python -m perception.train --help``. The defaults, with ``--coco`` naming the 2000
orchard views of ``python -m benchmarks.orchard_coco --out DIR --frames 2000`` (the robot's
own camera views of whole trellis stops; ``perception`` cannot render those itself, it never
imports the planner), reproduce the committed weights (``perception/weights/ssd_fruit.pt``,
run 6) from the committed base checkpoint (``perception/weights/ssd_fruit_r5.pt``, the
previous detector): those 2000 images plus 6000 synthetic 320×240 canopy frames (seed 2) and
200 synthetic validation frames, 2000 AdamW steps of 32 images (peak lr 5e-4, 200 warm-up
steps, cosine to zero) with random zoom, flip, colour, blur and noise augmentation, one CPU
thread. The schedule counts steps, not seconds, so a seeded run is deterministic;
``--time-budget-min`` is only a safety stop. See ``perception/weights/README.md`` for the
full history and timings. To retrain on your own labelled photos::

    python -m perception.train --coco labels.json --images photos/ --synthetic 0 \
        --init perception/weights/ssd_fruit.pt --out my_weights.pt

The score threshold stored in the checkpoint is the lowest (highest-recall) threshold whose
precision on held-out validation images (synthetic, or a split of the COCO images when
``--synthetic 0``) is at least ``--min-precision`` (0.95), else the F1 optimum.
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


#: Range of the random zoom of :func:`augment` (< 1 shrinks the scene, > 1 magnifies a crop).
SCALE_RANGE = (0.7, 1.4)
#: A target box cut by the zoomed image edge stays a target if it keeps this share of its area
#: (else it becomes an ignore box: its visible fraction is unknown after the cut).
KEEP_CUT_AREA = 0.6


def random_zoom(
    item: LabelledImage,
    rng: np.random.Generator,
    scale_range: tuple[float, float] = SCALE_RANGE,
    min_side_px: float = 4.0,
) -> LabelledImage:
    """Zoom the image about a random point (same size out; boxes follow).

    Zooming out (scale < 1) pads with the image's mean colour and makes every fruit smaller;
    zooming in crops a random window. Target boxes cut by the image edge to less than
    :data:`KEEP_CUT_AREA` of their area, or to a side below ``min_side_px``, become ignore boxes.
    """
    h, w = item.rgb.shape[:2]
    s = float(np.exp(rng.uniform(np.log(scale_range[0]), np.log(scale_range[1]))))
    tx = rng.uniform(min(0.0, w - s * w), max(0.0, w - s * w))
    ty = rng.uniform(min(0.0, h - s * h), max(0.0, h - s * h))
    M = np.array([[s, 0.0, tx], [0.0, s, ty]])
    fill = tuple(float(c) for c in item.rgb.reshape(-1, 3).mean(0))
    interp = cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR
    rgb = cv2.warpAffine(item.rgb, M, (w, h), flags=interp, borderValue=fill)
    lim = np.array([w, h, w, h], dtype=np.float64)
    off = np.array([tx, ty, tx, ty])

    def move(b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raw = b.reshape(-1, 4) * s + off
        cut = np.clip(raw, 0, lim)
        area = np.prod(np.clip(raw[:, 2:] - raw[:, :2], 1e-9, None), axis=1)
        kept = np.prod(np.clip(cut[:, 2:] - cut[:, :2], 0, None), axis=1)
        side = np.minimum(cut[:, 2] - cut[:, 0], cut[:, 3] - cut[:, 1])
        return cut, kept / area, side

    tb, share, side = move(item.boxes_xyxy)
    keep = (share >= KEEP_CUT_AREA) & (side >= min_side_px)
    ib, _, iside = move(item.ignore_xyxy)
    ignore = np.vstack([ib[iside > 0], tb[~keep & (side > 0)]]).reshape(-1, 4)
    return LabelledImage(rgb, tb[keep].reshape(-1, 4), ignore)


def augment(item: LabelledImage, rng: np.random.Generator, zoom_prob: float = 0.5) -> LabelledImage:
    """Random zoom, flips, colour/brightness/contrast jitter, blur and noise.

    The zoom (:func:`random_zoom`) is applied with probability ``zoom_prob``; boxes follow the
    zoom and the flips.
    """
    if zoom_prob > 0 and rng.random() < zoom_prob:
        item = random_zoom(item, rng)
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
    steps: int | None = None,
    batch_size: int = 32,
    lr: float = 3e-3,
    warmup_steps: int = 200,
    zoom_prob: float = 0.5,
    time_budget_s: float | None = None,
    min_precision: float | None = None,
    seed: int = 0,
    init: Path | None = None,
    width_mult: float = 1.0,
    meta: dict[str, object] | None = None,
) -> SSDNet:
    """Train an :class:`SSDNet` and write a checkpoint after every epoch and at the end.

    The learning-rate schedule (linear warm-up, cosine decay to zero) is defined by step
    counts only, so a seeded run on one thread is deterministic; ``time_budget_s`` is a
    safety stop that truncates the run (logged and recorded in the checkpoint's metadata).

    Args:
        items: Training images (resized to the network input inside).
        val: Validation images for the score threshold.
        out: Checkpoint path to write.
        epochs: Passes over ``items`` (used when ``steps`` is None).
        steps: Total optimiser steps (the cosine schedule spans them; epochs follow).
        batch_size: Images per step.
        lr: Peak AdamW learning rate.
        warmup_steps: Linear warm-up length (at most a tenth of the run).
        zoom_prob: Probability of the random zoom augmentation per image.
        time_budget_s: Optional wall-clock safety limit (None: none).
        min_precision: Score-threshold rule: the lowest grid threshold whose validation
            precision is at least this (None: the F1 optimum); see :func:`pick_threshold`.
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
    total = int(steps) if steps is not None else epochs * steps_per_epoch
    n_epochs = math.ceil(total / steps_per_epoch)
    warm = min(warmup_steps, total // 10)

    def lr_at(step: int) -> float:
        if step < warm:
            return lr * (step + 1) / warm
        return lr * 0.5 * (1 + math.cos(math.pi * min(1.0, (step - warm) / max(total - warm, 1))))

    t0 = time.perf_counter()
    step = 0
    truncated = False
    for epoch in range(n_epochs):
        net.train()
        perm = rng.permutation(len(items))
        run_cls = run_loc = 0.0
        for s in range(steps_per_epoch):
            if step >= total:
                break
            idx = perm[s * batch_size : (s + 1) * batch_size]
            batch = [augment(items[i], rng, zoom_prob) for i in idx]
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
            if time_budget_s is not None and time.perf_counter() - t0 >= time_budget_s:
                logger.warning(
                    "time budget %.0f s exhausted at step %d/%d: run truncated, not reproducible",
                    time_budget_s,
                    step,
                    total,
                )
                truncated = True
                break
        net.eval()
        threshold = pick_threshold(net, val, min_precision)
        save_weights(
            out,
            net,
            score_threshold=threshold,
            meta={
                **(meta or {}),
                "epochs_done": epoch + 1,
                "steps_done": step,
                "steps": total,
                "truncated": truncated,
                "threshold_rule": _rule_text(min_precision),
            },
        )
        logger.info("epoch %d done, saved %s (threshold %.2f)", epoch, out, threshold)
        if truncated or step >= total:
            break
    logger.info("training done: %d steps in %.0f s", step, time.perf_counter() - t0)
    return net


def _rule_text(min_precision: float | None) -> str:
    if min_precision is None:
        return "F1-optimal validation threshold"
    return f"lowest grid threshold with validation precision >= {min_precision:g} (else F1)"


#: Score thresholds the rule of :func:`pick_threshold` chooses from.
THRESHOLD_GRID = tuple(round(float(t), 2) for t in np.arange(0.2, 0.96, 0.05))


def pick_threshold(
    net: SSDNet, val: Sequence[LabelledImage], min_precision: float | None = None
) -> float:
    """Score threshold from validation images.

    With ``min_precision``: the lowest threshold of :data:`THRESHOLD_GRID` (so the highest
    recall) whose validation precision is at least ``min_precision``; if none reaches it, or
    with None, the F1-optimal one. 0.5 without validation images.
    """
    if not val:
        return 0.5
    det = SSDDetector.from_net(net, 0.5)
    res = evaluate(det, val, THRESHOLD_GRID)
    best = max(res, key=lambda r: 2 * r[1] * r[2] / max(r[1] + r[2], 1e-9))
    if min_precision is not None:
        ok = [r for r in res if r[1] >= min_precision]
        if ok:
            best = min(ok, key=lambda r: r[0])
    logger.info("validation: %s", " ".join(f"t{t:.2f}:P{p:.3f}/R{r:.3f}" for t, p, r in res))
    logger.info("chosen threshold %.2f: precision %.3f recall %.3f", *best)
    return best[0]


def rethreshold(
    path: str | Path,
    val: Sequence[LabelledImage],
    min_precision: float | None = 0.95,
    out: str | Path | None = None,
) -> tuple[float, float]:
    """Re-pick a checkpoint's stored score threshold by :func:`pick_threshold`'s rule.

    For a checkpoint whose weights are fine but whose decoding changed (for example NMS), or
    a new validation set. Writes the checkpoint (to ``out``, default in place) with the new
    threshold and the old one in ``meta["threshold_history"]``; returns (old, new).
    """
    net, ckpt = load_net(path)
    old = float(ckpt.get("score_threshold", 0.5))
    new = pick_threshold(net, val, min_precision)
    meta = dict(ckpt.get("meta", {}))
    meta["threshold_history"] = [*meta.get("threshold_history", []), old]
    meta["threshold_rule"] = _rule_text(min_precision)
    save_weights(out if out is not None else path, net, score_threshold=new, meta=meta)
    logger.info("%s: threshold %.2f -> %.2f", path, old, new)
    return old, new


def _save_cache(
    path: Path, items: Sequence[LabelledImage], val: Sequence[LabelledImage], key: str = ""
) -> None:
    arrays: dict[str, np.ndarray] = {"key": np.array(key)}
    for prefix, group in (("train", items), ("val", val)):
        arrays[f"{prefix}_rgb"] = np.stack([it.rgb for it in group])
        for k in ("boxes", "ignore"):
            lists = [it.boxes_xyxy if k == "boxes" else it.ignore_xyxy for it in group]
            arrays[f"{prefix}_{k}"] = np.concatenate(lists).reshape(-1, 4)
            arrays[f"{prefix}_{k}_n"] = np.array([len(b) for b in lists])
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]


def _cache_key(n: int, n_val: int, seed: int) -> str:
    return f"synthetic_images n={n} val={n_val} seed={seed} 320x240"


#: The synthetic validation frames of a run with ``--seed S`` are rendered with seed
#: ``S + VAL_SEED_OFFSET`` (a stream apart from the training frames').
VAL_SEED_OFFSET = 1_000_003


def _cached_frames(
    args: argparse.Namespace,
) -> tuple[list[LabelledImage], list[LabelledImage]] | None:
    """The ``--cache`` file's (training, validation) frames if it holds this run's, else None."""
    if args.cache is None or not args.cache.is_file():
        return None
    return _load_cache(args.cache, _cache_key(args.synthetic, args.val, args.seed))


def _load_cache(
    path: Path, key: str | None = None
) -> tuple[list[LabelledImage], list[LabelledImage]] | None:
    """Frames saved by :func:`_save_cache`; None when ``key`` differs from the stored one."""
    data = np.load(path)
    stored = str(data["key"]) if "key" in data.files else ""
    if key is not None and stored != key:
        logger.info("cache %s holds %r, not %r: rendering instead", path, stored, key)
        return None
    out = []
    for prefix in ("train", "val"):
        split = {}
        for k in ("boxes", "ignore"):
            n = data[f"{prefix}_{k}_n"]
            split[k] = np.split(data[f"{prefix}_{k}"], np.cumsum(n)[:-1])
        rgb = data[f"{prefix}_rgb"]
        out.append(
            [
                LabelledImage(rgb[i], split["boxes"][i], split["ignore"][i])
                for i in range(rgb.shape[0])
            ]
        )
    logger.info("loaded %d + %d cached frames from %s", len(out[0]), len(out[1]), path)
    return out[0], out[1]


#: Checkpoint the default recipe fine-tunes (the previous committed detector, see
#: ``perception/weights/README.md``).
BASE_WEIGHTS = DEFAULT_WEIGHTS.parent / "ssd_fruit_r5.pt"


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (``python -m perception.train``)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", type=Path, default=DEFAULT_WEIGHTS, help="checkpoint to write")
    ap.add_argument("--synthetic", type=int, default=6000, help="synthetic training frames")
    ap.add_argument("--val", type=int, default=200, help="synthetic validation frames")
    ap.add_argument("--coco", type=Path, default=None, help="COCO-style annotation JSON")
    ap.add_argument("--images", type=Path, default=None, help="folder of the COCO images")
    ap.add_argument("--category-ids", type=int, nargs="*", default=None, help="fruit categories")
    ap.add_argument(
        "--init",
        default=str(BASE_WEIGHTS),
        help="checkpoint to fine-tune ('none': random initialisation); default: %(default)s",
    )
    ap.add_argument("--epochs", type=int, default=16, help="used when --steps is 0")
    ap.add_argument("--steps", type=int, default=2000, help="optimiser steps (0: use --epochs)")
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--warmup-steps", type=int, default=200)
    ap.add_argument("--zoom-prob", type=float, default=0.5, help="random-zoom probability")
    ap.add_argument("--width-mult", type=float, default=1.0)
    ap.add_argument(
        "--min-precision",
        type=float,
        default=0.95,
        help="threshold rule: lowest threshold with this validation precision (0: F1 optimum)",
    )
    ap.add_argument(
        "--time-budget-min",
        type=float,
        default=0.0,
        help="optional wall-clock safety stop, min (0: none); a truncated run is not reproducible",
    )
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument(
        "--cache", type=Path, default=None, help="npz file to save/reuse the rendered frames"
    )
    ap.add_argument(
        "--rethreshold",
        type=Path,
        default=None,
        metavar="CHECKPOINT",
        help="do not train: re-pick CHECKPOINT's score threshold on the validation frames of "
        "--seed/--val (or --cache) and write it in place",
    )
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    t0 = time.perf_counter()
    min_precision = args.min_precision if args.min_precision > 0 else None
    if args.rethreshold is not None:
        cached = _cached_frames(args)
        val_only = (
            cached[1]
            if cached is not None
            else list(synthetic_images(args.val, seed=args.seed + VAL_SEED_OFFSET))
        )
        rethreshold(args.rethreshold, val_only, min_precision)
        return 0
    items: list[LabelledImage] = []
    val: list[LabelledImage] = []
    if args.synthetic > 0:
        cached = _cached_frames(args)
        if cached is not None:
            items, val = cached
        else:
            items += list(synthetic_images(args.synthetic, seed=args.seed))
            val += list(synthetic_images(args.val, seed=args.seed + VAL_SEED_OFFSET))
            if args.cache is not None:
                key = _cache_key(args.synthetic, args.val, args.seed)
                _save_cache(args.cache, items, val, key)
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
    init = None if str(args.init).lower() in ("", "none") else Path(args.init)
    train(
        items,
        val,
        args.out,
        epochs=args.epochs,
        steps=args.steps if args.steps > 0 else None,
        batch_size=args.batch_size,
        lr=args.lr,
        warmup_steps=args.warmup_steps,
        zoom_prob=args.zoom_prob,
        time_budget_s=args.time_budget_min * 60.0 if args.time_budget_min > 0 else None,
        min_precision=min_precision,
        seed=args.seed,
        init=init,
        width_mult=args.width_mult,
        meta={
            "synthetic": args.synthetic,
            "coco": str(args.coco) if args.coco else "",
            "seed": args.seed,
            "init": str(init.name) if init is not None else "",
            "lr": args.lr,
            "zoom_prob": args.zoom_prob,
        },
    )
    logger.info("total %.0f s", time.perf_counter() - t0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
