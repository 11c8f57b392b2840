"""Read and write MoveIt planning scenes (``moveit_msgs/PlanningScene`` as YAML) as a `Scene`.

Accepted layout (the message's own field names, as ``ros2 topic echo`` or MoveIt's scene
dumps write them; a bare ``PlanningSceneWorld`` with top-level ``collision_objects`` works too)::

    name: my_scene                       # optional
    fixed_frame_transforms:              # optional extra frames, parent must be known
      - header: {frame_id: world}
        child_frame_id: table
        transform: {translation: {x: 0, y: 0.5, z: 0.7}, rotation: {x: 0, y: 0, z: 0, w: 1}}
    world:
      collision_objects:
        - id: crate
          header: {frame_id: table}      # "", "world" or a known frame
          pose: {position: {x: 0, y: 0, z: 0}, orientation: {x: 0, y: 0, z: 0, w: 1}}
          primitives: [{type: 1, dimensions: [0.4, 0.3, 0.2]}]     # or type: BOX
          primitive_poses: [{position: {x: 0, y: 0, z: 0.1}}]
          operation: 0                   # ADD (0) | REMOVE (1) | APPEND (2) | MOVE (3)
    allowed_collision_matrix:
      entry_names: [crate, upper_ee]
      entry_values: [{enabled: [false, true]}, {enabled: [true, false]}]
      default_entry_names: [net]         # optional: object may touch every link
      default_entry_values: [true]

Rules:

* A primitive's pose in ``world`` is ``T_world_frame @ T_frame_object @ T_object_primitive``
  (object ``pose`` and ``primitive_poses`` both default to identity; quaternions are x, y, z, w).
* Primitive types (number or name): BOX (1, ``[x, y, z]``), SPHERE (2, ``[r]``), CYLINDER
  (3, ``[height, radius]``). CONE, PRISM, meshes, planes, octomaps and attached objects raise
  :class:`SceneError`.
* Quaternions: a norm within 1e-6 of 1 is used as is; within 1e-2 it is normalised and a warning
  is logged (rounded hand-written values such as 0.7071); an all-zero quaternion (an unset
  ROS message) means identity, with a warning, as in MoveIt; anything else raises.
* Operations run in file order: ADD replaces an object of the same id, REMOVE deletes it (empty
  id: every object), APPEND adds primitives to it (creating it if absent), MOVE sets its ``pose``.
* An object with one primitive keeps its id as name; with k > 1 they are named ``id/0`` …
  ``id/k-1`` (``Scene.without(["id"])`` removes them all).
* ACM entries (``entry_values[i].enabled[j]``) between an object and a name that is not an
  object become allowed ``(object, link)`` pairs; object–object entries are irrelevant (world
  objects are never checked against each other) and link–link entries are ignored (robot self
  collision comes from the SRDF); both are logged at INFO. ``default_entry_values: true`` for an
  object allows it against every link (``"*"``). A default of true for an object that also has an
  explicit ``false`` entry raises (it cannot be represented without the robot's link list).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from harvest_plan.exceptions import SceneError
from harvest_plan.scene.scene import ANY_LINK, Box, Cylinder, Primitive, Scene, Sphere

__all__ = [
    "load_moveit_scene",
    "save_moveit_scene",
    "scene_from_moveit_dict",
    "scene_to_moveit_dict",
]

logger = logging.getLogger(__name__)

WORLD_FRAME = "world"
_WORLD_ALIASES = ("", "world", "/world")
_TYPES = {"BOX": 1, "SPHERE": 2, "CYLINDER": 3, "CONE": 4, "PRISM": 5}
_TYPE_NAMES = {v: k for k, v in _TYPES.items()}
_N_DIMS = {1: 3, 2: 1, 3: 2}
_OPS = {"ADD": 0, "REMOVE": 1, "APPEND": 2, "MOVE": 3}
_TOP_KEYS = {
    "name",
    "robot_state",
    "robot_model_name",
    "fixed_frame_transforms",
    "allowed_collision_matrix",
    "link_padding",
    "link_scale",
    "object_colors",
    "world",
    "is_diff",
    "collision_objects",
    "octomap",
}


def _num(where: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise SceneError(f"{where}: expected a number, got {value!r}") from e
    if not np.isfinite(v):
        raise SceneError(f"{where}: value is NaN or inf")
    return v


def _mapping(where: str, value: Any) -> Mapping[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise SceneError(f"{where}: expected a mapping, got {type(value).__name__}: {value!r}")
    return value


def _list(where: str, value: Any) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list | tuple):
        raise SceneError(f"{where}: expected a list, got {type(value).__name__}: {value!r}")
    return list(value)


def _quat_xyzw(where: str, q: Mapping[str, Any]) -> np.ndarray:
    v = np.array([_num(f"{where}.{k}", q.get(k, 0.0)) for k in ("x", "y", "z", "w")])
    n = float(np.linalg.norm(v))
    if n == 0.0:
        logger.warning("%s: all-zero quaternion read as identity (unset ROS message)", where)
        return np.array([0.0, 0.0, 0.0, 1.0])
    if abs(n - 1.0) > 1e-2:
        raise SceneError(
            f"{where}: quaternion (x, y, z, w) = {v.tolist()} has norm {n:.4f}; give a unit "
            "quaternion (norms within 1e-2 of 1 are normalised with a warning)"
        )
    if abs(n - 1.0) > 1e-6:
        logger.warning("%s: quaternion norm %.6f normalised to 1", where, n)
    return v / n


def _pose(where: str, msg: Any) -> np.ndarray:
    """``geometry_msgs/Pose`` (or ``Transform``) mapping → 4×4."""
    m = _mapping(where, msg)
    pos = _mapping(f"{where}.position", m.get("position", m.get("translation")))
    ori = m.get("orientation", m.get("rotation"))
    xyz = [_num(f"{where}.position.{k}", pos.get(k, 0.0)) for k in ("x", "y", "z")]
    quat = _quat_xyzw(f"{where}.orientation", _mapping(where, ori)) if ori is not None else None
    if quat is None:
        quat = np.array([0.0, 0.0, 0.0, 1.0])
    return np.asarray(pin.XYZQUATToSE3(np.concatenate([xyz, quat])).homogeneous, dtype=np.float64)


def _pose_msg(T: np.ndarray) -> dict[str, Any]:
    v = np.asarray(pin.SE3ToXYZQUAT(pin.SE3(T[:3, :3], T[:3, 3])), dtype=np.float64)
    keys = ("x", "y", "z")
    return {
        "position": {k: float(v[i]) for i, k in enumerate(keys)},
        "orientation": {k: float(v[3 + i]) for i, k in enumerate((*keys, "w"))},
    }


def _resolve_frames(data: Mapping[str, Any], frames: Mapping[str, Any] | None) -> dict[str, Any]:
    known: dict[str, np.ndarray] = {name: np.eye(4) for name in _WORLD_ALIASES}
    for name, T in (frames or {}).items():
        M = np.asarray(T, dtype=np.float64)
        if M.shape != (4, 4) or not np.all(np.isfinite(M)):
            raise SceneError(f"frames[{name!r}] must be a finite 4x4 T_world_frame")
        known[name] = M
    pending = list(enumerate(_list("fixed_frame_transforms", data.get("fixed_frame_transforms"))))
    while pending:
        progress = []
        for i, tf in pending:
            where = f"fixed_frame_transforms[{i}]"
            tf = _mapping(where, tf)
            parent = str(_mapping(f"{where}.header", tf.get("header")).get("frame_id", ""))
            child = str(tf.get("child_frame_id", ""))
            if not child:
                raise SceneError(f"{where}: child_frame_id is missing or empty")
            if parent in known:
                known[child] = known[parent] @ _pose(f"{where}.transform", tf.get("transform"))
                progress.append(i)
        if not progress:
            bad = [_mapping("tf", tf).get("child_frame_id") for _, tf in pending]
            raise SceneError(
                f"fixed_frame_transforms {bad} hang from unknown parent frames; known frames: "
                f"{sorted(k for k in known if k)}"
            )
        pending = [(i, tf) for i, tf in pending if i not in progress]
    return known


def _primitive(where: str, msg: Any) -> tuple[int, list[float]]:
    m = _mapping(where, msg)
    raw = m.get("type")
    if isinstance(raw, str):
        if raw.upper() not in _TYPES:
            raise SceneError(f"{where}: unknown primitive type {raw!r}; use BOX, SPHERE, CYLINDER")
        kind = _TYPES[raw.upper()]
    else:
        kind = int(_num(f"{where}.type", raw))
    if kind not in _N_DIMS:
        name = _TYPE_NAMES.get(kind, str(kind))
        raise SceneError(
            f"{where}: primitive type {name} is not supported; use BOX (1), SPHERE (2) or "
            "CYLINDER (3) (approximate cones/prisms by a bounding cylinder or box)"
        )
    dims = [
        _num(f"{where}.dimensions", d) for d in _list(f"{where}.dimensions", m.get("dimensions"))
    ]
    if len(dims) != _N_DIMS[kind]:
        raise SceneError(
            f"{where}: {_TYPE_NAMES[kind]} needs {_N_DIMS[kind]} dimensions, got {dims}"
        )
    if any(d <= 0.0 for d in dims):
        raise SceneError(f"{where}: dimensions must be > 0 metres, got {dims}")
    return kind, dims


def _operation(where: str, raw: Any) -> int:
    if raw is None:
        return 0
    if isinstance(raw, str):
        if raw.upper() not in _OPS:
            raise SceneError(f"{where}: unknown operation {raw!r}; use one of {list(_OPS)}")
        return _OPS[raw.upper()]
    op = int(_num(where, raw))
    if op not in _OPS.values():
        raise SceneError(f"{where}: unknown operation {op}; use 0 ADD, 1 REMOVE, 2 APPEND, 3 MOVE")
    return op


_Obj = tuple[np.ndarray, list[tuple[int, list[float], np.ndarray]]]


def _collision_objects(items: list[Any], known: Mapping[str, np.ndarray]) -> dict[str, _Obj]:
    objects: dict[str, _Obj] = {}
    for i, raw in enumerate(items):
        where = f"collision_objects[{i}]"
        co = _mapping(where, raw)
        oid = str(co.get("id", "") or "")
        op = _operation(f"{where}.operation", co.get("operation"))
        for unsupported in ("meshes", "planes"):
            if _list(f"{where}.{unsupported}", co.get(unsupported)):
                raise SceneError(
                    f"{where} ({oid!r}): {unsupported} are not supported; give the object as "
                    "BOX/SPHERE/CYLINDER primitives"
                )
        if op == _OPS["REMOVE"]:
            if not oid:
                objects.clear()
            elif objects.pop(oid, None) is None:
                raise SceneError(f"{where}: REMOVE of {oid!r}, which does not exist at that point")
            continue
        if not oid:
            raise SceneError(f"{where}: collision object without an id")
        frame = str(_mapping(f"{where}.header", co.get("header")).get("frame_id", "") or "")
        if frame not in known:
            raise SceneError(
                f"{where} ({oid!r}): unknown frame_id {frame!r}; use 'world' or add it to "
                f"fixed_frame_transforms (known: {sorted(k for k in known if k)})"
            )
        T_world_obj = known[frame] @ _pose(f"{where}.pose", co.get("pose"))
        if op == _OPS["MOVE"]:
            if oid not in objects:
                raise SceneError(f"{where}: MOVE of {oid!r}, which does not exist at that point")
            objects[oid] = (T_world_obj, objects[oid][1])
            continue
        prims_msg = _list(f"{where}.primitives", co.get("primitives"))
        poses_msg = _list(f"{where}.primitive_poses", co.get("primitive_poses"))
        if poses_msg and len(poses_msg) != len(prims_msg):
            raise SceneError(
                f"{where} ({oid!r}): {len(prims_msg)} primitives but {len(poses_msg)} "
                "primitive_poses; give one pose per primitive (or none for identity)"
            )
        prims = []
        for k, pm in enumerate(prims_msg):
            kind, dims = _primitive(f"{where}.primitives[{k}]", pm)
            T_obj_prim = (
                _pose(f"{where}.primitive_poses[{k}]", poses_msg[k]) if poses_msg else np.eye(4)
            )
            prims.append((kind, dims, T_obj_prim))
        if op == _OPS["APPEND"] and oid in objects:
            T_old, old = objects[oid]
            rel = np.linalg.inv(T_old) @ T_world_obj
            objects[oid] = (T_old, old + [(k, d, rel @ T) for k, d, T in prims])
            continue
        if not prims:
            raise SceneError(f"{where} ({oid!r}): ADD without primitives")
        objects[oid] = (T_world_obj, prims)
    return objects


def _make(name: str, kind: int, dims: list[float], T: np.ndarray) -> Primitive:
    if kind == 1:
        return Box(name, (dims[0], dims[1], dims[2]), T)
    if kind == 2:
        return Sphere(name, dims[0], T)
    return Cylinder(name, radius_m=dims[1], length_m=dims[0], pose=T)


def _acm(data: Mapping[str, Any], groups: Mapping[str, list[str]]) -> frozenset[tuple[str, str]]:
    acm = _mapping("allowed_collision_matrix", data.get("allowed_collision_matrix"))
    names = [str(n) for n in _list("entry_names", acm.get("entry_names"))]
    values = _list("entry_values", acm.get("entry_values"))
    if len(values) != len(names):
        raise SceneError(
            f"allowed_collision_matrix: {len(names)} entry_names but {len(values)} entry_values"
        )
    matrix = np.zeros((len(names), len(names)), dtype=bool)
    for i, row in enumerate(values):
        enabled = _list(
            f"entry_values[{i}].enabled", _mapping(f"entry_values[{i}]", row).get("enabled")
        )
        if len(enabled) != len(names):
            raise SceneError(
                f"allowed_collision_matrix.entry_values[{i}].enabled has {len(enabled)} values, "
                f"expected {len(names)} (one per entry name)"
            )
        matrix[i] = [bool(e) for e in enabled]
    if not np.array_equal(matrix, matrix.T):
        logger.warning("allowed_collision_matrix is not symmetric; an entry set either way counts")
    matrix |= matrix.T
    allowed: set[tuple[str, str]] = set()
    denied: set[tuple[str, str]] = set()
    ignored = 0
    for i, a in enumerate(names):
        for j in range(i + 1, len(names)):
            b = names[j]
            if (a in groups) == (b in groups):
                ignored += int(matrix[i, j])
                continue
            obj, link = (a, b) if a in groups else (b, a)
            (allowed if matrix[i, j] else denied).add((obj, link))
    if ignored:
        logger.info("allowed_collision_matrix: %d object-object/link-link entries ignored", ignored)
    d_names = [str(n) for n in _list("default_entry_names", acm.get("default_entry_names"))]
    d_values = _list("default_entry_values", acm.get("default_entry_values"))
    if len(d_names) != len(d_values):
        raise SceneError("allowed_collision_matrix: default_entry_names/values differ in length")
    for name, value in zip(d_names, d_values, strict=True):
        if bool(value) and name in groups:
            if any(obj == name for obj, _ in denied):
                raise SceneError(
                    f"allowed_collision_matrix: object {name!r} has default_entry true and "
                    "explicit false entries; list the allowed links explicitly instead"
                )
            allowed.add((name, ANY_LINK))
    return frozenset((prim, link) for obj, link in allowed for prim in groups[obj])


def scene_from_moveit_dict(
    data: Mapping[str, Any], frames: Mapping[str, Any] | None = None
) -> Scene:
    """Build a :class:`Scene` from a MoveIt ``PlanningScene`` mapping (layout: module docstring).

    Args:
        data: The parsed message.
        frames: Extra named frames ``{name: T_world_frame}`` (4×4, m), e.g. robot links at a
            known configuration, usable as ``header.frame_id``.

    Raises:
        SceneError: For anything malformed or unsupported; the message names the entry.
    """
    data = _mapping("planning scene", data)
    unknown = set(data) - _TOP_KEYS
    if unknown:
        logger.warning("planning scene: unknown keys %s ignored", sorted(unknown))
    state = _mapping("robot_state", data.get("robot_state"))
    if _list("robot_state.attached_collision_objects", state.get("attached_collision_objects")):
        raise SceneError(
            "robot_state.attached_collision_objects are not supported; model attached bodies "
            "as URDF links or drop them"
        )
    world = _mapping("world", data.get("world")) if "world" in data else data
    octomap = _mapping("world.octomap", world.get("octomap"))
    if _list("octomap.data", _mapping("octomap", octomap.get("octomap")).get("data")):
        raise SceneError("world.octomap is not supported; give obstacles as primitives")
    known = _resolve_frames(data, frames)
    objects = _collision_objects(_list("collision_objects", world.get("collision_objects")), known)
    prims: list[Primitive] = []
    groups: dict[str, list[str]] = {}
    for oid, (T_world_obj, parts) in objects.items():
        names = [oid] if len(parts) == 1 else [f"{oid}/{k}" for k in range(len(parts))]
        groups[oid] = names
        for name, (kind, dims, T_obj_prim) in zip(names, parts, strict=True):
            prims.append(_make(name, kind, dims, T_world_obj @ T_obj_prim))
    return Scene(tuple(prims), _acm(data, groups))


def _object_msg(obj: Primitive) -> dict[str, Any]:
    ident = _pose_msg(np.eye(4))
    if isinstance(obj, Sphere):
        prims = [{"type": 2, "dimensions": [obj.radius_m]}]
        poses = [ident]
    elif isinstance(obj, Box):
        prims, poses = [{"type": 1, "dimensions": list(obj.size_m)}], [ident]
    elif isinstance(obj, Cylinder):
        prims, poses = [{"type": 3, "dimensions": [obj.length_m, obj.radius_m]}], [ident]
    else:  # Capsule: MoveIt has none; write its exact union, a cylinder and two end spheres.
        prims, poses = [], []
        if obj.length_m > 0.0:
            prims.append({"type": 3, "dimensions": [obj.length_m, obj.radius_m]})
            poses.append(ident)
        for sign in (-1.0, 1.0) if obj.length_m > 0.0 else (0.0,):
            T = np.eye(4)
            T[2, 3] = sign * 0.5 * obj.length_m
            prims.append({"type": 2, "dimensions": [obj.radius_m]})
            poses.append(_pose_msg(T))
    return {
        "id": obj.name,
        "header": {"frame_id": WORLD_FRAME},
        "pose": _pose_msg(obj.pose),
        "primitives": prims,
        "primitive_poses": poses,
        "operation": 0,
    }


def scene_to_moveit_dict(scene: Scene) -> dict[str, Any]:
    """A MoveIt ``PlanningScene`` mapping of ``scene`` (every primitive its own object).

    Capsules become a cylinder plus two spheres (the same solid); read back they are named
    ``name/0`` … ``name/2``.
    """
    explicit = sorted((o, link) for o, link in scene.allowed if link != ANY_LINK)
    defaults = sorted(o for o, link in scene.allowed if link == ANY_LINK)
    names = sorted({o for o, _ in explicit} | {link for _, link in explicit})
    index = {n: i for i, n in enumerate(names)}
    matrix = np.zeros((len(names), len(names)), dtype=bool)
    for o, link in explicit:
        matrix[index[o], index[link]] = matrix[index[link], index[o]] = True
    return {
        "name": "harvest_plan",
        "robot_model_name": "",
        "fixed_frame_transforms": [],
        "allowed_collision_matrix": {
            "entry_names": names,
            "entry_values": [{"enabled": [bool(v) for v in row]} for row in matrix],
            "default_entry_names": defaults,
            "default_entry_values": [True] * len(defaults),
        },
        "world": {"collision_objects": [_object_msg(o) for o in scene.objects]},
        "is_diff": False,
    }


def load_moveit_scene(path: str | Path, frames: Mapping[str, Any] | None = None) -> Scene:
    """Read a MoveIt planning-scene YAML file (first document if there are several)."""
    p = Path(path)
    try:
        docs = [d for d in yaml.safe_load_all(p.read_text()) if d is not None]
    except OSError as e:
        raise SceneError(f"cannot read planning scene {p}: {e}") from e
    except yaml.YAMLError as e:
        raise SceneError(f"{p} is not valid YAML: {e}") from e
    if not docs:
        raise SceneError(f"{p} holds no YAML document")
    if len(docs) > 1:
        logger.warning("%s holds %d YAML documents; reading the first", p, len(docs))
    return scene_from_moveit_dict(docs[0], frames=frames)


def save_moveit_scene(scene: Scene, path: str | Path) -> None:
    """Write ``scene`` to ``path`` as a MoveIt planning-scene YAML file."""
    Path(path).write_text(yaml.safe_dump(scene_to_moveit_dict(scene), sort_keys=False))
