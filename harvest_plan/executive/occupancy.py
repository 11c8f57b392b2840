"""An occupancy layer from the depth images: what the cameras see is in the way.

MoveIt keeps an octomap of the depth clouds so that whatever the cameras see and the world
model does not explain stays an obstacle. The installed Coal (3.0.3) has ``coal.OcTree``
(``coal.makeOctree(points, resolution)``), but this project's compiled planning core builds
its scene from primitives only (sphere, box, cylinder, capsule: ``src/cpp/world.cpp``), so
the smallest honest equivalent is used: the cloud is binned into cubic voxels of
``voxel_m``, each voxel holding at least ``min_points`` points becomes one box obstacle (the
voxel itself, a conservative cover of its points), and the core's broad phase (a dynamic AABB
tree) keeps the cost per check logarithmic in the number of boxes. Voxels that the world
model already explains are dropped: those within ``margin_m`` of a known fruit sphere (every
map fruit is an obstacle or a target already, and the target's free space must stay free)
or of a modelled trellis segment. What is left is what the map does not know: a fruit the
detector missed, a leaf, a branch not in the model. Frames: the robot's ``world`` at the stop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harvest_plan._validation import as_choice, as_float, as_int
from harvest_plan.scene.scene import Box

__all__ = ["OCCUPANCY_POINTS", "OccupancyParams", "occupancy_boxes"]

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
    """

    voxel_m: float = 0.03
    min_points: int = 4
    margin_m: float = 0.01
    max_range_m: float = 2.5
    z_min_m: float = 0.3
    points: str = "fruit-coloured"

    def __post_init__(self) -> None:
        as_float("voxel_m", self.voxel_m, low=0.005, high=0.5)
        as_int("min_points", self.min_points, low=1)
        as_float("margin_m", self.margin_m, low=0.0)
        as_float("max_range_m", self.max_range_m, low=0.0, low_open=True)
        as_float("z_min_m", self.z_min_m)
        as_choice("points", self.points, OCCUPANCY_POINTS)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) distances from points ``p`` (n, 3) to segments ``a``–``b`` ((m, 3)), m."""
    d = b - a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
    t = np.clip(np.einsum("nij,ij->ni", p[:, None, :] - a[None], d) / dd, 0.0, 1.0)
    closest = a[None] + t[..., None] * d[None]
    return np.linalg.norm(closest - p[:, None, :], axis=2)


def occupancy_boxes(
    points: np.ndarray,
    params: OccupancyParams,
    fruit_centres: np.ndarray,
    fruit_radii: np.ndarray,
    seg_p0: np.ndarray,
    seg_p1: np.ndarray,
    seg_radii: np.ndarray,
    prefix: str = "occupied",
) -> list[Box]:
    """Box obstacles of the occupied voxels the model does not explain (module docs).

    Args:
        points: (n, 3) depth points, robot ``world``, m.
        params: Voxel size and filters.
        fruit_centres: (f, 3) known fruit (targets and obstacles), m.
        fruit_radii: (f,) their radii, m.
        seg_p0: (s, 3) modelled segment starts (posts, wires, branches), m.
        seg_p1: (s, 3) their ends, m.
        seg_radii: (s,) their radii, m.
        prefix: Box name prefix (``<prefix>_<k>``).

    Returns:
        One axis-aligned box per kept voxel.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    p = p[(p[:, 2] >= params.z_min_m) & (np.linalg.norm(p, axis=1) <= params.max_range_m)]
    if p.size == 0:
        return []
    v = params.voxel_m
    keys, counts = np.unique(np.floor(p / v).astype(np.int64), axis=0, return_counts=True)
    centres = (keys[counts >= params.min_points] + 0.5) * v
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
    T = np.eye(4)
    out = []
    for k, c in enumerate(centres[keep]):
        T = T.copy()
        T[:3, 3] = c
        out.append(Box(f"{prefix}_{k}", (v, v, v), T))
    return out
