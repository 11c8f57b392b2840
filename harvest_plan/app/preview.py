"""Self-contained HTML preview of a robot, its scene and an animated run (one file, no server).

The page runs meshcat's viewer (its bundled three.js, orbit controls, lights and background,
inlined from the installed ``meshcat`` package) and builds the scene itself from compact data:

- **Each mesh is stored once.** A visual mesh file is loaded (trimesh; Pinocchio's own copy of
  the mesh when trimesh cannot read it or disagrees with it), its vertices are merged on a grid
  of ``mesh_step_m`` (1 mm by default: vertex clustering, a preview, not the collision model)
  and stored as 16-bit grid coordinates plus triangle indices. Every geometry object that uses
  the file (both arms, say) points at that one copy. Boxes, spheres and cylinders are one
  shared unit shape each, instanced per pose with a scale; the scene's primitives are drawn
  with one three.js ``InstancedMesh`` per shape and colour.
- **The animation is joint placements, not meshes.** Each sample stores the placement of each
  moving joint of the robot (position + quaternion, float32) and, for a moving platform, the
  robot body's pose in the row frame; the page interpolates between samples.
- **The default camera frames the robot and the working canopy** (the fruit near the robot at
  the first sample), looking across the alley; a ground plane lies at ``ground_z_m``.
- **An overlay** shows the title, the simulated clock (play/pause, a time slider), per arm the
  fruit picked so far and still to pick and the current action, and the fruit left on the
  canopy; a **legend** explains the colours. Each arm's end-effector trace grows as the run
  plays, and picked fruit disappear at their pick time.

Page options after ``#`` in the URL: ``t=12.5`` opens paused at 12.5 s of simulated time,
``clean`` hides the overlay, the legend and meshcat's controls (for screenshots).

Colours: fruit red (apple) / yellow-green (pear) by name or ``fruit_colors``, branches brown,
posts grey, wires dark grey, leaves green, anything else light grey; the robot keeps its mesh
materials (URDF colours for primitives).
"""

from __future__ import annotations

import base64
import html as html_lib
import json
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan._io import write_text_atomic
from harvest_plan._validation import as_array, as_float, as_rigid_transform
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.robot.mesh_arrays import bvh_arrays
from harvest_plan.robot.robot import frame_index
from harvest_plan.scene.scene import Box, Capsule, Cylinder, Mesh, Scene, Sphere

logger = logging.getLogger(__name__)

__all__ = ["PreviewRun", "preview_html", "write_preview"]

_COLOURS = {
    "fruit": 0xD23C28,
    "pear": 0xC8C83C,
    "apple": 0xD23C28,
    "branch": 0x7A5230,
    "post": 0x9A9A9A,
    "wire": 0x404040,
    "leaf": 0x3C8C3C,
}
_OTHER_COLOUR = 0xB4B4B4
_GROUND_COLOUR = 0x6E8B3D
_TRACE_COLOURS = (0x1E64FF, 0xFF8C00, 0x00A0A0, 0xA000A0)
_ROT_Y_TO_Z = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""three.js cylinders run along their local y axis; this maps local y onto z."""
_FRUIT_WORDS = ("fruit", "apple", "pear")
_WORKING_CANOPY_MARGIN_M = 1.0
"""Fruit within this distance (along the row, x) of the robot's box count as its canopy."""


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


@dataclass(frozen=True)
class PreviewRun:
    """A run to animate: full robot configurations at increasing times.

    Attributes:
        times_s: ``(m,)`` increasing sample times, s (simulated time).
        q: ``(m, nq)`` full Pinocchio configurations of the robot at those times, rad.
        hidden_from_s: Scene object name → time from which the object is hidden, s (a
            picked fruit disappears when it is picked).
        traces: Frame names whose positions are drawn as a line that grows over the run (for
            example each arm's end-effector tip).
        platform_poses: ``(m, 4, 4)`` pose of the robot body (the URDF's ``world``) in the
            scene's row frame at each sample time (``None``: identity throughout); the robot
            model and its traces move with it.
        actions: Arm name (``"upper"``, ``"lower"``) → ``(t0_s, t1_s, label)`` intervals, s;
            the overlay shows the label of the interval holding the clock as that arm's
            current action.
        picked_by: Scene fruit object name → the arm that picked it (its time is
            ``hidden_from_s[name]``), for the per-arm picked / remaining counters.
    """

    times_s: np.ndarray
    q: np.ndarray
    hidden_from_s: Mapping[str, float] = field(default_factory=dict)
    traces: tuple[str, ...] = ()
    platform_poses: np.ndarray | None = None
    actions: Mapping[str, Sequence[tuple[float, float, str]]] = field(default_factory=dict)
    picked_by: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = as_array("PreviewRun.times_s", self.times_s).reshape(-1)
        if t.size == 0:
            raise InvalidInputError("PreviewRun.times_s must hold at least one time")
        if np.any(np.diff(t) <= 0):
            raise InvalidInputError("PreviewRun.times_s must be strictly increasing")
        q = as_array("PreviewRun.q", self.q, (t.size, None))
        hidden = {
            str(k): as_float(f"PreviewRun.hidden_from_s[{k!r}]", v)
            for k, v in dict(self.hidden_from_s).items()
        }
        poses = None
        if self.platform_poses is not None:
            poses = as_array("PreviewRun.platform_poses", self.platform_poses, (t.size, 4, 4))
            for k, T in enumerate(poses):
                as_rigid_transform(f"PreviewRun.platform_poses[{k}]", T)
        actions: dict[str, tuple[tuple[float, float, str], ...]] = {}
        for arm, intervals in dict(self.actions).items():
            if not isinstance(arm, str) or not arm:
                raise InvalidInputError(f"PreviewRun.actions keys must be arm names, got {arm!r}")
            rows = []
            for i, item in enumerate(intervals):
                where = f"PreviewRun.actions[{arm!r}][{i}]"
                if not isinstance(item, Sequence) or isinstance(item, str) or len(item) != 3:
                    raise InvalidInputError(f"{where} must be (t0_s, t1_s, label)")
                t0 = as_float(f"{where}.t0_s", item[0])
                t1 = as_float(f"{where}.t1_s", item[1], low=t0)
                if not isinstance(item[2], str):
                    raise InvalidInputError(f"{where}.label must be a string, got {item[2]!r}")
                rows.append((t0, t1, item[2]))
            actions[arm] = tuple(rows)
        picked_by: dict[str, str] = {}
        for name, arm in dict(self.picked_by).items():
            if not isinstance(arm, str) or not arm:
                raise InvalidInputError(f"PreviewRun.picked_by[{name!r}] must be an arm name")
            if name not in hidden:
                raise InvalidInputError(
                    f"PreviewRun.picked_by names {name!r}, which has no time in hidden_from_s"
                )
            picked_by[str(name)] = arm
        if isinstance(self.traces, str):
            raise InvalidInputError("PreviewRun.traces must be a sequence of frame names")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "hidden_from_s", hidden)
        object.__setattr__(self, "traces", tuple(str(x) for x in self.traces))
        object.__setattr__(self, "platform_poses", poses)
        object.__setattr__(self, "actions", actions)
        object.__setattr__(self, "picked_by", picked_by)


