"""One planning backend shared by every step of the executive, scene switched on demand.

A :class:`~harvest_plan.executive.backend.PlanningBackend` holds one scene at a time, and building a
scene for the core is not free. :class:`SceneSwitch` remembers which variant the backend
holds (a base scene, the objects removed from it, the allowed object–link contacts) and
calls ``set_scene`` only when another variant is asked for.
"""

from __future__ import annotations

from harvest_plan.executive.backend import PlanningBackend
from harvest_plan.scene.scene import Scene

__all__ = ["SceneSwitch"]


class SceneSwitch:
    """The backend plus the scene variant it holds now."""

    def __init__(self, backend: PlanningBackend) -> None:
        """Wrap ``backend`` (its current scene is treated as unknown)."""
        self.backend = backend
        self._base: Scene | None = None
        self._key: object = None

    def use(
        self, base: Scene, removed: frozenset[str], allowed: tuple[tuple[str, str], ...]
    ) -> None:
        """Make the backend check against ``base`` without ``removed``, with ``allowed``.

        Names in ``removed`` that ``base`` lacks are ignored, and so are ``allowed`` pairs
        whose object is not left in the scene. The variant is known by the ``base`` object
        itself (kept here, so a new scene can never pass for it by reusing its ``id``).
        """
        if self._base is base and self._key == (removed, allowed):
            return
        names = set(base.names)
        scene = base.without(sorted(removed & names))
        left = set(scene.names)
        allowed_ok = [p for p in allowed if p[0] in left]
        if allowed_ok:
            scene = scene.with_allowed(allowed_ok)
        self.backend.set_scene(scene)
        self._base = base
        self._key = (removed, allowed)

    def use_robot_only(self) -> None:
        """Make the backend check the robot against itself only (an empty scene)."""
        self.use(Scene(), frozenset(), ())
        self.forget()  # the empty scene is a temporary: never match it again

    def forget(self) -> None:
        """Treat the backend's scene as unknown (someone else may have changed it)."""
        self._base = None
        self._key = None
