"""An occupancy layer from the depth images: what the cameras see is in the way.

MoveIt keeps an octomap of the depth clouds so that whatever the cameras see and the world
model does not explain stays an obstacle. The installed Coal (3.0.3) has ``coal.OcTree``
(``coal.makeOctree(points, resolution)``), but this project's compiled planning core builds
its scene from primitives and triangle meshes (``src/cpp/world.cpp``), not octrees, so
the smallest honest equivalent is used: the cloud is binned into cubic voxels of
``voxel_m``, each voxel holding at least ``min_points`` points becomes one box obstacle (the
voxel itself, a conservative cover of its points); the core culls them per check by their
boxes (the fast model tests the boxes of leaves of 8 objects first), so a thousand voxels
cost a check little. Voxels that the world
model already explains are dropped: those within ``margin_m`` of a known fruit sphere (every
map fruit is an obstacle or a target already, and the target's free space must stay free)
or of a modelled trellis segment. What is left is what the map does not know: a fruit the
detector missed, a leaf, a branch not in the model. Frames: the robot's ``world`` at the stop.

The boxes cover only what the cameras see of an object, the side facing them: a fruit the
detector missed is a slab of voxels on its near side, and an arm passing behind it meets the
far half (a case is measured in ``docs/tuning.md``). So each connected group of unexplained
voxels (26-neighbours) with enough points is also given the least-squares sphere through its
points (:func:`blob_spheres`: ``numpy.linalg.lstsq`` on ``|p|² = 2c·p + r² − |c|²``), kept as
an obstacle where its radius is that of a fruit (``blob_radius_m``) and it fits well
(``blob_max_rms_m``); the boxes stay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from harvest_plan._validation import as_bool, as_choice, as_float, as_int
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.scene.scene import Box, Sphere

__all__ = [
    "OCCUPANCY_POINTS",
    "OccupancyParams",
    "blob_spheres",
    "occupancy_obstacles",
]

OCCUPANCY_POINTS = ("fruit-coloured", "all")


@dataclass(frozen=True)
class OccupancyParams:
    """Parameters of the occupancy layer (metres).

    Attributes:
        voxel_m: Voxel edge, m.
        min_points: Points a voxel needs to count as occupied (sensor noise is dropped).
        margin_m: Voxels whose centre is within (radius + this + half the voxel diagonal) of
            a known fruit, or (radius + this + half diagonal) of a modelled segment, are
            explained by the model and dropped, m.
        max_range_m: Points farther than this from the platform origin are ignored, m.
        z_min_m: Points below this height are ignored (the ground), m.
        points: Which depth pixels the perceiver passes on (:data:`OCCUPANCY_POINTS`):
            ``"fruit-coloured"`` (default) keeps the pixels the colour segmentation marks as
            fruit, so a fruit the detector missed is in the way while foliage, which the
            end-effector pushes aside as harvesters' do, is not; ``"all"`` keeps every pixel
            (leaves become obstacles too and block much of the canopy).
        blob_spheres: Also fit a sphere to each connected group of unexplained voxels
            (module docs).
        blob_min_points: Points a group needs for its sphere fit.
        blob_radius_m: ``(low, high)`` radii a fitted sphere must have to be kept, m; the
            kept sphere is grown by ``margin_m``.
        blob_max_rms_m: Largest RMS distance of a group's points to its fitted sphere, m:
            a group of two touching fruit, or of a fruit and a leaf, fits no sphere well
            (the RMS of single and merged groups is measured in ``docs/tuning.md``).
    """

    voxel_m: float = 0.03
    min_points: int = 4
    margin_m: float = 0.01
    max_range_m: float = 2.5
    z_min_m: float = 0.3
    points: str = "fruit-coloured"
    blob_spheres: bool = True
    blob_min_points: int = 20
    blob_radius_m: tuple[float, float] = (0.02, 0.08)
    blob_max_rms_m: float = 0.006

    def __post_init__(self) -> None:
        as_float("voxel_m", self.voxel_m, low=0.005, high=0.5)
        as_int("min_points", self.min_points, low=1)
        as_float("margin_m", self.margin_m, low=0.0)
        as_float("max_range_m", self.max_range_m, low=0.0, low_open=True)
        as_float("z_min_m", self.z_min_m)
        as_choice("points", self.points, OCCUPANCY_POINTS)
        as_bool("blob_spheres", self.blob_spheres)
        as_int("blob_min_points", self.blob_min_points, low=4)
        if not isinstance(self.blob_radius_m, tuple) or len(self.blob_radius_m) != 2:
            raise InvalidInputError(
                "blob_radius_m must be a (low, high) pair of radii in m, "
                f"got {self.blob_radius_m!r}"
            )
        as_float("blob_max_rms_m", self.blob_max_rms_m, low=0.0, low_open=True)
        lo = as_float("blob_radius_m[0]", self.blob_radius_m[0], low=0.0, low_open=True)
        as_float("blob_radius_m[1]", self.blob_radius_m[1], low=lo)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) distances from points ``p`` (n, 3) to segments ``a``–``b`` ((m, 3)), m."""
    d = b - a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
    t = np.clip(np.einsum("nij,ij->ni", p[:, None, :] - a[None], d) / dd, 0.0, 1.0)
    closest = a[None] + t[..., None] * d[None]
    return np.linalg.norm(closest - p[:, None, :], axis=2)


