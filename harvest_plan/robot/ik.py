"""Closed-form inverse kinematics of the Universal Robots UR3 and UR5 (all 8 branches).

Frames: every pose here is the ``tool0`` flange pose in the arm's DH ``base`` frame (the
frame the UR controller calls "base"; in example-robot-data's URDF, ``base`` is
``base_link`` rotated by π about z, see :data:`T_BASELINK_BASE`). Units: metres, radians.

The solution follows the standard geometric decoupling of the UR wrist (Hawkins, *Analytic
inverse kinematics for the Universal Robots UR-5/UR-10 arms*, 2013), written for batches:

1. shoulder pan θ1 from the wrist-centre position ``p05 = p06 - d6 z6``; two branches;
2. wrist θ5 and θ6 from the axis z1 of joints 2-4 seen in the flange frame,
   ``R06ᵀ z1 = (s5 c6, -s5 s6, c5)``; two θ5 branches (±|s5|) per θ1;
3. θ2, θ3, θ4 from the planar 2R problem in the plane of joints 2-4; two elbow branches.

Branch ``b`` of the ``8`` solutions is ``4 * shoulder + 2 * wrist + elbow``.

Singularities:
    * **Shoulder**: the wrist centre lies within ``d4`` of the base z axis — no solution
      (reason ``"shoulder"``). On the boundary both θ1 branches coincide.
    * **Wrist** (``|sin θ5| < wrist_tol``, default 1e-9, at most :data:`MAX_WRIST_TOL`):
      joints 4 and 6 are aligned, θ6 is free. We set θ6 to ``q6_ref`` (default 0) and solve
      θ2-θ4 exactly for it; the other members of the 1-D family are omitted. Fixing θ6 moves
      the pose by about ``2 * wrist_tol`` (measured: 1.9e-9 at 1e-9, 1.8e-6 at 1e-6, 1.9e-3 at
      1e-3), so ``wrist_tol`` is bounded, and every such branch is checked by forward
      kinematics: one whose pose misses the target by more than :data:`FK_CHECK_TOL` is not
      returned (reason ``"wrist"`` when no branch is left).
    * **Stretched elbow** (θ3 = 0 exactly, on the reach boundary): rounding in the pose
      (1e-11 m) can put it out of reach by more than the boundary slack (1e-9 relative); the
      branch then reports no solution rather than a solution ~1e-7 m off. Worst with the wrist
      also near-aligned, where θ6 from the pose is noise. Measure-zero: none in 20,000 random
      samples of the benchmark.
    * **Elbow** (``cos θ3 = ±1``): both elbow branches coincide; beyond reach — no solution
      (reason ``"elbow"``).

Angles are returned wrapped to ``[-π, π]``. UR joints usually allow ±2π, so each angle has
a 2π-equivalent; :func:`nearest_equivalent` picks the one closest to a reference within
limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from harvest_plan._validation import as_array, as_float, short
from harvest_plan.exceptions import InvalidInputError, UnreachablePoseError

__all__ = [
    "FK_CHECK_TOL",
    "MAX_WRIST_TOL",
    "T_BASELINK_BASE",
    "UR_DH",
    "IKResult",
    "URParameters",
    "nearest_equivalent",
    "tool_pose_in_base",
    "ur_fk",
    "ur_ik",
    "ur_ik_single",
    "ur_ik_with_reasons",
]

URModel = Literal["ur3", "ur5"]


@dataclass(frozen=True)
class URParameters:
    """Standard DH parameters of a UR arm (metres).

    Attributes:
        d1: Base height (shoulder offset along z0).
        a2: Upper-arm length (negative by UR convention).
        a3: Forearm length (negative by UR convention).
        d4: Shoulder-to-wrist lateral offset.
        d5: Wrist 1 to wrist 2 offset.
        d6: Wrist 2 to flange offset.
    """

    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float

    @property
    def d(self) -> np.ndarray:
        """(6,) DH link offsets d_i, m."""
        return np.array([self.d1, 0.0, 0.0, self.d4, self.d5, self.d6])

    @property
    def a(self) -> np.ndarray:
        """(6,) DH link lengths a_i, m."""
        return np.array([0.0, self.a2, self.a3, 0.0, 0.0, 0.0])

    @property
    def alpha(self) -> np.ndarray:
        """(6,) DH link twists α_i, rad."""
        return np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0])


#: DH parameters of the arms (Universal Robots' published values; they match
#: example-robot-data's URDFs, which the tests check against Pinocchio).
UR_DH: dict[str, URParameters] = {
    "ur3": URParameters(d1=0.1519, a2=-0.24365, a3=-0.21325, d4=0.11235, d5=0.08535, d6=0.0819),
    "ur5": URParameters(d1=0.089159, a2=-0.425, a3=-0.39225, d4=0.10915, d5=0.09465, d6=0.0823),
}

#: Pose of the DH ``base`` frame in the URDF ``base_link`` frame: a rotation by π about z.
#: Hence ``T_baselink_tool0(q) = T_BASELINK_BASE @ ur_fk(model, q)``.
T_BASELINK_BASE = np.array(
    [[-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

#: Reasons a pose has no solution, per branch family.
REASONS = ("ok", "shoulder", "elbow", "wrist")

MAX_WRIST_TOL = 1e-6
"""Largest accepted ``wrist_tol`` (``|sin θ5|``): fixing θ6 there moves the pose ~2e-6."""

FK_CHECK_TOL = 1e-5
"""Largest entry of ``|FK(q) - T|`` (m for the translation, unitless for the rotation) of a
returned wrist-singular solution; a branch that misses by more is dropped."""

_ORTHO_TOL = 1e-6
#: Relative slack at the reach boundaries (stretched elbow, shoulder): a pose that misses a
#: boundary by less than this is solved on the boundary. It stays tight on purpose: next to
#: the stretched elbow θ3 ≈ sqrt(2 (1 - cos θ3)) amplifies rounding, and a slack of 1e-7
#: already returned solutions 1.8e-7 m off; see "Stretched elbow" in the module docstring.
_BOUNDARY_TOL = 1e-9
_TWO_PI = 2.0 * math.pi


def _params(model: str) -> URParameters:
    if not isinstance(model, str) or model not in UR_DH:
        raise InvalidInputError(f"unknown UR model {short(model)}; choose one of {sorted(UR_DH)}")
    return UR_DH[model]


def _check_wrist(wrist_tol: Any, q6_ref: Any) -> tuple[float, float]:
    """``wrist_tol`` in [0, :data:`MAX_WRIST_TOL`] and a finite ``q6_ref``, rad."""
    tol = as_float("wrist_tol", wrist_tol, low=0.0, high=MAX_WRIST_TOL)
    return tol, as_float("q6_ref", q6_ref)


def _fk_misses(model_params: URParameters, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(k,) bool: the FK pose of each (k, 6) solution misses its (k, 4, 4) target."""
    return np.abs(_fk(model_params, q) - T).max(axis=(1, 2)) > FK_CHECK_TOL


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to [-π, π] (the nearest 2π-equivalent of 0)."""
    return angle - _TWO_PI * np.round(angle * (1.0 / _TWO_PI))


def _check_poses(T: npt.ArrayLike) -> tuple[np.ndarray, bool]:
    """Validate a (4,4) or (N,4,4) homogeneous transform; return it as (N,4,4) float64."""
    arr = as_array("pose", T, finite=False)
    single = arr.ndim == 2
    if arr.shape[-2:] != (4, 4) or arr.ndim not in (2, 3):
        raise InvalidInputError(f"pose must have shape (4, 4) or (N, 4, 4), got {arr.shape}")
    arr = arr.reshape(-1, 4, 4)
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=(1, 2)))
        raise InvalidInputError(f"pose contains NaN or inf (pose indices {bad[:10].tolist()})")
    if not np.allclose(arr[:, 3, :], [0.0, 0.0, 0.0, 1.0], atol=1e-12):
        raise InvalidInputError("pose bottom row must be [0, 0, 0, 1]")
    R = arr[:, :3, :3]
    err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    bad = np.flatnonzero((err > _ORTHO_TOL) | (det < 0.0))
    if bad.size:
        raise InvalidInputError(
            f"pose rotation is not orthonormal with det +1 (pose indices {bad[:10].tolist()}, "
            f"max |RᵀR - I| = {err.max():.2e}); re-orthonormalise it (e.g. pin.SE3 / SVD)"
        )
    return arr, single


def _check_pose_one(T: npt.ArrayLike) -> np.ndarray | None:
    """Fast validation of a single pose; None when T is not a (4,4) array (use the batch path)."""
    try:
        arr = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        return None  # the batch path's as_array says what is wrong
    if arr.shape != (4, 4):
        return None
    rows = arr.tolist()
    if not all(math.isfinite(v) for row in rows for v in row):
        raise InvalidInputError("pose contains NaN or inf")
    if rows[3] != [0.0, 0.0, 0.0, 1.0]:
        raise InvalidInputError("pose bottom row must be [0, 0, 0, 1]")
    (a, b, c, _), (d, e, f, _), (g, h, i, _) = rows[:3]
    cols = ((a, d, g), (b, e, h), (c, f, i))
    for j in range(3):
        for k in range(j, 3):
            dot = sum(x * y for x, y in zip(cols[j], cols[k], strict=True))
            if abs(dot - (1.0 if j == k else 0.0)) > _ORTHO_TOL:
                raise InvalidInputError(
                    "pose rotation is not orthonormal; re-orthonormalise it (e.g. pin.SE3 / SVD)"
                )
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if det < 0.0:
        raise InvalidInputError("pose rotation has det -1 (a reflection), not a rotation")
    return arr


@dataclass(frozen=True)
class IKResult:
    """All closed-form IK solutions of a batch of poses.

    Attributes:
        q: (N, 8, 6) joint solutions, rad, wrapped to [-π, π]; NaN rows where a branch has
            no solution.
        valid: (N, 8) bool, which branches hold a solution.
        reason: (N,) str, ``"ok"`` when at least one branch is valid, otherwise the first
            failing stage: ``"shoulder"`` (wrist centre within d4 of the base axis),
            ``"elbow"`` (beyond the 2R reach) or ``"wrist"`` (only wrist-singular branches,
            and their fixed θ6 misses the pose; cannot happen with ``wrist_tol`` ≤
            :data:`MAX_WRIST_TOL`, kept as a guard).
        wrist_singular: (N, 8) bool, branches where θ6 was fixed to ``q6_ref``.
    """

    q: np.ndarray
    valid: np.ndarray
    reason: np.ndarray
    wrist_singular: np.ndarray


def _solve(T: np.ndarray, p: URParameters, wrist_tol: float, q6_ref: float) -> IKResult:
    """Batched IK core on validated (N,4,4) poses.

    Axes after the batch axis: shoulder branch, wrist branch, elbow branch (2 each).
    """
    n = T.shape[0]
    d1, a2, a3, d4, d5, d6 = p.d1, p.a2, p.a3, p.d4, p.d5, p.d6
    # Rotation columns x6, y6, z6 and position p06, each component as (N,1,1,1).
    r = T[:, :3, :].reshape(n, 12)[:, :, None, None, None]
    r00, r01, r02, px6, r10, r11, r12, py6, r20, r21, r22, pz6 = (r[:, i] for i in range(12))
    # Wrist centre p05 = p06 - d6 z6.
    p5x, p5y, p5z = px6 - d6 * r02, py6 - d6 * r12, pz6 - d6 * r22

    # θ1: two shoulder branches on axis 1.
    rho = np.hypot(p5x, p5y)
    ok1 = rho >= d4 * (1.0 - _BOUNDARY_TOL)
    phi2 = np.arccos(np.clip(d4 / np.where(rho > 0.0, rho, 1.0), -1.0, 1.0))
    sign = np.array([1.0, -1.0]).reshape(1, 2, 1, 1)
    th1 = np.arctan2(p5y, p5x) + sign * phi2 + np.pi / 2  # (N,2,1,1)
    s1, c1 = np.sin(th1), np.cos(th1)

    # θ5, θ6 from the axis z1 = (s1, -c1, 0) of joints 2-4 seen in the flange frame:
    # R06ᵀ z1 = (s5 c6, -s5 s6, c5). Given θ1, c5 = z6·z1 = (p06·z1 - d4) / d6 always lies
    # in [-1, 1], so this stage cannot fail; |s5| from the first two components is far
    # better conditioned near the wrist singularity than sqrt(1 - c5²).
    x6z1 = r00 * s1 - r10 * c1
    y6z1 = r01 * s1 - r11 * c1
    c5b = r02 * s1 - r12 * c1  # (N,2,1,1)
    wsign = sign.reshape(1, 1, 2, 1)
    s5 = wsign * np.hypot(x6z1, y6z1)  # (N,2,2,1): wrist branches on axis 2
    th5 = np.arctan2(s5, c5b)
    singular = np.abs(s5) < wrist_tol
    inv_s5 = 1.0 / np.where(singular, 1.0, s5)
    th6 = np.where(singular, q6_ref, np.arctan2(-y6z1 * inv_s5, x6z1 * inv_s5))
    # Away from the singularity (c6, s6) is (x6z1, -y6z1) / s5, normalised.
    norm = np.hypot(x6z1, y6z1)
    inv_norm = 1.0 / np.where(singular, 1.0, norm)
    c6 = np.where(singular, math.cos(q6_ref), x6z1 * inv_norm * np.sign(s5))
    s6 = np.where(singular, math.sin(q6_ref), -y6z1 * inv_norm * np.sign(s5))

    x4x, x4y, x4z, p4x, p4y, p4z = _frame4(
        (r00, r01, r02, r10, r11, r12, r20, r21, r22), (p5x, p5y, p5z), c5b, s5, c6, s6, d5
    )
    # In frame 1 (x1 = (c1, s1, 0), y1 = z0): the planar 2R problem of joints 2-4.
    u = c1 * p4x + s1 * p4y
    v = p4z - d1
    c3 = (u * u + v * v - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)  # (N,2,2,1)
    ok3 = np.abs(c3) <= 1.0 + _BOUNDARY_TOL
    c3c = np.clip(c3, -1.0, 1.0)
    esign = sign.reshape(1, 1, 1, 2)
    th3 = esign * np.arccos(c3c)  # (N,2,2,2)
    s3 = esign * np.sqrt(1.0 - c3c * c3c)
    th2 = np.arctan2(v, u) - np.arctan2(a3 * s3, a2 + a3 * c3c)
    th4 = np.arctan2(x4z, c1 * x4x + s1 * x4y) - th2 - th3

    shape = (n, 2, 2, 2)
    q_branches = np.empty((*shape, 6))
    q_branches[..., 0] = _wrap(th1)
    q_branches[..., 1] = _wrap(th2)
    q_branches[..., 2] = th3
    q_branches[..., 3] = _wrap(th4)
    q_branches[..., 4] = th5
    q_branches[..., 5] = th6
    valid = np.broadcast_to(ok1 & ok3, shape).reshape(n, 8).copy()
    q = q_branches.reshape(n, 8, 6)
    q[~valid] = np.nan
    ok1n = ok1.reshape(n)
    reason = np.where(valid.any(axis=1), "ok", np.where(~ok1n, "shoulder", "elbow"))
    wrist_sing = np.broadcast_to(singular, shape).reshape(n, 8) & valid
    if wrist_sing.any():  # θ6 was fixed: keep only branches that still reach the pose
        ii, bb = np.nonzero(wrist_sing)
        miss = _fk_misses(p, q[ii, bb], T[ii])
        valid[ii[miss], bb[miss]] = False
        wrist_sing[ii[miss], bb[miss]] = False
        q[~valid] = np.nan
        reason = np.where(valid.any(axis=1) | (reason != "ok"), reason, "wrist")
    return IKResult(q=q, valid=valid, reason=reason, wrist_singular=wrist_sing)


def _frame4(
    rot: tuple[Any, ...], p5: tuple[Any, Any, Any], c5: Any, s5: Any, c6: Any, s6: Any, d5: float
) -> tuple[Any, Any, Any, Any, Any, Any]:
    """Frame-4 x axis and origin in the base frame, for floats or broadcastable arrays alike.

    ``x4 = R06 (c5 c6, -c5 s6, -s5)``, ``y4 = R06 (s5 c6, -s5 s6, c5)``, ``z4 = x4 × y4`` and
    the origin ``p04 = p05 - d5 z4``; ``rot`` is R06 row by row, ``p5`` the wrist-5 origin, m.
    Plain arithmetic, so the scalar and the batched solver share it.

    Returns:
        ``(x4x, x4y, x4z, p4x, p4y, p4z)``.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    u0, u1, u2 = c5 * c6, -c5 * s6, -s5
    v0, v1, v2 = s5 * c6, -s5 * s6, c5
    x4x = r00 * u0 + r01 * u1 + r02 * u2
    x4y = r10 * u0 + r11 * u1 + r12 * u2
    x4z = r20 * u0 + r21 * u1 + r22 * u2
    y4x = r00 * v0 + r01 * v1 + r02 * v2
    y4y = r10 * v0 + r11 * v1 + r12 * v2
    y4z = r20 * v0 + r21 * v1 + r22 * v2
    p4x = p5[0] - d5 * (x4y * y4z - x4z * y4y)
    p4y = p5[1] - d5 * (x4z * y4x - x4x * y4z)
    p4z = p5[2] - d5 * (x4x * y4y - x4y * y4x)
    return x4x, x4y, x4z, p4x, p4y, p4z


