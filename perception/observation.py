"""The localised fruit record passed from perception to the planner (paper Eq. 7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class FruitObservation:
    """One fruit localised by one camera: σ = [X_arm Y_arm Z_arm R s] of the paper.

    Attributes:
        centre_m: (3,) sphere centre in the arm frame, m (read-only array).
        radius_m: Sphere radius, m.
        score: Centre score (Eq. 5), 1/px²: larger when the fruit is nearer the image centre.
        camera: Name of the camera that measured it.
        box_xyxy: Detection box in that camera's image, px.
        circle_px: Hough circle ``(u, v, r)`` in that image, px.
        detection_score: Detector confidence in [0, 1].
        n_points: Depth points used by the sphere fit.
    """

    centre_m: np.ndarray
    radius_m: float
    score: float
    camera: str = "camera"
    box_xyxy: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    circle_px: tuple[float, float, float] = (0.0, 0.0, 0.0)
    detection_score: float = 1.0
    n_points: int = 0

    def __post_init__(self) -> None:
        c = np.array(self.centre_m, dtype=np.float64).reshape(3)
        c.setflags(write=False)
        object.__setattr__(self, "centre_m", c)
