"""Audit of the platform's travel: the parked robot moving along the row, against the truth.

While the platform moves from one stop to the next, the arms stay where they are (at their
drop poses) and the whole robot translates along the row's x. Relative to the robot the
scene translates the other way, so the move is checked as one static configuration against
a scene holding every nearby object once per position, no more than ``max_sweep_m`` apart
(a pure translation moves every robot point by exactly that much): a contact between two
positions is then at most ``max_sweep_m / 2`` deep. Exact meshes, the core's checker. Frames:
the robot's ``world`` at the stop the move starts from; times on the row clock, s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from harvest_plan.executive.audit import contact_kind
from harvest_plan.executive.backend import PlanningBackend
from harvest_plan.executive.report import Contact
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import Box, Mesh, Primitive, Scene, Sphere

__all__ = ["audit_platform_move", "swept_scene"]

_SEP = "@"


def _reach_m(obj: Primitive) -> float:
    """Radius of a ball around the object's centre that contains it, m."""
    if isinstance(obj, Sphere):
        return obj.radius_m
    if isinstance(obj, Box):
        return 0.5 * float(np.linalg.norm(obj.size_m))
    if isinstance(obj, Mesh):
        return obj.bounding_radius_m
    return 0.5 * obj.length_m + obj.radius_m


def swept_scene(
    robot: DualArmRobot, scene: Scene, qs: np.ndarray, distance_m: float, max_sweep_m: float
) -> tuple[Scene, np.ndarray]:
    """``scene`` as the parked robot meets it while the platform moves ``distance_m`` along +x.

    Every object that comes near the robot parked at any of ``qs`` ((m, nq) rad) once per
    platform position, shifted by ``-shift`` and named ``<name>@<k>``; positions at most
    ``max_sweep_m`` apart. Returns the scene and the ``(n + 1,)`` shifts, m.
    """
    n = max(1, int(np.ceil(distance_m / max_sweep_m)))
    shifts = np.linspace(0.0, distance_m, n + 1)
    # Only objects that come near the robot on the way matter (those ahead come closer): the
    # box around every frame, grown by more than any link reaches from its frame.
    frames = np.vstack([robot.frame_positions(q) for q in np.atleast_2d(qs)])
    lo, hi = frames.min(axis=0) - 0.5, frames.max(axis=0) + 0.5
    hi[0] += distance_m
    near = [
        o
        for o in scene.objects
        if np.all(o.pose[:3, 3] + _reach_m(o) >= lo) and np.all(o.pose[:3, 3] - _reach_m(o) <= hi)
    ]
    offsets = np.zeros((len(shifts), 3))
    offsets[:, 0] = -shifts
    copies = [
        c
        for o in near
        for c in o.translated_copies(offsets, [f"{o.name}{_SEP}{k}" for k in range(len(shifts))])
    ]
    return Scene(tuple(copies)), shifts


def audit_platform_move(
    robot: DualArmRobot,
    backend: PlanningBackend,
    scene: Scene,
    q: np.ndarray,
    distance_m: float,
    time_of: Callable[[float], float],
    max_sweep_m: float,
) -> list[Contact]:
    """Contacts of the parked robot ``q`` while the platform moves ``distance_m`` along +x.

    Args:
        robot: The robot.
        backend: A checker; its scene is replaced (callers must forget what it held).
        scene: The real scene at the start of the move, ``world``.
        q: ``(nq,)`` configuration during the move, rad.
        distance_m: Travel, m (>= 0).
        time_of: Row-clock time at which the platform has travelled a given distance, s.
        max_sweep_m: Largest travel between two checked positions, m (> 0).

    Returns:
        One contact per colliding object, at the first position where it touches.
    """
    swept, shifts = swept_scene(robot, scene, q[None], distance_m, max_sweep_m)
    if not swept.objects:
        return []
    backend.set_scene(swept)
    first: dict[str, tuple[int, tuple[str, str]]] = {}
    # The backend names the first contact only: take each colliding object out in turn.
    while not bool(backend.is_free(q[None])[0]):
        hits = backend.contacts(q)
        if not hits:
            break
        a, b = hits[0]
        obj, link = (a, b) if _SEP in a else (b, a)
        if _SEP not in obj:  # the robot against itself: not the platform's doing
            break
        base, idx = obj.rsplit(_SEP, 1)
        if base not in first or int(idx) < first[base][0]:
            first[base] = (int(idx), (link, base))
        swept = swept.without([o.name for o in swept.objects if o.name.startswith(base + _SEP)])
        backend.set_scene(swept)
    return [
        Contact(time_of(float(shifts[k])), contact_kind(pair), pair, phase="travel")
        for k, pair in sorted(first.values())
    ]
