"""3-D fruit localisation from a detection box, the RGB image and the aligned depth map.

Per detection (paper, "Fruit localization"): a Hough circle inside the box
(``cv2.HoughCircles``), the depth pixels inside that circle back-projected with Eq. 3, a
robust sphere fit (RANSAC over linear least-squares fits, geometric refinement) with radius
limits, the centre mapped to the arm frame with Eq. 4, and the centre score of Eq. 5,
``s = 1/((w/2 − c_x)² + (h/2 − c_y)²)``. The last step refits the RANSAC inliers' depths
along their pixel rays (:func:`perception.sphere_fit.refine_sphere_along_rays`): stereo depth
noise lies along the rays, and orthogonal distances put far fruit too close to the camera
(on the robot's orchard views the centre error went from median 2.6 / p95 12.4 mm to
0.5 / 2.4 mm).

When a leaf or branch in front of the fruit fills that circle (its depth is then the median,
or it is the circle Hough found), the fit fails, lands outside the box or keeps under 60 % of
its points as inliers; for a confident detection the depth pixels of the whole box are then
split into depth layers and the best-supported sphere among them is kept. On the perception
benchmark's held-out stops this raised the 4-camera merge recall from 0.980 to 0.985
(front-lit) and 0.986 (back-lit); see ``perception/weights/README.md``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from perception._validation import as_float, as_int, short
from perception.camera import DEFAULT_DEPTH_SCALE_M, Camera
from perception.detection import Detection, check_rgb
from perception.errors import NoValidDepthError, PerceptionInputError
from perception.observation import FruitObservation
from perception.sphere_fit import (
    MAX_RANSAC_ITERATIONS,
    SphereFit,
    fit_sphere_ransac,
    ray_sphere_terms,
    refine_sphere_along_rays,
)

logger = logging.getLogger(__name__)

#: Largest plausible median depth of a depth map, m. Float depth must be metres: a float map
#: in millimetres (medians of hundreds to thousands) is refused rather than read as metres.
MAX_DEPTH_M = 20.0

#: Most RANSAC hypotheses per fruit in :class:`LocaliserConfig` (the depth-layer fallback
#: runs five times as many).
MAX_CONFIG_RANSAC_ITERATIONS = MAX_RANSAC_ITERATIONS // 5

#: Smallest squared pixel distance used in Eq. 5, px² (a fruit exactly at the image centre
#: gets the finite score half-diagonal² / MIN_CENTRE_DIST2_PX2 instead of a division by zero).
MIN_CENTRE_DIST2_PX2 = 0.25


@dataclass(frozen=True)
class LocaliserConfig:
    """Parameters of :func:`localise`.

    Attributes:
        radius_limits_m: Plausible fruit radii (min, max), m; fits outside are rejected.
        inlier_tolerance_m: RANSAC inlier distance at 1 m depth, m (grows with z² like
            stereo depth noise, never below 2 mm).
        ransac_iterations: RANSAC hypotheses per fruit, 1 to
            :data:`MAX_CONFIG_RANSAC_ITERATIONS`.
        circle_shrink: Fraction of the Hough radius whose disc supplies depth pixels.
        min_points: Fewest valid depth points for a fit.
        max_points: Depth points subsampled for RANSAC (speed).
        max_refine_points: Most inlier points of the final fit along the rays.
        layered_min_score: Lowest detection score for which a sphere found only by the
            depth-layer fallback (see the module docstring) is kept. A sphere fits the front
            strip of a branch as well as a fruit's crescent; on the robot's orchard views the
            detector's false boxes on branches that the fallback turned into fruit scored
            0.44–0.97 (median 0.72), most of the hidden-centre fruit it recovers on synthetic
            stops 0.95–1.0.
    """

    radius_limits_m: tuple[float, float] = (0.025, 0.075)
    inlier_tolerance_m: float = 0.006
    ransac_iterations: int = 40
    circle_shrink: float = 0.85
    min_points: int = 20
    max_points: int = 300
    max_refine_points: int = 1000
    layered_min_score: float = 0.9

    def __post_init__(self) -> None:
        lims = self.radius_limits_m
        if isinstance(lims, str) or not hasattr(lims, "__len__") or len(lims) != 2:
            raise PerceptionInputError(
                f"radius_limits_m must be (min, max) in m, got {short(self.radius_limits_m)}"
            )
        lo = as_float("radius_limits_m[0]", lims[0], low=0.0, low_open=True)
        hi = as_float("radius_limits_m[1]", lims[1], low=lo)
        object.__setattr__(self, "radius_limits_m", (lo, hi))
        as_float("inlier_tolerance_m", self.inlier_tolerance_m, low=0.0, low_open=True)
        as_int(
            "ransac_iterations",
            self.ransac_iterations,
            low=1,
            high=MAX_CONFIG_RANSAC_ITERATIONS,
        )
        as_float("circle_shrink", self.circle_shrink, low=0.0, low_open=True, high=1.0)
        as_int("min_points", self.min_points, low=4)  # a sphere needs 4 points
        as_int("max_points", self.max_points, low=self.min_points)
        as_int("max_refine_points", self.max_refine_points, low=4)
        as_float("layered_min_score", self.layered_min_score, low=0.0, high=1.0)


def check_depth(
    depth: object,
    shape_hw: tuple[int, int] | None = None,
    depth_scale_m: float = DEFAULT_DEPTH_SCALE_M,
) -> np.ndarray:
    """Validate a depth map and return it as (H, W) float32 metres with 0 for no depth.

    Accepts float metres (NaN/inf/≤ 0 mean no depth) or uint16 units of ``depth_scale_m``
    metres (the camera's :attr:`~perception.camera.CameraIntrinsics.depth_scale_m`; 1 mm by
    default).

    Raises:
        PerceptionInputError: Not 2-D, empty, unsupported dtype, size different from the RGB
            image, no valid pixel at all (all zeros or NaN), finite values beyond the float32
            range, or a median valid depth over :data:`MAX_DEPTH_M` (e.g. float millimetres).
    """
    if not isinstance(depth, np.ndarray):
        raise PerceptionInputError(f"depth must be a numpy array, got {type(depth).__name__}")
    if depth.size == 0 or depth.ndim != 2:
        raise PerceptionInputError(f"depth must be a non-empty (H, W) array, got {depth.shape}")
    if depth.dtype == np.uint16:
        d = depth.astype(np.float32) * np.float32(depth_scale_m)
        hint = (
            f"uint16 depth is read as units of {depth_scale_m:g} m; give the camera's own "
            "depth_scale_m"
        )
    elif np.issubdtype(depth.dtype, np.floating):
        d = float_depth_f32(depth)
        hint = FLOAT_DEPTH_HINT
    else:
        raise PerceptionInputError(
            f"depth must be float metres or uint16 millimetres, got {depth.dtype}"
        )
    if shape_hw is not None and d.shape != tuple(shape_hw):
        raise PerceptionInputError(
            f"depth size {d.shape} differs from the RGB size {tuple(shape_hw)}; align depth to "
            "colour (rs.align) before localising"
        )
    return valid_depth_m(d, hint)


#: Quoted when a float depth map's median exceeds :data:`MAX_DEPTH_M`.
FLOAT_DEPTH_HINT = (
    "it looks like millimetres: float depth must be metres (divide by 1000, or pass uint16 "
    "millimetres)"
)


def float_depth_f32(depth: np.ndarray) -> np.ndarray:
    """A float depth array (m) as float32; finite values beyond the float32 range are refused.

    Raises:
        PerceptionInputError: a finite value over float32's maximum (it would become inf,
            i.e. no depth).
    """
    if depth.dtype.itemsize > 4:
        big = np.isfinite(depth) & (np.abs(depth) > np.finfo(np.float32).max)
        if big.any():
            raise PerceptionInputError(
                f"depth holds {int(big.sum())} finite values beyond the float32 range (up to "
                f"{float(np.abs(depth[big]).max()):.3g}); float depth must be metres"
            )
    return depth.astype(np.float32)


def valid_depth_m(d: np.ndarray, hint: str) -> np.ndarray:
    """(H, W) float32 metres with 0 where ``d`` is NaN/inf/≤ 0, checked for plausible units.

    ``hint`` (how the input's units are read) is quoted when the median valid depth exceeds
    :data:`MAX_DEPTH_M`.

    Raises:
        PerceptionInputError: no valid pixel, or a median valid depth over MAX_DEPTH_M.
    """
    d = np.where(np.isfinite(d) & (d > 0), d, np.float32(0.0)).astype(np.float32)
    valid = d[d > 0]
    if valid.size == 0:
        raise NoValidDepthError("depth has no valid pixel (all zeros or NaN)")
    med = float(np.median(valid))
    if med > MAX_DEPTH_M:
        raise PerceptionInputError(
            f"depth median {med:.4g} m exceeds MAX_DEPTH_M = {MAX_DEPTH_M} m; {hint}"
        )
    return d


def centre_score(u: float, v: float, width: int, height: int) -> float:
    """Eq. 5, comparable across cameras: squared half-diagonal / squared distance to the centre.

    The distance is from ``(u, v)`` to the image centre ``(w/2, h/2)``, px; the score is
    dimensionless. Within one camera it orders detections as the paper's ``1 / ((w/2-u)² +
    (h/2-v)²)`` does (it is that, times the constant ``(w/2)² + (h/2)²``); dividing by the image
    size lets a merge compare a 160x120 camera with a 4K one by how far from the centre, as a
    fraction of the image, each saw the fruit. The centre is the image's, not the principal
    point.
    """
    d2 = (width / 2.0 - u) ** 2 + (height / 2.0 - v) ** 2
    half_diag2 = (width / 2.0) ** 2 + (height / 2.0) ** 2
    return half_diag2 / max(d2, MIN_CENTRE_DIST2_PX2)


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
        detections: Boxes in ``rgb`` pixels (a list or other iterable; each detection's
            result depends only on its own box).
        camera: The camera (intrinsics must match the image size; ``T_arm_cam`` maps its
            optical frame to the arm frame).
        config: Localisation parameters.

    Returns:
        One observation per detection that yields a valid sphere (detections without enough
        depth or without a plausible sphere are dropped and logged at debug level); never
        NaN.

    Raises:
        PerceptionInputError: Invalid image or depth (see :func:`check_depth`), size mismatch
            with each other or with the camera intrinsics, ``detections`` not a list of
            detections, ``camera`` not a :class:`Camera`, ``config`` not a LocaliserConfig.
    """
    cfg = _check_config(config)
    dets = _check_detections(detections)
    if not isinstance(camera, Camera):
        raise PerceptionInputError(
            f"camera must be a perception.Camera, got {type(camera).__name__}"
        )
    img = check_rgb(rgb)
    H, W = img.shape[:2]
    k = camera.intrinsics
    d = check_depth(depth, (H, W), k.depth_scale_m)
    if (k.width, k.height) != (W, H):
        raise PerceptionInputError(
            f"camera intrinsics are {k.width}x{k.height} but the image is {W}x{H}; use "
            "CameraIntrinsics.scaled() or the stream's own intrinsics"
        )
    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    out: list[FruitObservation] = []
    for det in dets:
        # A generator of its own per detection: a fruit's result depends only on its box,
        # not on the other detections or their order.
        obs = _localise_one(grey, d, det, camera, cfg, np.random.default_rng(_RNG_SEED))
        if obs is not None:
            out.append(obs)
    return out


