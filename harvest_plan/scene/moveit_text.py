"""Read and write MoveIt's plain-text scene geometry (``.scene`` files) as a `Scene`.

This is the format of MoveIt's ``PlanningScene::saveGeometryToStream`` and
``loadGeometryFromStream`` (RViz's "Export" / "Import" of scene geometry, and the scene files
of MoveIt's benchmark resources). Values are separated by white space; the layout MoveIt
writes is::

    kitchen                      the scene's name (the whole first line)
    * table                      an object: a "*" marker, then its id (the rest of the line)
    0 0.5 0.7                    the object's position x y z, m         (newer format only)
    0 0 0 1                      its orientation as a quaternion x y z w (newer format only)
    2                            the number of shapes; then, for each shape:
    box                          its type: box | sphere | cylinder | mesh
    1.2 0.8 0.04                 box: sizes x y z; sphere: radius; cylinder: radius length;
                                 mesh: V T, then V vertices "x y z", then T triangles "i j k"
    0 0 0.35                     the shape's position in the object frame
    0 0 0 1                      the shape's orientation (x y z w)
    0 0 0 0                      a colour r g b a (read, not used)
    ...                          (the second shape)
    0                            the number of subframes, each a name and a pose (newer only)
    .                            the end of the scene

Rules:

* **Versions.** Older MoveIt releases wrote neither the object pose nor the subframes. As in
  MoveIt, the line after the first object's id decides: three numbers (a position) mean the
  newer format, one count the older. In the older format the shapes' poses are in ``world``.
* **Frame.** Every pose is in the planning frame, read as ``world``; a shape's pose in
  ``world`` is ``T_world_object @ T_object_shape``. Quaternions follow
  :func:`harvest_plan.scene.moveit_fields.quaternion` (norm within 1e-2 of 1, normalised).
* **Shapes.** Cones and planes are refused (as by the YAML reader); subframes and colours are
  read and dropped: neither changes the geometry. A mesh is its surface, as in MoveIt.
* **Ids.** An object with one shape keeps its id as name; with k > 1 its shapes are ``id/0``
  ... ``id/k-1``, as :mod:`harvest_plan.scene.moveit_io` names them. An id given again with
  shapes replaces the earlier object (MoveIt removes it first); given again with none, it
  moves the earlier object to the new pose.
* **Numbers** are decimal (``1e-3`` and ``.5`` included, as C++ streams read them) within
  ±1e6 (:data:`~harvest_plan.scene.moveit_fields.MAX_COORDINATE`); NaN, infinities, a
  count that is not a whole number and a file that ends before the ``.``
  marker are refused. Anything after the ``.`` marker is ignored, as MoveIt does, with a
  warning.
* **Errors** are :class:`~harvest_plan.exceptions.SceneError` and name the line, the object
  and what was expected there.

The writer writes the newer format: every object of the scene as one object of one shape
(a capsule as a cylinder and two spheres, as the YAML writer does), numbers as Python's
shortest round-trip decimals. The format has no allowed-contact matrix, so a scene with
allowed pairs is refused there; write it as YAML.
"""

from __future__ import annotations

import bisect
import logging
import re
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from harvest_plan._io import write_text_atomic
from harvest_plan._validation import DECIMAL_NUMBER, plural, short
from harvest_plan.exceptions import SceneError
from harvest_plan.scene.moveit_fields import MAX_COORDINATE, quaternion
from harvest_plan.scene.scene import (
    MAX_MESH_TRIANGLES,
    Box,
    Capsule,
    Cylinder,
    Mesh,
    Primitive,
    Scene,
    Sphere,
)
from harvest_plan.scene.yaml_input import bounded_text, read_input_file

__all__ = [
    "SCENE_SUFFIX",
    "load_moveit_text_scene",
    "moveit_shapes",
    "save_moveit_text_scene",
    "scene_from_moveit_text",
    "scene_to_moveit_text",
]

logger = logging.getLogger(__name__)

SCENE_SUFFIX = ".scene"
"""File suffix of MoveIt's text scene geometry."""

_NOT_NUMERIC = re.compile(r"[^0-9eE+\-.\s]")
_COUNT = re.compile(r"\+?[0-9]+")
_SHAPES = ("box", "sphere", "cylinder", "mesh")
_REFUSED_SHAPES = {
    "cone": "cones are not supported; give a cylinder or a mesh",
    "plane": "planes are not supported (an infinite plane has no bounded form here); give a "
    "thin box",
}


