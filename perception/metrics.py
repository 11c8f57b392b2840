"""Detection matching for evaluation: greedy IoU matching with ignore regions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.ssd.anchors import iou_matrix


@dataclass(frozen=True, eq=False)
class MatchResult:
    """Outcome of matching one image's detections to its ground truth.

    Attributes:
        tp: Detections matched to a target box.
        fp: Detections matched to nothing (detections on ignore boxes are not counted).
        fn: Target boxes left unmatched.
        det_to_gt: (d,) index of the matched target per detection, -1 none, -2 ignored.
    """

    tp: int
    fp: int
    fn: int
    det_to_gt: np.ndarray


def match_detections(
    det_xyxy: np.ndarray,
    det_scores: np.ndarray,
    gt_xyxy: np.ndarray,
    ignore_xyxy: np.ndarray | None = None,
    iou_threshold: float = 0.5,
    gt_alt_xyxy: np.ndarray | None = None,
    ignore_alt_xyxy: np.ndarray | None = None,
) -> MatchResult:
    """Greedy matching (highest score first) of detections to targets at IoU ≥ threshold.

    A detection that matches no target but overlaps an ignore box (IoU ≥ threshold, or more
    than half of the detection inside it) is ignored rather than counted as a false positive.
    ``gt_alt_xyxy`` / ``ignore_alt_xyxy`` give a second valid box per object (e.g. the full
    circle of a partly hidden fruit next to its visible-pixel box); the better IoU counts.
    """
    d = np.asarray(det_xyxy, dtype=np.float64).reshape(-1, 4)
    g = np.asarray(gt_xyxy, dtype=np.float64).reshape(-1, 4)
    ig = np.zeros((0, 4)) if ignore_xyxy is None else np.asarray(ignore_xyxy).reshape(-1, 4)
    if ignore_alt_xyxy is not None:
        ig = np.vstack([ig, np.asarray(ignore_alt_xyxy, dtype=np.float64).reshape(-1, 4)])
    order = np.argsort(-np.asarray(det_scores, dtype=np.float64).reshape(-1), kind="stable")
    iou = iou_matrix(d, g)
    if gt_alt_xyxy is not None:
        iou = np.maximum(iou, iou_matrix(d, np.asarray(gt_alt_xyxy, np.float64).reshape(-1, 4)))
    used = np.zeros(g.shape[0], dtype=bool)
    det_to_gt = np.full(d.shape[0], -1, dtype=np.int64)
    for i in order:
        if g.shape[0]:
            cand = np.where(used, -1.0, iou[i])
            j = int(cand.argmax())
            if cand[j] >= iou_threshold:
                used[j] = True
                det_to_gt[i] = j
                continue
        if ig.shape[0]:
            lt = np.maximum(d[i, :2], ig[:, :2])
            rb = np.minimum(d[i, 2:], ig[:, 2:])
            inter = np.prod(np.clip(rb - lt, 0, None), axis=1)
            area = max(float(np.prod(d[i, 2:] - d[i, :2])), 1e-9)
            if np.any(iou_matrix(d[i : i + 1], ig)[0] >= iou_threshold) or np.any(
                inter / area > 0.5
            ):
                det_to_gt[i] = -2
    tp = int((det_to_gt >= 0).sum())
    fp = int((det_to_gt == -1).sum())
    return MatchResult(tp, fp, int(g.shape[0] - used.sum()), det_to_gt)
