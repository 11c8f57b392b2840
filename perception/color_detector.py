"""Classical colour-segmentation fruit detector (no weights): HSV thresholds + contours.

Baseline and fallback for the SSD. A pixel is fruit-coloured when its hue lies in the red
(apple) or yellow-orange-brown (pear) ranges with enough saturation and brightness; the mask
is cleaned with morphology, touching fruit are split at distance-transform peaks, and each
connected component large enough becomes a box. Scores grow with the component's fill ratio
and saturation.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception._validation import as_int, short
from perception.detection import Detection, check_rgb
from perception.errors import PerceptionInputError

#: Largest hue of OpenCV's 8-bit HSV (degrees / 2).
MAX_HUE = 179

#: Largest saturation and value of 8-bit HSV.
MAX_SV = 255

#: Image area at which ``min_area_px`` applies, px² (640×480).
REFERENCE_AREA_PX = 640 * 480


@dataclass(frozen=True)
class ColorThresholds:
    """HSV ranges (OpenCV scale: H 0–179, S and V 0–255) of fruit pixels.

    Attributes:
        hue_ranges: Inclusive hue intervals ``(lo, hi)``, integers with 0 ≤ lo ≤ hi ≤ 179,
            counted as fruit; at least one (red wraps around 0/179: give two intervals).
        min_saturation: Minimum saturation, integer 0–255.
        min_value: Minimum brightness, integer 0–255.
        min_area_px: Smallest component area, px (at 640×480; scaled with image area),
            integer 0 to 640·480.

    Raises:
        PerceptionInputError: any field of the wrong type or out of range.
    """

    hue_ranges: tuple[tuple[int, int], ...] = ((0, 24), (165, 179))
    min_saturation: int = 70
    min_value: int = 35
    min_area_px: int = 120

    def __post_init__(self) -> None:
        object.__setattr__(self, "hue_ranges", _check_hue_ranges(self.hue_ranges))
        for name, high in (
            ("min_saturation", MAX_SV),
            ("min_value", MAX_SV),
            ("min_area_px", REFERENCE_AREA_PX),
        ):
            object.__setattr__(self, name, as_int(name, getattr(self, name), low=0, high=high))


def _check_hue_ranges(ranges: object) -> tuple[tuple[int, int], ...]:
    """``ranges`` as a non-empty tuple of ``(lo, hi)`` hue pairs, 0 ≤ lo ≤ hi ≤ 179."""
    if isinstance(ranges, str | bytes | dict) or not isinstance(ranges, list | tuple):
        raise PerceptionInputError(
            f"hue_ranges must be a tuple of (lo, hi) hue pairs, got {short(ranges)}"
        )
    if not ranges:
        raise PerceptionInputError("hue_ranges must hold at least one (lo, hi) pair")
    out = []
    for i, pair in enumerate(ranges):
        if not isinstance(pair, list | tuple) or len(pair) != 2:
            raise PerceptionInputError(
                f"hue_ranges[{i}] must be a (lo, hi) pair, got {short(pair)}"
            )
        lo = as_int(f"hue_ranges[{i}][0]", pair[0], low=0, high=MAX_HUE)
        hi = as_int(f"hue_ranges[{i}][1]", pair[1], low=lo, high=MAX_HUE)
        out.append((lo, hi))
    return tuple(out)


class ColorDetector:
    """HSV colour-segmentation fruit detector implementing :class:`perception.Detector`."""

    def __init__(self, thresholds: ColorThresholds | None = None) -> None:
        if thresholds is not None and not isinstance(thresholds, ColorThresholds):
            raise PerceptionInputError(
                f"thresholds must be a ColorThresholds or None, got {type(thresholds).__name__}"
                f" {short(thresholds)}; build one with ColorThresholds(**fields)"
            )
        self.thresholds = thresholds or ColorThresholds()

    def mask(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W) uint8 mask (255 = fruit-coloured) after morphological cleaning."""
        img = check_rgb(rgb)
        t = self.thresholds
        hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV)
        h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        hue_ok = np.zeros(h.shape, dtype=bool)
        for lo, hi in t.hue_ranges:
            hue_ok |= (h >= lo) & (h <= hi)
        raw = np.where(hue_ok & (s >= t.min_saturation) & (v >= t.min_value), 255, 0)
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
        m = cv2.morphologyEx(raw.astype(np.uint8), cv2.MORPH_OPEN, k)
        return cv2.morphologyEx(m, cv2.MORPH_CLOSE, k)

    def detect(self, rgb: np.ndarray) -> list[Detection]:
        """Detect fruit in an (H, W, 3) uint8 RGB image; best score first."""
        img = check_rgb(rgb)
        H, W = img.shape[:2]
        m = self.mask(img)
        min_area = self.thresholds.min_area_px * (H * W) / (640 * 480)
        dist = cv2.distanceTransform(m, cv2.DIST_L2, 5)
        # Split touching fruit: markers at strong distance-transform peaks.
        peaks = (dist >= 0.6 * cv2.dilate(dist, np.ones((3, 3), np.uint8), iterations=6)) & (
            dist > 4
        )
        n_mk, markers = cv2.connectedComponents(peaks.astype(np.uint8))
        if n_mk <= 1:
            n_lab, labels = cv2.connectedComponents(m)
        else:
            ws = markers.astype(np.int32) + 1
            ws[(m > 0) & (markers == 0)] = 0
            cv2.watershed(cv2.cvtColor(img, cv2.COLOR_RGB2BGR), ws)
            labels = np.where(ws > 1, ws - 1, 0).astype(np.int32)
            labels[m == 0] = 0
            n_lab = int(labels.max()) + 1
        sat = cv2.cvtColor(img, cv2.COLOR_RGB2HSV)[..., 1].astype(np.float64)
        out = []
        for lab in range(1, n_lab):
            ys, xs = np.nonzero(labels == lab)
            if xs.size < min_area:
                continue
            x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
            bw, bh = x1 - x0, y1 - y0
            fill = xs.size / float(bw * bh)
            aspect = min(bw, bh) / max(bw, bh)
            if fill < 0.35 or aspect < 0.3:
                continue
            score = float(np.clip(0.5 * fill + 0.3 * aspect + 0.2 * sat[ys, xs].mean() / 255, 0, 1))
            out.append(Detection((float(x0), float(y0), float(x1), float(y1)), score))
        out.sort(key=lambda d: -d.score)
        return out
