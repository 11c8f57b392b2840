"""Python-side collision checks of a robot plus a scene, with the exact meshes or the fast model.

For tests, validation and benchmarks (the planner's checks run in the compiled core). The fast
verdict uses a :class:`~harvest_plan.collision.capsules.CapsuleModel`: a robot pair listed in
``model.exact_link_pairs`` counts only when its wraps overlap *and* its meshes collide.

Coal's cached GJK guess is switched off in every request used here
(:func:`disable_cached_gjk_guess`): with it, one capsule–cylinder overlap of 9 mm was reported
free in 20,000 states, depending on the state checked before.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan.collision.capsules import CapsuleModel
from harvest_plan.exceptions import SceneError
from harvest_plan.robot.robot import Robot, disable_cached_gjk_guess
from harvest_plan.scene.scene import ANY_LINK, Scene

__all__ = ["CollisionChecker", "disable_cached_gjk_guess"]


class CollisionChecker:
    """Python-side collision check of a robot plus a scene, exact or fast (for tests, benchmarks).

    ``fast`` uses the capsule model: a robot pair in ``model.exact_link_pairs`` counts only when
    its wraps overlap and its meshes collide. Scene objects are checked against every robot
    link except the ``scene.allowed`` pairs. Not thread-safe (holds Pinocchio data).
    """

    def __init__(self, robot: Robot, scene: Scene | None = None, model: CapsuleModel | None = None):
        """Build the geometry models.

        Args:
            robot: The robot.
            scene: Obstacles (``world`` frame); None for self-collision only.
            model: The capsule model for a fast checker; None checks the exact meshes.
        """
        self.robot = robot
        self._data = robot.model.createData()
        scene = scene or Scene()
        allowed = set(scene.allowed_pairs(self._link_names()))
        exact = set(model.exact_link_pairs) if model is not None else set()
        if model is None:
            shapes = [
                (robot.link_of_geometry(i), go)
                for i, go in enumerate(robot.collision_model.geometryObjects)
            ]
        else:
            shapes = model.geometry_objects(robot)
        active = set(robot.active_link_pairs())
        self._main = pin.GeometryModel()
        self._confirm_wraps = pin.GeometryModel()
        links = [link for link, _ in shapes]
        for _, go in shapes:
            self._main.addGeometryObject(go)
            self._confirm_wraps.addGeometryObject(go)
        self._confirm_pairs: list[tuple[str, str]] = []
        for i in range(len(links)):
            for j in range(i + 1, len(links)):
                pair = (min(links[i], links[j]), max(links[i], links[j]))
                if pair not in active:
                    continue
                target = self._confirm_wraps if pair in exact else self._main
                target.addCollisionPair(pin.CollisionPair(i, j))
                if pair in exact:
                    self._confirm_pairs.append(pair)
        self._scene_pairs: dict[tuple[str, str], list[int]] = {}
        for obj in scene.to_geometry_objects():
            j = self._main.addGeometryObject(obj)
            for i, link in enumerate(links):
                self._scene_pairs.setdefault((obj.name, link), []).append(
                    len(self._main.collisionPairs)
                )
                self._main.addCollisionPair(pin.CollisionPair(i, j))
        self._main_data = pin.GeometryData(self._main)
        self.set_allowed(allowed)
        self._wrap_data = pin.GeometryData(self._confirm_wraps)
        disable_cached_gjk_guess(self._main_data)
        disable_cached_gjk_guess(self._wrap_data)
        # Exact mesh pairs, grouped by link pair, to confirm a wrap overlap.
        self._exact = robot.collision_model
        self._exact_data = pin.GeometryData(self._exact)
        disable_cached_gjk_guess(self._exact_data)
        self._exact_index: dict[tuple[str, str], list[int]] = {}
        for k, cp in enumerate(self._exact.collisionPairs):
            a, b = robot.link_of_geometry(cp.first), robot.link_of_geometry(cp.second)
            pair = (min(a, b), max(a, b))
            if pair in exact:
                self._exact_index.setdefault(pair, []).append(k)

    def set_allowed(self, pairs: Iterable[tuple[str, str]]) -> None:
        """Replace the allowed ``(object name, link name)`` contacts (``"*"`` = every link).

        Raises:
            SceneError: If a pair names an object that is not in the scene.
        """
        links = self._link_names()
        wanted: set[tuple[str, str]] = set()
        objects = {o for o, _ in self._scene_pairs}
        for obj, link in pairs:
            if obj not in objects:
                raise SceneError(f"allowed pair ({obj!r}, {link!r}): no such object in the scene")
            if link == ANY_LINK:
                wanted.update((obj, name) for name in links)
            else:
                wanted.add((obj, link))
        for key, indices in self._scene_pairs.items():
            for k in indices:
                if key in wanted:
                    self._main_data.deactivateCollisionPair(k)
                else:
                    self._main_data.activateCollisionPair(k)

    def _link_names(self) -> list[str]:
        return [f.name for f in self.robot.model.frames if f.type == pin.FrameType.BODY]

    def in_collision(self, q: npt.ArrayLike) -> bool:
        """True if the full configuration ``q`` ((nq,), rad) is in collision."""
        model, data = self.robot.model, self._data
        qa = np.asarray(q, dtype=np.float64)
        if pin.computeCollisions(model, data, self._main, self._main_data, qa, True):
            return True
        if not self._confirm_pairs:
            return False
        pin.computeCollisions(model, data, self._confirm_wraps, self._wrap_data, qa, False)
        overlapping = {
            self._confirm_pairs[k]
            for k in range(len(self._confirm_pairs))
            if self._wrap_data.collisionResults[k].isCollision()
        }
        if not overlapping:
            return False
        pin.updateGeometryPlacements(model, data, self._exact, self._exact_data)
        for pair in overlapping:
            for k in self._exact_index.get(pair, []):
                if pin.computeCollision(self._exact, self._exact_data, k):
                    return True
        return False
