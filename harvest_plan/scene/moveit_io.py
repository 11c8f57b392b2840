"""Read and write MoveIt planning scenes (``moveit_msgs/PlanningScene`` as YAML) as a `Scene`.

(:func:`load_moveit_scene` and :func:`save_moveit_scene` hand a path ending in ``.scene`` to
:mod:`harvest_plan.scene.moveit_text`, MoveIt's plain-text scene geometry.)

Two dialects are read, mixed freely in one file: the ROS message layout (``ros2 topic echo``,
MoveIt's scene dumps) and robowflex's (the format of MotionBenchMaker's published problem
sets), which writes vectors and quaternions as lists, omits ``header`` when the frame is
``world`` and writes ACM rows as plain lists. A bare ``PlanningSceneWorld`` with top-level
``collision_objects`` works too::

    name: my_scene                       # optional
    fixed_frame_transforms:              # optional extra frames, parent must be known
      - header: {frame_id: world}        # no header: world
        child_frame_id: table
        transform: {translation: {x: 0, y: 0.5, z: 0.7}, rotation: {x: 0, y: 0, z: 0, w: 1}}
      - {child_frame_id: world, transform: {translation: [0, 0, 0], rotation: [0, 0, 0, 1]}}
    world:
      collision_objects:
        - id: crate
          header: {frame_id: table}      # "", "world", a known frame, a robot link, an object
          pose: {position: [0, 0, 0], orientation: [0, 0, 0, 1]}
          primitives: [{type: box, dimensions: [0.4, 0.3, 0.2]}]   # or type: 1 / BOX
          primitive_poses: [{position: {x: 0, y: 0, z: 0.1}}]
          operation: 0                   # ADD (0) | REMOVE (1) | APPEND (2) | MOVE (3)
    allowed_collision_matrix:
      entry_names: [crate, upper_ee]
      entry_values: [{enabled: [false, true]}, [true, false]]   # either row form
      default_entry_names: [net]         # optional: object may touch every link
      default_entry_values: [true]

Rules:

* A primitive's pose in ``world`` is ``T_world_frame @ T_frame_object @ T_object_primitive``
  (object ``pose`` and ``primitive_poses`` both default to identity). Vectors and quaternions
  are read by :mod:`harvest_plan.scene.moveit_fields` (its quaternion rule: exact zeros are an
  unset message = identity; otherwise the norm must be within 1e-2 of 1; coordinates within
  ±1e6 m).
* ``frame_id`` may name, in MoveIt's order: ``world``, a robot link or a frame of
  ``fixed_frame_transforms``, then an object read before it or one of that object's
  subframes (``id/subframe``, from ``subframe_names``/``subframe_poses``). One leading ``/``
  is dropped (ROS 1 names). A moving link needs the scene's ``robot_state`` with every joint
  within its limits, and the error says which is missing.
* ``fixed_frame_transforms`` entries come in MoveIt's own form (``child_frame_id`` the
  planning frame, ``world`` or the robot's root link; ``header.frame_id`` the frame; the
  transform its pose; the planning frame's identity entry is a no-op) or tf's (header the
  parent of the child). A frame defined twice at different poses raises. Robot links are
  frames only when a robot is given (:func:`robot_frames`).
* Primitive types (integer or name, any case): BOX (1, ``[x, y, z]``), SPHERE (2, ``[r]``),
  CYLINDER (3, ``[height, radius]``). CONE, PRISM, ``planes``, octomaps and attached objects
  raise :class:`SceneError`. A type or operation of 1.7 is refused, not truncated; so are
  boolean or string dimensions.
* ``meshes`` with ``mesh_poses`` become :class:`~harvest_plan.scene.scene.Mesh` objects (their
  surfaces, as in MoveIt): inline ``vertices``/``triangles`` or a ``resource`` file, read by
  :mod:`harvest_plan.scene.moveit_mesh` (relative paths from the scene file's folder,
  ``package://`` through ``package_dirs``). The writer writes them inline.
* Operations run in file order: ADD replaces an object of the same id, REMOVE deletes it (empty
  id: every object), APPEND adds primitives and meshes to it in its own frame (MoveIt's
  ``World::addToObject``: the APPEND's header and pose are not used, with a warning when they
  differ; an absent object is created as by ADD), MOVE sets its ``pose``. An operation may be
  a number, a name, or a ROS ``byte`` as ``ros2 topic echo`` prints it (one
  character such as NUL, or the text of a bytes literal).
* An object with one shape keeps its id as name; with k > 1 (primitives first, then meshes)
  they are named ``id/0`` … ``id/k-1`` (``Scene.without(["id"])`` removes them all).
* ACM values must be YAML booleans (``true``/``false``; a quoted ``'false'`` raises). Each
  object–link pair follows MoveIt's rule: an explicit entry decides; otherwise the defaults
  (``default_entry_names``/``values``) do: neither given, the pair is checked; one given, it
  decides; both given, the pair is allowed only when both are true. An object allowed against
  every link is ``(object, "*")``; when its default true has exceptions, its allowed links are
  listed, which needs the robot (without one that raises). Object–object entries are
  irrelevant (world objects are never checked against each other) and link–link entries are
  ignored (robot self collision comes from the SRDF); both are logged at INFO. With a robot,
  names that are neither objects nor links are logged as a warning. As in MoveIt, only the
  entries above the diagonal count (a matrix that is not symmetric is warned about).
* Errors name the key path in the file (``world.collision_objects[3].primitives[0].type``)
  and quote values through :func:`harvest_plan._validation.short`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan._io import write_text_atomic
from harvest_plan._validation import as_rigid_transform, short
from harvest_plan.exceptions import HarvestPlanError, SceneError
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.moveit_fields import (
    WORLD_ALIASES,
    as_list,
    as_mapping,
    frame_id,
    frame_name,
    joint_positions,
    message_bool,
    message_int,
    message_number,
    message_string,
    message_strings,
    pose,
)
from harvest_plan.scene.moveit_mesh import mesh_from_message
from harvest_plan.scene.moveit_text import (
    SCENE_SUFFIX,
    load_moveit_text_scene,
    moveit_shapes,
    save_moveit_text_scene,
)
from harvest_plan.scene.scene import ANY_LINK, Box, Cylinder, Mesh, Primitive, Scene, Sphere
from harvest_plan.scene.yaml_input import MAX_EXPANDED_NODES, dump_yaml, load_yaml

__all__ = [
    "load_moveit_scene",
    "load_moveit_scene_and_state",
    "robot_frames",
    "save_moveit_scene",
    "scene_from_moveit_dict",
    "scene_joint_state",
    "scene_to_moveit_dict",
]

logger = logging.getLogger(__name__)

WORLD_FRAME = "world"
_TYPES = {"BOX": 1, "SPHERE": 2, "CYLINDER": 3, "CONE": 4, "PRISM": 5}
_TYPE_NAMES = {v: k for k, v in _TYPES.items()}
_N_DIMS = {1: 3, 2: 1, 3: 2}
_OPS = {"ADD": 0, "REMOVE": 1, "APPEND": 2, "MOVE": 3}
# ``operation`` is a ROS ``byte``: ``ros2 topic echo`` prints it as one character ("\0") or as
# a Python bytes literal (b'\x00').
_BYTE_OPS = {
    **{chr(v): v for v in _OPS.values()},
    **{f"b'\\x{v:02x}'": v for v in _OPS.values()},
}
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
_OBJECT_KEYS = {
    "header",
    "id",
    "pose",
    "type",
    "primitives",
    "primitive_poses",
    "meshes",
    "mesh_poses",
    "planes",
    "plane_poses",
    "subframe_names",
    "subframe_poses",
    "operation",
}


def _known_frames(
    data: Mapping[str, Any], frames: Mapping[str, Any] | None, root_link: str | None = None
) -> dict[str, np.ndarray]:
    """``{frame: T_world_frame}``: world, the caller's frames, then ``fixed_frame_transforms``.

    Two forms of entry are read. MoveIt's own (``Transforms::copyTransforms``) has the planning
    frame as ``child_frame_id`` (``world``, or ``root_link``, the robot's root link) and names
    the frame in ``header.frame_id``, with ``T_planning_frame`` as the transform; its identity
    entry for the planning frame itself is a no-op. Any other entry is read as tf does:
    ``header.frame_id`` is the parent of the new ``child_frame_id``. MoveIt's entries are read
    first, so a frame defined twice is refused in either order, since it would silently move
    every object given in it.
    """
    known: dict[str, np.ndarray] = {WORLD_FRAME: np.eye(4)}
    for name, T in (frames or {}).items():
        if str(name) in WORLD_ALIASES:
            raise SceneError(f"frames: {name!r} is the planning frame and cannot be redefined")
        known[str(name)] = as_rigid_transform(f"frames[{short(name)}]", T, error=SceneError)
    where_list = "fixed_frame_transforms"
    pending = list(enumerate(as_list(where_list, data.get("fixed_frame_transforms"))))
    planning = {WORLD_FRAME} | ({root_link} if root_link is not None else set())
    parsed: dict[int, tuple[str, str, np.ndarray]] = {}
    entries = []
    for i, tf in pending:
        where = f"{where_list}[{i}]"
        m = as_mapping(where, tf)
        child = frame_name(message_string(f"{where}.child_frame_id", m.get("child_frame_id")))
        entries.append((child not in planning, i, tf))  # MoveIt's form first, then tf's
    for _, i, tf in sorted(entries, key=lambda e: (e[0], e[1])):
        where = f"{where_list}[{i}]"
        m = as_mapping(where, tf)
        parent = frame_id(f"{where}.header", m.get("header"))
        child = message_string(f"{where}.child_frame_id", m.get("child_frame_id"))
        if not child.strip("/"):
            raise SceneError(f"{where}.child_frame_id is missing or empty")
        child = frame_name(child)
        T = pose(f"{where}.transform", m.get("transform"), transform=True)
        if child in planning:  # MoveIt's form: header.frame_id is the frame, T its pose
            if parent in known:
                if not np.allclose(known[parent], T, rtol=0.0, atol=1e-9) and parent in planning:
                    raise SceneError(
                        f"{where}: header {parent!r} and child_frame_id {child!r} are both the "
                        "planning frame; a transform other than the identity would redefine the "
                        "planning frame and move every object given in it"
                    )
                if not np.allclose(known[parent], T, rtol=0.0, atol=1e-9):
                    raise SceneError(
                        f"{where}: frame {parent!r} is defined twice, at different poses "
                        f"(child_frame_id {child!r} is the planning frame, so this entry "
                        "gives the pose of its header.frame_id)"
                    )
                continue
            known[parent] = T
            continue
        if child in known or any(c == child for _, c, _ in parsed.values()):
            raise SceneError(f"{where}: frame {child!r} is defined twice")
        parsed[i] = (parent, child, T)
    todo = dict(parsed)
    while todo:
        progress = [i for i, (parent, _, _) in todo.items() if parent in known]
        if not progress:
            bad = {todo[i][1]: todo[i][0] for i in sorted(todo)}
            raise SceneError(
                f"{where_list}: frames {short(bad)} (child: parent) hang from unknown parent "
                f"frames; known frames: {short(sorted(known))}"
            )
        for i in progress:
            parent, child, T = todo.pop(i)
            known[child] = known[parent] @ T
    return known


def _primitive(where: str, msg: Any) -> tuple[int, list[float]]:
    m = as_mapping(where, msg)
    raw = m.get("type")
    if isinstance(raw, str):
        if raw.upper() not in _TYPES:
            raise SceneError(
                f"{where}.type: unknown primitive type {short(raw)}; use box, sphere, cylinder"
            )
        kind = _TYPES[raw.upper()]
    else:
        kind = message_int(f"{where}.type", raw)
    if kind not in _N_DIMS:
        name = _TYPE_NAMES.get(kind, str(kind))
        raise SceneError(
            f"{where}.type: primitive type {name} is not supported; use BOX (1), SPHERE (2) or "
            "CYLINDER (3) (approximate cones/prisms by a bounding cylinder or box)"
        )
    dims_where = f"{where}.dimensions"
    dims = [
        message_number(f"{dims_where}[{k}]", d)
        for k, d in enumerate(as_list(dims_where, m.get("dimensions")))
    ]
    if len(dims) != _N_DIMS[kind]:
        raise SceneError(
            f"{dims_where}: {_TYPE_NAMES[kind]} needs {_N_DIMS[kind]} dimensions, got {short(dims)}"
        )
    if any(d <= 0.0 for d in dims):
        raise SceneError(f"{dims_where}: dimensions must be > 0 metres, got {short(dims)}")
    return kind, dims


def _operation(where: str, raw: Any) -> int:
    if raw is None:
        return 0
    if isinstance(raw, str) and raw in _BYTE_OPS:
        return _BYTE_OPS[raw]
    if isinstance(raw, str):
        if raw.upper() not in _OPS:
            raise SceneError(f"{where}: unknown operation {short(raw)}; use one of {list(_OPS)}")
        return _OPS[raw.upper()]
    op = message_int(where, raw)
    if op not in _OPS.values():
        raise SceneError(f"{where}: unknown operation {op}; use 0 ADD, 1 REMOVE, 2 APPEND, 3 MOVE")
    return op


# One shape of an object: (kind, dimensions, T_object_shape); kind _MESH_KIND holds the
# checked Mesh (at the identity pose) as its dimensions.
_MESH_KIND = 0
_Part = tuple[int, Any, np.ndarray]
_Obj = tuple[np.ndarray, list[_Part]]


def _shapes(
    where: str, co: Mapping[str, Any], oid: str, base_dir: Path, package_dirs: Sequence[str | Path]
) -> list[_Part]:
    """The object's primitives, then its meshes, each with its pose in the object's frame."""
    out: list[_Part] = []
    for key, pose_key in (("primitives", "primitive_poses"), ("meshes", "mesh_poses")):
        msgs = as_list(f"{where}.{key}", co.get(key))
        poses_msg = as_list(f"{where}.{pose_key}", co.get(pose_key))
        if poses_msg and len(poses_msg) != len(msgs):
            raise SceneError(
                f"{where}.{pose_key} ({short(oid)}): {len(msgs)} {key} but "
                f"{len(poses_msg)} {pose_key}; give one pose per entry (or none)"
            )
        for k, msg in enumerate(msgs):
            item = f"{where}.{key}[{k}]"
            if key == "primitives":
                kind, dims = _primitive(item, msg)
                part: Any = dims
            else:
                kind = _MESH_KIND
                part = mesh_from_message(item, msg, base_dir=base_dir, package_dirs=package_dirs)
            T = pose(f"{where}.{pose_key}[{k}]", poses_msg[k]) if poses_msg else np.eye(4)
            out.append((kind, part, T))
    return out


def _subframes(where: str, co: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """``{name: T_object_subframe}`` from ``subframe_names`` and ``subframe_poses``."""
    names = message_strings(f"{where}.subframe_names", co.get("subframe_names"))
    poses_msg = as_list(f"{where}.subframe_poses", co.get("subframe_poses"))
    if len(poses_msg) != len(names):
        raise SceneError(
            f"{where}: {len(names)} subframe_names but {len(poses_msg)} subframe_poses"
        )
    return {
        n: pose(f"{where}.subframe_poses[{k}]", m)
        for k, (n, m) in enumerate(zip(names, poses_msg, strict=True))
    }


class _Frames:
    """The frames a ``header.frame_id`` may name, in MoveIt's order.

    Robot links (and the caller's frames) first, then the objects read so far and their
    subframes (``id/name``), then the frames of ``fixed_frame_transforms``
    (``PlanningScene::getFrameTransform``: the robot state, the world, the fixed transforms).
    """

    def __init__(
        self,
        known: Mapping[str, np.ndarray],
        robot_names: Collection[str],
        unplaced: Mapping[str, str],
    ) -> None:
        self.robot = {k: v for k, v in known.items() if k in robot_names or k == WORLD_FRAME}
        self.fixed = {k: v for k, v in known.items() if k not in self.robot}
        self.unplaced = unplaced  # moving robot links without a usable robot_state -> why
        self.subframes: dict[str, dict[str, np.ndarray]] = {}

    def get(self, where: str, frame: str, objects: Mapping[str, _Obj]) -> np.ndarray:
        if frame in self.robot:
            return self.robot[frame]
        if frame in objects:
            return objects[frame][0]
        oid, _, sub = frame.partition("/")  # MoveIt splits "object/subframe" at the first /
        if oid in objects and sub in self.subframes.get(oid, {}):
            return objects[oid][0] @ self.subframes[oid][sub]
        if frame in self.fixed:
            return self.fixed[frame]
        if frame in self.unplaced:
            raise SceneError(
                f"{where}: frame_id {short(frame)} is a moving link of the robot, placed by the "
                f"scene's robot_state, which {self.unplaced[frame]}"
            )
        raise SceneError(
            f"{where}: unknown frame_id {short(frame)}; use 'world', a robot link (with a robot "
            "given), a frame of fixed_frame_transforms or an object read before (known: "
            f"{short(sorted({**self.robot, **self.fixed}))})"
        )


def _collision_objects(
    base: str,
    items: list[Any],
    frames: _Frames,
    base_dir: Path,
    package_dirs: Sequence[str | Path],
) -> dict[str, _Obj]:
    objects: dict[str, _Obj] = {}
    for i, raw in enumerate(items):
        where = f"{base}[{i}]"
        co = as_mapping(where, raw)
        oid = message_string(f"{where}.id", co.get("id"))
        label = f"{where} ({short(oid)})"
        unknown = sorted(str(k) for k in co if k not in _OBJECT_KEYS)
        if unknown:
            logger.warning("%s: unknown keys %s ignored", label, short(unknown))
        op = _operation(f"{where}.operation", co.get("operation"))
        if as_list(f"{where}.planes", co.get("planes")):
            raise SceneError(
                f"{where}.planes ({short(oid)}): planes are not supported (an infinite plane "
                "has no bounded form here); give a thin box"
            )
        if op == _OPS["REMOVE"]:
            if not oid:
                objects.clear()
                frames.subframes.clear()
            elif objects.pop(oid, None) is None:
                raise SceneError(
                    f"{label}: REMOVE of {short(oid)}, which does not exist at that point"
                )
            frames.subframes.pop(oid, None)
            continue
        if not oid:
            raise SceneError(f"{where}.id: collision object without an id")
        frame = frame_id(f"{where}.header", co.get("header"))
        T_frame = frames.get(f"{where}.header.frame_id ({short(oid)})", frame, objects)
        T_world_obj = T_frame @ pose(f"{where}.pose", co.get("pose"))
        subs = _subframes(where, co)
        if op == _OPS["MOVE"]:
            if oid not in objects:
                raise SceneError(f"{label}: MOVE of {short(oid)}, which does not exist then")
            objects[oid] = (T_world_obj, objects[oid][1])
            continue
        prims = _shapes(where, co, oid, base_dir, package_dirs)
        if op == _OPS["APPEND"] and oid in objects:
            # MoveIt (World::addToObject) keeps an existing object's pose: the shapes go in
            # its frame, and the message's header and pose are not used.
            T_old, old = objects[oid]
            if not np.allclose(T_world_obj, T_old, rtol=0.0, atol=1e-9):
                logger.warning(
                    "%s: APPEND to an existing object keeps its pose (as MoveIt does); the "
                    "header and pose of this message are not used",
                    label,
                )
            objects[oid] = (T_old, old + prims)
            frames.subframes[oid] = subs  # MoveIt's setSubframesOfObject replaces them
            continue
        if not prims:
            raise SceneError(f"{where}.primitives ({short(oid)}): ADD without primitives or meshes")
        objects[oid] = (T_world_obj, prims)
        frames.subframes[oid] = subs
    return objects


def _make(name: str, kind: int, dims: Any, T: np.ndarray) -> Primitive:
    if kind == _MESH_KIND:
        return dims.placed(name, T)  # checked once, when read
    if kind == 1:
        return Box(name, (dims[0], dims[1], dims[2]), T)
    if kind == 2:
        return Sphere(name, dims[0], T)
    return Cylinder(name, radius_m=dims[1], length_m=dims[0], pose=T)


def _acm_row(where: str, row: Any) -> list[Any]:
    """One ``entry_values`` row: ``{enabled: [...]}`` (ROS) or a plain list (robowflex)."""
    if isinstance(row, list | tuple):
        return list(row)
    m = as_mapping(where, row)
    unknown = sorted(str(k) for k in m if k != "enabled")
    if unknown:
        raise SceneError(f"{where}: unknown keys {short(unknown)}; an entry has 'enabled'")
    return as_list(f"{where}.enabled", m.get("enabled"))


def _acm(
    data: Mapping[str, Any], groups: Mapping[str, list[str]], links: set[str] | None = None
) -> frozenset[tuple[str, str]]:
    """The allowed ``(primitive, link)`` pairs, by MoveIt's rule for each object-link pair.

    An explicit entry decides; without one the defaults do (neither: checked; one: it; both:
    allowed only when both are true). ``links`` are the robot's link names, needed when an
    object's default true has exceptions (then its allowed links are listed).
    """
    base = "allowed_collision_matrix"
    acm = as_mapping(base, data.get(base))
    names = message_strings(f"{base}.entry_names", acm.get("entry_names"))
    values = as_list(f"{base}.entry_values", acm.get("entry_values"))
    if len(values) != len(names):
        raise SceneError(
            f"{base}: {len(names)} entry_names but {len(values)} entry_values (one row per name)"
        )
    matrix = np.zeros((len(names), len(names)), dtype=bool)
    for i, row in enumerate(values):
        where = f"{base}.entry_values[{i}]"
        enabled = _acm_row(where, row)
        if len(enabled) != len(names):
            raise SceneError(
                f"{where} has {len(enabled)} values, expected {len(names)} (one per entry name)"
            )
        matrix[i] = [message_bool(f"{where}[{j}]", e) for j, e in enumerate(enabled)]
    if not np.array_equal(matrix, matrix.T):
        logger.warning(
            "%s is not symmetric; only the entries above the diagonal count, as in MoveIt", base
        )
    matrix = np.triu(matrix, 1)  # MoveIt's AllowedCollisionMatrix(msg) reads these only
    matrix |= matrix.T
    explicit: dict[tuple[str, str], bool] = {}
    ignored = 0
    for i, a in enumerate(names):
        for j in range(i + 1, len(names)):
            b = names[j]
            if (a in groups) == (b in groups):
                ignored += int(matrix[i, j])
                continue
            obj, link = (a, b) if a in groups else (b, a)
            explicit[(obj, link)] = bool(matrix[i, j])
    if ignored:
        logger.info("%s: %d object-object/link-link entries ignored", base, ignored)
    defaults = _acm_defaults(acm, names)
    if links is not None:
        strays = sorted({n for n in (*names, *defaults) if n not in groups and n not in links})
        if strays:
            logger.warning(
                "%s: %s name neither an object of the scene nor a robot link; their entries "
                "allow nothing",
                base,
                short(strays),
            )
    link_defaults = {n: v for n, v in defaults.items() if n not in groups}
    allowed: set[tuple[str, str]] = set()
    for obj in groups:
        d_obj = defaults.get(obj)
        candidates = set(link_defaults) | {lk for (o, lk) in explicit if o == obj}
        if d_obj:
            exceptions = sorted(
                lk for lk in candidates if not explicit.get((obj, lk), link_defaults.get(lk, True))
            )
            if not exceptions:
                allowed.add((obj, ANY_LINK))
                continue
            if links is None:
                raise SceneError(
                    f"{base}: object {short(obj)} has default_entry true with exceptions "
                    f"{short(exceptions)}; give the robot to list its allowed links, or list "
                    "them explicitly"
                )
            candidates |= links
        for lk in candidates:
            entry = explicit.get((obj, lk))
            if entry is None:
                d_link = link_defaults.get(lk)
                both = [d for d in (d_obj, d_link) if d is not None]
                entry = bool(both) and all(both)
            if entry:
                allowed.add((obj, lk))
    return frozenset((prim, link) for obj, link in allowed for prim in groups[obj])


def _acm_defaults(acm: Mapping[str, Any], names: list[str]) -> dict[str, bool]:
    """``{name: default}`` of ``default_entry_names`` / ``default_entry_values``."""
    base = "allowed_collision_matrix"
    d_names = message_strings(f"{base}.default_entry_names", acm.get("default_entry_names"))
    d_values = [
        message_bool(f"{base}.default_entry_values[{i}]", v)
        for i, v in enumerate(
            as_list(f"{base}.default_entry_values", acm.get("default_entry_values"))
        )
    ]
    if len(d_names) != len(d_values):
        if d_names == names and d_values:
            # robowflex writes entry_names as default_entry_names (whatever the defaults'
            # own names were): the names are lost, so no default allows anything (the
            # conservative reading: more checks, never a contact the file did not allow).
            logger.warning(
                "%s: default_entry_names repeat entry_names (%d) for %d default values "
                "(robowflex writes them so); the defaults are ignored",
                base,
                len(d_names),
                len(d_values),
            )
            return {}
        raise SceneError(
            f"{base}: {len(d_names)} default_entry_names but {len(d_values)} default_entry_values"
        )
    return dict(zip(d_names, d_values, strict=True))


def _root_link(robot: Robot) -> str | None:
    """The URDF's root link (its frame hangs from the universe frame)."""
    for f in robot.model.frames:
        if f.type == pin.FrameType.BODY and f.parentFrame == 0:
            return str(f.name)
    return None


def robot_frames(robot: Robot, q: npt.ArrayLike | None = None) -> dict[str, np.ndarray]:
    """Robot link frames usable as a scene object's ``header.frame_id``.

    Args:
        robot: The robot (its URDF root frame is ``world``).
        q: (nq,) configuration, rad. ``None`` gives only the links rigidly attached to the root
            (their pose does not depend on the joints), which is what a scene file can name
            without a robot state; with ``q`` every link at that configuration (MoveIt places
            objects given in a moving link's frame with the current robot state).

    Returns:
        ``{link name: T_world_link}`` (4×4, m).
    """
    model = robot.model
    q_arr = robot.neutral() if q is None else robot.check_full(q, "q")
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_arr)  # once, for every frame
    return {
        str(model.frames[i].name): np.asarray(data.oMf[i].homogeneous).copy()
        for i in sorted(_link_frames(robot))
        if q is not None or model.frames[i].parentJoint == 0
    }


def _link_frames(robot: Robot) -> set[int]:
    """Indices of the robot's link frames a ``frame_id`` may name (world's aliases excluded)."""
    return {
        i
        for i, f in enumerate(robot.model.frames)
        if f.type == pin.FrameType.BODY and f.name not in WORLD_ALIASES
    }


def scene_from_moveit_dict(
    data: Mapping[str, Any],
    frames: Mapping[str, Any] | None = None,
    *,
    robot: Robot | None = None,
    base_dir: str | Path = ".",
    package_dirs: Sequence[str | Path] = (),
) -> Scene:
    """Build a :class:`Scene` from a MoveIt ``PlanningScene`` mapping (layout: module docstring).

    Args:
        data: The parsed message (ROS mapping form, robowflex list form, or both mixed).
        frames: Extra named frames ``{name: T_world_frame}`` (4×4, m), e.g. robot links at a
            known configuration, usable as ``header.frame_id``.
        robot: A robot whose links may be named as ``frame_id``: the links fixed to the root
            always, moving links at the scene's ``robot_state.joint_state`` when it gives every
            joint (see :func:`robot_frames`).
        base_dir: Folder that relative mesh ``resource`` paths start from.
        package_dirs: Folders holding ROS packages, for ``package://`` mesh resources
            (:mod:`harvest_plan.scene.moveit_mesh`).

    Raises:
        SceneError: For anything malformed or unsupported; the message names the file's key path.
    """
    data = as_mapping("planning scene", data)
    unknown = sorted(str(k) for k in data if k not in _TOP_KEYS)
    if unknown and len(unknown) == len(data):
        hint = (
            " (it reads like a MotionPlanRequest)"
            if {"goal_constraints", "start_state"} & set(unknown)
            else ""
        )
        raise SceneError(
            f"not a planning scene: none of its keys {short(unknown)} is a PlanningScene or "
            f"PlanningSceneWorld field{hint}"
        )
    if unknown:
        logger.warning("planning scene: unknown keys %s ignored", short(unknown))
    state = as_mapping("robot_state", data.get("robot_state"))
    if as_list("robot_state.attached_collision_objects", state.get("attached_collision_objects")):
        raise SceneError(
            "robot_state.attached_collision_objects are not supported; model attached bodies "
            "as URDF links or drop them"
        )
    all_frames: dict[str, Any] = {}
    unplaced: dict[str, str] = {}
    links: set[str] | None = None
    if robot is not None:
        try:
            q_scene, why = _scene_state(robot, scene_joint_state(data))
        except SceneError as e:  # MoveIt logs a malformed state and loads the scene
            logger.warning("the scene's robot_state is not used: %s", e)
            q_scene, why = None, f"is malformed ({e})"
        all_frames.update(robot_frames(robot, q_scene))
        links = {str(robot.model.frames[i].name) for i in _link_frames(robot)}
        unplaced = {link: why for link in links if link not in all_frames}
    all_frames.update(frames or {})
    in_world = "world" in data
    world = as_mapping("world", data.get("world")) if in_world else data
    prefix = "world." if in_world else ""
    octomap = as_mapping(f"{prefix}octomap", world.get("octomap"))
    inner = as_mapping(f"{prefix}octomap.octomap", octomap.get("octomap"))
    if inner.get("data"):
        raise SceneError(f"{prefix}octomap is not supported; give obstacles as primitives")
    known = _known_frames(data, all_frames, _root_link(robot) if robot is not None else None)
    objects = _collision_objects(
        f"{prefix}collision_objects",
        as_list(f"{prefix}collision_objects", world.get("collision_objects")),
        _Frames(known, set(all_frames), unplaced),
        Path(base_dir),
        package_dirs,
    )
    prims: list[Primitive] = []
    groups: dict[str, list[str]] = {}
    for oid, (T_world_obj, parts) in objects.items():
        names = [oid] if len(parts) == 1 else [f"{oid}/{k}" for k in range(len(parts))]
        groups[oid] = names
        for name, (kind, dims, T_obj_prim) in zip(names, parts, strict=True):
            prims.append(_make(name, kind, dims, T_world_obj @ T_obj_prim))
    return Scene(tuple(prims), _acm(data, groups, links))


def scene_joint_state(data: Mapping[str, Any]) -> dict[str, float]:
    """``{joint: position}`` of a planning scene's ``robot_state.joint_state`` (rad or m).

    Raises:
        SceneError: names and positions of different lengths (MoveIt refuses such a state
            too), a name given twice, a position that is not a finite number.
    """
    state = as_mapping("robot_state", as_mapping("planning scene", data).get("robot_state"))
    return joint_positions("robot_state.joint_state", state.get("joint_state"))


def _scene_state(robot: Robot, values: Mapping[str, float]) -> tuple[np.ndarray | None, str]:
    """The scene's joint state as a full configuration, or ``None`` and why it is unusable.

    ``None`` unless it gives every joint of the robot within limits (then only the links
    fixed to the root are frames).
    """
    grp = robot.groups["all"]
    if not values:
        return None, "gives no joint_state"
    missing = [j for j in grp.joint_names if j not in values]
    if missing:
        return None, f"lacks joints {short(missing)} (give every joint)"
    full = robot.rest_configuration()
    try:
        full[grp.q_indices] = grp.check(
            [values[j] for j in grp.joint_names], "robot_state.joint_state"
        )
    except HarvestPlanError as e:
        return None, f"is not usable: {e}"
    return full, ""


def _pose_msg(T: np.ndarray) -> dict[str, Any]:
    v = np.asarray(pin.SE3ToXYZQUAT(pin.SE3(T[:3, :3], T[:3, 3])), dtype=np.float64)
    keys = ("x", "y", "z")
    return {
        "position": {k: float(v[i]) for i, k in enumerate(keys)},
        "orientation": {k: float(v[3 + i]) for i, k in enumerate((*keys, "w"))},
    }


def _object_msg(obj: Primitive) -> dict[str, Any]:
    ident = _pose_msg(np.eye(4))
    msg: dict[str, Any] = {"id": obj.name, "header": {"frame_id": WORLD_FRAME}}
    msg["pose"] = _pose_msg(obj.pose)
    if isinstance(obj, Mesh):
        mesh = {"vertices": obj.vertices_m.tolist(), "triangles": obj.triangles.tolist()}
        return {**msg, "meshes": [mesh], "mesh_poses": [ident], "operation": 0}
    prims, poses = [], []
    for shape, T in moveit_shapes(obj):  # a capsule: a cylinder and two end spheres
        if isinstance(shape, Sphere):
            prims.append({"type": 2, "dimensions": [shape.radius_m]})
        elif isinstance(shape, Box):
            prims.append({"type": 1, "dimensions": list(shape.size_m)})
        else:
            assert isinstance(shape, Cylinder)
            prims.append({"type": 3, "dimensions": [shape.length_m, shape.radius_m]})
        poses.append(_pose_msg(T))
    return {**msg, "primitives": prims, "primitive_poses": poses, "operation": 0}


def scene_to_moveit_dict(scene: Scene) -> dict[str, Any]:
    """A MoveIt ``PlanningScene`` mapping of ``scene`` (every primitive its own object).

    Capsules become a cylinder plus two spheres (the same solid); read back they are named
    ``name/0`` … ``name/2``. Meshes are written inline as ``[x, y, z]`` and ``[a, b, c]`` lists
    (robowflex's form, which either dialect reads back).

    Raises:
        SceneError: The inline meshes would hold more YAML nodes than the reader accepts
            (:data:`harvest_plan.scene.yaml_input.MAX_EXPANDED_NODES`); such a mesh belongs
            in a mesh file, named by a ``resource``.
    """
    mesh_nodes = {
        o.name: 4 * (len(o.vertices_m) + len(o.triangles))
        for o in scene.objects
        if isinstance(o, Mesh)
    }
    if sum(mesh_nodes.values()) + 100 * len(scene.objects) > MAX_EXPANDED_NODES:
        biggest = max(mesh_nodes, key=mesh_nodes.__getitem__)
        raise SceneError(
            f"the scene's inline meshes need about {sum(mesh_nodes.values()):,} YAML nodes, more "
            f"than the {MAX_EXPANDED_NODES:,} a scene file may hold (largest: {biggest!r}); "
            "write such a mesh to a mesh file and give it as a resource"
        )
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


def load_moveit_scene(
    path: str | Path,
    frames: Mapping[str, Any] | None = None,
    *,
    robot: Robot | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> Scene:
    """Read a MoveIt planning-scene file: YAML, or MoveIt's text geometry if it ends in ``.scene``.

    A YAML file (first document if there are several) is read with
    :func:`harvest_plan.scene.yaml_input.load_yaml` (bounded size, depth and alias expansion,
    UTF-8, no duplicate keys). ``frames``, ``robot`` and ``package_dirs`` as in
    :func:`scene_from_moveit_dict`; relative mesh resources start from the file's folder. A
    ``.scene`` file is read by :func:`harvest_plan.scene.moveit_text.load_moveit_text_scene`
    (every pose in ``world``; ``frames``, ``robot`` and ``package_dirs`` are not used).

    Raises:
        SceneError: unreadable or malformed file; the message names the file and key path (or
            line).
    """
    return _load(path, frames, robot, package_dirs, with_state=False)[0]


def load_moveit_scene_and_state(
    path: str | Path,
    frames: Mapping[str, Any] | None = None,
    *,
    robot: Robot | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> tuple[Scene, dict[str, float]]:
    """:func:`load_moveit_scene`, with the scene's ``robot_state`` joints, from one read.

    The joints are :func:`scene_joint_state`'s (empty for a ``.scene`` file); a query starts
    from them, so a malformed state is an error here (:func:`load_moveit_scene` ignores it).

    Raises:
        SceneError: as :func:`load_moveit_scene`, or a malformed ``robot_state``.
    """
    return _load(path, frames, robot, package_dirs, with_state=True)


def _load(
    path: str | Path,
    frames: Mapping[str, Any] | None,
    robot: Robot | None,
    package_dirs: Sequence[str | Path],
    with_state: bool,
) -> tuple[Scene, dict[str, float]]:
    if isinstance(path, str | os.PathLike) and Path(path).suffix.lower() == SCENE_SUFFIX:
        return load_moveit_text_scene(path), {}
    data = load_yaml(path, what="planning scene")
    try:
        scene = scene_from_moveit_dict(
            data,
            frames=frames,
            robot=robot,
            base_dir=Path(path).parent,
            package_dirs=package_dirs,
        )
        return scene, scene_joint_state(data) if with_state else {}
    except SceneError as e:
        raise SceneError(f"{path}: {e}") from e


def _to_robowflex(node: Any, key: str = "") -> Any:
    """The ROS mapping form rewritten in robowflex's list form (same message)."""
    if isinstance(node, dict):
        if key in ("position", "translation") and set(node) == {"x", "y", "z"}:
            return [node["x"], node["y"], node["z"]]
        if key in ("orientation", "rotation") and set(node) == {"x", "y", "z", "w"}:
            return [node["x"], node["y"], node["z"], node["w"]]
        out = {k: _to_robowflex(v, k) for k, v in node.items()}
        if out.get("header") == {"frame_id": WORLD_FRAME}:
            del out["header"]  # robowflex omits a world header
        if key == "" and "primitives" in out:
            for prim in out["primitives"]:
                prim["type"] = _TYPE_NAMES[int(prim["type"])].lower()
        return out
    if isinstance(node, list):
        if key == "entry_values":
            return [row["enabled"] for row in node]
        return [_to_robowflex(v, "" if key == "collision_objects" else key) for v in node]
    return node


def save_moveit_scene(scene: Scene, path: str | Path, *, dialect: str = "ros") -> None:
    """Write ``scene`` to ``path`` as a MoveIt planning-scene file (atomically).

    Args:
        scene: The scene.
        path: Output file. A ``.scene`` path gets MoveIt's text geometry
            (:func:`harvest_plan.scene.moveit_text.scene_to_moveit_text`), any other YAML.
        dialect: For YAML, ``"ros"`` (message mappings) or ``"robowflex"`` (lists, as
            MotionBenchMaker writes its scene files); both read back with
            :func:`load_moveit_scene`.

    Raises:
        SceneError: an unknown dialect, a dialect other than ``"ros"`` for a ``.scene`` path,
            or a scene the text format cannot hold (allowed contacts).
        InvalidInputError: ``path`` is a folder or lies in a missing folder (the message names
            it; :class:`harvest_plan._io.OutputPathError`).
    """
    if isinstance(path, str | os.PathLike) and Path(path).suffix.lower() == SCENE_SUFFIX:
        if dialect != "ros":
            raise SceneError(
                f"dialect {short(dialect)} is a YAML dialect; {path} is a .scene path, written in "
                "MoveIt's text format"
            )
        save_moveit_text_scene(scene, path)
        return
    data = scene_to_moveit_dict(scene)
    if dialect == "robowflex":
        data = _to_robowflex(data)
        data.pop("is_diff", None)
    elif dialect != "ros":
        raise SceneError(f"dialect must be 'ros' or 'robowflex', got {short(dialect)}")
    text = dump_yaml(data, sort_keys=False, default_flow_style=None)
    write_text_atomic(path, text)
