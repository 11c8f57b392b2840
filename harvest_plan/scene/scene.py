"""Planning scene: primitive obstacles in the ``world`` frame and allowed contacts.

Conventions follow MoveIt's ``shape_msgs/SolidPrimitive``: a :class:`Box` is centred on its
pose with edge lengths ``size_m = (x, y, z)``; a :class:`Cylinder` runs along its local z axis,
centred, ``length_m`` long; a :class:`Sphere` is centred. :class:`Capsule` (not a MoveIt
primitive) is a cylinder of ``length_m`` along local z, centred, capped by two hemispheres of
``radius_m``; its total length is ``length_m + 2 * radius_m``. Every pose is ``T_world_object``
(4×4, metres). All values are validated once, at construction; objects are immutable.

A :class:`Mesh` is a triangle surface given in its own frame (vertices in metres, triangles as
vertex indices), as MoveIt's ``shape_msgs/Mesh``. As in MoveIt (FCL) and Coal, a mesh is its
surface: a robot part wholly inside a closed mesh does not touch it.

``Scene.allowed`` holds ``(object name, robot link name)`` pairs that may touch (for example the
target fruit and the end-effector during insertion). The link name ``"*"`` means every link.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Self, TypeAlias

import numpy as np
import numpy.typing as npt

from harvest_plan._validation import as_array, as_float, as_rigid_transform
from harvest_plan.exceptions import SceneError
from harvest_plan.robot.zero_area import zero_area

logger = logging.getLogger(__name__)

__all__ = [
    "ANY_LINK",
    "Box",
    "Capsule",
    "Cylinder",
    "KIND_BOX",
    "KIND_CAPSULE",
    "KIND_CYLINDER",
    "KIND_MESH",
    "KIND_SPHERE",
    "MAX_MESH_TRIANGLES",
    "Mesh",
    "Primitive",
    "Scene",
    "Sphere",
]

ANY_LINK = "*"
"""Link name in ``Scene.allowed`` that stands for every robot link."""

KIND_SPHERE = 0
KIND_BOX = 1
KIND_CYLINDER = 2
KIND_CAPSULE = 3
KIND_MESH = 4

MAX_MESH_TRIANGLES = 2_000_000
"""Most triangles one :class:`Mesh` may hold (a larger one is refused, not truncated)."""


def _check_pose(name: str, pose: npt.ArrayLike) -> np.ndarray:
    T = as_rigid_transform(f"object {name!r}: pose", pose, error=SceneError)
    T.flags.writeable = False
    return T


def _check_length(name: str, what: str, value: float, allow_zero: bool = False) -> float:
    return as_float(
        f"object {name!r}: {what} (m)", value, low=0.0, low_open=not allow_zero, error=SceneError
    )


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not name or name == ANY_LINK:
        raise SceneError(f"object names must be non-empty strings other than '*', got {name!r}")
    return name


def _pose_from_axis(p0: npt.ArrayLike, p1: npt.ArrayLike) -> tuple[np.ndarray, float]:
    """Pose whose local z runs from ``p0`` to ``p1``, centred between them, and the length."""
    a = np.asarray(p0, dtype=np.float64).reshape(3)
    b = np.asarray(p1, dtype=np.float64).reshape(3)
    d = b - a
    length = float(np.linalg.norm(d))
    if not np.isfinite(length) or length <= 0.0:
        raise SceneError(f"segment end points must differ and be finite, got {a} and {b}")
    z = d / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = 0.5 * (a + b)
    return T, length


class _PrimitiveMixin:
    """Equality over name, dimensions and pose for the array-holding primitives."""

    name: str
    pose: np.ndarray

    def _dims(self) -> tuple[float, ...]:
        raise NotImplementedError

    @property
    def position(self) -> np.ndarray:
        """(3,) object centre in ``world``, m."""
        return self.pose[:3, 3].copy()

    def translated(self, offset_m: npt.ArrayLike, name: str | None = None) -> Self:
        """This object moved by ``offset_m`` ((3,) in ``world``, m), renamed ``name`` if given.

        Cheap (no re-validation of the pose: a translation keeps it rigid), for scenes of
        many moved copies.

        Raises:
            SceneError: If the offset is not three finite numbers or the name is invalid.
        """
        off = np.asarray(offset_m, dtype=np.float64).reshape(-1)
        if off.shape != (3,) or not np.isfinite(off).all():
            raise SceneError(f"object {self.name!r}: offset must be 3 finite numbers, got {off}")
        T = self.pose.copy()
        T[:3, 3] += off
        return self._with_pose(T, self.name if name is None else _check_name(name))

    def placed(self, name: str, pose: npt.ArrayLike) -> Self:
        """This shape named ``name`` at ``pose`` ((4, 4) ``T_world_object``, m).

        The name and pose are checked, the shape is not again (it was at construction): for
        a mesh read once and placed.

        Raises:
            SceneError: An invalid name or a pose that is not a finite rigid transform.
        """
        return self._with_pose(_check_pose(name, pose), _check_name(name))

    def _with_pose(self, T: np.ndarray, name: str) -> Self:
        """A copy at rigid pose ``T`` (made read-only) named ``name``, as ``copy.copy`` would.

        Without copy's generic protocol: these classes are frozen and have no slots.
        """
        T.flags.writeable = False
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out.__dict__["pose"] = T
        out.__dict__["name"] = name
        return out

    def translated_copies(self, offsets_m: npt.ArrayLike, names: Iterable[str]) -> list[Self]:
        """Copies moved by each row of ``offsets_m`` ((k, 3) in ``world``, m), named ``names``.

        What :meth:`translated` gives per row (same poses bit for bit), the offsets checked
        once for all.

        Raises:
            SceneError: If the offsets are not (k, 3) finite numbers, ``names`` does not
                give one valid name per row.
        """
        offs = np.asarray(offsets_m, dtype=np.float64)
        if offs.ndim != 2 or offs.shape[1] != 3 or not np.isfinite(offs).all():
            raise SceneError(
                f"object {self.name!r}: offsets must be (k, 3) finite numbers, got shape "
                f"{offs.shape}"
            )
        labels = [_check_name(n) for n in names]
        if len(labels) != len(offs):
            raise SceneError(f"object {self.name!r}: {len(offs)} offsets but {len(labels)} names")
        poses = np.repeat(self.pose[None], len(offs), axis=0)
        poses[:, :3, 3] += offs
        # each copy its own array (a view into poses would share one base)
        return [self._with_pose(T.copy(), label) for T, label in zip(poses, labels, strict=True)]

    def __eq__(self, other: object) -> bool:
        return (
            type(self) is type(other)
            and self.name == other.name
            and self._dims() == other._dims()
            and bool(np.array_equal(self.pose, other.pose))
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Sphere(_PrimitiveMixin):
    """Sphere centred on its pose.

    Attributes:
        name: Unique object name in its scene.
        radius_m: Radius, m (> 0).
        pose: (4, 4) ``T_world_object``; only the translation matters.
    """

    name: str
    radius_m: float
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _check_name(self.name))
        object.__setattr__(self, "radius_m", _check_length(self.name, "radius_m", self.radius_m))
        object.__setattr__(self, "pose", _check_pose(self.name, self.pose))

    @classmethod
    def at(cls, name: str, centre: npt.ArrayLike, radius_m: float) -> Sphere:
        """Sphere of ``radius_m`` at ``centre`` ((3,) in ``world``, m)."""
        T = np.eye(4)
        T[:3, 3] = np.asarray(centre, dtype=np.float64).reshape(3)
        return cls(name, radius_m, T)

    def _dims(self) -> tuple[float, ...]:
        return (self.radius_m,)


@dataclass(frozen=True, eq=False)
class Box(_PrimitiveMixin):
    """Box centred on its pose.

    Attributes:
        name: Unique object name in its scene.
        size_m: Edge lengths along the box's local x, y, z, m (each > 0).
        pose: (4, 4) ``T_world_object``.
    """

    name: str
    size_m: tuple[float, float, float]
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _check_name(self.name))
        size = as_array(f"object {self.name!r}: size_m", self.size_m, (3,), error=SceneError)
        checked = tuple(_check_length(self.name, "size_m", s) for s in size.tolist())
        object.__setattr__(self, "size_m", checked)
        object.__setattr__(self, "pose", _check_pose(self.name, self.pose))

    def _dims(self) -> tuple[float, ...]:
        return self.size_m


@dataclass(frozen=True, eq=False)
class _AxialPrimitive(_PrimitiveMixin):
    """Shared fields and checks of the shapes defined by a radius and a length along local z."""

    name: str
    radius_m: float
    length_m: float
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))

    _zero_length_ok: ClassVar[bool] = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _check_name(self.name))
        object.__setattr__(self, "radius_m", _check_length(self.name, "radius_m", self.radius_m))
        length = _check_length(
            self.name, "length_m", self.length_m, allow_zero=self._zero_length_ok
        )
        object.__setattr__(self, "length_m", length)
        object.__setattr__(self, "pose", _check_pose(self.name, self.pose))

    @classmethod
    def between(cls, name: str, p0: npt.ArrayLike, p1: npt.ArrayLike, radius_m: float) -> Self:
        """The shape whose axis runs from ``p0`` to ``p1`` ((3,) in ``world``, m)."""
        T, length = _pose_from_axis(p0, p1)
        return cls(name, radius_m, length, T)

    def _dims(self) -> tuple[float, ...]:
        return (self.radius_m, self.length_m)


@dataclass(frozen=True, eq=False)
class Cylinder(_AxialPrimitive):
    """Cylinder along its local z axis, centred on its pose.

    Attributes:
        name: Unique object name in its scene.
        radius_m: Radius, m (> 0).
        length_m: Length along local z, m (> 0).
        pose: (4, 4) ``T_world_object``.
    """


@dataclass(frozen=True, eq=False)
class Capsule(_AxialPrimitive):
    """Capsule: segment along local z of ``length_m``, centred, swept by a ball of ``radius_m``.

    Attributes:
        name: Unique object name in its scene.
        radius_m: Radius, m (> 0).
        length_m: Length of the cylindrical part (the segment), m (>= 0).
        pose: (4, 4) ``T_world_object``.
    """

    _zero_length_ok: ClassVar[bool] = True


@dataclass(frozen=True, eq=False)
class Mesh(_PrimitiveMixin):
    """Triangle mesh (its surface), given in its own frame and placed by its pose.

    Attributes:
        name: Unique object name in its scene.
        vertices_m: (n, 3) vertex positions in the object's frame, m (read-only float64).
        triangles: (m, 3) vertex indices of each triangle, 0 <= index < n (read-only int32);
            1 <= m <= :data:`MAX_MESH_TRIANGLES`, and at least one triangle has an area;
            triangles of zero area are dropped (logged).
        pose: (4, 4) ``T_world_object``.
    """

    name: str
    vertices_m: np.ndarray
    triangles: np.ndarray
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        name = _check_name(self.name)
        object.__setattr__(self, "name", name)
        V = as_array(f"object {name!r}: vertices_m", self.vertices_m, (None, 3), error=SceneError)
        raw = as_array(f"object {name!r}: triangles", self.triangles, (None, 3), error=SceneError)
        if len(raw) == 0:
            raise SceneError(f"object {name!r}: a mesh needs at least one triangle")
        if len(raw) > MAX_MESH_TRIANGLES:
            raise SceneError(
                f"object {name!r}: {len(raw)} triangles, more than MAX_MESH_TRIANGLES = "
                f"{MAX_MESH_TRIANGLES}; simplify the mesh"
            )
        if not np.array_equal(raw, np.round(raw)):
            raise SceneError(f"object {name!r}: triangles must hold integer vertex indices")
        if raw.min() < 0 or raw.max() >= len(V):
            bad = int(raw.min()) if raw.min() < 0 else int(raw.max())
            raise SceneError(
                f"object {name!r}: triangle vertex index {bad} outside [0, {len(V)}) "
                f"({len(V)} vertices)"
            )
        T = raw.astype(np.int32)
        zero = zero_area(V, T)
        if zero.all():
            raise SceneError(f"object {name!r}: every triangle of the mesh has zero area")
        if zero.any():  # see harvest_plan.robot.zero_area: Coal would call them colliding
            logger.warning(
                "object %r: dropped %d zero-area triangle(s) of %d from the mesh",
                name,
                int(zero.sum()),
                len(T),
            )
            T = np.ascontiguousarray(T[~zero])
        V.flags.writeable = False
        T.flags.writeable = False
        object.__setattr__(self, "vertices_m", V)
        object.__setattr__(self, "triangles", T)
        object.__setattr__(self, "pose", _check_pose(name, self.pose))

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the ball about the object's origin that holds every vertex, m."""
        return float(np.linalg.norm(self.vertices_m, axis=1).max())

    def _dims(self) -> tuple[float, ...]:
        return (float(len(self.vertices_m)), float(len(self.triangles)))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Mesh)
            and super().__eq__(other)
            and bool(np.array_equal(self.vertices_m, other.vertices_m))
            and bool(np.array_equal(self.triangles, other.triangles))
        )

    __hash__ = None