#: Seed of each detection's random generator (RANSAC subsampling and hypotheses).
_RNG_SEED = 0


def _check_config(config: object) -> LocaliserConfig:
    """``config`` itself, or the default :class:`LocaliserConfig` for None."""
    if config is None:
        return LocaliserConfig()
    if not isinstance(config, LocaliserConfig):
        raise PerceptionInputError(
            f"config must be a LocaliserConfig or None, got {type(config).__name__} "
            f"{short(config)}; build one with LocaliserConfig(**fields)"
        )
    return config


def _check_detections(detections: object) -> list[Detection]:
    """``detections`` as a list, each with a valid box and score (see :func:`_check_detection`)."""
    if detections is None or isinstance(detections, Detection | str | bytes | dict):
        raise PerceptionInputError(
            f"detections must be a list of Detection, got {type(detections).__name__} "
            f"{short(detections)}; wrap a single detection in a list"
        )
    try:
        dets = list(detections)  # type: ignore[call-overload]
    except TypeError:
        raise PerceptionInputError(
            f"detections must be a list of Detection, got {type(detections).__name__}"
        ) from None
    for i, det in enumerate(dets):
        _check_detection(i, det)
    return dets


def _check_detection(i: int, det: object) -> None:
    """A detection has a box of 4 numbers (px; NaN boxes are skipped later) and a score."""
    box, score = getattr(det, "box_xyxy", None), getattr(det, "score", None)
    try:
        ok = box is not None and len(box) == 4 and all(isinstance(float(v), float) for v in box)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise PerceptionInputError(
            f"detections[{i}].box_xyxy must be 4 numbers (x_min, y_min, x_max, y_max) px, "
            f"got {short(box)}"
        )
    as_float(f"detections[{i}].score", score)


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
    if not np.isfinite([x0, y0, x1, y1]).all():
        logger.debug("skipping non-finite box %s", det.box_xyxy)
        return None
    # Clip to the image: a box far outside it (±2e5 px) made the Hough search run for minutes.
    x0, x1 = min(max(x0, 0.0), float(W)), min(max(x1, 0.0), float(W))
    y0, y1 = min(max(y0, 0.0), float(H)), min(max(y1, 0.0), float(H))
    if not (x1 > x0 + 1 and y1 > y0 + 1):
        logger.debug("skipping degenerate box %s", det.box_xyxy)
        return None
    box = (x0, y0, x1, y1)
    circle = hough_circle(grey, box)
    if circle is None:
        # Fallback: the circle inscribed in the box (partly hidden fruit give boxes smaller
        # than the fruit; the sphere fit below recovers the true radius from depth).
        circle = ((x0 + x1) / 2, (y0 + y1) / 2, min(x1 - x0, y1 - y0) / 2)
    u, v, r = circle
    rr = max(1.5, cfg.circle_shrink * r)
    # Pixels of the Hough disc, restricted to the detection box (outside it is something else).
    pix = _depth_pixels(depth, box, (u, v, rr, rr))
    fit = None
    if pix is not None and pix[2].size >= cfg.min_points:
        fit = _fit_layer(pix, float(np.median(pix[2])), r, camera, cfg, rng)
    if fit is not None and not _centre_in_box(fit.centre, camera, box):
        fit = None
    if det.score >= cfg.layered_min_score and (
        fit is None or fit.inliers.mean() < _MIN_INLIER_FRACTION
    ):
        # A leaf or branch in front of the fruit can fill the Hough disc (then its depth is
        # the median) or be the circle Hough found: try every depth layer of the box's
        # inscribed ellipse and keep the sphere with the most inliers. Its own generator,
        # so the draws of the Hough-disc fit above do not change it.
        layered = _fit_best_layer(depth, box, camera, cfg, np.random.default_rng(_RNG_SEED))
        if layered is not None and (fit is None or layered.inliers.sum() > fit.inliers.sum()):
            fit = layered
    if fit is None:
        logger.debug("box %s: no sphere within radius limits", det.box_xyxy)
        return None
    n_in = int(fit.inliers.sum())
    centre_arm = camera.cam_to_arm(fit.centre)[0]
    return FruitObservation(
        centre_m=centre_arm,
        radius_m=fit.radius_m,
        score=centre_score(u, v, W, H),
        camera=camera.name,
        box_xyxy=(x0, y0, x1, y1),
        circle_px=(u, v, r),
        detection_score=float(det.score),
        n_points=n_in,
    )


