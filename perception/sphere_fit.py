"""Sphere fitting to 3-D points: linear least squares inside RANSAC, then geometric refinement."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from perception.errors import PerceptionInputError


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


def fit_sphere_lsq(points: npt.ArrayLike) -> tuple[np.ndarray, float]:
    """Algebraic least-squares sphere through ≥ 4 points.

    Solves ``|p|² = 2 c·p + (r² − |c|²)`` linearly (``numpy.linalg.lstsq``).

    Returns:
        (centre (3,), radius); radius NaN if the system is degenerate.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] < 4:
        raise PerceptionInputError(f"a sphere fit needs at least 4 points, got {p.shape[0]}")
    mu = p.mean(0)
    q = p - mu  # centring improves conditioning
    A = np.column_stack([2.0 * q, np.ones(q.shape[0])])
    b = (q * q).sum(1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    return c + mu, float(np.sqrt(r2)) if r2 > 0 else float("nan")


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
        points: (n, 3) surface points, m.
        tolerance_m: Inlier distance to the sphere surface, m.
        radius_limits_m: Hypotheses with a radius outside (min, max) are rejected, m.
        iterations: RANSAC hypotheses.
        rng: Random generator (default: seeded with 0, so results are repeatable).

    Returns:
        The fit, or None when no hypothesis within the radius limits has ≥ 4 inliers or the
        refined radius leaves the limits.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = p.shape[0]
    if n < 4:
        return None
    rng = rng if rng is not None else np.random.default_rng(0)
    lo, hi = radius_limits_m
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
    dist = np.linalg.norm(p[None, :, :] - cs[:, None, :], axis=2)
    counts = (np.abs(dist - rs[:, None]) < tolerance_m).sum(1)
    j = int(counts.argmax())
    if counts[j] < 4:
        return None
    best = (cs[j], float(rs[j]))
    c, r = best
    inl = np.abs(np.linalg.norm(p - c, axis=1) - r) < tolerance_m
    c, r = fit_sphere_lsq(p[inl])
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