Primitive: TypeAlias = Sphere | Box | Cylinder | Capsule | Mesh
_OBJECT_TYPES = (Sphere, Box, Cylinder, Capsule, Mesh)


def coal_shape(obj: Primitive) -> Any:
    """The Coal collision shape of a primitive, in the primitive's own frame (m)."""
    import coal

    if isinstance(obj, Sphere):
        return coal.Sphere(obj.radius_m)
    if isinstance(obj, Box):
        return coal.Box(*obj.size_m)
    if isinstance(obj, Cylinder):
        return coal.Cylinder(obj.radius_m, obj.length_m)
    if isinstance(obj, Mesh):
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(obj.triangles), len(obj.vertices_m))
        bvh.addVertices(np.ascontiguousarray(obj.vertices_m))
        bvh.addTriangles(np.ascontiguousarray(obj.triangles))
        bvh.endModel()
        return bvh
    return coal.Capsule(obj.radius_m, obj.length_m)


def _check_allowed(pairs: Iterable[tuple[str, str]], names: set[str]) -> frozenset[tuple[str, str]]:
    out = set()
    for pair in pairs:
        if not (isinstance(pair, tuple | list) and len(pair) == 2):
            raise SceneError(f"allowed entries are (object name, link name) pairs, got {pair!r}")
        obj, link = str(pair[0]), str(pair[1])
        if obj not in names:
            raise SceneError(
                f"allowed entry {pair!r} names object {obj!r}, which is not in the scene; "
                f"objects: {sorted(names)[:20]}"
            )
        if not link:
            raise SceneError(f"allowed entry {pair!r} has an empty link name")
        out.add((obj, link))
    return frozenset(out)