#: Below this inlier fraction a fit in the Hough disc is checked against the depth layers
#: of the whole box (on held-out synthetic frames, fits under 0.6 were off by > 20 mm in
#: half the cases, fits above it in 1 %).
_MIN_INLIER_FRACTION = 0.6

#: A depth-layer fit is dropped when more of its silhouette than this shows depth behind it
#: (see :func:`_seen_through_fraction`).
_MAX_SEEN_THROUGH = 0.15

#: Depth layers tried by the fallback fit: these quantiles of the box's depth values, so a
#: fruit covering a tenth of the box or more has a layer centred on it.
_LAYER_QUANTILES = (0.1, 0.3, 0.5, 0.7, 0.9)


def _depth_pixels(
    depth: np.ndarray,
    box: tuple[float, float, float, float],
    ellipse: tuple[float, float, float, float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Pixels ``(u, v, z)`` with depth inside ``ellipse`` (centre u, v; semi-axes, px) ∩ box."""
    H, W = depth.shape
    x0, y0, x1, y1 = box
    u, v, au, av = ellipse
    ua0, va0 = (
        int(max(0, np.floor(u - au), np.floor(x0))),
        int(max(0, np.floor(v - av), np.floor(y0))),
    )
    ua1 = int(min(W, np.ceil(u + au) + 1, np.ceil(x1)))
    va1 = int(min(H, np.ceil(v + av) + 1, np.ceil(y1)))
    if ua1 <= ua0 or va1 <= va0:
        return None
    vv, uu = np.mgrid[va0:va1, ua0:ua1]
    zz = depth[va0:va1, ua0:ua1]
    m = (((uu - u) / au) ** 2 + ((vv - v) / av) ** 2 <= 1.0) & (zz > 0)
    return uu[m].astype(np.float64), vv[m].astype(np.float64), zz[m].astype(np.float64)


def _fit_layer(
    pix: tuple[np.ndarray, np.ndarray, np.ndarray],
    z_layer: float,
    r_px: float,
    camera: Camera,
    cfg: LocaliserConfig,
    rng: np.random.Generator,
    front: bool = False,
) -> SphereFit | None:
    """Sphere fit to the pixels within a fruit's depth extent of ``z_layer`` (m).

    ``r_px`` is the fruit's expected image radius, px. The depth window is ±1.5 expected
    radii around ``z_layer``, or with ``front`` the extent of a fruit whose nearest point is
    at ``z_layer`` (a quarter radius before it to one and a quarter behind), fitted with
    five times the RANSAC hypotheses because a leaf may share the window. Returns None
    without enough points, a radius within the limits, or a centre behind the visible
    surface.
    """
    us, vs, zs = pix
    k = camera.intrinsics
    r_expect = r_px * z_layer / k.fx
    iterations = cfg.ransac_iterations
    if front:
        lo, hi = z_layer - max(0.25 * r_expect, 0.005), z_layer + 1.25 * r_expect
        iterations *= 5
    else:
        band = max(1.5 * r_expect, 0.02)
        lo, hi = z_layer - band, z_layer + band
    keep = (zs > lo) & (zs < hi)
    if int(keep.sum()) < cfg.min_points:
        return None
    pts = k.back_project(us[keep], vs[keep], zs[keep])
    if k.distorted:  # pixels beyond the lens model's valid range come back NaN
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < cfg.min_points:
            return None
    sample = pts
    if len(pts) > cfg.max_points:
        sample = pts[rng.choice(len(pts), cfg.max_points, replace=False)]
    tol = max(0.002, cfg.inlier_tolerance_m * z_layer * z_layer)
    fit = fit_sphere_ransac(
        sample,
        tolerance_m=tol,
        radius_limits_m=cfg.radius_limits_m,
        iterations=iterations,
        rng=rng,
    )
    if fit is not None:
        # RANSAC ran on a sample (speed). The final fit uses up to `max_refine_points` of the
        # pixels it explains, and fits their depths along the rays (the direction of depth
        # noise) rather than orthogonal distances, which bias far fruit towards the camera.
        inl = np.abs(np.linalg.norm(pts - fit.centre, axis=1) - fit.radius_m) < tol
        sub = np.flatnonzero(inl)
        if sub.size > cfg.max_refine_points:
            sub = sub[np.linspace(0, sub.size - 1, cfg.max_refine_points).astype(np.int64)]
        ray = refine_sphere_along_rays(pts[sub], fit.centre, fit.radius_m)
        lo, hi = cfg.radius_limits_m
        if (
            ray is not None
            and lo <= ray[1] <= hi
            and np.linalg.norm(ray[0] - fit.centre) < fit.radius_m
        ):
            c, r = ray[0], ray[1]
            inl = np.abs(np.linalg.norm(pts - c, axis=1) - r) < tol
            if inl.sum() >= 4:
                fit = SphereFit(c, r, inl, ray[2])
    if fit is None or fit.centre[2] <= z_layer - 0.5 * fit.radius_m:
        # No sphere, or its centre in front of the visible surface.
        return None
    return fit


def _centre_in_box(
    centre_cam: np.ndarray, camera: Camera, box: tuple[float, float, float, float]
) -> bool:
    """Whether a sphere centre (camera frame, m) projects into ``box`` grown by a quarter."""
    x0, y0, x1, y1 = box
    g = 0.25 * max(x1 - x0, y1 - y0)
    u, v = camera.intrinsics.project(centre_cam)[0]
    return bool(x0 - g <= u <= x1 + g and y0 - g <= v <= y1 + g)


def _seen_through_fraction(fit: SphereFit, depth: np.ndarray, camera: Camera) -> float:
    """Fraction of the sphere's silhouette pixels whose depth lies behind its front surface.

    A real fruit hides what is behind it, so its silhouette holds only its own surface and
    whatever is in front of it (leaves); a sphere fitted to a branch or to a few leaves has
    background visible through it. Pixels without depth are not counted; noise margin 1 cm.
    """
    k = camera.intrinsics
    c, r = np.asarray(fit.centre, dtype=np.float64), float(fit.radius_m)
    H, W = depth.shape
    u0, v0 = k.project(c)[0]
    rp = k.fx * r / max(float(c[2]), 1e-6)
    ua0, ua1 = int(max(0, np.floor(u0 - rp))), int(min(W, np.ceil(u0 + rp) + 1))
    va0, va1 = int(max(0, np.floor(v0 - rp))), int(min(H, np.ceil(v0 + rp) + 1))
    if k.distorted:  # a lens bends the silhouette: the window of its extreme points, grown
        uv = k.project(c + r * np.vstack([np.eye(3), -np.eye(3)]))
        uv = uv[np.isfinite(uv).all(axis=1)]
        if len(uv) == 0:
            return 0.0
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        grow = np.maximum(1.0, 0.25 * (hi - lo))
        ua0, va0 = (int(max(0, np.floor(x))) for x in lo - grow)
        ua1, va1 = (
            int(min(W, np.ceil(hi[0] + grow[0]) + 1)),
            int(min(H, np.ceil(hi[1] + grow[1]) + 1)),
        )
    if ua1 <= ua0 or va1 <= va0:
        return 0.0
    vv, uu = np.mgrid[va0:va1, ua0:ua1]
    rays = k.back_project(uu, vv, np.ones(uu.shape))  # (x, y, 1) per pixel, through the lens
    a, b, disc = ray_sphere_terms(rays, c, r)
    zz = depth[va0:va1, ua0:ua1]
    m = (disc > 0) & (zz > 0)
    if not m.any():
        return 0.0
    z_front = (b[m] - np.sqrt(disc[m])) / a[m]  # the optical z of the ray's first hit
    return float(np.mean(zz[m] > z_front + 0.01))


def _fit_best_layer(
    depth: np.ndarray,
    box: tuple[float, float, float, float],
    camera: Camera,
    cfg: LocaliserConfig,
    rng: np.random.Generator,
) -> SphereFit | None:
    """The most-supported sphere over the depth layers of the box's inscribed ellipse."""
    x0, y0, x1, y1 = box
    ellipse = ((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
    pix = _depth_pixels(depth, box, ellipse)
    if pix is None or pix[2].size < cfg.min_points:
        return None
    r_px = 0.5 * max(x1 - x0, y1 - y0)
    best: SphereFit | None = None
    for z_layer in np.unique(np.quantile(pix[2], _LAYER_QUANTILES)):
        fit = _fit_layer(pix, float(z_layer), r_px, camera, cfg, rng, front=True)
        if fit is None or not _centre_in_box(fit.centre, camera, box):
            continue
        if _seen_through_fraction(fit, depth, camera) > _MAX_SEEN_THROUGH:
            continue
        if best is None or int(fit.inliers.sum()) > int(best.inliers.sum()):
            best = fit
    return best
