"""Conservative capsule model of a robot's collision meshes (the ``fast`` collision model).

Every mesh link gets ``per_link`` capsules that hold every triangle of its collision meshes
(fitting in :mod:`harvest_plan.collision.capsule_fit`); non-mesh collision geometry (URDF boxes,
cylinders, spheres: the body, the arm platform, the end-effector) is kept exactly as
:class:`LinkPrimitive`. So a pair of links whose fast geometry does not touch has meshes that
do not touch: the fast model never says "free" where the exact model says "collision".

Mesh-confirmed pairs. Links of one arm often pass millimetres from each other (the UR5's upper
arm 5–18 mm above its base plate); no conservative wrap resolves that, and such a pair would
collide in most configurations although the meshes touch in only a few percent (measured: wraps
52–100 %, meshes 5 % for the UR5 base–upper arm). Disabling such a pair is unsafe (19 false
"free" in 2,000 samples when tried), so
:attr:`CapsuleModel.exact_link_pairs` lists the robot pairs whose wrap overlap must be
**confirmed with the exact meshes**: a state is in collision for such a pair only if its fast
geometry overlaps *and* its meshes collide. They are chosen by sampling (pairs whose wraps
overlap in more than ``exact_pair_threshold`` of 400 seeded configurations beyond the meshes'
own contact rate); the choice affects speed and free rate, never safety.

Python-side checks with either model: :class:`harvest_plan.collision.checker.CollisionChecker`.

Fits are cached as JSON keyed by a hash of the URDF text, the mesh vertices and the fit
settings: ``urdf/capsules/`` of the repository (committed for the shipped robot) is read
first, then ``cache_dir`` (default :func:`default_cache_dir`, overridable with
``$HARVEST_PLAN_CACHE_DIR``), where new fits are written; the first fit of a robot logs a
line and shows a progress bar (tqdm, on a terminal).
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan.collision.capsule_fit import (
    T_link_geometry,
    fit_link_capsules,
    link_mesh_points,
    mesh_vertex_bytes,
)
from harvest_plan.exceptions import InvalidInputError, RobotModelError
from harvest_plan.paths import urdf_dir
from harvest_plan.robot.robot import Robot, frame_index
from harvest_plan.scene.scene import (
    KIND_BOX,
    KIND_CAPSULE,
    KIND_CYLINDER,
    KIND_SPHERE,
)

__all__ = [
    "CapsuleModel",
    "LinkCapsule",
    "LinkPrimitive",
    "default_cache_dir",
    "fit_capsules",
]

logger = logging.getLogger(__name__)

FIT_VERSION = 8
"""Bumped whenever the fitting algorithm changes (part of the cache key)."""


def _ro(values: Any) -> np.ndarray:
    a = np.array(values, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class LinkCapsule:
    """One capsule rigidly attached to a link.

    Attributes:
        link_name: Link (Pinocchio BODY frame) name.
        frame_id: Pinocchio frame index of that link.
        T_link_capsule: (4, 4) capsule pose in the link frame; axis = local z, centred.
        radius_m: Radius including the safety margin, m.
        length_m: Length of the cylindrical part (the segment), m.
    """

    link_name: str
    frame_id: int
    T_link_capsule: np.ndarray
    radius_m: float
    length_m: float

    def segment_in_link(self) -> tuple[np.ndarray, np.ndarray]:
        """The segment's end points in the link frame, (3,) each, m."""
        half = 0.5 * self.length_m * self.T_link_capsule[:3, 2]
        c = self.T_link_capsule[:3, 3]
        return c - half, c + half


@dataclass(frozen=True, eq=False)
class LinkPrimitive:
    """Non-mesh collision geometry of a link, kept exactly.

    Attributes:
        link_name: Link name.
        frame_id: Pinocchio frame index of the link.
        kind: ``scene.KIND_SPHERE`` (0), ``KIND_BOX`` (1), ``KIND_CYLINDER`` (2) or
            ``KIND_CAPSULE`` (3).
        size: (3,) as in ``Scene.to_arrays``: sphere ``r,0,0``; box ``x,y,z``;
            cylinder/capsule ``r, length, 0``, m.
        T_link_primitive: (4, 4) pose in the link frame (cylinder/capsule axis = local z).
    """

    link_name: str
    frame_id: int
    kind: int
    size: np.ndarray
    T_link_primitive: np.ndarray


def _coal_shape(kind: int, size: npt.ArrayLike) -> Any:
    s = np.asarray(size, dtype=np.float64)
    if kind == KIND_SPHERE:
        return coal.Sphere(float(s[0]))
    if kind == KIND_BOX:
        return coal.Box(float(s[0]), float(s[1]), float(s[2]))
    if kind == KIND_CYLINDER:
        return coal.Cylinder(float(s[0]), float(s[1]))
    return coal.Capsule(float(s[0]), float(s[1]))


