"""The full chain for one robot stop: detect, localise per camera, merge across cameras."""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from perception._validation import short
from perception.camera import Camera
from perception.detection import Detector
from perception.errors import NoValidDepthError, PerceptionInputError
from perception.localise import LocaliserConfig, localise
from perception.merge import SAME_FRUIT_DISTANCE_M, merge_observations
from perception.observation import FruitObservation

logger = logging.getLogger(__name__)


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

    Raises:
        PerceptionInputError: A detector without a ``detect`` method, or what
            :func:`perception.localise` refuses.
    """
    if not callable(getattr(detector, "detect", None)):
        raise PerceptionInputError(
            f"detector must have a detect(rgb) method (SSDDetector, ColorDetector), got "
            f"{type(detector).__name__}"
        )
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

    A frame whose depth has no valid pixel (a camera that sees only sky) adds nothing, with
    a warning; any other refused frame is an error naming ``frames[i]`` and its camera.

    Raises:
        PerceptionInputError: ``frames`` not a sequence of ``(rgb, depth, camera)`` triples,
            or what :func:`observe` refuses.
    """
    if isinstance(frames, str | bytes) or not isinstance(frames, Sequence):
        raise PerceptionInputError(
            f"frames must be a sequence of (rgb, depth, camera), got {type(frames).__name__}"
        )
    for i, frame in enumerate(frames):
        if not isinstance(frame, tuple | list) or len(frame) != 3:
            raise PerceptionInputError(
                f"frames[{i}] must be an (rgb, depth, camera) triple, got {short(frame)}"
            )
    per_camera = []
    for i, (rgb, depth, cam) in enumerate(frames):
        name = getattr(cam, "name", "?")
        try:
            per_camera.append(observe(rgb, depth, cam, detector, config))
        except NoValidDepthError:  # e.g. a camera that sees only sky: the others still count
            logger.warning("frames[%d] (camera %r): no valid depth pixel; frame skipped", i, name)
            per_camera.append([])
        except PerceptionInputError as e:
            raise PerceptionInputError(f"frames[{i}] (camera {name!r}): {e}") from e
    return merge_observations(per_camera, distance_m)