def _unexplained(
    points: np.ndarray,
    params: OccupancyParams,
    fruit_centres: np.ndarray,
    fruit_radii: np.ndarray,
    seg_p0: np.ndarray,
    seg_p1: np.ndarray,
    seg_radii: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filtered points (n, 3), their voxel keys (n, 3) and the kept voxels' keys (k, 3)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    p = p[(p[:, 2] >= params.z_min_m) & (np.linalg.norm(p, axis=1) <= params.max_range_m)]
    v = params.voxel_m
    point_keys = np.floor(p / v).astype(np.int64)
    if p.size == 0:
        return p, point_keys, np.zeros((0, 3), dtype=np.int64)
    keys, counts = np.unique(point_keys, axis=0, return_counts=True)
    keys = keys[counts >= params.min_points]
    centres = (keys + 0.5) * v
    half_diag = 0.5 * v * np.sqrt(3.0)
    keep = np.ones(len(centres), dtype=bool)
    fc = np.asarray(fruit_centres, dtype=float).reshape(-1, 3)
    if fc.size and centres.size:
        d = np.linalg.norm(centres[:, None, :] - fc[None], axis=2)
        keep &= ~np.any(d <= np.asarray(fruit_radii)[None] + params.margin_m + half_diag, axis=1)
    a = np.asarray(seg_p0, dtype=float).reshape(-1, 3)
    if a.size and centres.size:
        for lo in range(0, len(centres), 512):
            sl = slice(lo, lo + 512)
            d = _segment_distance(centres[sl], a, np.asarray(seg_p1, dtype=float).reshape(-1, 3))
            near = np.any(d <= np.asarray(seg_radii)[None] + params.margin_m + half_diag, axis=1)
            keep[sl] &= ~near
    return p, point_keys, keys[keep]


def _boxes(kept: np.ndarray, v: float, prefix: str) -> list[Box]:
    out = []
    for k, c in enumerate((kept + 0.5) * v):
        T = np.eye(4)
        T[:3, 3] = c
        out.append(Box(f"{prefix}_{k}", (v, v, v), T))
    return out


def blob_spheres(
    points: np.ndarray, point_keys: np.ndarray, kept: np.ndarray, params: OccupancyParams
) -> list[tuple[np.ndarray, float]]:
    """Fruit-sized spheres fitted to the connected groups of kept voxels (module docs).

    Args:
        points: (n, 3) filtered depth points, m.
        point_keys: (n, 3) their voxel keys.
        kept: (k, 3) keys of the unexplained voxels.
        params: ``blob_min_points``, ``blob_radius_m``, ``blob_max_rms_m``, ``margin_m``.

    Returns:
        ``(centre (3,), radius grown by margin_m)`` per kept fit, m.
    """
    if len(kept) == 0:
        return []
    lo = kept.min(axis=0)
    grid = np.zeros(tuple(kept.max(axis=0) - lo + 1), dtype=bool)
    grid[tuple((kept - lo).T)] = True
    labels, n = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    inside = np.all((point_keys >= lo) & (point_keys < lo + grid.shape), axis=1)
    label_of = np.zeros(len(points), dtype=np.int64)
    label_of[inside] = labels[tuple((point_keys[inside] - lo).T)]
    r_lo, r_hi = params.blob_radius_m
    out = []
    for g in range(1, n + 1):
        q = points[label_of == g]
        if len(q) < params.blob_min_points:
            continue
        mu = q.mean(axis=0)
        d = q - mu
        A = np.column_stack([2.0 * d, np.ones(len(d))])
        sol, *_ = np.linalg.lstsq(A, (d * d).sum(axis=1), rcond=None)
        r2 = sol[3] + sol[:3] @ sol[:3]
        if not r2 > 0:
            continue
        r = float(np.sqrt(r2))
        c = sol[:3] + mu
        rms = float(np.sqrt(np.mean((np.linalg.norm(q - c, axis=1) - r) ** 2)))
        if r_lo <= r <= r_hi and rms <= params.blob_max_rms_m:
            out.append((c, r + params.margin_m))
    return out


def occupancy_obstacles(
    points: np.ndarray,
    params: OccupancyParams,
    fruit_centres: np.ndarray,
    fruit_radii: np.ndarray,
    seg_p0: np.ndarray,
    seg_p1: np.ndarray,
    seg_radii: np.ndarray,
    prefix: str = "occupied",
) -> list[Box | Sphere]:
    """The occupancy layer's obstacles: a box per unexplained voxel, then the blob spheres.

    Args:
        points: (n, 3) depth points, robot ``world``, m.
        params: Voxel size and filters.
        fruit_centres: (f, 3) known fruit (targets and obstacles), m.
        fruit_radii: (f,) their radii, m.
        seg_p0: (s, 3) modelled segment starts (posts, wires, branches), m.
        seg_p1: (s, 3) their ends, m.
        seg_radii: (s,) their radii, m.
        prefix: Name prefix: boxes ``<prefix>_<k>``, spheres ``<prefix>_blob_<k>``.

    Returns:
        One axis-aligned box per kept voxel, then one sphere per kept blob fit.
    """
    p, keys, kept = _unexplained(
        points, params, fruit_centres, fruit_radii, seg_p0, seg_p1, seg_radii
    )
    out: list[Box | Sphere] = list(_boxes(kept, params.voxel_m, prefix))
    if params.blob_spheres:
        out += [
            Sphere.at(f"{prefix}_blob_{k}", c, r)
            for k, (c, r) in enumerate(blob_spheres(p, keys, kept, params))
        ]
    return out
