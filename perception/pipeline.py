"""The full chain for one robot stop: detect, localise per camera, merge across cameras."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from perception.camera import Camera
from perception.detection import Detector
from perception.localise import LocaliserConfig, localise
from perception.merge import SAME_FRUIT_DISTANCE_M, merge_observations
from perception.observation import FruitObservation


def observe(
    rgb: np.ndarray,
    depth: np.ndarray,
    camera: Camera,
    detector: Detector,
    config: LocaliserConfig | None = None,
) -> list[FruitObservation]:
    """Detect fruit in one RGB-D frame and localise them in the arm frame.

    Args:
        rgb: (H, W, 3) uint8 RGB image.
        depth: (H, W) aligned depth, float metres or uint16 millimetres (0/NaN = none).
        camera: Camera model and ``T_arm_cam``.
        detector: Any :class:`perception.Detector` (e.g. ``SSDDetector()``).
        config: Localisation parameters.

    Returns:
        Observations of this camera (possibly empty).
    """
    return localise(rgb, depth, detector.detect(rgb), camera, config)


def perceive(
    frames: Sequence[tuple[np.ndarray, np.ndarray, Camera]],
    detector: Detector,
    *,
    distance_m: float = SAME_FRUIT_DISTANCE_M,
    config: LocaliserConfig | None = None,
) -> list[FruitObservation]:
    """Observe every ``(rgb, depth, camera)`` frame and merge them with Algorithm 1.

    Returns:
        The merged fruit list in the arm frame (order of first sighting; use
        :func:`perception.order_for_harvest` for the picking order).
    """
    per_camera = [observe(rgb, depth, cam, detector, config) for rgb, depth, cam in frames]
    return merge_observations(per_camera, distance_m)
