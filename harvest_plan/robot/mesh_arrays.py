"""A Coal mesh's vertices and triangles as numpy arrays."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["bvh_arrays"]


def bvh_arrays(g: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (n, 3) float64 in the mesh frame, m; triangles (t, 3) int64)`` of a Coal BVH."""
    V = np.asarray(g.vertices(), dtype=np.float64).reshape(-1, 3)
    F = np.array(
        [[t[0], t[1], t[2]] for t in map(g.tri_indices, range(g.num_tris))], dtype=np.int64
    ).reshape(-1, 3)
    return V, F