# ---------------------------------------------------------------------------------------------
# Scene colours and categories.


def _category(name: str, fruit_colors: Mapping[str, int]) -> tuple[str, int]:
    """(legend label, 0xRRGGBB) of a scene object."""
    low = name.lower()
    if name in fruit_colors:
        colour = int(fruit_colors[name])
        for key in ("pear", "apple"):
            if key in low or colour == _COLOURS[key]:
                return key, colour
        return "fruit", colour
    for key in ("pear", "apple", "fruit", "branch", "post", "wire", "leaf"):
        if key in low:
            return key, _COLOURS[key]
    return "other", _OTHER_COLOUR


def _is_fruit(name: str, fruit_colors: Mapping[str, int], hidden: Mapping[str, float]) -> bool:
    low = name.lower()
    return name in fruit_colors or name in hidden or any(w in low for w in _FRUIT_WORDS)


def _colour_of(rgba: Any) -> int:
    c = np.clip(np.asarray(rgba, dtype=float).reshape(-1)[:3], 0.0, 1.0)
    r, g, b = (int(round(255 * x)) for x in c)
    return (r << 16) | (g << 8) | b


# ---------------------------------------------------------------------------------------------
# Meshes: loaded once per file, merged on a grid, 16-bit coordinates.


def _mesh_parts_trimesh(path: str, scale: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, int]]:
    import trimesh  # a yourdfpy dependency; imported here because it is slow to import

    loaded: Any = trimesh.load(path, force="scene")
    parts = []
    for m in loaded.dump():
        if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
            continue
        colour = _OTHER_COLOUR
        vis: Any = m.visual
        material = getattr(vis, "material", None)
        if material is not None and getattr(material, "main_color", None) is not None:
            colour = _colour_of(np.asarray(material.main_color, dtype=float) / 255.0)
        elif getattr(vis, "main_color", None) is not None:
            colour = _colour_of(np.asarray(vis.main_color, dtype=float) / 255.0)
        parts.append((np.asarray(m.vertices, dtype=float) * scale, np.asarray(m.faces), colour))
    return parts


def _mesh_parts_coal(geometry: Any, colour: int) -> list[tuple[np.ndarray, np.ndarray, int]]:
    verts, faces = bvh_arrays(geometry)
    return [(verts, faces, colour)]