class _Tokens:
    """The file's white-space separated values after its first line, with their lines."""

    def __init__(self, lines: list[str]) -> None:
        self.items: list[str] = []
        self.starts: list[int] = []  # index in items of each line's first value
        self.rest: dict[int, str] = {}  # a "*" marker's index -> the rest of its line
        for line in lines:
            self.starts.append(len(self.items))
            if "*" not in line:
                self.items.extend(line.split())
                continue
            for m in re.finditer(r"\S+", line):
                self.items.append(m.group())
                if m.group() == "*":
                    self.rest[len(self.items) - 1] = line[m.end() :].strip()
                    break
        self.pos = 0

    def line(self, index: int | None = None) -> int:
        """1-based line of the file (its first line is the name) holding value ``index``."""
        i = self.pos if index is None else index
        return bisect.bisect_right(self.starts, min(i, len(self.items))) + 1

    def error(self, message: str, index: int | None = None) -> SceneError:
        if (self.pos if index is None else index) >= len(self.items):
            return SceneError(f"the file ends where {message}")
        return SceneError(f"line {self.line(index)}: {message}")

    def take(self, n: int, what: str) -> list[str]:
        if n > len(self.items) - self.pos:
            raise self.error(f"{what} was expected ({plural(n, 'value')})", len(self.items))
        out = self.items[self.pos : self.pos + n]
        self.pos += n
        return out

    def word(self, what: str) -> str:
        return self.take(1, what)[0]

    def count(self, what: str, limit: int) -> int:
        start = self.pos
        tok = self.word(what)
        if not _COUNT.fullmatch(tok):
            raise self.error(f"{what} must be a whole number >= 0, got {short(tok)}", start)
        n = int(tok)
        if n > limit:
            raise self.error(f"{what} is {n:,}, more than the limit of {limit:,}", start)
        return n

    def numbers(self, n: int, what: str) -> np.ndarray:
        """(n,) finite floats; one vectorised conversion, then the strict grammar checked."""
        start = self.pos
        toks = self.take(n, what)
        bad = _NOT_NUMERIC.search(" ".join(toks)) is not None
        values = np.zeros(n)
        if not bad:
            try:
                values = np.array(toks, dtype=np.float64)
            except ValueError:
                bad = True
        if bad or not np.isfinite(values).all():
            k = next(
                k
                for k, t in enumerate(toks)
                if not DECIMAL_NUMBER.fullmatch(t) or not np.isfinite(float(t))
            )
            raise self.error(
                f"{what}: value {k + 1} of {n} is {short(toks[k])}, not a finite decimal number",
                start + k,
            )
        if n and np.abs(values).max() > MAX_COORDINATE:
            k = int(np.argmax(np.abs(values)))
            raise self.error(
                f"{what}: value {k + 1} of {n} is {short(toks[k])}, beyond "
                f"±{MAX_COORDINATE:g} (m); a planning scene spans metres",
                start + k,
            )
        return values

    def pose(self, of: str) -> np.ndarray:
        """4x4 from "x y z" then "qx qy qz qw" (``of``: whose pose, for messages)."""
        start = self.pos
        xyz = self.numbers(3, f"the position (x y z) of {of}")
        quat = self.numbers(4, f"the orientation (qx qy qz qw) of {of}")
        q = quaternion(f"line {self.line(start + 3)}: the orientation of {of}", quat.tolist())
        return np.asarray(pin.XYZQUATToSE3(np.concatenate([xyz, q])).homogeneous)


