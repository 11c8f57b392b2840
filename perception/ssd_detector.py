"""Trained SSD fruit detector: preprocessing, inference, decoding and NMS (cv2.dnn.NMSBoxes)."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from perception._validation import as_float, as_int
from perception.detection import Detection, check_rgb
from perception.errors import WeightsNotFoundError
from perception.ssd.anchors import AnchorConfig, decode, iou_matrix, make_anchors
from perception.ssd.model import SSDNet

logger = logging.getLogger(__name__)

#: Committed weights trained on synthetic canopy images by ``python -m perception.train``.
DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "weights" / "ssd_fruit.pt"

#: Feature strides of the detection heads of :class:`~perception.ssd.model.SSDNet`, px.
_NET_STRIDES = (8, 16, 32)

#: Largest network input side a checkpoint may declare, px.
_MAX_INPUT_SIDE_PX = 4096


def save_weights(
    path: str | Path, net: SSDNet, *, score_threshold: float, meta: dict[str, Any] | None = None
) -> None:
    """Write a detector checkpoint (state dict, anchor layout, threshold, metadata)."""
    cfg = net.cfg
    torch.save(
        {
            "format": "perception-ssd-v1",
            "state_dict": {k: v.detach().cpu() for k, v in net.state_dict().items()},
            "anchors": {
                "width": cfg.width,
                "height": cfg.height,
                "strides": list(cfg.strides),
                "sizes": [list(s) for s in cfg.sizes],
                "aspect_ratios": list(cfg.aspect_ratios),
            },
            "width_mult": float(getattr(net, "width_mult", 1.0)),
            "score_threshold": float(score_threshold),
            "meta": dict(meta or {}),
        },
        str(path),
    )


def load_net(path: str | Path) -> tuple[SSDNet, dict[str, Any]]:
    """Load a checkpoint written by :func:`save_weights`; returns (network in eval mode, ckpt).

    The file is read with ``torch.load(weights_only=True)`` (no arbitrary objects unpickled).

    Raises:
        WeightsNotFoundError: missing, corrupt, or not a format-v1 checkpoint (missing keys,
            a state dict that does not fit the network).
    """
    p = Path(path)
    if p.is_dir():
        raise WeightsNotFoundError(f"detector weights {p} is a folder; pass the .pt file in it")
    if not p.is_file():
        raise WeightsNotFoundError(
            f"detector weights not found at {p}; train them with `python -m perception.train` "
            "or pass weights=<path>"
        )
    try:
        ckpt = torch.load(str(p), map_location="cpu", weights_only=True)
    except Exception as e:  # UnpicklingError, RuntimeError (not a zip), EOFError, ...
        raise WeightsNotFoundError(
            f"cannot read detector weights {p} ({type(e).__name__}: {str(e)[:200]}); the file "
            "is corrupt or not a torch checkpoint"
        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != "perception-ssd-v1":
        raise WeightsNotFoundError(f"{p} is not a perception SSD checkpoint (format v1)")
    try:
        a = ckpt["anchors"]
        cfg = AnchorConfig(
            width=int(a["width"]),
            height=int(a["height"]),
            strides=tuple(int(s) for s in a["strides"]),
            sizes=tuple(tuple(float(x) for x in s) for s in a["sizes"]),
            aspect_ratios=tuple(float(r) for r in a["aspect_ratios"]),
        )
        _check_anchor_config(cfg)
        width_mult = float(ckpt.get("width_mult", 1.0))
        if not (math.isfinite(width_mult) and width_mult > 0):
            raise ValueError(f"width_mult must be finite and > 0, got {width_mult}")
        net = SSDNet(cfg, width_mult=width_mult)
        net.load_state_dict(ckpt["state_dict"])
        _check_finite_weights(net)
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise WeightsNotFoundError(
            f"{p} is a damaged perception SSD checkpoint ({type(e).__name__}: {str(e)[:200]}); "
            "it needs 'anchors' (width, height, strides, sizes, aspect_ratios) and a "
            "'state_dict' matching the network"
        ) from None
    net.eval()
    return net, ckpt


def _check_anchor_config(cfg: AnchorConfig) -> None:
    """Raise ValueError unless the anchor layout is usable (sizes px, positive, finite)."""
    if not all(1 <= n <= _MAX_INPUT_SIDE_PX for n in (cfg.width, cfg.height)):
        raise ValueError(
            f"anchor input size must be 1 to {_MAX_INPUT_SIDE_PX} px, got {cfg.width}x{cfg.height}"
        )
    if cfg.strides != _NET_STRIDES:
        raise ValueError(f"anchor strides must be the network's {_NET_STRIDES}, got {cfg.strides}")
    if len(cfg.sizes) != len(_NET_STRIDES):
        raise ValueError(f"anchors need {len(_NET_STRIDES)} levels of sizes, got {cfg.sizes}")
    per_level = {len(s) for s in cfg.sizes}
    if per_level == {0} or len(per_level) != 1:
        raise ValueError(f"every anchor level needs the same number (>= 1) of sizes: {cfg.sizes}")
    values = [x for s in cfg.sizes for x in s] + list(cfg.aspect_ratios)
    if not cfg.aspect_ratios or not all(math.isfinite(x) and x > 0 for x in values):
        raise ValueError(
            f"anchor sizes and aspect_ratios must be finite and > 0, got {cfg.sizes}, "
            f"{cfg.aspect_ratios}"
        )


def _check_finite_weights(net: SSDNet) -> None:
    """Raise ValueError naming the first parameter or buffer holding NaN/inf."""
    for name, t in net.state_dict().items():
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise ValueError(f"weight {name!r} holds NaN or inf")


class SSDDetector:
    """SSD fruit detector (the trained default model, or any checkpoint of the same format).

    Args:
        weights: Checkpoint path; default: the committed ``perception/weights/ssd_fruit.pt``.
        score_threshold: Minimum fruit score kept; default: the value stored in the checkpoint
            (chosen on validation images at training time).
        nms_iou: IoU above which ``cv2.dnn.NMSBoxes`` suppresses the lower-scored box.
        vote_iou: Each kept box is replaced by the score-weighted mean of the candidates
            overlapping it by at least this IoU (box voting); None keeps the NMS winner.
        max_detections: Maximum boxes returned per image.
        num_threads: If given, ``torch.set_num_threads`` is called with it once the weights
            have loaded (a failed construction leaves the thread count alone).

    Raises:
        PerceptionInputError: ``score_threshold`` or ``nms_iou`` not in [0, 1], ``vote_iou``
            not in (0, 1] (0 would merge every box into one), ``max_detections`` or
            ``num_threads`` not an integer >= 1.
        WeightsNotFoundError: the weights file is missing, corrupt or not a checkpoint of this
            format (missing keys, a state dict that does not fit).
    """

    def __init__(
        self,
        weights: str | Path | None = None,
        *,
        score_threshold: float | None = None,
        nms_iou: float = 0.45,
        vote_iou: float | None = 0.6,
        max_detections: int = 100,
        num_threads: int | None = None,
    ) -> None:
        nms_iou = as_float("nms_iou", nms_iou, low=0.0, high=1.0)
        if vote_iou is not None:
            vote_iou = as_float("vote_iou", vote_iou, low=0.0, low_open=True, high=1.0)
        max_detections = as_int("max_detections", max_detections, low=1)
        if score_threshold is not None:
            score_threshold = as_float("score_threshold", score_threshold, low=0.0, high=1.0)
        if num_threads is not None:
            num_threads = as_int("num_threads", num_threads, low=1)
        self.weights_path = Path(weights) if weights is not None else DEFAULT_WEIGHTS
        self.net, ckpt = load_net(self.weights_path)
        self.score_threshold = as_float(
            "score_threshold",
            ckpt.get("score_threshold", 0.5) if score_threshold is None else score_threshold,
            low=0.0,
            high=1.0,
        )
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        self.nms_iou = nms_iou
        self.vote_iou = vote_iou
        self.max_detections = max_detections
        self._anchors = torch.from_numpy(make_anchors(self.net.cfg))

    @classmethod
    def from_net(cls, net: SSDNet, score_threshold: float = 0.5) -> SSDDetector:
        """Wrap an in-memory network (e.g. during training) without reading a file."""
        self = cls.__new__(cls)
        self.weights_path = Path("<in-memory>")
        self.net = net
        self.score_threshold = as_float("score_threshold", score_threshold, low=0.0, high=1.0)
        self.nms_iou = 0.45
        self.vote_iou = 0.6
        self.max_detections = 100
        self._anchors = torch.from_numpy(make_anchors(net.cfg))
        return self

    def raw(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scores (A,) and boxes (A, 4) in input-image pixels before thresholding and NMS."""
        img = check_rgb(rgb)
        H, W = img.shape[:2]
        cfg = self.net.cfg
        interp = cv2.INTER_AREA if W > cfg.width else cv2.INTER_LINEAR
        small = cv2.resize(img, (cfg.width, cfg.height), interpolation=interp)
        x = torch.from_numpy(small).permute(2, 0, 1).unsqueeze(0).float().div_(255.0)
        was_training = self.net.training
        self.net.eval()
        with torch.inference_mode():
            logits, offsets = self.net(x)
            scores = torch.softmax(logits[0], -1)[:, 1]
            boxes = decode(offsets[0], self._anchors)
        if was_training:
            self.net.train()
        b = boxes.numpy().astype(np.float64)
        b[:, [0, 2]] *= W / cfg.width
        b[:, [1, 3]] *= H / cfg.height
        b[:, [0, 2]] = b[:, [0, 2]].clip(0, W)
        b[:, [1, 3]] = b[:, [1, 3]].clip(0, H)
        return scores.numpy().astype(np.float64), b

    def detect(self, rgb: np.ndarray) -> list[Detection]:
        """Detect fruit in an (H, W, 3) uint8 RGB image of any size; best score first."""
        scores, boxes = self.raw(rgb)
        keep = np.nonzero(scores >= self.score_threshold)[0]
        if keep.size == 0:
            return []
        # Every box above the threshold enters NMS: a capped candidate list fills up with the
        # many overlapping anchors of a few large, confident fruit and drops the other fruit.
        keep = keep[np.argsort(-scores[keep], kind="stable")]
        b = boxes[keep]
        wh = b[:, 2:] - b[:, :2]
        ok = np.all(wh >= 2.0, axis=1)
        keep, b, wh = keep[ok], b[ok], wh[ok]
        if keep.size == 0:
            return []
        rects = [
            (float(x), float(y), float(w), float(h))
            for (x, y), (w, h) in zip(b[:, :2], wh, strict=True)
        ]
        nms = cv2.dnn.NMSBoxes(
            rects,
            scores[keep].tolist(),
            self.score_threshold,
            self.nms_iou,
        )
        # (NMSBoxes' own top_k caps its *input* boxes, so the cap is applied to its output.)
        idx = np.asarray(nms, dtype=np.int64).reshape(-1)[: self.max_detections]
        out = b[idx].copy()
        if self.vote_iou is not None and idx.size:
            w = (iou_matrix(out, b) >= self.vote_iou) * scores[keep][None, :]
            out = (w @ b) / w.sum(1, keepdims=True)
        return [
            Detection(
                box_xyxy=(float(o[0]), float(o[1]), float(o[2]), float(o[3])),
                score=float(scores[keep[i]]),
            )
            for o, i in zip(out, idx, strict=True)
        ]
