"""Read one MoveIt ``shape_msgs/Mesh`` message: inline triangles and vertices, or a mesh file.

Two forms, as MoveIt and robowflex (MotionBenchMaker) write and read them:

* inline: ``vertices`` (``[x, y, z]`` lists, robowflex, or ``{x, y, z}`` mappings, ROS) and
  ``triangles`` (``[a, b, c]`` lists, robowflex, or ``{vertex_indices: [a, b, c]}``, ROS);
* ``resource``: a mesh file (STL, OBJ, PLY, OFF and the other formats trimesh reads without
  extra packages), with an optional ``dimensions: [sx, sy, sz]`` scale (robowflex's key).
  ``file:///abs/path``, an absolute path, a path relative to the scene file's folder, or
  ``package://pkg/rel``, looked up as ``DIR/pkg/rel`` in each of ``package_dirs``, in each
  ``ROS_PACKAGE_PATH`` entry, then in the scene file's folder and its parents (a parent
  named ``pkg`` gives ``PARENT/rel``). A resource that resolves nowhere raises, naming the
  places tried.

Vertices are metres in the object's frame. Every error names the key path in the file.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan._validation import short
from harvest_plan.exceptions import SceneError
from harvest_plan.scene.mesh_files import read_mesh_file
from harvest_plan.scene.moveit_fields import (
    as_list,
    as_mapping,
    message_int,
    message_string,
    vector3,
)
from harvest_plan.scene.scene import Mesh

__all__ = ["mesh_from_message"]

_KEYS = {"resource", "dimensions", "vertices", "triangles"}
_PREFIX = "object 'mesh': "  # how Mesh names mesh_from_message's object in its errors
_MAX_INDEX = 2**31  # vertex indices are int32 in the core


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _vertices(where: str, raw: Any) -> np.ndarray:
    items = as_list(where, raw)
    if all(isinstance(v, list) and len(v) == 3 and all(map(_is_number, v)) for v in items):
        return np.array(items, dtype=np.float64).reshape(-1, 3)  # robowflex lists, fast path
    return np.array([vector3(f"{where}[{i}]", v) for i, v in enumerate(items)]).reshape(-1, 3)


def _triangle(where: str, raw: Any) -> list[int]:
    if isinstance(raw, Mapping):
        m = as_mapping(where, raw)
        unknown = sorted(str(k) for k in m if k != "vertex_indices")
        if unknown:
            raise SceneError(
                f"{where}: unknown keys {short(unknown)}; a triangle has vertex_indices"
            )
        where, raw = f"{where}.vertex_indices", m.get("vertex_indices")
    idx = as_list(where, raw)
    if len(idx) != 3:
        raise SceneError(f"{where}: a triangle has 3 vertex indices, got {short(idx)}")
    out = [message_int(f"{where}[{k}]", v) for k, v in enumerate(idx)]
    for k, v in enumerate(out):
        if not 0 <= v < _MAX_INDEX:
            raise SceneError(f"{where}[{k}]: vertex index {short(v)} is negative or too large")
    return out


def _triangles(where: str, raw: Any) -> np.ndarray:
    items = as_list(where, raw)
    if all(
        isinstance(t, list)
        and len(t) == 3
        and all(type(v) is int and 0 <= v < _MAX_INDEX for v in t)
        for t in items
    ):
        return np.array(items, dtype=np.int64).reshape(-1, 3)  # robowflex lists, fast path
    return np.array([_triangle(f"{where}[{i}]", t) for i, t in enumerate(items)]).reshape(-1, 3)


def _candidates(uri: str, base_dir: Path, package_dirs: Sequence[str | Path]) -> list[Path]:
    base_dir = base_dir.resolve()  # its parents, not the working folder's, are searched
    if uri.startswith("file://"):
        rest = uri[len("file://") :]
        return [Path(rest[len("localhost") :] if rest.startswith("localhost/") else rest)]
    if uri.startswith("package://"):
        pkg, _, rel = uri[len("package://") :].partition("/")
        roots = [Path(d) for d in package_dirs]
        roots += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
        out = [r / pkg / rel for r in roots]
        for anc in (base_dir, *base_dir.parents):
            out.append(anc / rel if anc.name == pkg else anc / pkg / rel)
        return out
    p = Path(uri)
    return [p if p.is_absolute() else base_dir / p]


def _resolve(where: str, uri: str, base_dir: Path, package_dirs: Sequence[str | Path]) -> Path:
    if "://" in uri and not uri.startswith(("file://", "package://")):
        raise SceneError(f"{where}: resource {short(uri)}: only file://, package:// and paths")
    tried = _candidates(uri, base_dir, package_dirs)
    for p in tried:
        if p.is_file():
            return p
    folders = [str(p) for p in tried if p.is_dir()]
    if folders:
        raise SceneError(f"{where}: mesh resource {short(uri)} is a folder ({short(folders[0])})")
    raise SceneError(
        f"{where}: mesh resource {short(uri)} not found; tried {short([str(p) for p in tried])} "
        "(give package_dirs= for package:// URIs)"
    )


def mesh_from_message(
    where: str,
    msg: Any,
    *,
    base_dir: str | Path = ".",
    package_dirs: Sequence[str | Path] = (),
) -> Mesh:
    """The checked mesh of a ``shape_msgs/Mesh``, named ``"mesh"`` at the identity pose.

    Vertices are metres in the object's frame; :meth:`Mesh.placed` names and places it
    without checking the triangles again.

    Args:
        where: The message's key path, for errors.
        msg: The message (forms in the module docstring).
        base_dir: Folder that relative resource paths start from (the scene file's).
        package_dirs: Folders holding ROS packages, for ``package://`` resources.

    Raises:
        SceneError: A malformed message, an unresolvable or unreadable resource, or a mesh
            that :class:`harvest_plan.scene.scene.Mesh` refuses (its reason, with ``where``).
    """
    m = as_mapping(where, msg)
    unknown = sorted(str(k) for k in m if k not in _KEYS)
    if unknown:
        raise SceneError(f"{where}: unknown keys {short(unknown)}; a mesh has {sorted(_KEYS)}")
    if m.get("resource") is not None:
        if m.get("vertices") is not None or m.get("triangles") is not None:
            raise SceneError(f"{where}: give either resource or vertices and triangles, not both")
        uri = message_string(f"{where}.resource", m.get("resource"))
        V, T = read_mesh_file(
            _resolve(f"{where}.resource", uri, Path(base_dir), package_dirs), where
        )
        if m.get("dimensions") is not None:
            scale = vector3(f"{where}.dimensions", m.get("dimensions"))
            if not np.all(scale > 0.0):
                raise SceneError(
                    f"{where}.dimensions: scales must be > 0, got {short(scale.tolist())}"
                )
            V = V * scale
    else:
        if m.get("dimensions") is not None:
            raise SceneError(f"{where}.dimensions: a scale applies to a resource only")
        V = _vertices(f"{where}.vertices", m.get("vertices"))
        T = _triangles(f"{where}.triangles", m.get("triangles"))
    try:
        return Mesh("mesh", V, T)
    except SceneError as e:
        raise SceneError(f"{where}: {str(e).removeprefix(_PREFIX)}") from e