def _shape(tokens: _Tokens, oid: str) -> Primitive:
    """One shape (its type, sizes and pose in the object frame), named ``oid`` for now."""
    label = f"object {short(oid)}"
    start = tokens.pos
    kind = tokens.word(f"the type of a shape of {label}")
    if kind in _REFUSED_SHAPES:
        raise tokens.error(f"{label}: {_REFUSED_SHAPES[kind]}", start)
    if kind not in _SHAPES:
        raise tokens.error(
            f"{label}: unknown shape type {short(kind)}; MoveIt's types are box, sphere, "
            "cylinder and mesh",
            start,
        )
    try:
        if kind == "mesh":
            n_v = tokens.count(f"the vertex count of the mesh of {label}", 3 * MAX_MESH_TRIANGLES)
            n_t = tokens.count(f"the triangle count of the mesh of {label}", MAX_MESH_TRIANGLES)
            V = tokens.numbers(3 * n_v, f"the {n_v} vertices of the mesh of {label}")
            where = f"the {n_t} triangles of the mesh of {label}"
            T_start = tokens.pos
            raw = tokens.take(3 * n_t, where)
            if not all(_COUNT.fullmatch(t) for t in raw):
                k = next(k for k, t in enumerate(raw) if not _COUNT.fullmatch(t))
                raise tokens.error(
                    f"{where}: index {short(raw[k])} is not a whole number >= 0", T_start + k
                )
            try:
                tri = np.array(raw, dtype=np.int64).reshape(-1, 3)
            except OverflowError as e:
                raise tokens.error(
                    f"{where}: an index is larger than any vertex count", T_start
                ) from e
            dims: tuple[Any, ...] = (V.reshape(-1, 3), tri)
        else:
            n_dims = {"box": 3, "sphere": 1, "cylinder": 2}[kind]
            dims = tuple(tokens.numbers(n_dims, f"the sizes of the {kind} of {label}").tolist())
        T = tokens.pose(f"the {kind} of {label}")
        tokens.numbers(4, f"the colour (r g b a) of the {kind} of {label}")
        if kind == "box":
            return Box(oid, (dims[0], dims[1], dims[2]), T)
        if kind == "sphere":
            return Sphere(oid, dims[0], T)
        if kind == "cylinder":
            return Cylinder(oid, radius_m=dims[0], length_m=dims[1], pose=T)
        return Mesh(oid, dims[0], dims[1], T)
    except SceneError as e:
        text = str(e)
        if text.startswith(("line ", "the file ends")):
            raise
        raise tokens.error(f"the {kind}: {text}", start) from e


def _is_newer_format(tokens: _Tokens) -> bool:
    """MoveIt's rule: the line after the first object's id holds a space (a position)."""
    first = min(tokens.rest, default=None)
    if first is None or first + 1 >= len(tokens.items):
        return True
    k = tokens.line(first + 1) - 2  # index of that line in tokens.starts
    end = tokens.starts[k + 1] if k + 1 < len(tokens.starts) else len(tokens.items)
    return end - tokens.starts[k] > 1


def scene_from_moveit_text(text: str | bytes, *, source: str = "scene text") -> Scene:
    """Build a :class:`Scene` from MoveIt's text scene geometry (layout: module docstring).

    Args:
        text: The file's contents (bytes are decoded as UTF-8; a byte-order mark is allowed).
        source: What to call the input in messages.

    Raises:
        SceneError: Anything malformed or unsupported; the message names the line.
    """
    body = bounded_text(text, source=source)
    lines = body.splitlines()
    if not lines or not body.strip():
        raise SceneError(f"{source}: empty scene file (MoveIt's first line is the scene's name)")
    if lines[0].split()[:1] == ["*"]:
        raise SceneError(
            f"{source}: line 1 must be the scene's name, but it starts an object "
            f"({short(lines[0])}); add a line with the name first"
        )
    tokens = _Tokens(lines[1:])
    newer = _is_newer_format(tokens)
    objects: dict[str, tuple[np.ndarray, list[Primitive]]] = {}
    try:
        while True:
            start = tokens.pos
            marker = tokens.word("an object ('*' and its id) or the end marker '.'")
            if marker == ".":
                break
            if marker != "*":
                raise tokens.error(
                    f"expected an object ('*' and its id) or the end marker '.', got "
                    f"{short(marker)}",
                    start,
                )
            oid = tokens.rest.get(start, "")
            if not oid:
                raise tokens.error("an object without an id ('*' alone on its line)", start)
            label = f"object {short(oid)}"
            T_obj = tokens.pose(label) if newer else np.eye(4)
            n = tokens.count(f"the shape count of {label}", len(tokens.items))
            shapes = [_shape(tokens, oid) for _ in range(n)]
            if newer:
                for _ in range(tokens.count(f"the subframe count of {label}", len(tokens.items))):
                    sub = tokens.word(f"a subframe name of {label}")
                    tokens.pose(f"subframe {short(sub)} of {label}")
            if shapes:
                objects.pop(oid, None)  # MoveIt removes an object read again, then adds it
                objects[oid] = (T_obj, shapes)
            elif oid in objects:
                objects[oid] = (T_obj, objects[oid][1])
            else:
                logger.warning(
                    "%s: line %d: %s has no shapes; skipped", source, tokens.line(start), label
                )
    except SceneError as e:
        raise SceneError(f"{source}: {e}") from e
    if tokens.pos < len(tokens.items):
        logger.warning(
            "%s: line %d: text after the end marker '.' ignored (as MoveIt does)",
            source,
            tokens.line(),
        )
    prims: list[Primitive] = []
    for oid, (T_obj, shapes) in objects.items():
        names = [oid] if len(shapes) == 1 else [f"{oid}/{k}" for k in range(len(shapes))]
        prims.extend(s.placed(name, T_obj @ s.pose) for name, s in zip(names, shapes, strict=True))
    try:
        return Scene(tuple(prims))
    except SceneError as e:
        raise SceneError(f"{source}: {e}") from e


