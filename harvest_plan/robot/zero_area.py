"""Collision meshes without their zero-area triangles.

Coal 3.0.3's sphere–triangle test reports a collision with a triangle of exactly zero area
(collinear or repeated corners) however far the sphere is, so a mesh holding one collided with
spheres it does not touch in the exact model, while the sphere trees, which test the geometry,
called the pair free. Such a triangle has no surface of its own; dropping it leaves the mesh's
surface as it is and makes the two agree.
"""

from __future__ import annotations

import logging
from typing import Any

import coal
import numpy as np

from harvest_plan.exceptions import RobotModelError
from harvest_plan.robot.mesh_arrays import bvh_arrays

__all__ = ["drop_zero_area_triangles", "zero_area"]

log = logging.getLogger(__name__)


def zero_area(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(m,) True for each triangle (rows of vertex indices) whose area is exactly zero."""
    V = np.asarray(vertices, dtype=np.float64)
    e1 = V[triangles[:, 1]] - V[triangles[:, 0]]
    e2 = V[triangles[:, 2]] - V[triangles[:, 0]]
    return ~(np.linalg.norm(np.cross(e1, e2), axis=1) > 0.0)


def drop_zero_area_triangles(model: Any, collision_model: Any, where: str) -> None:
    """Rebuild every collision mesh of ``collision_model`` that has zero-area triangles.

    Args:
        model: The ``pinocchio.Model`` (names the links in messages).
        collision_model: Its ``pinocchio.GeometryModel``; meshes are replaced in place.
        where: How messages name the robot.

    Raises:
        RobotModelError: A mesh whose every triangle has zero area (it has no surface).
    """
    for go in collision_model.geometryObjects:
        g = go.geometry
        if not isinstance(g, coal.BVHModelBase) or g.num_tris == 0:
            continue
        V, F = bvh_arrays(g)
        zero = zero_area(V, F)
        if not zero.any():
            continue
        link = str(model.frames[go.parentFrame].name)
        if zero.all():
            raise RobotModelError(
                f"{where}: link {link!r}: every triangle of the mesh of collision object "
                f"{go.name!r} ({go.meshPath}) has zero area"
            )
        mesh = coal.BVHModelOBBRSS()
        mesh.beginModel(int((~zero).sum()), len(V))
        mesh.addVertices(V)
        mesh.addTriangles(F[~zero])
        mesh.endModel()
        go.geometry = mesh
        log.warning(
            "%s: link %r: dropped %d zero-area triangle(s) of %d from the mesh of collision "
            "object %r (Coal would call them colliding at any distance)",
            where,
            link,
            int(zero.sum()),
            len(F),
            go.name,
        )
