"""SSD prior boxes, box encoding/decoding and ground-truth matching (numpy + torch).

Boxes are ``(x_min, y_min, x_max, y_max)`` in pixels of the network input image. Offsets are
encoded as in SSD (Liu et al., 2016) with variances (0.1, 0.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

VARIANCES = (0.1, 0.2)


@dataclass(frozen=True)
class AnchorConfig:
    """Anchor layout for an input of ``width`` × ``height`` px.

    Attributes:
        width: Network input width, px.
        height: Network input height, px.
        strides: Feature-map stride per detection level, px.
        sizes: Per level, the anchor side lengths (square-equivalent), px.
        aspect_ratios: Width/height ratios used at every size.
    """

    width: int = 320
    height: int = 240
    strides: tuple[int, ...] = (8, 16, 32)
    sizes: tuple[tuple[float, ...], ...] = ((12.0, 20.0), (30.0, 45.0), (68.0, 100.0))
    aspect_ratios: tuple[float, ...] = (1.0, 1.6, 1.0 / 1.6)

    @property
    def per_location(self) -> int:
        """Anchors per feature-map cell."""
        return len(self.sizes[0]) * len(self.aspect_ratios)

    def feature_shapes(self) -> list[tuple[int, int]]:
        """(rows, cols) of each level's feature map."""
        return [(-(-self.height // s), -(-self.width // s)) for s in self.strides]


def make_anchors(cfg: AnchorConfig) -> np.ndarray:
    """Return the (A, 4) anchors as centre-size ``(cx, cy, w, h)`` px, ordered like the heads.

    Order: level, row, column, then (size, aspect ratio) — matching a head output permuted
    to (N, H, W, per_location·k) and reshaped to (N, H·W·per_location, k).
    """
    out = []
    for (rows, cols), stride, sizes in zip(
        cfg.feature_shapes(), cfg.strides, cfg.sizes, strict=True
    ):
        ys, xs = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
        cx = (xs + 0.5) * stride
        cy = (ys + 0.5) * stride
        wh = []
        for s in sizes:
            for ar in cfg.aspect_ratios:
                wh.append((s * np.sqrt(ar), s / np.sqrt(ar)))
        wh_a = np.array(wh)  # (P, 2)
        P = wh_a.shape[0]
        a = np.zeros((rows, cols, P, 4))
        a[..., 0] = cx[..., None]
        a[..., 1] = cy[..., None]
        a[..., 2] = wh_a[:, 0]
        a[..., 3] = wh_a[:, 1]
        out.append(a.reshape(-1, 4))
    return np.concatenate(out, 0).astype(np.float32)


def cxcywh_to_xyxy(b: np.ndarray) -> np.ndarray:
    """Convert (n, 4) centre-size boxes to corner boxes."""
    return np.concatenate([b[:, :2] - b[:, 2:] / 2, b[:, :2] + b[:, 2:] / 2], 1)


def iou_matrix(a_xyxy: np.ndarray, b_xyxy: np.ndarray) -> np.ndarray:
    """(n, m) intersection-over-union of two sets of corner boxes."""
    if a_xyxy.shape[0] == 0 or b_xyxy.shape[0] == 0:
        return np.zeros((a_xyxy.shape[0], b_xyxy.shape[0]))
    lt = np.maximum(a_xyxy[:, None, :2], b_xyxy[None, :, :2])
    rb = np.minimum(a_xyxy[:, None, 2:], b_xyxy[None, :, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
    area_a = np.prod(a_xyxy[:, 2:] - a_xyxy[:, :2], axis=1)
    area_b = np.prod(b_xyxy[:, 2:] - b_xyxy[:, :2], axis=1)
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-9)


def encode(gt_xyxy: np.ndarray, anchors_cxcywh: np.ndarray) -> np.ndarray:
    """Encode (A, 4) matched ground-truth boxes as SSD offsets w.r.t. the anchors."""
    g_c = (gt_xyxy[:, :2] + gt_xyxy[:, 2:]) / 2
    g_wh = np.maximum(gt_xyxy[:, 2:] - gt_xyxy[:, :2], 1e-3)
    d_c = (g_c - anchors_cxcywh[:, :2]) / (VARIANCES[0] * anchors_cxcywh[:, 2:])
    d_wh = np.log(g_wh / anchors_cxcywh[:, 2:]) / VARIANCES[1]
    return np.concatenate([d_c, d_wh], 1).astype(np.float32)


def decode(offsets: torch.Tensor, anchors_cxcywh: torch.Tensor) -> torch.Tensor:
    """Decode (..., A, 4) SSD offsets to corner boxes, px."""
    c = anchors_cxcywh[..., :2] + offsets[..., :2] * VARIANCES[0] * anchors_cxcywh[..., 2:]
    wh = anchors_cxcywh[..., 2:] * torch.exp(torch.clamp(offsets[..., 2:] * VARIANCES[1], max=4.0))
    return torch.cat([c - wh / 2, c + wh / 2], -1)


def match(
    anchors_cxcywh: np.ndarray,
    gt_xyxy: np.ndarray,
    ignore_xyxy: np.ndarray | None = None,
    pos_iou: float = 0.5,
    neg_iou: float = 0.4,
) -> tuple[np.ndarray, np.ndarray]:
    """Assign anchors to ground truth.

    Args:
        anchors_cxcywh: (A, 4) anchors.
        gt_xyxy: (g, 4) boxes to detect, px.
        ignore_xyxy: (k, 4) boxes of barely visible objects: anchors overlapping them by
            ≥ ``neg_iou`` are neither positive nor negative.
        pos_iou: IoU from which an anchor is positive (plus each box's best anchor).
        neg_iou: IoU below which an anchor is negative.

    Returns:
        ``labels`` (A,) int64: 1 positive, 0 negative, -1 ignored; and ``targets`` (A, 4)
        float32 encoded offsets (meaningful where positive).
    """
    A = anchors_cxcywh.shape[0]
    labels = np.zeros(A, dtype=np.int64)
    targets = np.zeros((A, 4), dtype=np.float32)
    a_xyxy = cxcywh_to_xyxy(anchors_cxcywh)
    if ignore_xyxy is not None and ignore_xyxy.shape[0]:
        labels[iou_matrix(a_xyxy, ignore_xyxy).max(1) >= neg_iou] = -1
    if gt_xyxy.shape[0] == 0:
        return labels, targets
    iou = iou_matrix(a_xyxy, gt_xyxy)
    best_gt = iou.argmax(1)
    best_iou = iou[np.arange(A), best_gt]
    labels[(best_iou >= neg_iou) & (best_iou < pos_iou)] = -1
    pos = best_iou >= pos_iou
    best_anchor = iou.argmax(0)
    best_gt[best_anchor] = np.arange(gt_xyxy.shape[0])
    pos[best_anchor] = True
    labels[pos] = 1
    targets[pos] = encode(gt_xyxy[best_gt[pos]], anchors_cxcywh[pos])
    return labels, targets