def _quantise(
    parts: list[tuple[np.ndarray, np.ndarray, int]], step_m: float
) -> dict[str, Any] | None:
    """Merge the parts' vertices on a grid; one position array, triangles grouped by colour."""
    allv = np.concatenate([p[0] for p in parts])
    lo = allv.min(axis=0)
    step = max(step_m, float((allv.max(axis=0) - lo).max()) / 65535.0)
    cells = np.round((allv - lo) / step).astype(np.int64)
    uniq, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    offset = 0
    by_colour: dict[int, list[np.ndarray]] = {}
    for verts, faces, colour in parts:
        f = inverse[np.asarray(faces, dtype=np.int64) + offset]
        offset += len(verts)
        keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
        by_colour.setdefault(colour, []).append(f[keep])
    groups = []
    index = []
    for colour, fs in by_colour.items():
        f = np.concatenate(fs)
        # Drop repeated triangles (the same three cells in any order).
        _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
        f = f[np.sort(first)]
        if len(f):
            groups.append({"count": int(f.size), "color": colour})
            index.append(f)
    if not index:
        return None
    idx = np.concatenate(index).reshape(-1)
    wide = len(uniq) > 65535
    return {
        "origin": [float(x) for x in lo],
        "step": step,
        "pos": _b64(uniq.astype(np.uint16)),
        "index": _b64(idx.astype(np.uint32 if wide else np.uint16)),
        "index32": wide,
        "groups": groups,
        "n_tris": int(idx.size // 3),
    }


def _load_mesh(geom_obj: Any, step_m: float) -> dict[str, Any] | None:
    scale = np.asarray(geom_obj.meshScale, dtype=float).reshape(3)
    colour = _colour_of(geom_obj.meshColor)
    parts: list[tuple[np.ndarray, np.ndarray, int]] = []
    reference = None
    if hasattr(geom_obj.geometry, "vertices"):
        reference = np.asarray(geom_obj.geometry.vertices(), dtype=float)
    try:
        parts = _mesh_parts_trimesh(geom_obj.meshPath, scale)
    except Exception as e:  # any reader failure: fall back to Pinocchio's copy below
        logger.debug("trimesh could not read %s: %s", geom_obj.meshPath, e)
    if parts and reference is not None and len(reference):
        v = np.concatenate([p[0] for p in parts])
        tol = 1e-3 + 0.01 * float(np.ptp(reference, axis=0).max())
        if not (
            np.allclose(v.min(axis=0), reference.min(axis=0), atol=tol)
            and np.allclose(v.max(axis=0), reference.max(axis=0), atol=tol)
        ):
            logger.info(
                "trimesh's %s differs from Pinocchio's; using Pinocchio's", geom_obj.meshPath
            )
            parts = []
    if not parts and reference is not None and hasattr(geom_obj.geometry, "tri_indices"):
        parts = _mesh_parts_coal(geom_obj.geometry, colour)
    if geom_obj.overrideMaterial:
        parts = [(v, f, colour) for v, f, _ in parts]
    return _quantise(parts, step_m) if parts else None


def _primitive(geometry: Any) -> tuple[str, np.ndarray] | None:
    """(unit shape, scale matrix placing it) of a coal primitive, or None."""
    kind = type(geometry).__name__
    if kind == "Box":
        return "box", np.diag([*(2.0 * np.asarray(geometry.halfSide, dtype=float)), 1.0])
    if kind == "Sphere":
        r = float(geometry.radius)
        return "sphere", np.diag([r, r, r, 1.0])
    if kind == "Cylinder":
        r, length = float(geometry.radius), 2.0 * float(geometry.halfLength)
        return "cylinder", _ROT_Y_TO_Z @ np.diag([r, length, r, 1.0])
    return None


def _col_major(T: np.ndarray) -> list[float]:
    return [round(float(x), 7) for x in np.asarray(T, dtype=float).T.reshape(-1)]


def _robot_data(
    robot: Any, step_m: float
) -> tuple[dict[str, Any], list[dict[str, Any]], list[int], int]:
    """Robot geometry objects, the mesh table, the joints they hang on, the triangle count."""
    model: pin.Model = robot.model
    meshes: list[dict[str, Any]] = []
    mesh_index: dict[tuple[str, tuple[float, ...], bool, int], int | None] = {}
    geoms = []
    for go in robot.visual_model.geometryObjects:
        prim = _primitive(go.geometry)
        placement = np.asarray(go.placement.homogeneous, dtype=float)
        entry: dict[str, Any] = {"joint": int(go.parentJoint), "name": go.name}
        if prim is not None:
            entry["prim"] = prim[0]
            entry["matrix"] = _col_major(placement @ prim[1])
            entry["color"] = _colour_of(go.meshColor)
        else:
            key = (
                str(go.meshPath),
                tuple(float(x) for x in np.asarray(go.meshScale).reshape(-1)),
                bool(go.overrideMaterial),
                _colour_of(go.meshColor) if go.overrideMaterial else -1,
            )
            if key not in mesh_index:
                mesh = _load_mesh(go, step_m)
                mesh_index[key] = None if mesh is None else len(meshes)
                if mesh is not None:
                    meshes.append(mesh)
            if mesh_index[key] is None:
                logger.warning("preview: geometry %r has no drawable mesh; skipped", go.name)
                continue
            entry["mesh"] = mesh_index[key]
            entry["matrix"] = _col_major(placement)
        geoms.append(entry)
    joints = sorted({g["joint"] for g in geoms})
    if any(j < 0 or j >= model.njoints for j in joints):
        raise InvalidInputError("a visual geometry hangs on a joint the model does not have")
    n_tris = sum(m["n_tris"] for m in meshes)
    return {"geoms": geoms}, meshes, joints, n_tris


# ---------------------------------------------------------------------------------------------
# Scene primitives, instanced per shape and colour.


def _scene_data(
    scene: Scene, fruit_colors: Mapping[str, int], hidden: Mapping[str, float]
) -> tuple[list[dict[str, Any]], list[tuple[str, int]], dict[str, Any], list[tuple[Mesh, int]]]:
    """Instanced primitive batches, legend rows, fruit boxes, and the meshes with colours."""
    batches: dict[tuple[str, int], dict[str, Any]] = {}
    legend: dict[tuple[str, int], None] = {}
    fruit: dict[str, Any] = {"names": [], "boxes": []}
    scene_meshes: list[tuple[Mesh, int]] = []

    def add(shape: str, colour: int, M: np.ndarray, name: str) -> None:
        b = batches.setdefault((shape, colour), {"shape": shape, "color": colour, "m": [], "h": []})
        if name in hidden:
            b["h"].append([len(b["m"]), float(hidden[name])])
        b["m"].append(np.asarray(M, dtype=np.float32).T.reshape(-1))

    for obj in scene.objects:
        label, colour = _category(obj.name, fruit_colors)
        legend[(label, colour)] = None
        T = np.asarray(obj.pose, dtype=float)
        if isinstance(obj, Sphere):
            r = obj.radius_m
            add("sphere", colour, T @ np.diag([r, r, r, 1.0]), obj.name)
            half = np.full(3, r)
        elif isinstance(obj, Box):
            add("box", colour, T @ np.diag([*obj.size_m, 1.0]), obj.name)
            half = 0.5 * np.abs(T[:3, :3]) @ np.asarray(obj.size_m, dtype=float)
        elif isinstance(obj, Cylinder | Capsule):
            r, length = obj.radius_m, obj.length_m
            add("cylinder", colour, T @ _ROT_Y_TO_Z @ np.diag([r, length, r, 1.0]), obj.name)
            if isinstance(obj, Capsule):
                for sign in (-1.0, 1.0):
                    E = np.eye(4)
                    E[2, 3] = sign * length / 2.0
                    add("sphere", colour, T @ E @ np.diag([r, r, r, 1.0]), obj.name)
            half = 0.5 * length * np.abs(T[:3, 2]) + r
        elif isinstance(obj, Mesh):
            scene_meshes.append((obj, colour))
            lo, hi = obj.vertices_m.min(axis=0), obj.vertices_m.max(axis=0)
            T = T.copy()
            T[:3, 3] = T[:3, :3] @ (0.5 * (lo + hi)) + T[:3, 3]  # the box about the vertices
            half = 0.5 * np.abs(T[:3, :3]) @ (hi - lo)
        else:  # pragma: no cover - Scene only holds the five object kinds
            raise InvalidInputError(f"cannot draw scene object {obj.name!r} of {type(obj)}")
        if _is_fruit(obj.name, fruit_colors, hidden):
            fruit["names"].append(obj.name)
            c = T[:3, 3]
            fruit["boxes"].append([*(c - half), *(c + half)])
    out = []
    for b in batches.values():
        out.append(
            {
                "shape": b["shape"],
                "color": b["color"],
                "n": len(b["m"]),
                "m": _b64(np.stack(b["m"]).astype(np.float32)),
                "h": b["h"],
            }
        )
    return out, list(legend), fruit, scene_meshes


def _scene_mesh_data(
    scene_meshes: list[tuple[Mesh, int]],
    meshes: list[dict[str, Any]],
    step_m: float,
    hidden: Mapping[str, float],
) -> list[dict[str, Any]]:
    """Scene meshes appended to the mesh table (``meshes``), and each one's placed entry.

    An entry's ``h`` is the time the mesh vanishes at, s (absent: never).
    """
    out = []
    for obj, colour in scene_meshes:
        table = _quantise([(obj.vertices_m, obj.triangles, colour)], step_m)
        if table is None:
            logger.warning("preview: scene mesh %r has no drawable triangle; skipped", obj.name)
            continue
        meshes.append(table)
        entry = {"mesh": len(meshes) - 1, "matrix": _col_major(obj.pose), "name": obj.name}
        if obj.name in hidden:
            entry["h"] = float(hidden[obj.name])
        out.append(entry)
    return out


def _scene_box(scene: Scene) -> np.ndarray | None:
    """(6,) box (lo, hi) of the objects' centres and every mesh's vertices, m, in ``world``."""
    if not scene.objects:
        return None
    parts = [
        obj.vertices_m @ obj.pose[:3, :3].T + obj.pose[:3, 3]
        if isinstance(obj, Mesh)
        else obj.pose[:3, 3][None]
        for obj in scene.objects
    ]
    pts = np.concatenate(parts)
    return np.concatenate([pts.min(axis=0), pts.max(axis=0)])


# ---------------------------------------------------------------------------------------------
# Animation: joint placements per sample.


def _quat_pos(T: np.ndarray) -> np.ndarray:
    q = pin.Quaternion(T[:3, :3]).coeffs()  # x, y, z, w
    return np.concatenate([T[:3, 3], np.asarray(q)])


def _joint_tracks(
    model: pin.Model, joints: Sequence[int], qs: np.ndarray
) -> tuple[list[int], np.ndarray, dict[int, list[float]]]:
    """Placements of ``joints`` at each configuration: (moving ids, (n, J, 7), static)."""
    data = model.createData()
    tracks = np.zeros((len(qs), len(joints), 7))
    for k, qk in enumerate(qs):
        pin.forwardKinematics(model, data, qk)
        for j, jid in enumerate(joints):
            tracks[k, j] = _quat_pos(np.asarray(data.oMi[jid].homogeneous))
    for k in range(1, len(qs)):  # one hemisphere per track, for interpolation
        flip = np.sum(tracks[k, :, 3:] * tracks[k - 1, :, 3:], axis=1) < 0
        tracks[k, flip, 3:] *= -1.0
    moving = [j for j in range(len(joints)) if np.ptp(tracks[:, j], axis=0).max() > 1e-7]
    static = {
        int(joints[j]): [float(x) for x in tracks[0, j]]
        for j in range(len(joints))
        if j not in moving
    }
    return [int(joints[j]) for j in moving], tracks[:, moving], static


def _frame_positions(
    model: pin.Model, frames: Sequence[str], q: np.ndarray, platform: np.ndarray | None
) -> np.ndarray:
    data = model.createData()
    ids = []
    for name in frames:
        if not model.existFrame(name):
            raise InvalidInputError(f"trace frame {name!r} is not a frame of the robot model")
        ids.append(frame_index(model, name))
    out = np.empty((len(frames), q.shape[0], 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        for j, fid in enumerate(ids):
            p = data.oMf[fid].translation
            out[j, k] = p if platform is None else platform[k, :3, :3] @ p + platform[k, :3, 3]
    return out


def _resample(run: PreviewRun, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Piecewise-linear configurations and the nearest-sample platform poses at ``ts``."""
    qs = np.stack([np.interp(ts, run.times_s, run.q[:, j]) for j in range(run.q.shape[1])], axis=1)
    poses = None
    if run.platform_poses is not None:
        idx = np.clip(np.searchsorted(run.times_s, ts), 0, len(run.times_s) - 1)
        poses = run.platform_poses[idx]
    return qs, poses


# ---------------------------------------------------------------------------------------------
# The page.


def _viewer_js() -> str:
    return (
        resources.files("meshcat")
        .joinpath("viewer", "dist", "main.min.js")
        .read_text(encoding="utf-8")
    )


def preview_html(
    robot: Any,
    scene: Scene,
    run: PreviewRun | None = None,
    *,
    q_static: npt.ArrayLike | None = None,
    fps: float = 10.0,
    playback_speed: float = 1.0,
    fruit_colors: Mapping[str, int] | None = None,
    camera_target: npt.ArrayLike | None = None,
    camera_offset: npt.ArrayLike | None = None,
    title: str = "harvest_plan: simulated harvest",
    ground_z_m: float | None = 0.0,
    mesh_step_m: float = 1e-3,
) -> str:
    """Build the self-contained HTML preview.

    Args:
        robot: A :class:`harvest_plan.robot.robot.Robot` (anything with ``model`` and
            ``visual_model``).
        scene: Obstacles to draw, in the row frame (``world`` when there is no platform).
        run: The animated run; ``None`` draws the robot at ``q_static`` only.
        q_static: ``(nq,)`` configuration shown without a run (default: the robot's
            ``rest_configuration``, else neutral), rad.
        fps: Animation samples per second of simulated time (the run is resampled).
        playback_speed: Simulated seconds per second of playback (> 0; 10 plays a 300 s
            run in 30 s).
        fruit_colors: Optional object name → 0xRRGGBB colour overrides.
        camera_target: (3,) point the camera orbits and looks at, row frame, m (default:
            the centre of the robot and its working canopy).
        camera_offset: (3,) camera position relative to the target, row frame, m (default:
            from behind the robot across the alley, far enough to fit the robot and its
            working canopy in the view).
        title: Page title, also shown in the overlay.
        ground_z_m: Height of the ground plane, m (``None``: no ground).
        mesh_step_m: Grid on which each mesh's vertices are merged, m (> 0).

    Returns:
        The HTML document as a string.

    Raises:
        InvalidInputError: On a configuration of the wrong size, bad fps/speed values, a
            hidden or picked object that is not in the scene, or an unknown trace frame.
    """
    model: pin.Model = robot.model
    fps = as_float("fps", fps, low=0.0, low_open=True)
    playback_speed = as_float("playback_speed", playback_speed, low=0.0, low_open=True)
    mesh_step_m = as_float("mesh_step_m", mesh_step_m, low=0.0, low_open=True)
    if run is not None and run.q.shape[1] != model.nq:
        raise InvalidInputError(
            f"run.q has {run.q.shape[1]} columns; the robot has nq = {model.nq}"
        )
    rest = getattr(robot, "rest_configuration", None)  # a Robot holds its mimic drivers there
    q_default = rest() if callable(rest) else pin.neutral(model)
    q0 = q_default if q_static is None else as_array("q_static", q_static, (model.nq,))
    fruit_colors = dict(fruit_colors or {})
    hidden = dict(run.hidden_from_s) if run is not None else {}
    names = set(scene.names)
    for name in hidden:
        if name not in names:
            raise InvalidInputError(f"hidden object {name!r} is not in the scene")

    robot_data, meshes, joints, n_tris = _robot_data(robot, mesh_step_m)
    if run is None:
        ts = np.zeros(1)
        qs, poses = q0[None, :], None
    else:
        t_end = float(run.times_s[-1])
        n = max(2, int(np.floor((t_end - run.times_s[0]) * fps)) + 1)
        ts = np.linspace(float(run.times_s[0]), t_end, n)
        qs, poses = _resample(run, ts)
    moving, tracks, static = _joint_tracks(model, joints, qs)
    anim: dict[str, Any] = {
        "t": _b64(ts.astype(np.float32)),
        "n": int(ts.size),
        "joints": moving,
        "tracks": _b64(tracks.astype(np.float32)),
        "static": {str(k): v for k, v in static.items()},
        "platform": None,
        "speed": playback_speed,
    }
    if poses is not None:
        anim["platform"] = _b64(np.stack([_quat_pos(T) for T in poses]).astype(np.float32))

    traces = []
    if run is not None and run.traces:
        n_tr = max(2, int(np.floor((ts[-1] - ts[0]) * 4.0 * fps)) + 1)
        tt = np.linspace(ts[0], ts[-1], n_tr)
        q_tr, p_tr = _resample(run, tt)
        positions = _frame_positions(model, run.traces, q_tr, p_tr)
        for j, name in enumerate(run.traces):
            traces.append(
                {
                    "name": name,
                    "color": _TRACE_COLOURS[j % len(_TRACE_COLOURS)],
                    "t": _b64(tt.astype(np.float32)),
                    "p": _b64(positions[j].astype(np.float32)),
                    "n": int(n_tr),
                }
            )

    batches, legend, fruit, scene_meshes = _scene_data(scene, fruit_colors, hidden)
    placed_meshes = _scene_mesh_data(scene_meshes, meshes, mesh_step_m, hidden)
    picked_by = dict(run.picked_by) if run is not None else {}
    for name in picked_by:
        if name not in names:
            raise InvalidInputError(f"picked object {name!r} is not in the scene")
    arms = list(dict.fromkeys([*(run.actions if run else {}), *picked_by.values()]))
    overlay = {
        "title": title,
        "t_end": float(ts[-1]),
        "n_fruit": len(fruit["names"]),
        "fruit_hidden": sorted(float(hidden[n]) for n in fruit["names"] if n in hidden),
        "arms": [
            {
                "name": arm,
                "picked": sorted(float(hidden[n]) for n, a in picked_by.items() if a == arm),
                "actions": [list(a) for a in (run.actions.get(arm, ()) if run else ())],
            }
            for arm in arms
        ],
    }
    legend_rows = [{"label": label, "color": colour} for label, colour in legend]
    legend_rows += [{"label": f"trace of {tr['name']}", "color": tr["color"]} for tr in traces]

    # The framing: the robot (measured in the page) and the fruit near it at the first sample.
    robot_x = float(poses[0][0, 3]) if poses is not None else 0.0
    canopy = None
    if fruit["boxes"]:
        boxes = np.array(fruit["boxes"])
        reach = np.abs(0.5 * (boxes[:, 0] + boxes[:, 3]) - robot_x) < (
            _WORKING_CANOPY_MARGIN_M + 1.0
        )
        if reach.any():
            near = boxes[reach]
            canopy = [[round(float(x), 4) for x in b] for b in near]
    camera: dict[str, Any] = {"dir": [0.9, -1.0, 0.55]}
    if camera_target is not None:
        camera["target"] = [float(x) for x in as_array("camera_target", camera_target, (3,))]
    if camera_offset is not None:
        camera["offset"] = [float(x) for x in as_array("camera_offset", camera_offset, (3,))]
    ground = None
    if ground_z_m is not None:
        gz = as_float("ground_z_m", ground_z_m)
        box = _scene_box(scene)
        lo = np.array([-2.0, -2.0]) if box is None else box[:2] - 2.0
        hi = np.array([2.0, 2.0]) if box is None else box[3:5] + 2.0
        if poses is not None:
            lo = np.minimum(lo, poses[:, :2, 3].min(axis=0) - 2.0)
            hi = np.maximum(hi, poses[:, :2, 3].max(axis=0) + 2.0)
        ground = {"z": gz, "lo": [float(x) for x in lo], "hi": [float(x) for x in hi]}

    data = {
        "meshes": meshes,
        "robot": robot_data,
        "anim": anim,
        "scene": batches,
        "scene_meshes": placed_meshes,
        "traces": traces,
        "overlay": overlay,
        "legend": legend_rows,
        "canopy": canopy,
        "camera": camera,
        "ground": ground,
    }
    logger.info(
        "preview: %d meshes (%d triangles), %d scene batches, %d frames over %.1f s simulated",
        len(meshes), n_tris, len(batches), ts.size, float(ts[-1] - ts[0]),
    )  # fmt: skip
    payload = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    head, rest = _PAGE.replace("@TITLE@", html_lib.escape(title)).split("@VIEWER_JS@")
    middle, rest = rest.split("@DATA@")
    middle2, tail = rest.split("@APP_JS@")
    viewer_js = _viewer_js().replace("</script", "<\\/script")
    return "".join((head, viewer_js, middle, payload, middle2, _APP_JS, tail))


def write_preview(
    path: str | Path, robot: Any, scene: Scene, run: PreviewRun | None = None, **kwargs: Any
) -> Path:
    """Write :func:`preview_html` to ``path`` atomically (parents created).

    Args:
        path: Output ``.html`` file.
        robot: See :func:`preview_html`.
        scene: See :func:`preview_html`.
        run: See :func:`preview_html`.
        **kwargs: Passed to :func:`preview_html`.

    Returns:
        The written path.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(out, preview_html(robot, scene, run, **kwargs))


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>
body { margin: 0; font: 12px/1.3 system-ui, sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
.hp-panel { position: absolute; background: rgba(12, 22, 58, 0.82); color: #a8d4ff;
  border-radius: 6px; padding: 8px 10px; pointer-events: auto; }
#hp-overlay { left: 10px; top: 10px; max-width: 330px; }
#hp-overlay h1 { font-size: 15px; margin: 0 0 4px 0; color: #cfe6ff; }
#hp-overlay table { border-collapse: collapse; margin: 4px 0; }
#hp-overlay td, #hp-overlay th { padding: 1px 6px 1px 0; text-align: left; white-space: nowrap; }
#hp-overlay th { font-weight: 600; }
#hp-overlay button { font: inherit; margin-right: 6px; }
#hp-slider { width: 190px; vertical-align: middle; }
#hp-legend { left: 10px; bottom: 10px; }
#hp-legend div { white-space: nowrap; }
.hp-swatch { display: inline-block; width: 11px; height: 11px; margin-right: 6px;
  vertical-align: -1px; border-radius: 2px; }
body.hp-clean .hp-panel, body.hp-clean .dg.main { display: none !important; }
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="hp-overlay" class="hp-panel">
  <h1 id="hp-title"></h1>
  <div><button id="hp-play">pause</button><input id="hp-slider" type="range" min="0" max="1"
    step="0.01" value="0"></div>
  <div id="hp-clock"></div>
  <table id="hp-arms"></table>
  <div id="hp-fruit"></div>
  <div><label><input id="hp-follow" type="checkbox" checked> camera follows the robot</label></div>
</div>
<div id="hp-legend" class="hp-panel"></div>
<script>@VIEWER_JS@</script>
<script id="hp-data" type="application/json">@DATA@</script>
<script>@APP_JS@</script>
</body>
</html>
"""

_APP_JS = r"""
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("hp-data").textContent);
  const THREE = MeshCat.THREE;
  const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  viewer.set_property(["Grid"], "visible", false);
  viewer.set_property(["Axes"], "visible", false);

  function bytes(s) {
    const bin = atob(s), u = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) u[i] = bin.charCodeAt(i);
    return u.buffer;
  }
  const f32 = (s) => new Float32Array(bytes(s));
  const mats = {};
  function material(color) {
    if (!(color in mats)) mats[color] = new THREE.MeshLambertMaterial({ color: color });
    return mats[color];
  }
  function group(path) {
    const g = new THREE.Group();
    viewer.set_object(path, g);
    return g;
  }
  const unit = {
    box: new THREE.BoxGeometry(1, 1, 1),
    sphere: new THREE.SphereGeometry(1, 20, 14),
    cylinder: new THREE.CylinderGeometry(1, 1, 1, 20),
  };

  // Meshes: one geometry per file, grid coordinates back to metres.
  const meshes = D.meshes.map((m) => {
    const q = new Uint16Array(bytes(m.pos)), pos = new Float32Array(q.length);
    for (let i = 0; i < q.length; i++) pos[i] = m.origin[i % 3] + q[i] * m.step;
    const idx = m.index32 ? new Uint32Array(bytes(m.index)) : new Uint16Array(bytes(m.index));
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    g.setIndex(new THREE.BufferAttribute(idx, 1));
    let start = 0;
    m.groups.forEach((gr, k) => { g.addGroup(start, gr.count, k); start += gr.count; });
    g.computeVertexNormals();
    return { geometry: g, materials: m.groups.map((gr) => material(gr.color)) };
  });

  // Robot: platform -> joints -> geometry objects.
  const robotRoot = group(["harvest", "robot"]);
  const platform = new THREE.Group();
  robotRoot.add(platform);
  const jointNodes = {};
  function jointNode(j) {
    if (!(j in jointNodes)) { jointNodes[j] = new THREE.Group(); platform.add(jointNodes[j]); }
    return jointNodes[j];
  }
  D.robot.geoms.forEach((o) => {
    const mesh = o.prim !== undefined
      ? new THREE.Mesh(unit[o.prim], material(o.color))
      : new THREE.Mesh(meshes[o.mesh].geometry, meshes[o.mesh].materials);
    mesh.matrixAutoUpdate = false;
    mesh.matrix.fromArray(o.matrix);
    mesh.name = o.name;
    jointNode(o.joint).add(mesh);
  });
  function setPose(node, a, k) {
    node.position.set(a[k], a[k + 1], a[k + 2]);
    node.quaternion.set(a[k + 3], a[k + 4], a[k + 5], a[k + 6]);
  }
  for (const j in D.anim.static) setPose(jointNode(j), D.anim.static[j], 0);

  // Scene primitives: one InstancedMesh per shape and colour; picked fruit vanish.
  const canopy = group(["harvest", "canopy"]);
  const hideable = [];
  const zero = new THREE.Matrix4().makeScale(0, 0, 0);
  D.scene.forEach((b) => {
    const im = new THREE.InstancedMesh(unit[b.shape], material(b.color), b.n);
    const m = f32(b.m), M = new THREE.Matrix4();
    for (let i = 0; i < b.n; i++) { M.fromArray(m, 16 * i); im.setMatrixAt(i, M); }
    im.frustumCulled = false;
    canopy.add(im);
    b.h.forEach(([i, t]) => hideable.push({ im: im, i: i, t: t,
      M: new THREE.Matrix4().fromArray(m, 16 * i), shown: true }));
  });

  const hiddenMeshes = [];
  D.scene_meshes.forEach((o) => {
    const mesh = new THREE.Mesh(meshes[o.mesh].geometry, meshes[o.mesh].materials);
    mesh.matrixAutoUpdate = false;
    mesh.matrix.fromArray(o.matrix);
    mesh.name = o.name;
    canopy.add(mesh);
    if (o.h !== undefined) hiddenMeshes.push({ mesh: mesh, t: o.h });
  });

  if (D.ground) {
    const g = D.ground, w = g.hi[0] - g.lo[0], h = g.hi[1] - g.lo[1];
    const plane = new THREE.Mesh(new THREE.PlaneGeometry(w, h),
      new THREE.MeshLambertMaterial({ color: 0x6e8b3d, side: THREE.DoubleSide }));
    plane.position.set(0.5 * (g.lo[0] + g.hi[0]), 0.5 * (g.lo[1] + g.hi[1]), g.z - 1e-3);
    group(["harvest", "ground"]).add(plane);
  }

  // Traces grow with the clock.
  const traceRoot = group(["harvest", "traces"]);
  const traces = D.traces.map((tr) => {
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(f32(tr.p), 3));
    g.setDrawRange(0, 0);
    const line = new THREE.Line(g, new THREE.LineBasicMaterial({ color: tr.color }));
    line.frustumCulled = false;
    traceRoot.add(line);
    return { g: g, t: f32(tr.t) };
  });

  // Animation.
  const A = D.anim, times = f32(A.t), tracks = f32(A.tracks), J = A.joints.length;
  const plat = A.platform ? f32(A.platform) : null;
  const T_END = times[times.length - 1], T0 = times[0];
  const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
  const pa = new THREE.Vector3(), pb = new THREE.Vector3();
  function search(arr, t) {  // last index with arr[i] <= t
    let lo = 0, hi = arr.length - 1;
    if (t <= arr[0]) return 0;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (arr[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }
  function blend(node, a, stride, k, off, u, k2) {
    const i = k * stride + off, j = k2 * stride + off;
    pa.set(a[i], a[i + 1], a[i + 2]); pb.set(a[j], a[j + 1], a[j + 2]);
    qa.set(a[i + 3], a[i + 4], a[i + 5], a[i + 6]); qb.set(a[j + 3], a[j + 4], a[j + 5], a[j + 6]);
    node.position.copy(pa.lerp(pb, u));
    node.quaternion.copy(qa.slerp(qb, u));
  }
  function pose(t) {
    const k = search(times, t), k2 = Math.min(k + 1, times.length - 1);
    const u = k2 > k ? Math.min(1, Math.max(0, (t - times[k]) / (times[k2] - times[k]))) : 0;
    for (let j = 0; j < J; j++) blend(jointNode(A.joints[j]), tracks, 7 * J, k, 7 * j, u, k2);
    if (plat) blend(platform, plat, 7, k, 0, u, k2);
    hiddenMeshes.forEach((h) => { h.mesh.visible = t < h.t; });
    hideable.forEach((h) => {
      const show = t < h.t;
      if (show !== h.shown) {
        h.shown = show;
        h.im.setMatrixAt(h.i, show ? h.M : zero);
        h.im.instanceMatrix.needsUpdate = true;
      }
    });
    let drawn = 0;
    traces.forEach((tr) => {
      const n = t <= tr.t[0] ? 0 : search(tr.t, t) + 1;
      tr.g.setDrawRange(0, n);
      drawn += n;
    });
    document.body.dataset.tracePoints = drawn;
  }

  // Camera: the robot and its working canopy, looking across the alley. meshcat rotates its
  // scene into three.js' y-up world and hangs the camera under a node that undoes it; the
  // orbit controls work in that y-up world, so the framing is computed there: (x, y, z) of the
  // row frame is (x, z, -y) in it.
  const up = (v) => new THREE.Vector3(v[0], v[2], -v[1]);
  pose(T0);
  viewer.scene.updateMatrixWorld(true);
  const points = [];
  function addBox(b) {
    for (let c = 0; c < 8; c++) points.push(new THREE.Vector3(
      c & 1 ? b.max.x : b.min.x, c & 2 ? b.max.y : b.min.y, c & 4 ? b.max.z : b.min.z));
  }
  robotRoot.traverse((o) => { if (o.isMesh) addBox(new THREE.Box3().setFromObject(o)); });
  (D.canopy || []).forEach((b) => addBox(new THREE.Box3().setFromPoints([up(b.slice(0, 3)),
                                                                          up(b.slice(3))])));
  if (!points.length) {
    addBox(new THREE.Box3(new THREE.Vector3(-1, 0, -1), new THREE.Vector3(1, 2, 1)));
  }
  const box = new THREE.Box3().setFromPoints(points);
  const cam = viewer.camera, W = window.innerWidth || 800, H = window.innerHeight || 600;
  cam.aspect = W / H; cam.updateProjectionMatrix();
  let target = D.camera.target ? up(D.camera.target) : box.getCenter(new THREE.Vector3());
  let offset;
  if (D.camera.offset) {
    offset = up(D.camera.offset);
  } else {
    // The nearest distance at which every point is inside 90 % of the view, then the view
    // re-centred on the points' projected extent (twice).
    const dir = up(D.camera.dir).normalize(), probe = cam.clone();
    function extent(d) {
      probe.position.copy(target).addScaledVector(dir, d);
      probe.up.set(0, 1, 0); probe.lookAt(target); probe.updateMatrixWorld(true);
      const e = { x0: 1e9, x1: -1e9, y0: 1e9, y1: -1e9, behind: false };
      points.forEach((p) => {
        const v = p.clone().project(probe);
        if (v.z >= 1 || v.z <= -1) e.behind = true;
        e.x0 = Math.min(e.x0, v.x); e.x1 = Math.max(e.x1, v.x);
        e.y0 = Math.min(e.y0, v.y); e.y1 = Math.max(e.y1, v.y);
      });
      return e;
    }
    let d = 60;
    for (let pass = 0; pass < 3; pass++) {
      let lo = 0.2, hi = 60;
      for (let it = 0; it < 40; it++) {
        const mid = 0.5 * (lo + hi), e = extent(mid);
        const ok = !e.behind && Math.max(-e.x0, e.x1, -e.y0, e.y1) <= 0.9;
        if (ok) hi = mid; else lo = mid;
      }
      d = hi;
      if (pass === 2) break;
      const e = extent(d), halfH = d * Math.tan((cam.fov * Math.PI) / 360);
      const right = new THREE.Vector3().setFromMatrixColumn(probe.matrixWorld, 0);
      const upv = new THREE.Vector3().setFromMatrixColumn(probe.matrixWorld, 1);
      target = target.clone()
        .addScaledVector(right, 0.5 * (e.x0 + e.x1) * halfH * cam.aspect)
        .addScaledVector(upv, 0.5 * (e.y0 + e.y1) * halfH);
    }
    offset = dir.multiplyScalar(d);
  }
  cam.position.copy(target).add(offset);
  viewer.controls.target.copy(target);
  viewer.controls.update();
  viewer.set_dirty();
  function reportCamera() {
    const c = viewer.controls.target, p = cam.position;
    document.body.dataset.camera = JSON.stringify({ target: [c.x, -c.z, c.y],
      position: [p.x, -p.z, p.y] });
  }
  reportCamera();
  // With a moving platform the camera follows the robot body's translation (a checkbox turns
  // it off); orbiting and zooming still work around the moved target.
  const followBox = document.getElementById("hp-follow");
  const platform0 = platform.position.clone();
  const shifted = new THREE.Vector3();
  if (!plat) followBox.parentElement.style.display = "none";
  function follow() {
    if (!plat || !followBox.checked) return;
    const want = up(platform.position.clone().sub(platform0).toArray());
    const step = want.clone().sub(shifted);
    if (step.lengthSq() === 0) return;
    cam.position.add(step);
    viewer.controls.target.add(step);
    viewer.controls.update();
    shifted.copy(want);
    reportCamera();
  }

  // Overlay and legend.
  const O = D.overlay;
  document.getElementById("hp-title").textContent = O.title;
  const legend = document.getElementById("hp-legend");
  const swatch = (c) => '<span class="hp-swatch" style="background:#' +
    c.toString(16).padStart(6, "0") + '"></span>';
  const ENT = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" };
  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ENT[c]);
  legend.innerHTML = "<b>Colours</b>" + D.legend.map((r) =>
    "<div>" + swatch(r.color) + esc(r.label) + "</div>").join("") +
    "<div>" + swatch(0xb0b8c0) + "robot (its mesh colours)</div>" +
    (D.ground ? "<div>" + swatch(0x6e8b3d) + "ground</div>" : "");
  const armsTable = document.getElementById("hp-arms");
  if (O.arms.length) {
    armsTable.innerHTML = "<tr><th>arm</th><th>picked</th><th>to pick</th><th>doing</th></tr>" +
      O.arms.map((a, i) => '<tr><td>' + esc(a.name) + '</td><td id="hp-picked-' + i +
        '"></td><td id="hp-left-' + i + '"></td><td id="hp-action-' + i + '"></td></tr>').join("");
  }
  const count = (sorted, t) => {
    let n = 0;
    while (n < sorted.length && sorted[n] <= t) n++;
    return n;
  };
  let shown = "";
  function overlay(t) {
    const parts = [];
    const clock = "simulated t = " + t.toFixed(1) + " s of " + T_END.toFixed(1) + " s (×" +
      A.speed + ")";
    const picked = count(O.fruit_hidden, t);
    // a scene without fruit (any robot's plan) gets no fruit counter
    const fruit = O.n_fruit > 0 ? "fruit on the canopy: " + (O.n_fruit - picked) + " of " +
      O.n_fruit + " (" + picked + " picked)" : "";
    parts.push(clock, fruit);
    const cells = O.arms.map((a) => {
      const p = count(a.picked, t);
      const act = a.actions.find((x) => x[0] <= t && t < x[1]);
      return [String(p), String(a.picked.length - p), act ? act[2] : "idle"];
    });
    const key = parts.join("|") + JSON.stringify(cells);
    if (key === shown) return;
    shown = key;
    document.getElementById("hp-clock").textContent = clock;
    const f = document.getElementById("hp-fruit");
    f.textContent = fruit;
    f.dataset.picked = picked;
    cells.forEach((c, i) => {
      document.getElementById("hp-picked-" + i).textContent = c[0];
      document.getElementById("hp-left-" + i).textContent = c[1];
      document.getElementById("hp-action-" + i).textContent = c[2];
    });
    document.body.dataset.t = t.toFixed(3);
  }

  // Clock: real time × speed, looping with a short hold at the end; #t=.. opens paused.
  const opts = {};
  location.hash.replace(/^#/, "").split("&").filter((s) => s).forEach((s) => {
    const [k, v] = s.split("="); opts[k] = v === undefined ? true : v;
  });
  if (opts.clean) document.body.classList.add("hp-clean");
  let t = T0, playing = times.length > 1, last = null, lastDraw = -1;
  if (opts.t !== undefined) {
    t = Math.min(T_END, Math.max(T0, parseFloat(opts.t) || T0));
    playing = false;
  }
  const play = document.getElementById("hp-play"), slider = document.getElementById("hp-slider");
  slider.min = T0; slider.max = T_END; slider.step = Math.max(1e-3, (T_END - T0) / 1000);
  function draw() {
    const tc = Math.min(t, T_END);
    pose(tc);
    follow();
    overlay(tc);
    slider.value = tc;
    play.textContent = playing ? "pause" : "play";
    viewer.set_dirty();
  }
  play.onclick = () => { playing = !playing; last = null; draw(); };
  slider.oninput = () => { t = parseFloat(slider.value); playing = false; draw(); };
  function tick(now) {
    requestAnimationFrame(tick);
    if (!playing) { last = null; return; }
    if (last === null) last = now;
    const dt = (now - last) / 1000;
    if (now - lastDraw < 50) return;  // at most 20 redraws per second
    last = now; lastDraw = now;
    t += dt * A.speed;
    if (t > T_END + 1.5 * A.speed) t = T0;
    draw();
  }
  draw();
  requestAnimationFrame(tick);
  window.harvestPreview = { viewer: viewer, seek: (x) => { t = x; playing = false; draw(); } };
})();
"""
