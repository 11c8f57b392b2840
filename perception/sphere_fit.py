"""Sphere fitting to 3-D points: linear least squares inside RANSAC, then geometric refinement."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from perception._validation import as_float, as_int, short
from perception.errors import PerceptionInputError

#: Most RANSAC hypotheses one :func:`fit_sphere_ransac` call accepts.
MAX_RANSAC_ITERATIONS = 500_000

#: Hypothesis × point distances evaluated at once while counting inliers (bounds memory).
_DIST_BLOCK = 1 << 20


@dataclass(frozen=True, eq=False)
class SphereFit:
    """A fitted sphere.

    Attributes:
        centre: (3,) centre, m (frame of the input points).
        radius_m: Radius, m.
        inliers: (n,) bool mask of the points within tolerance of the surface.
        rms_m: RMS distance of the inliers to the surface, m.
    """

    centre: np.ndarray
    radius_m: float
    inliers: np.ndarray
    rms_m: float


def check_points(points: object, name: str = "points") -> np.ndarray:
    """``points`` as an (n, 3) float64 array of finite numbers with n ≥ 4.

    Raises:
        PerceptionInputError: not numeric, not (n, 3), fewer than 4 points or NaN/inf.
    """
    if isinstance(points, str | bytes) or points is None:
        raise PerceptionInputError(f"{name} must be an (n, 3) array, got {short(points)}")
    try:
        a = np.asarray(points)
    except (TypeError, ValueError):  # ragged nested lists
        raise PerceptionInputError(
            f"{name} must be an (n, 3) array of numbers, got {short(points)}"
        ) from None
    if a.dtype.kind not in "iuf":  # bool, complex, strings, objects, ragged lists
        raise PerceptionInputError(
            f"{name} must be an (n, 3) array of real numbers, got dtype {a.dtype}"
        )
    if a.ndim != 2 or a.shape[1] != 3:
        raise PerceptionInputError(f"{name} must have shape (n, 3), got {a.shape}")
    if a.shape[0] < 4:
        raise PerceptionInputError(f"a sphere fit needs at least 4 points, got {a.shape[0]}")
    p = a.astype(np.float64)
    if not np.all(np.isfinite(p)):
        raise PerceptionInputError(f"{name} must be finite (no NaN/inf), m")
    return p


def fit_sphere_lsq(points: npt.ArrayLike) -> tuple[np.ndarray, float]:
    """Algebraic least-squares sphere through ≥ 4 points (m).

    Solves ``|p|² = 2 c·p + (r² − |c|²)`` linearly (``numpy.linalg.lstsq``).

    Returns:
        (centre (3,), radius), m; centre and radius NaN if the system is degenerate
        (identical, collinear or coplanar points: no unique sphere).

    Raises:
        PerceptionInputError: ``points`` not (n, 3) finite numbers with n ≥ 4.
    """
    p = check_points(points)
    return _lsq(p)


def _lsq(p: np.ndarray) -> tuple[np.ndarray, float]:
    with np.errstate(all="ignore"):  # overflow of huge coordinates gives NaN below
        mu = p.mean(0)
        q = p - mu  # centring improves conditioning
        A = np.column_stack([2.0 * q, np.ones(q.shape[0])])
        b = (q * q).sum(1)
        if not np.all(np.isfinite(b)):
            return np.full(3, np.nan), float("nan")
        sol, _, rank, _ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    if rank < 4 or not np.all(np.isfinite(sol)) or not r2 > 0:
        return np.full(3, np.nan), float("nan")
    return c + mu, float(np.sqrt(r2))


def _refine(p: np.ndarray, c: np.ndarray, r: float, iters: int = 4) -> tuple[np.ndarray, float]:
    """Gauss-Newton on the geometric distances ``|p − c| − r`` (normal equations, 4×4)."""
    x = np.append(c, r)
    for _ in range(iters):
        d = p - x[:3]
        n = np.maximum(np.sqrt((d * d).sum(1)), 1e-12)
        res = n - x[3]
        J = np.empty((p.shape[0], 4))
        J[:, :3] = -d / n[:, None]
        J[:, 3] = -1.0
        try:
            step = np.linalg.solve(J.T @ J, -(J.T @ res))
        except np.linalg.LinAlgError:
            break
        x = x + step
        if np.abs(step).max() < 1e-7:
            break
    return x[:3], float(x[3])


def fit_sphere_ransac(
    points: npt.ArrayLike,
    *,
    tolerance_m: float = 0.004,
    radius_limits_m: tuple[float, float] = (0.02, 0.08),
    iterations: int = 60,
    rng: np.random.Generator | None = None,
) -> SphereFit | None:
    """Robust sphere fit: RANSAC over 4-point linear fits, then LSQ + geometric refinement.

    Args:
        points: (n, 3) finite surface points, n ≥ 4, m.
        tolerance_m: Inlier distance to the sphere surface, m (finite, > 0).
        radius_limits_m: Hypotheses with a radius outside (min, max) are rejected, m
            (0 < min ≤ max, finite).
        iterations: RANSAC hypotheses, an integer in [1, :data:`MAX_RANSAC_ITERATIONS`].
        rng: A ``numpy.random.Generator`` (default: seeded with 0, so results are
            repeatable).

    Returns:
        The fit, or None when no hypothesis within the radius limits has ≥ 4 inliers or the
        refined radius leaves the limits (degenerate input: identical, collinear or coplanar
        points, gives None).

    Raises:
        PerceptionInputError: bad ``points`` (see :func:`fit_sphere_lsq`) or arguments.
    """
    p = check_points(points)
    n = p.shape[0]
    tolerance_m = as_float("tolerance_m", tolerance_m, low=0.0, low_open=True)
    lo, hi = check_radius_limits(radius_limits_m)
    iterations = as_int("iterations", iterations, low=1, high=MAX_RANSAC_ITERATIONS)
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        raise PerceptionInputError(
            f"rng must be a numpy.random.Generator (np.random.default_rng(seed)) or None, got "
            f"{type(rng).__name__}"
        )
    samples = rng.integers(0, n, size=(iterations, 4))
    q = p[samples]  # (k, 4, 3)
    mu = q.mean(1, keepdims=True)
    qc = q - mu
    A = np.concatenate([2.0 * qc, np.ones((iterations, 4, 1))], axis=2)
    b = (qc * qc).sum(2)
    ok = np.abs(np.linalg.det(A)) > 1e-15
    if not ok.any():
        return None
    sol = np.linalg.solve(A[ok], b[ok][..., None])[..., 0]
    cs = sol[:, :3] + mu[ok, 0]
    r2 = sol[:, 3] + (sol[:, :3] ** 2).sum(1)
    rs = np.sqrt(np.maximum(r2, 0.0))
    valid = (r2 > 0) & (rs >= lo) & (rs <= hi)
    if not valid.any():
        return None
    cs, rs = cs[valid], rs[valid]
    counts = _inlier_counts(p, cs, rs, tolerance_m)
    j = int(counts.argmax())
    if counts[j] < 4:
        return None
    return _refine_sphere(p, cs[j], float(rs[j]), tolerance_m, (lo, hi))


def _inlier_counts(p: np.ndarray, cs: np.ndarray, rs: np.ndarray, tol: float) -> np.ndarray:
    """Points of ``p`` within ``tol`` of each sphere ``(cs[k], rs[k])``, in blocks of spheres."""
    step = max(1, _DIST_BLOCK // p.shape[0])
    out = []
    for k in range(0, cs.shape[0], step):
        dist = np.linalg.norm(p[None, :, :] - cs[k : k + step, None, :], axis=2)
        out.append((np.abs(dist - rs[k : k + step, None]) < tol).sum(1))
    return np.concatenate(out)


def check_radius_limits(limits: Any, name: str = "radius_limits_m") -> tuple[float, float]:
    """``limits`` as ``(lo, hi)`` floats with 0 < lo ≤ hi, finite, m.

    Raises:
        PerceptionInputError: not a pair of numbers in that order.
    """
    if isinstance(limits, str | bytes) or not hasattr(limits, "__len__") or len(limits) != 2:
        raise PerceptionInputError(f"{name} must be (min, max) in m, got {short(limits)}")
    lo = as_float(f"{name}[0]", limits[0], low=0.0, low_open=True)
    hi = as_float(f"{name}[1]", limits[1], low=lo)
    return lo, hi


def refine_sphere(
    points: npt.ArrayLike,
    centre: npt.ArrayLike,
    radius_m: float,
    tolerance_m: float,
    radius_limits_m: tuple[float, float] = (0.02, 0.08),
) -> SphereFit | None:
    """Least-squares sphere on the points within ``tolerance_m`` of a first guess, refined.

    Linear LSQ on the inliers of ``(centre, radius_m)``, then two rounds of geometric
    (Gauss-Newton) refinement with the inliers re-selected. All in metres, any frame.

    Returns:
        The fit, or None with fewer than 4 inliers, degenerate inliers or a radius outside
        the limits.

    Raises:
        PerceptionInputError: bad ``points`` (see :func:`fit_sphere_lsq`), centre, radius,
            tolerance or limits.
    """
    p = check_points(points)
    try:
        c = np.asarray(centre, dtype=np.float64)
    except (TypeError, ValueError):
        c = np.empty(0)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise PerceptionInputError(f"centre must be 3 finite numbers, m, got {short(centre)}")
    r = as_float("radius_m", radius_m)
    tol = as_float("tolerance_m", tolerance_m, low=0.0, low_open=True)
    return _refine_sphere(p, c, r, tol, check_radius_limits(radius_limits_m))


def _refine_sphere(
    p: np.ndarray, c: np.ndarray, r: float, tolerance_m: float, limits: tuple[float, float]
) -> SphereFit | None:
    lo, hi = limits
    inl = np.abs(np.linalg.norm(p - c, axis=1) - r) < tolerance_m
    if inl.sum() < 4:
        return None
    c, r = _lsq(p[inl])
    if not np.isfinite(r):
        return None
    for _ in range(2):
        c, r = _refine(p[inl], c, r)
        inl = np.abs(np.linalg.norm(p - c, axis=1) - r) < tolerance_m
        if inl.sum() < 4:
            return None
    if not (lo <= r <= hi) or not np.all(np.isfinite(c)):
        return None
    res = np.linalg.norm(p[inl] - c, axis=1) - r
    return SphereFit(c, float(r), inl, float(np.sqrt(np.mean(res * res))))


def ray_sphere_terms(
    rays: np.ndarray, centre: np.ndarray, radius_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the rays ``t·d`` from the optical centre meet a sphere.

    ``rays`` holds directions ``d = (x/z, y/z, 1)`` in its last axis. Returns ``(a, b, disc)``
    of ``a t² − 2 b t + (|c|² − r²) = 0``: a ray hits the sphere when ``disc > 0``, first at
    optical depth ``t = (b − √disc) / a``. Camera optical frame, m.
    """
    c = np.asarray(centre, dtype=np.float64)
    a = (rays * rays).sum(-1)
    b = rays @ c
    disc = b * b - a * (c @ c - radius_m * radius_m)
    return a, b, disc


