"""The localised fruit record passed from perception to the planner (paper Eq. 7)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception._validation import as_float, short
from perception.errors import PerceptionInputError


@dataclass(frozen=True, eq=False)
class FruitObservation:
    """One fruit localised by one camera: σ = [X_arm Y_arm Z_arm R s] of the paper.

    Attributes:
        centre_m: (3,) sphere centre in the arm frame, m (read-only array).
        radius_m: Sphere radius, m.
        score: Centre score (Eq. 5 over the image's half-diagonal, dimensionless): larger
            when the fruit is nearer the image centre.
        camera: Name of the camera that measured it.
        box_xyxy: Detection box in that camera's image, px.
        circle_px: Hough circle ``(u, v, r)`` in that image, px.
        detection_score: Detector confidence in [0, 1].
        n_points: Depth points used by the sphere fit.

    Raises:
        PerceptionInputError: ``centre_m`` not 3 finite numbers, ``radius_m`` not finite
            and > 0, ``score`` not finite and >= 0, or ``camera`` not a str.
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
        try:
            c = np.array(self.centre_m, dtype=np.float64)
        except (TypeError, ValueError):
            c = np.empty(0)
        if c.shape != (3,) or not all(math.isfinite(x) for x in c):
            raise PerceptionInputError(
                f"centre_m must be 3 finite numbers (x, y, z), m, got {short(self.centre_m)}"
            )
        c.setflags(write=False)
        object.__setattr__(self, "centre_m", c)
        object.__setattr__(
            self, "radius_m", as_float("radius_m", self.radius_m, low=0.0, low_open=True)
        )
        object.__setattr__(self, "score", as_float("score", self.score, low=0.0))
        if not isinstance(self.camera, str):
            raise PerceptionInputError(f"camera must be a str name, got {short(self.camera)}")
