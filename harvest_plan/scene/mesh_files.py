"""Mesh files (STL, OBJ, PLY, OFF, glTF; DAE through pycollada) as scene :class:`Mesh` objects.

One reader, trimesh's (a yourdfpy dependency), serves :func:`load_mesh` and the MoveIt
``resource`` meshes of :mod:`harvest_plan.scene.moveit_mesh`. A file holding a whole scene
(several meshes) becomes one mesh in the file's frame. Vertices are read as the file gives
them (metres unless scaled) and nothing is merged or repaired.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import numpy.typing as npt

from harvest_plan._validation import as_array, short
from harvest_plan.exceptions import SceneError
from harvest_plan.scene.scene import Mesh

__all__ = ["load_mesh", "read_mesh_file"]


def read_mesh_file(path: str | Path, where: str = "mesh file") -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) float64 vertices (the file's units and frame) and (t, 3) triangles of a file.

    Raises:
        SceneError: Not a path, a missing file or a folder, an unreadable file or one without
            triangles; the message starts with ``where``.
    """
    if not isinstance(path, str | os.PathLike):
        raise SceneError(f"{where}: a path must be a str or pathlib.Path, got {short(path)}")
    p = Path(path)
    if not p.is_file():
        raise SceneError(f"{where}: {p} is {'a folder' if p.is_dir() else 'not a file'}")
    import trimesh  # a yourdfpy dependency

    try:
        tm = trimesh.load(str(p), force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds for unreadable or unsupported files
        raise SceneError(f"{where}: cannot read mesh file {p}: {e}") from e
    faces, vertices = getattr(tm, "faces", None), getattr(tm, "vertices", None)
    if faces is None or vertices is None or len(faces) == 0:
        raise SceneError(f"{where}: mesh file {p} holds no triangles")
    return np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)


def load_mesh(
    name: str,
    path: str | Path,
    pose: npt.ArrayLike | None = None,
    scale: float | npt.ArrayLike = 1.0,
) -> Mesh:
    """The mesh of file ``path`` as a scene object.

    Args:
        name: Object name.
        path: The mesh file.
        pose: (4, 4) ``T_world_object`` (default: identity), m.
        scale: Factor per axis applied to the file's vertices (one number or three, > 0;
            0.001 for a CAD file in millimetres).

    Raises:
        SceneError: An unreadable file, a bad scale, or a mesh :class:`Mesh` refuses.
    """
    V, T = read_mesh_file(path, f"object {name!r}")
    s = np.broadcast_to(as_array("scale", scale, error=SceneError), (3,))
    if not np.all(s > 0):
        raise SceneError(f"object {name!r}: scale must be > 0 per axis, got {short(s.tolist())}")
    T_world = np.eye(4) if pose is None else np.asarray(pose, dtype=np.float64)
    return Mesh(name, V * s, T, T_world)
