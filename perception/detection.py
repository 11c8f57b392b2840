"""Detection result type, the detector interface and RGB input validation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from perception.errors import PerceptionInputError


@dataclass(frozen=True)
class Detection:
    """One detected fruit in an image.

    Attributes:
        box_xyxy: ``(x_min, y_min, x_max, y_max)`` in pixels of the input image
            (paper Eq. 2, reordered as corners).
        score: Detector confidence in [0, 1].
        label: Class name (``"fruit"``).
    """

    box_xyxy: tuple[float, float, float, float]
    score: float
    label: str = "fruit"

    @property
    def width_px(self) -> float:
        """Box width, px."""
        return self.box_xyxy[2] - self.box_xyxy[0]

    @property
    def height_px(self) -> float:
        """Box height, px."""
        return self.box_xyxy[3] - self.box_xyxy[1]


@runtime_checkable
class Detector(Protocol):
    """Anything that finds fruit boxes in an RGB image."""

    def detect(self, rgb: np.ndarray) -> list[Detection]:
        """Return the fruit detections of an (H, W, 3) uint8 RGB image, best first."""
        ...


def check_rgb(rgb: object) -> np.ndarray:
    """Validate an RGB image and return it as a C-contiguous (H, W, 3) uint8 array.

    Raises:
        PerceptionInputError: Not an array, empty, not (H, W, 3), or not uint8.
    """
    if not isinstance(rgb, np.ndarray):
        raise PerceptionInputError(f"rgb must be a numpy array, got {type(rgb).__name__}")
    if rgb.size == 0:
        raise PerceptionInputError(f"rgb image is empty (shape {rgb.shape})")
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise PerceptionInputError(
            f"rgb must have shape (H, W, 3) in RGB order, got {rgb.shape}; convert greyscale "
            "or RGBA images first"
        )
    if rgb.dtype != np.uint8:
        raise PerceptionInputError(
            f"rgb must be uint8 (0-255), got {rgb.dtype}; scale float images with "
            "(img * 255).round().astype(np.uint8)"
        )
    return np.ascontiguousarray(rgb)