@dataclass(frozen=True)
class Scene:
    """Obstacles in the ``world`` frame plus allowed (object, link) contacts.

    Attributes:
        objects: The primitives, names unique.
        allowed: ``(object name, robot link name)`` pairs that may touch; link ``"*"`` = any link.
    """

    objects: tuple[Primitive, ...] = ()
    allowed: frozenset[tuple[str, str]] = frozenset()

    def __post_init__(self) -> None:
        given: Any = self.objects
        if isinstance(given, _OBJECT_TYPES):
            raise SceneError(
                f"Scene takes an iterable of objects, got a single {type(given).__name__} "
                f"{given.name!r}; wrap it: Scene([obj])"
            )
        if isinstance(given, str | bytes | Mapping) or not isinstance(given, Iterable):
            raise SceneError(
                "Scene takes an iterable of objects (Sphere, Box, Cylinder, Capsule, Mesh), got "
                f"{type(given).__name__}"
            )
        objects = tuple(given)
        seen: set[str] = set()
        for obj in objects:
            if not isinstance(obj, _OBJECT_TYPES):
                raise SceneError(
                    f"scene objects must be Sphere, Box, Cylinder, Capsule or Mesh, got {type(obj)}"
                )
            if obj.name in seen:
                raise SceneError(f"duplicate object name {obj.name!r}; names must be unique")
            seen.add(obj.name)
        object.__setattr__(self, "objects", objects)
        object.__setattr__(self, "allowed", _check_allowed(self.allowed, seen))

    def __len__(self) -> int:
        return len(self.objects)

    @property
    def names(self) -> list[str]:
        """Object names in scene order."""
        return [o.name for o in self.objects]

    def get(self, name: str) -> Primitive:
        """The object called ``name``; raises :class:`SceneError` if absent."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise SceneError(f"no object named {name!r}; objects: {self.names[:20]}")

    def with_objects(self, objects: Iterable[Primitive]) -> Scene:
        """A new scene with ``objects`` appended (names must stay unique)."""
        return Scene(self.objects + tuple(objects), self.allowed)

    def with_allowed(self, pairs: Iterable[tuple[str, str]]) -> Scene:
        """A new scene that also allows the given ``(object name, link name)`` contacts."""
        return Scene(self.objects, self.allowed | frozenset((str(a), str(b)) for a, b in pairs))

    def without(self, names: Iterable[str]) -> Scene:
        """A new scene without the named objects (and their allowed entries).

        A name ``"tree"`` also removes the shapes ``"tree/0"``, ``"tree/1"``, … that a
        multi-shape MoveIt object was split into (an object named ``"tree/a"`` stays).

        Raises:
            SceneError: If a name matches no object (a typo would otherwise pass silently).
        """
        drop = set(names)
        keep: list[Primitive] = []
        matched: set[str] = set()
        for obj in self.objects:
            stem, _, index = obj.name.rpartition("/")
            base = stem if stem and index.isdigit() else None
            if obj.name in drop:
                matched.add(obj.name)
            elif base is not None and base in drop:
                matched.add(base)
            else:
                keep.append(obj)
        missing = drop - matched
        if missing:
            raise SceneError(f"cannot remove {sorted(missing)}: no such objects in the scene")
        kept = {o.name for o in keep}
        return Scene(tuple(keep), frozenset(p for p in self.allowed if p[0] in kept))

    def allowed_pairs(self, link_names: Iterable[str]) -> list[tuple[str, str]]:
        """Allowed ``(object, link)`` pairs with ``"*"`` expanded over ``link_names``, sorted."""
        links = list(link_names)
        out: set[tuple[str, str]] = set()
        for obj, link in self.allowed:
            if link == ANY_LINK:
                out.update((obj, name) for name in links)
            else:
                out.add((obj, link))
        return sorted(out)

    def to_arrays(self) -> dict[str, Any]:
        """Plain arrays for the compiled core.

        Returns:
            ``kind`` (n,) int32 (0 sphere, 1 box, 2 cylinder, 3 capsule, 4 mesh); ``size``
            (n, 3) float64 (sphere ``r, 0, 0``; box ``x, y, z``; cylinder/capsule
            ``r, length, 0``; mesh zeros, m); ``pose`` (n, 4, 4) float64 ``T_world_object``;
            ``names`` list[str]; ``meshes`` ``[(index, vertices (k, 3) float64 m,
            triangles (t, 3) int32)]`` for the meshes, in scene order.
        """
        n = len(self.objects)
        kinds: list[int] = []
        sizes: list[tuple[float, float, float]] = []
        meshes: list[tuple[int, np.ndarray, np.ndarray]] = []
        for i, obj in enumerate(self.objects):
            if isinstance(obj, Mesh):
                kinds.append(KIND_MESH)
                sizes.append((0.0, 0.0, 0.0))
                meshes.append((i, obj.vertices_m, obj.triangles))
            elif isinstance(obj, Sphere):
                kinds.append(KIND_SPHERE)
                sizes.append((obj.radius_m, 0.0, 0.0))
            elif isinstance(obj, Box):
                kinds.append(KIND_BOX)
                sizes.append(obj.size_m)
            else:
                kinds.append(KIND_CYLINDER if isinstance(obj, Cylinder) else KIND_CAPSULE)
                sizes.append((obj.radius_m, obj.length_m, 0.0))
        kind = np.array(kinds, dtype=np.int32).reshape(n)
        size = np.array(sizes, dtype=np.float64).reshape(n, 3)
        pose = np.array([obj.pose for obj in self.objects], dtype=np.float64).reshape(n, 4, 4)
        return {"kind": kind, "size": size, "pose": pose, "names": self.names, "meshes": meshes}

    def to_geometry_objects(self) -> list[Any]:
        """Pinocchio ``GeometryObject`` per object (Coal shapes on the universe joint), in order.

        For Python-side checks: add them to a ``pin.GeometryModel`` together with the robot's.
        """
        import pinocchio as pin

        out = []
        for obj in self.objects:
            placement = pin.SE3(obj.pose[:3, :3].copy(), obj.pose[:3, 3].copy())
            out.append(pin.GeometryObject(obj.name, 0, 0, placement, coal_shape(obj)))
        return out

    def to_coal(self) -> list[tuple[str, Any, Any]]:
        """``(name, coal shape, coal.Transform3s pose in world)`` per object, in order."""
        import coal

        return [
            (o.name, coal_shape(o), coal.Transform3s(o.pose[:3, :3].copy(), o.pose[:3, 3].copy()))
            for o in self.objects
        ]