def refine_sphere_along_rays(
    points_cam: npt.ArrayLike,
    centre_cam: npt.ArrayLike,
    radius_m: float,
    iterations: int = 10,
) -> tuple[np.ndarray, float, float] | None:
    """Sphere that best explains depth measured along each pixel's ray (Gauss-Newton).

    A depth camera's error lies along the viewing ray, not along the surface normal. Fitting
    orthogonal distances to a cap seen from afar then pulls the sphere towards the camera
    and shrinks it (with σ = 5 mm at 1.4 m, a 4 cm fruit's centre came 7 mm too close). This
    minimises ``Σ (t_i(c, r) − z_i)²``, where ``t_i`` is the optical z of ray i's first hit
    on the sphere, the maximum-likelihood fit under depth noise.

    Args:
        points_cam: (n, 3) back-projected surface points in the camera optical frame, m
            (z > 0); each defines its pixel's ray ``(x/z, y/z, 1)`` and measured depth z.
        centre_cam: (3,) starting centre (camera optical frame), m, e.g. a geometric fit.
        radius_m: Starting radius, m.
        iterations: Most Gauss-Newton steps.

    Returns:
        (centre (3,), radius, RMS depth residual) in m, or None when fewer than half of the
        rays hit the sphere, fewer than 4 do, or the solution is not finite.
    """
    p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] < 4 or not np.all(p[:, 2] > 0):
        return None
    d = p / p[:, 2:3]
    z = p[:, 2]
    x = np.append(np.asarray(centre_cam, dtype=np.float64), float(radius_m))
    rms = float("nan")
    for _ in range(iterations):
        c, r = x[:3], x[3]
        a, b, disc = ray_sphere_terms(d, c, r)
        hit = disc > 1e-12
        if hit.sum() < max(4, p.shape[0] // 2):
            return None
        sq = np.sqrt(disc[hit])
        ah, bh, dh = a[hit], b[hit], d[hit]
        res = (bh - sq) / ah - z[hit]
        rms = float(np.sqrt(np.mean(res * res)))
        J = np.empty((dh.shape[0], 4))
        J[:, :3] = (dh - (bh[:, None] * dh - ah[:, None] * c[None, :]) / sq[:, None]) / ah[:, None]
        J[:, 3] = -r / sq
        try:
            step = np.linalg.solve(J.T @ J, -(J.T @ res))
        except np.linalg.LinAlgError:
            return None
        x = x + step
        if not np.all(np.isfinite(x)):
            return None
        if np.abs(step).max() < 1e-7:
            break
    return x[:3], float(x[3]), rms
