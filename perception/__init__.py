"""Fruit perception for the harvest robot: detection, 3-D localisation, multi-camera merge.

Independent of :mod:`harvest_plan` (plain numpy geometry in, frozen dataclasses out). Chain:
``SSDDetector`` (or ``ColorDetector``) → :func:`localise` (Hough circle, depth sphere fit,
arm frame, centre score) → :func:`merge_observations` (paper Algorithm 1) →
:func:`order_for_harvest`. :mod:`perception.synthetic` renders labelled RGB-D frames.
"""

from perception.camera import Camera, CameraIntrinsics, look_at
from perception.color_detector import ColorDetector, ColorThresholds
from perception.detection import Detection, Detector
from perception.errors import (
    NoValidDepthError,
    PerceptionError,
    PerceptionInputError,
    WeightsNotFoundError,
)
from perception.io import (
    load_camera,
    load_depth,
    load_extrinsics,
    load_intrinsics_json,
    load_rgb,
    save_depth_png,
)
from perception.localise import LocaliserConfig, centre_score, localise
from perception.merge import SAME_FRUIT_DISTANCE_M, merge_observations, order_for_harvest
from perception.observation import FruitObservation
from perception.pipeline import observe, perceive
from perception.sphere_fit import SphereFit, fit_sphere_lsq, fit_sphere_ransac
from perception.ssd_detector import DEFAULT_WEIGHTS, SSDDetector

__version__ = "0.1.0"

__all__ = [
    "Camera",
    "CameraIntrinsics",
    "ColorDetector",
    "ColorThresholds",
    "DEFAULT_WEIGHTS",
    "Detection",
    "Detector",
    "FruitObservation",
    "LocaliserConfig",
    "NoValidDepthError",
    "PerceptionError",
    "PerceptionInputError",
    "SAME_FRUIT_DISTANCE_M",
    "SSDDetector",
    "SphereFit",
    "WeightsNotFoundError",
    "__version__",
    "centre_score",
    "fit_sphere_lsq",
    "fit_sphere_ransac",
    "load_camera",
    "load_depth",
    "load_extrinsics",
    "load_intrinsics_json",
    "load_rgb",
    "localise",
    "look_at",
    "merge_observations",
    "observe",
    "order_for_harvest",
    "perceive",
    "save_depth_png",
]
