"""3-D fruit localisation from a detection box, the RGB image and the aligned depth map.

Per detection (paper, "Fruit localization"): a Hough circle inside the box
(``cv2.HoughCircles``), the depth pixels inside that circle back-projected with Eq. 3, a
robust sphere fit (RANSAC over linear least-squares fits, geometric refinement) with radius
limits, the centre mapped to the arm frame with Eq. 4, and the centre score of Eq. 5,
``s = 1/((w/2 − c_x)² + (h/2 − c_y)²)``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from perception.camera import Camera
from perception.detection import Detection, check_rgb
from perception.errors import PerceptionInputError
from perception.observation import FruitObservation
from perception.sphere_fit import fit_sphere_ransac

logger = logging.getLogger(__name__)

#: Smallest squared pixel distance used in Eq. 5, px² (a fruit exactly at the image centre
#: gets the finite score 1/MIN_CENTRE_DIST2_PX2 instead of a division by zero).
MIN_CENTRE_DIST2_PX2 = 0.25


@dataclass(frozen=True)
class LocaliserConfig:
    """Parameters of :func:`localise`.

    Attributes:
        radius_limits_m: Plausible fruit radii (min, max), m; fits outside are rejected.
        inlier_tolerance_m: RANSAC inlier distance at 1 m depth, m (grows with z² like
            stereo depth noise, never below 2 mm).
        ransac_iterations: RANSAC hypotheses per fruit.
        circle_shrink: Fraction of the Hough radius whose disc supplies depth pixels.
        min_points: Fewest valid depth points for a fit.
        max_points: Depth points subsampled for the fit (speed).
    """

    radius_limits_m: tuple[float, float] = (0.025, 0.075)
    inlier_tolerance_m: float = 0.006
    ransac_iterations: int = 40
    circle_shrink: float = 0.85
    min_points: int = 20
    max_points: int = 300


def check_depth(depth: object, shape_hw: tuple[int, int] | None = None) -> np.ndarray:
    """Validate a depth map and return it as (H, W) float32 metres with 0 for no depth.

    Accepts float metres (NaN/inf/≤ 0 mean no depth) or uint16 millimetres.

    Raises:
        PerceptionInputError: Not 2-D, empty, unsupported dtype, size different from the RGB
            image, or no valid pixel at all (all zeros or NaN).
    """
    if not isinstance(depth, np.ndarray):
        raise PerceptionInputError(f"depth must be a numpy array, got {type(depth).__name__}")
    if depth.size == 0 or depth.ndim != 2:
        raise PerceptionInputError(f"depth must be a non-empty (H, W) array, got {depth.shape}")
    if depth.dtype == np.uint16:
        d = depth.astype(np.float32) * np.float32(0.001)
    elif np.issubdtype(depth.dtype, np.floating):
        d = depth.astype(np.float32)
    else:
        raise PerceptionInputError(
            f"depth must be float metres or uint16 millimetres, got {depth.dtype}"
        )
    if shape_hw is not None and d.shape != tuple(shape_hw):
        raise PerceptionInputError(
            f"depth size {d.shape} differs from the RGB size {tuple(shape_hw)}; align depth to "
            "colour (rs.align) before localising"
        )
    d = np.where(np.isfinite(d) & (d > 0), d, np.float32(0.0))
    if not np.any(d > 0):
        raise PerceptionInputError("depth has no valid pixel (all zeros or NaN)")
    return d


def centre_score(u: float, v: float, width: int, height: int) -> float:
    """Eq. 5: reciprocal squared pixel distance of ``(u, v)`` to the image centre, 1/px²."""
    d2 = (width / 2.0 - u) ** 2 + (height / 2.0 - v) ** 2
    return 1.0 / max(d2, MIN_CENTRE_DIST2_PX2)


def hough_circle(
    grey: np.ndarray, box: tuple[float, float, float, float]
) -> tuple[float, float, float] | None:
    """Best Hough circle ``(u, v, r)`` px of a fruit inside ``box`` of a greyscale image.

    Searches radii from 35% to 75% of the larger box side around the box and returns the
    circle with the most votes whose centre lies inside the box, or None.
    """
    H, W = grey.shape
    x0, y0, x1, y1 = box
    bw, bh = x1 - x0, y1 - y0
    side = max(bw, bh)
    m = 0.15 * side
    u0, v0 = int(max(0, np.floor(x0 - m))), int(max(0, np.floor(y0 - m)))
    u1, v1 = int(min(W, np.ceil(x1 + m))), int(min(H, np.ceil(y1 + m)))
    crop = grey[v0:v1, u0:u1]
    if crop.shape[0] < 8 or crop.shape[1] < 8:
        return None
    crop = cv2.GaussianBlur(crop, (0, 0), max(1.0, side / 40))
    rmin = max(3, int(0.35 * side))
    rmax = max(rmin + 2, int(0.75 * side))
    circles = cv2.HoughCircles(
        crop,
        cv2.HOUGH_GRADIENT,
        dp=1.0,
        minDist=max(4.0, side / 2),
        param1=60,
        param2=max(6.0, 0.25 * side),
        minRadius=rmin,
        maxRadius=rmax,
    )
    if circles is None:
        return None
    for cu, cv_, cr in circles.reshape(-1, 3):  # sorted by votes
        u, v = float(cu) + u0, float(cv_) + v0
        if x0 <= u <= x1 and y0 <= v <= y1:
            return u, v, float(cr)
    return None


def localise(
    rgb: np.ndarray,
    depth: np.ndarray,
    detections: Sequence[Detection],
    camera: Camera,
    config: LocaliserConfig | None = None,
) -> list[FruitObservation]:
    """Localise each detected fruit as a sphere in the arm frame.

    Args:
        rgb: (H, W, 3) uint8 RGB image.
        depth: (H, W) depth aligned to ``rgb``: float metres or uint16 millimetres (0 or NaN
            = no depth).
        detections: Boxes in ``rgb`` pixels.
        camera: The camera (intrinsics must match the image size; ``T_arm_cam`` maps its
            optical frame to the arm frame).
        config: Localisation parameters.

    Returns:
        One observation per detection that yields a valid sphere (detections without enough
        depth or without a plausible sphere are dropped and logged at debug level); never
        NaN.

    Raises:
        PerceptionInputError: Invalid image or depth, size mismatch with each other or with
            the camera intrinsics.
    """
    cfg = config or LocaliserConfig()
    img = check_rgb(rgb)
    H, W = img.shape[:2]
    d = check_depth(depth, (H, W))
    k = camera.intrinsics
    if (k.width, k.height) != (W, H):
        raise PerceptionInputError(
            f"camera intrinsics are {k.width}x{k.height} but the image is {W}x{H}; use "
            "CameraIntrinsics.scaled() or the stream's own intrinsics"
        )
    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    rng = np.random.default_rng(0)
    out: list[FruitObservation] = []
    for det in detections:
        obs = _localise_one(grey, d, det, camera, cfg, rng)
        if obs is not None:
            out.append(obs)
    return out


def _localise_one(
    grey: np.ndarray,
    depth: np.ndarray,
    det: Detection,
    camera: Camera,
    cfg: LocaliserConfig,
    rng: np.random.Generator,
) -> FruitObservation | None:
    H, W = grey.shape
    x0, y0, x1, y1 = (float(v) for v in det.box_xyxy)
    if not (np.isfinite([x0, y0, x1, y1]).all() and x1 > x0 + 1 and y1 > y0 + 1):
        logger.debug("skipping degenerate box %s", det.box_xyxy)
        return None
    circle = hough_circle(grey, (x0, y0, x1, y1))
    if circle is None:
        # Fallback: the circle inscribed in the box (partly hidden fruit give boxes smaller
        # than the fruit; the sphere fit below recovers the true radius from depth).
        circle = ((x0 + x1) / 2, (y0 + y1) / 2, min(x1 - x0, y1 - y0) / 2)
    u, v, r = circle
    rr = max(1.5, cfg.circle_shrink * r)
    ua0, va0 = int(max(0, np.floor(u - rr))), int(max(0, np.floor(v - rr)))
    ua1, va1 = int(min(W, np.ceil(u + rr) + 1)), int(min(H, np.ceil(v + rr) + 1))
    # Restrict to the detection box too: pixels outside it belong to something else.
    ua0, va0 = max(ua0, int(np.floor(x0))), max(va0, int(np.floor(y0)))
    ua1, va1 = min(ua1, int(np.ceil(x1))), min(va1, int(np.ceil(y1)))
    if ua1 <= ua0 or va1 <= va0:
        return None
    vv, uu = np.mgrid[va0:va1, ua0:ua1]
    zz = depth[va0:va1, ua0:ua1]
    m = ((uu - u) ** 2 + (vv - v) ** 2 <= rr * rr) & (zz > 0)
    if int(m.sum()) < cfg.min_points:
        logger.debug("box %s: only %d depth pixels", det.box_xyxy, int(m.sum()))
        return None
    us, vs, zs = uu[m].astype(np.float64), vv[m].astype(np.float64), zz[m].astype(np.float64)
    # Keep the depth layer of the fruit: drop leaves in front / background behind.
    k = camera.intrinsics
    z_med = float(np.median(zs))
    r_expect = r * z_med / k.fx
    band = max(1.5 * r_expect, 0.02)
    keep = np.abs(zs - z_med) < band
    us, vs, zs = us[keep], vs[keep], zs[keep]
    if us.size < cfg.min_points:
        return None
    if us.size > cfg.max_points:
        sel = rng.choice(us.size, cfg.max_points, replace=False)
        us, vs, zs = us[sel], vs[sel], zs[sel]
    pts = k.back_project(us, vs, zs)
    tol = max(0.002, cfg.inlier_tolerance_m * z_med * z_med)
    fit = fit_sphere_ransac(
        pts,
        tolerance_m=tol,
        radius_limits_m=cfg.radius_limits_m,
        iterations=cfg.ransac_iterations,
        rng=rng,
    )
    if fit is None:
        logger.debug("box %s: no sphere within radius limits", det.box_xyxy)
        return None
    if fit.centre[2] <= z_med - 0.5 * fit.radius_m:
        # The centre must lie behind the visible surface.
        return None
    centre_arm = camera.cam_to_arm(fit.centre)[0]
    return FruitObservation(
        centre_m=centre_arm,
        radius_m=fit.radius_m,
        score=centre_score(u, v, W, H),
        camera=camera.name,
        box_xyxy=(x0, y0, x1, y1),
        circle_px=(u, v, r),
        detection_score=float(det.score),
        n_points=int(fit.inliers.sum()),
    )
