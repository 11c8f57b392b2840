"""Self-contained meshcat HTML preview of a robot, its scene and an animated run.

The preview is built with Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer` (robot
meshes) and meshcat's :class:`~meshcat.animation.Animation` (one keyframe per sample of the
run), then frozen into one HTML file by ``vis.static_html()``: the meshcat viewer's
JavaScript, the meshes and the animation are all embedded, so the file opens in a browser
with no network and no server.

Building it starts a private meshcat server subprocess on loopback (that is how meshcat
records a scene); it is stopped before :func:`preview_html` returns.

Colours: fruit red (apple) / yellow-green (pear) by name or ``fruit_colors``, branches and
posts brown/grey, wires dark grey, everything else light grey; the end-effector tip trace
of each animated arm is drawn as a line.
"""

from __future__ import annotations

import contextlib
import io
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import meshcat
import meshcat.animation
import meshcat.geometry as mg
import numpy as np
import numpy.typing as npt
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.scene.scene import Box, Capsule, Cylinder, Scene, Sphere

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
    "trace": 0x1E64FF,
}
_TRACE_COLOURS = (0x1E64FF, 0xFF8C00, 0x00A0A0, 0xA000A0)
_ROT_Y_TO_Z = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""meshcat cylinders run along their local y axis; this maps local y onto z."""


@dataclass(frozen=True)
class PreviewRun:
    """A run to animate: full robot configurations at increasing times.

    Attributes:
        times_s: ``(m,)`` increasing sample times, s (simulated time).
        q: ``(m, nq)`` full Pinocchio configurations of the robot at those times, rad.
        hidden_from_s: Scene object name → time from which the object is hidden, s (a
            picked fruit disappears when it is picked).
        traces: Frame names whose world positions are drawn as a line over the run (for
            example each arm's end-effector tip).
    """

    times_s: np.ndarray
    q: np.ndarray
    hidden_from_s: Mapping[str, float] = field(default_factory=dict)
    traces: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        t = np.asarray(self.times_s, dtype=float).reshape(-1)
        q = np.asarray(self.q, dtype=float)
        if q.ndim != 2 or q.shape[0] != t.size or t.size == 0:
            raise InvalidInputError(
                f"q must have shape (m, nq) with m = len(times_s) = {t.size}, got {q.shape}"
            )
        if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)) or not np.all(np.isfinite(q)):
            raise InvalidInputError("times_s must be finite and strictly increasing; q finite")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "traces", tuple(self.traces))


def _object_colour(name: str, fruit_colors: Mapping[str, int]) -> int:
    if name in fruit_colors:
        return int(fruit_colors[name])
    low = name.lower()
    for key in ("pear", "apple", "fruit", "branch", "post", "wire", "leaf"):
        if key in low:
            return _COLOURS[key]
    return 0xB4B4B4


def _add_scene(vis: meshcat.Visualizer, scene: Scene, fruit_colors: Mapping[str, int]) -> None:
    for obj in scene.objects:
        node = vis["scene"][obj.name.replace("/", "_")]
        material = mg.MeshLambertMaterial(color=_object_colour(obj.name, fruit_colors))
        if isinstance(obj, Sphere):
            node.set_object(mg.Sphere(obj.radius_m), material)
            node.set_transform(obj.pose)
        elif isinstance(obj, Box):
            node.set_object(mg.Box(list(obj.size_m)), material)
            node.set_transform(obj.pose)
        elif isinstance(obj, Cylinder):
            node.set_object(mg.Cylinder(obj.length_m, obj.radius_m), material)
            node.set_transform(obj.pose @ _ROT_Y_TO_Z)
        elif isinstance(obj, Capsule):
            # Drawn as its cylinder plus two end spheres.
            node["body"].set_object(mg.Cylinder(obj.length_m, obj.radius_m), material)
            node["body"].set_transform(_ROT_Y_TO_Z)
            for k, sign in enumerate((-1.0, 1.0)):
                T = np.eye(4)
                T[2, 3] = sign * obj.length_m / 2.0
                node[f"cap{k}"].set_object(mg.Sphere(obj.radius_m), material)
                node[f"cap{k}"].set_transform(T)
            node.set_transform(obj.pose)


def _set_camera(vis: meshcat.Visualizer, target: npt.ArrayLike, offset: npt.ArrayLike) -> None:
    T = np.eye(4)
    T[:3, 3] = np.asarray(target, dtype=float).reshape(3)
    vis["/Cameras/default"].set_transform(T)
    # The camera node below "rotated" lives in three.js' y-up convention: (x, z, -y).
    dx, dy, dz = (float(v) for v in np.asarray(offset, dtype=float).reshape(3))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)


def _frame_positions(model: pin.Model, frames: Sequence[str], q: np.ndarray) -> np.ndarray:
    data = model.createData()
    ids = []
    for name in frames:
        if not model.existFrame(name):
            raise InvalidInputError(f"trace frame {name!r} is not a frame of the robot model")
        ids.append(model.getFrameId(name))
    out = np.empty((len(frames), q.shape[0], 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        for j, fid in enumerate(ids):
            out[j, k] = data.oMf[fid].translation
    return out


def preview_html(
    robot: Any,
    scene: Scene,
    run: PreviewRun | None = None,
    *,
    q_static: npt.ArrayLike | None = None,
    fps: float = 10.0,
    playback_speed: float = 1.0,
    fruit_colors: Mapping[str, int] | None = None,
    camera_target: npt.ArrayLike = (0.0, 0.6, 1.1),
    camera_offset: npt.ArrayLike = (3.2, -1.4, 0.5),
) -> str:
    """Build the self-contained HTML preview.

    Args:
        robot: A :class:`harvest_plan.robot.robot.Robot` (anything with ``model`` and
            ``visual_model``; ``collision_model`` is optional).
        scene: Obstacles to draw, in ``world``.
        run: The animated run; ``None`` draws the robot at ``q_static`` only.
        q_static: ``(nq,)`` configuration shown without a run (default: neutral), rad.
        fps: Animation samples per second of simulated time (the run is resampled).
        playback_speed: Simulated seconds per second of playback (> 0; 10 plays a 300 s
            run in 30 s).
        fruit_colors: Optional object name → 0xRRGGBB colour overrides.
        camera_target: (3,) point the camera orbits and looks at, ``world``, m.
        camera_offset: (3,) camera position relative to the target, ``world``, m.

    Returns:
        The HTML document as a string.

    Raises:
        InvalidInputError: On a configuration of the wrong size or bad fps/speed values.
    """
    model: pin.Model = robot.model
    if fps <= 0 or playback_speed <= 0:
        raise InvalidInputError(f"fps and playback_speed must be > 0, got {fps}, {playback_speed}")
    if run is not None and run.q.shape[1] != model.nq:
        raise InvalidInputError(
            f"run.q has {run.q.shape[1]} columns; the robot has nq = {model.nq}"
        )
    q0 = pin.neutral(model) if q_static is None else np.asarray(q_static, dtype=float)
    if q0.shape != (model.nq,):
        raise InvalidInputError(f"q_static must have shape ({model.nq},), got {q0.shape}")

    # meshcat prints the server URL on stdout; library code must not print.
    with contextlib.redirect_stdout(io.StringIO()):
        vis = meshcat.Visualizer()
    try:
        viz = MeshcatVisualizer(model, getattr(robot, "collision_model", None), robot.visual_model)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName="robot")
        _add_scene(vis, scene, fruit_colors or {})
        _set_camera(vis, camera_target, camera_offset)
        viz.display(q0 if run is None else run.q[0])
        if run is not None:
            _add_animation(vis, viz, scene, run, fps, playback_speed)
        html: str = vis.static_html()
    finally:
        proc = getattr(vis.window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait()
    return html


def _add_animation(
    vis: meshcat.Visualizer,
    viz: Any,
    scene: Scene,
    run: PreviewRun,
    fps: float,
    playback_speed: float,
) -> None:
    t_end = float(run.times_s[-1])
    n = max(2, int(np.floor((t_end - run.times_s[0]) * fps)) + 1)
    ts = np.linspace(float(run.times_s[0]), t_end, n)
    # Piecewise-linear resampling of the run (the run itself is densely sampled).
    qs = np.stack([np.interp(ts, run.times_s, run.q[:, j]) for j in range(run.q.shape[1])], axis=1)
    anim_fps = fps * playback_speed
    anim = meshcat.animation.Animation(default_framerate=anim_fps)
    viewer = viz.viewer
    try:
        for k, qk in enumerate(qs):
            with anim.at_frame(vis, k) as frame:
                viz.viewer = frame  # pinocchio's display() writes through self.viewer
                viz.display(qk)
    finally:
        viz.viewer = viewer
    names = set(scene.names)
    for name, t_hide in run.hidden_from_s.items():
        if name not in names:
            raise InvalidInputError(f"hidden object {name!r} is not in the scene")
        k_hide = int(np.searchsorted(ts, t_hide))
        node = name.replace("/", "_")
        with anim.at_frame(vis, 0) as frame:
            frame["scene"][node].set_property("visible", "boolean", True)
        if k_hide < n:
            with anim.at_frame(vis, max(k_hide, 1)) as frame:
                frame["scene"][node].set_property("visible", "boolean", False)
    if run.traces:
        positions = _frame_positions(viz.model, run.traces, run.q)
        for j, name in enumerate(run.traces):
            pts = positions[j].T.astype(np.float32)
            colour = _TRACE_COLOURS[j % len(_TRACE_COLOURS)]
            vis["traces"][name].set_object(
                mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=colour))
            )
    vis.set_animation(anim, play=True, repetitions=1)
    logger.info("preview animation: %d frames over %.1f s simulated", n, t_end)


def write_preview(
    path: str | Path, robot: Any, scene: Scene, run: PreviewRun | None = None, **kwargs: Any
) -> Path:
    """Write :func:`preview_html` to ``path`` (parents created).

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
    out.write_text(preview_html(robot, scene, run, **kwargs), encoding="utf-8")
    return out