def _solve_one(T: np.ndarray, p: URParameters, wrist_tol: float, q6_ref: float) -> np.ndarray:
    """Scalar twin of :func:`_solve` for one validated (4,4) pose, with ``math`` (≈10× faster).

    Returns (8, 6) solutions with NaN rows, in the same branch order as :func:`_solve`.
    """
    (r00, r01, r02, px6), (r10, r11, r12, py6), (r20, r21, r22, pz6) = T[:3].tolist()
    d1, a2, a3, d4, d5, d6 = p.d1, p.a2, p.a3, p.d4, p.d5, p.d6
    p5x, p5y, p5z = px6 - d6 * r02, py6 - d6 * r12, pz6 - d6 * r22
    rot, p5 = (r00, r01, r02, r10, r11, r12, r20, r21, r22), (p5x, p5y, p5z)
    out = [[math.nan] * 6 for _ in range(8)]
    rho = math.hypot(p5x, p5y)
    if rho < d4 * (1.0 - _BOUNDARY_TOL):
        return np.array(out)
    phi1 = math.atan2(p5y, p5x)
    phi2 = math.acos(min(1.0, d4 / rho))
    two_pi, sin, cos, atan2, sqrt = _TWO_PI, math.sin, math.cos, math.atan2, math.sqrt
    singular: list[int] = []  # first branch index of each wrist-singular pair
    for i1, sg1 in enumerate((1.0, -1.0)):
        th1 = phi1 + sg1 * phi2 + math.pi / 2
        th1 -= two_pi * round(th1 / two_pi)
        s1, c1 = sin(th1), cos(th1)
        x6z1 = r00 * s1 - r10 * c1
        y6z1 = r01 * s1 - r11 * c1
        c5 = r02 * s1 - r12 * c1
        for i5, sg5 in enumerate((1.0, -1.0)):
            s5 = sg5 * math.hypot(x6z1, y6z1)
            th5 = atan2(s5, c5)
            if abs(s5) < wrist_tol:
                th6, c6, s6 = q6_ref, cos(q6_ref), sin(q6_ref)
                singular.append(4 * i1 + 2 * i5)
            else:
                th6 = atan2(-y6z1 / s5, x6z1 / s5)
                c6, s6 = cos(th6), sin(th6)
            x4x, x4y, x4z, p4x, p4y, p4z = _frame4(rot, p5, c5, s5, c6, s6, d5)
            u = c1 * p4x + s1 * p4y
            v = p4z - d1
            c3 = (u * u + v * v - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
            if abs(c3) > 1.0 + _BOUNDARY_TOL:
                continue
            c3 = max(-1.0, min(1.0, c3))
            th234 = atan2(x4z, c1 * x4x + s1 * x4y)
            base = atan2(v, u)
            for i3, sg3 in enumerate((1.0, -1.0)):
                th3 = sg3 * math.acos(c3)
                th2 = base - atan2(a3 * sg3 * sqrt(1.0 - c3 * c3), a2 + a3 * c3)
                th4 = th234 - th2 - th3
                th2 -= two_pi * round(th2 / two_pi)
                th4 -= two_pi * round(th4 / two_pi)
                out[4 * i1 + 2 * i5 + i3] = [th1, th2, th3, th4, th5, th6]
    q = np.array(out)
    if singular:  # θ6 was fixed: keep only branches that still reach the pose
        rows = [b + k for b in singular for k in (0, 1) if not math.isnan(out[b + k][0])]
        if rows:
            miss = _fk_misses(p, q[rows], np.broadcast_to(T, (len(rows), 4, 4)))
            q[np.asarray(rows)[miss]] = np.nan
    return q


def ur_ik_with_reasons(
    model: str, T: npt.ArrayLike, *, wrist_tol: float = 1e-9, q6_ref: float = 0.0
) -> IKResult:
    """Solve IK for a batch of tool0 poses and say why poses have no solution.

    Args:
        model: ``"ur3"`` or ``"ur5"``.
        T: (4, 4) or (N, 4, 4) tool0 pose(s) in the arm's DH ``base`` frame, m.
        wrist_tol: ``|sin θ5|`` below which the wrist counts as singular (θ6 := q6_ref), in
            [0, :data:`MAX_WRIST_TOL`].
        q6_ref: θ6 used at a wrist singularity, rad (finite).

    Returns:
        An :class:`IKResult` with a leading batch axis (N = 1 for a single pose).

    Raises:
        InvalidInputError: wrong shape, NaN/inf, non-orthonormal rotation, unknown model,
            ``wrist_tol`` outside [0, :data:`MAX_WRIST_TOL`] or ``q6_ref`` not finite.
    """
    params = _params(model)
    wrist_tol, q6_ref = _check_wrist(wrist_tol, q6_ref)
    arr, _ = _check_poses(T)
    return _solve(arr, params, wrist_tol, q6_ref)


def ur_ik(
    model: str, T: npt.ArrayLike, *, wrist_tol: float = 1e-9, q6_ref: float = 0.0
) -> np.ndarray:
    """All closed-form IK solutions of a UR arm.

    Args:
        model: ``"ur3"`` or ``"ur5"``.
        T: (4, 4) or (N, 4, 4) tool0 pose(s) in the arm's DH ``base`` frame, m.
        wrist_tol: ``|sin θ5|`` below which the wrist counts as singular, in
            [0, :data:`MAX_WRIST_TOL`].
        q6_ref: θ6 chosen at a wrist singularity, rad (finite).

    Returns:
        (8, 6) or (N, 8, 6) joint angles, rad, wrapped to [-π, π], NaN rows where a branch
        has no solution. Use :func:`ur_ik_with_reasons` to learn why.

    Raises:
        InvalidInputError: as :func:`ur_ik_with_reasons`.
    """
    params = _params(model)
    wrist_tol, q6_ref = _check_wrist(wrist_tol, q6_ref)
    one = _check_pose_one(T)
    if one is not None:
        return _solve_one(one, params, wrist_tol, q6_ref)
    arr, _ = _check_poses(T)
    return _solve(arr, params, wrist_tol, q6_ref).q


def ur_ik_single(model: str, T: npt.ArrayLike) -> np.ndarray:
    """IK of one pose that raises when there is no solution.

    Args:
        model: ``"ur3"`` or ``"ur5"``.
        T: (4, 4) tool0 pose in the arm's DH ``base`` frame, m.

    Returns:
        (k, 6) valid solutions (1 ≤ k ≤ 8), rad.

    Raises:
        UnreachablePoseError: no branch reaches the pose; ``reason`` says which stage failed.
    """
    res = ur_ik_with_reasons(model, np.asarray(T, dtype=np.float64).reshape(1, 4, 4))
    if not res.valid[0].any():
        reason = str(res.reason[0])
        raise UnreachablePoseError(
            f"{model} cannot reach the pose: {reason} "
            f"({'wrist centre too close to the base axis' if reason == 'shoulder' else ''}"
            f"{'beyond the arm reach' if reason == 'elbow' else ''})",
            reason=reason,
        )
    return res.q[0][res.valid[0]]


def ur_fk(model: str, q: npt.ArrayLike) -> np.ndarray:
    """Forward kinematics of a UR arm with its DH parameters.

    Args:
        model: ``"ur3"`` or ``"ur5"``.
        q: (6,) or (N, 6) joint angles, rad.

    Returns:
        (4, 4) or (N, 4, 4) tool0 pose(s) in the arm's DH ``base`` frame, m.
    """
    p = _params(model)
    arr = as_array("q", q, finite=False)
    single = arr.ndim == 1
    if arr.shape[-1] != 6 or arr.ndim not in (1, 2):
        raise InvalidInputError(f"q must have shape (6,) or (N, 6), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError("q contains NaN or inf")
    T = _fk(p, arr.reshape(-1, 6))
    return T[0] if single else T


def _fk(p: URParameters, arr: np.ndarray) -> np.ndarray:
    """(N, 4, 4) DH forward kinematics of validated (N, 6) joint angles."""
    n = arr.shape[0]
    ct, st = np.cos(arr), np.sin(arr)
    ca, sa = np.cos(p.alpha), np.sin(p.alpha)
    A = np.zeros((n, 6, 4, 4))
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = p.a * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = p.a * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = p.d
    A[..., 3, 3] = 1.0
    T = A[:, 0]
    for i in range(1, 6):
        T = T @ A[:, i]
    return T


def nearest_equivalent(
    q: npt.ArrayLike, q_ref: npt.ArrayLike, lower: npt.ArrayLike, upper: npt.ArrayLike
) -> np.ndarray:
    """Shift each angle by multiples of 2π to be closest to a reference within limits.

    Args:
        q: (..., 6) joint angles, rad (NaN allowed, kept NaN).
        q_ref: (6,) reference configuration, rad.
        lower: (6,) lower joint limits, rad.
        upper: (6,) upper joint limits, rad.

    Returns:
        (..., 6) angles; an entry with no 2π-equivalent inside the limits becomes NaN.
    """
    qa = np.asarray(q, dtype=np.float64)
    ref = np.asarray(q_ref, dtype=np.float64)
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    cand = ref + _wrap(qa - ref)
    # cand is the 2π-equivalent of qa nearest to ref; pull it inside the limits if possible.
    cand = np.where(cand > hi, cand - _TWO_PI, cand)
    cand = np.where(cand < lo, cand + _TWO_PI, cand)
    inside = (cand >= lo - 1e-12) & (cand <= hi + 1e-12)
    return np.where(inside, cand, np.nan)


def tool_pose_in_base(
    robot: Any,
    T_world_tool: npt.ArrayLike,
    base_frame: str = "base",
    q: npt.ArrayLike | None = None,
) -> np.ndarray:
    """``T_base_tool``, the pose :func:`ur_ik` expects, from a tool pose in the robot's ``world``.

    :func:`ur_ik` works in the arm's DH ``base`` frame; a pose from
    ``Robot.frame_pose("tool0", q)`` is in the URDF root frame (``world``), and passing it
    directly gives wrong joints whenever the two differ (example-robot-data's ``base_link`` is
    turned by π about z from ``base``). This helper names the frame instead::

        T = robot.frame_pose("tool0", q)
        q_all = ur_ik("ur5", tool_pose_in_base(robot, T))   # one row equals q (mod 2π)

    Args:
        robot: A :class:`harvest_plan.robot.robot.Robot` (anything with ``frame_pose``,
            ``model`` and ``neutral``).
        T_world_tool: (4, 4) ``tool0`` pose in the URDF root frame, m.
        base_frame: The arm's DH base frame in the URDF (``"base"`` in example-robot-data;
            ``"upper_base"``/``"lower_base"`` on the dual-arm robot).
        q: (nq,) configuration giving the base frame's pose, rad; needed only when the base
            hangs from moving joints (default: neutral).

    Raises:
        InvalidInputError: ``T_world_tool`` is not a rigid transform.
        RobotModelError: no frame ``base_frame``.
    """
    from harvest_plan._validation import as_rigid_transform

    T = as_rigid_transform("T_world_tool", T_world_tool)
    q_arr = robot.neutral() if q is None else np.asarray(q, dtype=np.float64)
    T_world_base = np.asarray(robot.frame_pose(base_frame, q_arr), dtype=np.float64)
    return np.asarray(np.linalg.inv(T_world_base) @ T, dtype=np.float64)