@dataclass(frozen=True, eq=False)
class CapsuleModel:
    """The fast collision model: capsules for meshes, exact primitives for the rest.

    Attributes:
        capsules: Capsules of every mesh link.
        primitives: The robot's non-mesh collision geometry, exact.
        per_link: Capsules per mesh link.
        margin_m: Safety margin added to every capsule radius, m.
        key: Cache key (hash of URDF text, mesh vertices and settings).
        exact_link_pairs: Sorted robot link pairs whose fast overlap must be confirmed by the
            exact meshes (module docstring).
    """

    capsules: tuple[LinkCapsule, ...]
    primitives: tuple[LinkPrimitive, ...]
    per_link: int
    margin_m: float
    key: str
    exact_link_pairs: tuple[tuple[str, str], ...] = ()

    def to_arrays(self) -> dict[str, Any]:
        """Plain arrays for the compiled core.

        Returns:
            ``capsule_link`` list[str], ``capsule_frame`` (n,) int32, ``capsule_pose``
            (n, 4, 4) ``T_link_capsule``, ``capsule_radius`` (n,) m, ``capsule_length`` (n,) m;
            ``primitive_link`` list[str], ``primitive_frame`` (p,) int32, ``primitive_kind``
            (p,) int32, ``primitive_size`` (p, 3) m, ``primitive_pose`` (p, 4, 4)
            ``T_link_primitive``; ``exact_link_pairs`` list of ``[link_a, link_b]``.
        """
        caps, prims = self.capsules, self.primitives
        return {
            "capsule_link": [c.link_name for c in caps],
            "capsule_frame": np.array([c.frame_id for c in caps], dtype=np.int32),
            "capsule_pose": np.array([c.T_link_capsule for c in caps]).reshape(-1, 4, 4),
            "capsule_radius": np.array([c.radius_m for c in caps], dtype=np.float64),
            "capsule_length": np.array([c.length_m for c in caps], dtype=np.float64),
            "primitive_link": [p.link_name for p in prims],
            "primitive_frame": np.array([p.frame_id for p in prims], dtype=np.int32),
            "primitive_kind": np.array([p.kind for p in prims], dtype=np.int32),
            "primitive_size": np.array([p.size for p in prims]).reshape(-1, 3),
            "primitive_pose": np.array([p.T_link_primitive for p in prims]).reshape(-1, 4, 4),
            "exact_link_pairs": [list(p) for p in self.exact_link_pairs],
        }

    def geometry_objects(self, robot: Robot) -> list[tuple[str, pin.GeometryObject]]:
        """``(link name, GeometryObject)`` of every fast shape, named ``<link>_fast_<k>``.

        Raises:
            RobotModelError: If the model was fitted to another robot.
        """
        items = [
            (c.link_name, c.frame_id, c.T_link_capsule, coal.Capsule(c.radius_m, c.length_m))
            for c in self.capsules
        ] + [
            (p.link_name, p.frame_id, p.T_link_primitive, _coal_shape(p.kind, p.size))
            for p in self.primitives
        ]
        out = []
        counter: dict[str, int] = {}
        for link, frame_id, T, geom in items:
            if frame_id >= robot.model.nframes or robot.model.frames[frame_id].name != link:
                raise RobotModelError(
                    f"capsule model does not match this robot: frame {frame_id} is not {link!r}; "
                    "refit with fit_capsules(robot)"
                )
            frame = robot.model.frames[frame_id]
            k = counter.get(link, 0)
            counter[link] = k + 1
            placement = frame.placement * pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
            go = pin.GeometryObject(
                f"{link}_fast_{k}", frame.parentJoint, frame_id, placement, geom
            )
            out.append((link, go))
        return out

    def to_geometry_model(self, robot: Robot) -> pin.GeometryModel:
        """Pinocchio GeometryModel of the fast shapes with every active robot pair.

        Pairs: each fast shape of link A with each of link B, for every pair in
        ``robot.active_link_pairs()``. This checks :attr:`exact_link_pairs` with the wraps
        alone (conservative but pessimistic);
        :class:`~harvest_plan.collision.checker.CollisionChecker` confirms them.
        """
        gm = pin.GeometryModel()
        links = []
        for link, go in self.geometry_objects(robot):
            gm.addGeometryObject(go)
            links.append(link)
        active = set(robot.active_link_pairs())
        for i in range(len(links)):
            for j in range(i + 1, len(links)):
                if (min(links[i], links[j]), max(links[i], links[j])) in active:
                    gm.addCollisionPair(pin.CollisionPair(i, j))
        return gm

    def to_json(self) -> dict[str, Any]:
        """JSON-ready mapping; :meth:`from_json` reads it back exactly."""
        return {
            "version": FIT_VERSION,
            "key": self.key,
            "per_link": self.per_link,
            "margin_m": self.margin_m,
            "exact_link_pairs": [list(p) for p in self.exact_link_pairs],
            "capsules": [
                {
                    "link": c.link_name,
                    "frame_id": c.frame_id,
                    "T_link_capsule": c.T_link_capsule.tolist(),
                    "radius_m": c.radius_m,
                    "length_m": c.length_m,
                }
                for c in self.capsules
            ],
            "primitives": [
                {
                    "link": p.link_name,
                    "frame_id": p.frame_id,
                    "kind": p.kind,
                    "size": p.size.tolist(),
                    "T_link_primitive": p.T_link_primitive.tolist(),
                }
                for p in self.primitives
            ],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> CapsuleModel:
        """Inverse of :meth:`to_json`."""
        return cls(
            capsules=tuple(
                LinkCapsule(
                    c["link"],
                    int(c["frame_id"]),
                    _ro(c["T_link_capsule"]),
                    float(c["radius_m"]),
                    float(c["length_m"]),
                )
                for c in data["capsules"]
            ),
            primitives=tuple(
                LinkPrimitive(
                    p["link"],
                    int(p["frame_id"]),
                    int(p["kind"]),
                    _ro(p["size"]),
                    _ro(p["T_link_primitive"]),
                )
                for p in data["primitives"]
            ),
            per_link=int(data["per_link"]),
            margin_m=float(data["margin_m"]),
            key=str(data["key"]),
            exact_link_pairs=tuple((str(a), str(b)) for a, b in data.get("exact_link_pairs", [])),
        )


def default_cache_dir() -> Path:
    """Where new capsule fits are written: :func:`harvest_plan.collision.robot_cache.cache_dir`.

    ``$HARVEST_PLAN_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/harvest_plan`` or
    ``~/.cache/harvest_plan``.
    """
    from harvest_plan.collision.robot_cache import cache_dir

    return cache_dir()


def _primitives(robot: Robot) -> list[LinkPrimitive]:
    out = []
    for i, go in enumerate(robot.collision_model.geometryObjects):
        g = go.geometry
        if isinstance(g, coal.BVHModelBase):
            continue
        if isinstance(g, coal.Sphere):
            kind, size = KIND_SPHERE, [g.radius, 0.0, 0.0]
        elif isinstance(g, coal.Box):
            kind, size = KIND_BOX, list(2.0 * np.asarray(g.halfSide))
        elif isinstance(g, coal.Capsule):
            kind, size = KIND_CAPSULE, [g.radius, 2.0 * g.halfLength, 0.0]
        elif isinstance(g, coal.Cylinder):
            kind, size = KIND_CYLINDER, [g.radius, 2.0 * g.halfLength, 0.0]
        else:
            raise RobotModelError(
                f"collision geometry {go.name!r} is a {type(g).__name__}; the fast model supports "
                "meshes, boxes, cylinders, spheres and capsules"
            )
        T = _ro(T_link_geometry(robot, i))
        out.append(
            LinkPrimitive(robot.link_of_geometry(i), int(go.parentFrame), kind, _ro(size), T)
        )
    return out


def _select_exact_pairs(
    robot: Robot, model: CapsuleModel, threshold: float, n_samples: int = 400
) -> tuple[tuple[str, str], ...]:
    """Robot link pairs whose wraps overlap far more often than their meshes collide."""
    gm = model.to_geometry_model(robot)
    links = [go.name.rsplit("_fast_", 1)[0] for go in gm.geometryObjects]
    rng = np.random.default_rng(0)
    data = robot.model.createData()
    gdata = pin.GeometryData(gm)
    wrap_hits: dict[tuple[str, str], int] = {}
    mesh_hits: dict[tuple[str, str], int] = {}
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    for _ in range(n_samples):
        q = rng.uniform(lo, hi)
        pin.computeCollisions(robot.model, data, gm, gdata, q, False)
        seen = set()
        for k, cp in enumerate(gm.collisionPairs):
            if gdata.collisionResults[k].isCollision():
                a, b = links[cp.first], links[cp.second]
                seen.add((min(a, b), max(a, b)))
        for pair in seen:
            wrap_hits[pair] = wrap_hits.get(pair, 0) + 1
        if seen:
            for a, b in set(robot.colliding_link_pairs(q)):
                pair = (min(a, b), max(a, b))
                mesh_hits[pair] = mesh_hits.get(pair, 0) + 1
    chosen = sorted(
        p for p, n in wrap_hits.items() if n - mesh_hits.get(p, 0) > threshold * n_samples
    )
    for p in chosen:
        logger.info(
            "fast model confirms %s-%s with the meshes (wraps overlap in %.0f%%, meshes in %.0f%%)",
            p[0],
            p[1],
            100.0 * wrap_hits[p] / n_samples,
            100.0 * mesh_hits.get(p, 0) / n_samples,
        )
    return tuple(chosen)


def _cache_key(robot: Robot, per_link: int, margin_m: float, threshold: float) -> str:
    h = hashlib.sha256()
    h.update(robot.urdf_xml.encode())
    h.update(mesh_vertex_bytes(robot))
    h.update(",".join(f"{a}:{b}" for a, b in robot.active_link_pairs()).encode())
    h.update(f"k={per_link};margin={margin_m:.9f};x={threshold:.6f};v={FIT_VERSION}".encode())
    return h.hexdigest()


def fit_capsules(
    robot: Robot,
    per_link: int = 3,
    margin_m: float = 1e-3,
    cache_dir: str | Path | None = None,
    use_cache: bool = True,
    exact_pair_threshold: float = 0.03,
) -> CapsuleModel:
    """Fit (or load from cache) the conservative capsule model of ``robot``'s meshes.

    Args:
        robot: The robot; its collision meshes are wrapped.
        per_link: Capsules per mesh link (1–6).
        margin_m: Safety margin added to every radius, m (0–0.05).
        cache_dir: Where fits are read and written (default ``~/.cache/harvest_plan``);
            ``urdf/capsules/`` of the repository is always read first.
        use_cache: False forces a fresh fit (still written to ``cache_dir``).
        exact_pair_threshold: Robot link pairs whose wraps overlap in more than this fraction
            of 400 seeded random configurations beyond their meshes' own contact rate are
            confirmed with the meshes (:attr:`CapsuleModel.exact_link_pairs`); 1 disables it.

    Returns:
        The model; every mesh triangle lies inside its link's capsules.

    Raises:
        InvalidInputError: An argument is out of range.
        RobotModelError: Unsupported collision geometry, or a fit failed verification.
    """
    if isinstance(per_link, bool) or int(per_link) != per_link or not 1 <= per_link <= 6:
        raise InvalidInputError(f"per_link must be an integer in 1..6, got {per_link!r}")
    if not (np.isfinite(margin_m) and 0.0 <= margin_m <= 0.05):
        raise InvalidInputError(f"margin_m must be in [0, 0.05] m, got {margin_m}")
    if not 0.0 <= exact_pair_threshold <= 1.0:
        raise InvalidInputError(
            f"exact_pair_threshold must be in [0, 1], got {exact_pair_threshold}"
        )
    key = _cache_key(robot, int(per_link), margin_m, exact_pair_threshold)
    name = f"capsules_{key[:16]}.json"
    write_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    if use_cache:
        for folder in (urdf_dir() / "capsules", write_dir):
            path = folder / name
            if path.is_file():
                data = json.loads(path.read_text())
                if data.get("key") == key and data.get("version") == FIT_VERSION:
                    logger.debug("capsule model loaded from %s", path)
                    return CapsuleModel.from_json(data)
    capsules = []
    meshes = link_mesh_points(robot)
    logger.info(
        "fitting the capsule model of a robot not seen before (%d mesh links; once per robot, "
        "cached in %s)",
        len(meshes),
        write_dir,
    )
    from tqdm import tqdm

    for link, (verts, tris) in tqdm(
        meshes.items(), desc="capsule fit", unit="link", disable=None, leave=False
    ):
        frame_id = frame_index(robot.model, link)
        for T, r, length in fit_link_capsules(verts, tris, int(per_link), margin_m):
            capsules.append(LinkCapsule(link, frame_id, _ro(T), r, length))
    model = CapsuleModel(tuple(capsules), tuple(_primitives(robot)), int(per_link), margin_m, key)
    if exact_pair_threshold < 1.0:
        pairs = _select_exact_pairs(robot, model, exact_pair_threshold)
        model = CapsuleModel(model.capsules, model.primitives, model.per_link, margin_m, key, pairs)
    try:
        from harvest_plan._io import write_text_atomic

        write_dir.mkdir(parents=True, exist_ok=True)
        write_text_atomic(write_dir / name, json.dumps(model.to_json(), indent=1))
    except OSError as e:
        logger.warning("could not write the capsule cache to %s: %s", write_dir, e)
    return model