def load_moveit_text_scene(path: str | Path) -> Scene:
    """Read a MoveIt ``.scene`` file (bounded like the YAML reader: 64 MiB, UTF-8).

    Raises:
        SceneError: An unreadable or malformed file; the message names the file and line.
    """
    data = read_input_file(path, what="planning scene")
    return scene_from_moveit_text(data, source=str(Path(path)))


def _number(x: float) -> str:
    return repr(float(x))


def _pose_lines(T: np.ndarray) -> list[str]:
    v = np.asarray(pin.SE3ToXYZQUAT(pin.SE3(T[:3, :3], T[:3, 3])), dtype=np.float64)
    return [" ".join(map(_number, v[:3])), " ".join(map(_number, v[3:]))]


def _shape_lines(obj: Primitive, T_obj_shape: np.ndarray) -> list[str]:
    if isinstance(obj, Box):
        head = ["box", " ".join(map(_number, obj.size_m))]
    elif isinstance(obj, Sphere):
        head = ["sphere", _number(obj.radius_m)]
    elif isinstance(obj, Cylinder):
        head = ["cylinder", f"{_number(obj.radius_m)} {_number(obj.length_m)}"]
    else:
        assert isinstance(obj, Mesh)
        head = ["mesh", f"{len(obj.vertices_m)} {len(obj.triangles)}"]
        head += [" ".join(map(_number, v)) for v in obj.vertices_m]
        head += [" ".join(map(str, t)) for t in obj.triangles.tolist()]
    return [*head, *_pose_lines(T_obj_shape), "0 0 0 0"]


def moveit_shapes(obj: Primitive) -> list[tuple[Primitive, np.ndarray]]:
    """``obj`` as MoveIt shapes, each with its pose in ``obj``'s frame (both writers use it).

    Itself, or for a capsule (MoveIt has none) its exact union: a cylinder and two end
    spheres, one sphere if it has no length.
    """
    if not isinstance(obj, Capsule):
        return [(obj, np.eye(4))]
    out: list[tuple[Primitive, np.ndarray]] = []
    if obj.length_m > 0.0:
        out.append((Cylinder("c", radius_m=obj.radius_m, length_m=obj.length_m), np.eye(4)))
    for sign in (-1.0, 1.0) if obj.length_m > 0.0 else (0.0,):
        T = np.eye(4)
        T[2, 3] = sign * 0.5 * obj.length_m
        out.append((Sphere("s", obj.radius_m), T))
    return out


def scene_to_moveit_text(scene: Scene, *, name: str = "harvest_plan") -> str:
    """``scene`` as MoveIt's text scene geometry (newer format; rules: module docstring).

    Raises:
        SceneError: The scene allows contacts (the format cannot hold them), an object name
            that would not read back (a line break, or space at either end), or a scene name
            with a line break.
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"scene must be a Scene, got {type(scene).__name__}")
    if not isinstance(name, str) or "\n" in name or "\r" in name:
        raise SceneError(f"the scene name must be one line of text, got {short(name)}")
    if scene.allowed:
        raise SceneError(
            f"the scene allows {len(scene.allowed)} contacts (e.g. "
            f"{short(sorted(scene.allowed)[0])}), which MoveIt's text format cannot hold; save it "
            "as YAML (save_moveit_scene to a .yaml path)"
        )
    out = [name]
    for obj in scene.objects:
        if obj.name != obj.name.strip() or len(obj.name.splitlines()) != 1:
            raise SceneError(
                f"object name {short(obj.name)} would not read back from a .scene file (a line "
                "break, or white space at either end); rename it or save the scene as YAML"
            )
        shapes = moveit_shapes(obj)
        out += [f"* {obj.name}", *_pose_lines(obj.pose), str(len(shapes))]
        for shape, T in shapes:
            out += _shape_lines(shape, T)
        out.append("0")
    out.append(".")
    return "\n".join(out) + "\n"


def save_moveit_text_scene(scene: Scene, path: str | Path, *, name: str = "harvest_plan") -> None:
    """Write ``scene`` to ``path`` as a MoveIt ``.scene`` file (atomically).

    Raises:
        SceneError: As :func:`scene_to_moveit_text`.
        InvalidInputError: ``path`` is a folder or lies in a missing folder.
    """
    write_text_atomic(path, scene_to_moveit_text(scene, name=name))
