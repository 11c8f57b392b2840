"""Whether one arm's configuration is collision-free with the other arm left out.

:class:`ArmFeasibility` checks one arm's links (exact collision meshes, Coal) against the
objects of a scene and against the parts of the robot that do not move with the *other*
arm (the body, the pedestals, the arm bases, this arm's own links, with the robot's
disabled pairs left out as everywhere else). The other arm's moving links are ignored: it
may be anywhere at that time, so a contact with it says nothing about what any schedule can
do. The makespan bound (:mod:`~harvest_plan.executive.stop_planner`) uses it with the static
trellis only, to drop the grasps no schedule can execute; the stop planner with the known
scene (trellis and map fruit), so that its options are grasps the arm can actually take.

Joint values in rad; scenes in ``world``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import Scene

__all__ = ["ArmFeasibility"]


class ArmFeasibility:
    """Exact single-arm collision checks of configurations (see the module docs)."""

    def __init__(self, robot: DualArmRobot) -> None:
        """Set up the checks of ``robot``'s two arms (``robot.arms``)."""
        import pinocchio as pin

        self.robot = robot
        model, gmodel = robot.model, robot.collision_model
        self._data, self._gdata = model.createData(), pin.GeometryData(gmodel)
        arm_joints = {
            arm: {model.getJointId(n) for n in robot.groups[arm].joint_names} for arm in robot.arms
        }

        def moves_with(gid: int, arm: str) -> bool:
            support = set(model.supports[gmodel.geometryObjects[gid].parentJoint])
            return bool(support & arm_joints[arm])

        n = len(gmodel.geometryObjects)
        self._moving: dict[str, list[int]] = {}
        self._pairs: dict[str, list[tuple[int, int]]] = {}
        for arm in robot.arms:
            other = [a for a in robot.arms if a != arm]
            moving = [g for g in range(n) if moves_with(g, arm)]
            still = {g for g in range(n) if not any(moves_with(g, o) for o in other)}
            self._moving[arm] = moving
            self._pairs[arm] = [
                (i, j)
                for i, j in robot.collision_pairs()
                if (i in moving and j in still) or (j in moving and i in still)
            ]
        for go in gmodel.geometryObjects:
            go.geometry.computeLocalAABB()
        self._local_centre = [
            np.asarray(go.geometry.aabb_center, dtype=float) for go in gmodel.geometryObjects
        ]
        self._radius = np.array([float(go.geometry.aabb_radius) for go in gmodel.geometryObjects])
        self._pair_index = {
            arm: (
                np.array([i for i, _ in pairs], dtype=int),
                np.array([j for _, j in pairs], dtype=int),
            )
            for arm, pairs in self._pairs.items()
        }
        self._scene_cache: dict[int, tuple[Scene, Any]] = {}

    def _scene(self, scene: Scene) -> tuple[list[tuple[str, Any, Any]], np.ndarray, np.ndarray]:
        """Scene shapes with poses, and their bounding spheres (cached per scene object)."""
        entry = self._scene_cache.get(id(scene))
        if entry is None or entry[0] is not scene:  # the entry holds its scene: no id reuse
            shapes = scene.to_coal()
            centres, radii = np.zeros((len(shapes), 3)), np.zeros(len(shapes))
            for k, (_, shape, T) in enumerate(shapes):
                shape.computeLocalAABB()
                centres[k] = T.transform(np.asarray(shape.aabb_center, dtype=float))
                radii[k] = float(shape.aabb_radius)
            entry = (scene, (shapes, centres, radii))
            self._scene_cache[id(scene)] = entry
        return entry[1]

    def is_free(
        self, arm: str, q_arm: np.ndarray, scene: Scene, ignore: frozenset[str] = frozenset()
    ) -> bool:
        """Whether ``arm`` at ``q_arm`` (6,) touches neither ``scene`` nor the still robot.

        Args:
            arm: ``"upper"`` or ``"lower"``.
            q_arm: The arm's joint values, rad.
            scene: Objects to check against (``world``).
            ignore: Scene object names left out (e.g. the target fruit).
        """
        import coal
        import pinocchio as pin

        robot = self.robot
        model, gmodel = robot.model, robot.collision_model
        q = robot.neutral()
        q[robot.groups[arm].q_indices] = np.asarray(q_arm, dtype=float)
        pin.updateGeometryPlacements(model, self._data, gmodel, self._gdata, q)
        oMg = self._gdata.oMg
        geoms = gmodel.geometryObjects
        centre = np.array(
            [oMg[g].act(c) for g, c in enumerate(self._local_centre)], dtype=float
        ).reshape(-1, 3)
        tf: dict[int, Any] = {}

        def place(g: int) -> Any:
            if g not in tf:
                tf[g] = coal.Transform3s(oMg[g].rotation, oMg[g].translation)
            return tf[g]

        # Bounding spheres that do not meet cannot collide: a conservative prefilter.
        pi, pj = self._pair_index[arm]
        near_pairs = (
            np.linalg.norm(centre[pi] - centre[pj], axis=1) <= self._radius[pi] + self._radius[pj]
        )
        for i, j in zip(pi[near_pairs], pj[near_pairs], strict=True):
            res = coal.CollisionResult()
            gi, gj = geoms[int(i)].geometry, geoms[int(j)].geometry
            if coal.collide(gi, place(int(i)), gj, place(int(j)), coal.CollisionRequest(), res):
                return False
        shapes, centres, radii = self._scene(scene)
        if not shapes:
            return True
        moving = self._moving[arm]
        d = np.linalg.norm(centres[None, :, :] - centre[moving][:, None, :], axis=2)
        near = d <= radii[None, :] + self._radius[moving][:, None]
        for r, k in zip(*np.nonzero(near), strict=True):
            name, shape, T_obj = shapes[int(k)]
            if name in ignore:
                continue
            g = moving[int(r)]
            res = coal.CollisionResult()
            if coal.collide(
                geoms[g].geometry, place(g), shape, T_obj, coal.CollisionRequest(), res
            ):
                return False
        return True
