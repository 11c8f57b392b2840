"""Which arms can grasp a fruit from below (the harvest rate's denominators).

Two definitions, both for the grasp pose of
:func:`harvest_plan.harvest.grasp.grasp_poses_from_below`
(tool up, the tip ``grasp_tip_offset_m`` into the fruit) with an IK solution within the joint
limits: :meth:`Reachability.ee_reachable_by` asks only the end-effector to be free,
:meth:`Reachability.reachable_by` the whole robot (the other arm at its drop pose). And one
necessary condition of a pick from a platform pose, :meth:`Reachability.robot_allows`: the
whole pick sequence free of the robot itself. Positions are in ``world``, m.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from harvest_plan.executive.arm_configuration import ARMS, full_configuration, other_arm
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.harvest.grasp import grasp_poses_from_below
from harvest_plan.harvest.motion import with_twist_start
from harvest_plan.robot.dual_arm import ArmInfo, DualArmRobot
from harvest_plan.scene.scene import Scene

__all__ = ["Reachability"]


class Reachability:
    """Reachability queries of one robot, cached per scene object."""

    def __init__(
        self,
        robot: DualArmRobot,
        params: ExecutiveParams,
        switch: SceneSwitch,
        q_drop: Mapping[str, np.ndarray],
    ) -> None:
        """Set up the queries.

        Args:
            robot: The dual-arm robot.
            params: Executive parameters (grasp offset, twist margin).
            switch: The shared backend, for the whole-robot checks.
            q_drop: Per arm, its drop pose (6,), rad (where the other arm waits).
        """
        self.robot = robot
        self.params = params
        self.switch = switch
        self.q_drop = q_drop
        self._reach_cache: dict[object, tuple[Scene, tuple[str, ...]]] = {}
        self._coal_cache: dict[int, tuple[Scene, Any]] = {}
        self._pin_data: tuple[Any, Any] | None = None
        self._ik_cache: dict[tuple[str, bytes, float], np.ndarray] = {}
        self._ee_gids: dict[str, list[int]] = {}
        self._robot_cache: dict[
            tuple[str, tuple[float, ...], float],
            tuple[np.ndarray, list[tuple[int, int]], np.ndarray],
        ] = {}

    def _grasp_solutions(self, info: ArmInfo, centre: np.ndarray, radius: float) -> np.ndarray:
        """``(k, 6)`` IK solutions (rad, within limits) of the arm's grasp of a fruit.

        Read-only, cached per (arm, exact centre, radius): the same fruit is asked for again
        from stop to stop and in every round of :meth:`ee_reachable_by`'s callers.
        """
        from harvest_plan.robot.ik import nearest_equivalent, ur_ik

        c = np.asarray(centre, dtype=float).reshape(3)
        key = (info.name, c.tobytes(), float(radius))
        hit = self._ik_cache.get(key)
        if hit is not None:
            return hit
        T = grasp_poses_from_below(
            c, radius, info.ee_length_m, [0.0], self.params.motion.grasp_tip_offset_m
        )[0]
        sols = ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, T))
        sols = nearest_equivalent(sols, np.zeros(6), info.group.lower, info.group.upper)
        out = sols[~np.isnan(sols).any(axis=1)]
        out.flags.writeable = False
        self._ik_cache[key] = out
        return out

    def ee_reachable_by(
        self, centre: np.ndarray, radius: float, name: str | None, scene: Scene
    ) -> tuple[str, ...]:
        """Arms with an IK grasp of a fruit whose end-effector is collision-free.

        The issue's definition of a *reachable* fruit: some IK solution of the grasp pose
        exists within the joint limits, and the end-effector there (its exact collision
        geometry, checked with Coal) touches no scene object but the fruit itself; the rest
        of the arm is not checked (:meth:`reachable_by` checks it). The end-effector is
        axially symmetric and its pose is fixed by the grasp, so any one solution decides.

        Args:
            centre: (3,) fruit centre, ``world``, m.
            radius: Fruit radius, m.
            name: The fruit's object name in ``scene`` (ignored in the check), or ``None``.
            scene: Scene to check against.
        """
        import coal
        import pinocchio as pin

        shapes, centres, radii = self._coal_scene(scene)
        model, gmodel = self.robot.model, self.robot.collision_model
        if self._pin_data is None:  # every placement is recomputed from q below
            self._pin_data = (model.createData(), pin.GeometryData(gmodel))
        data, gdata = self._pin_data
        out = []
        for arm in ARMS:
            info = self.robot.arm(arm)
            sols = self._grasp_solutions(info, centre, radius)
            if sols.size == 0:
                continue
            q = self.robot.neutral()
            q[info.group.q_indices] = sols[0]
            pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
            free = True
            for gid in self._ee_geometries(arm):
                go = gmodel.geometryObjects[gid]
                T_ee = coal.Transform3s(gdata.oMg[gid].rotation, gdata.oMg[gid].translation)
                go.geometry.computeLocalAABB()
                c_ee = gdata.oMg[gid].act(np.asarray(go.geometry.aabb_center, dtype=float))
                # Bounding spheres that do not meet cannot collide: a conservative prefilter.
                near = np.linalg.norm(centres - c_ee, axis=1) <= radii + go.geometry.aabb_radius
                for k in np.flatnonzero(near):
                    obj_name, shape, T_obj = shapes[int(k)]
                    if obj_name == name:
                        continue
                    req, res = coal.CollisionRequest(), coal.CollisionResult()
                    if coal.collide(go.geometry, T_ee, shape, T_obj, req, res):
                        free = False
                        break
                if not free:
                    break
            if free:
                out.append(arm)
        return tuple(out)

    def _ee_geometries(self, arm: str) -> list[int]:
        """Indices of the collision geometries of ``arm``'s end-effector link (cached)."""
        if arm not in self._ee_gids:
            n = len(self.robot.collision_model.geometryObjects)
            link = f"{arm}_ee"
            self._ee_gids[arm] = [g for g in range(n) if self.robot.link_of_geometry(g) == link]
        return self._ee_gids[arm]

    def _coal_scene(
        self, scene: Scene
    ) -> tuple[list[tuple[str, Any, Any]], np.ndarray, np.ndarray]:
        """Scene primitives as Coal shapes with their poses, and bounding spheres (cached).

        Returns:
            ``(shapes, centres (n, 3) world m, radii (n,) m)``: each shape's local AABB's
            centre in ``world`` and half diagonal.
        """
        # Keyed by id, with the scene kept in the entry: a live scene's id is never reused.
        entry = self._coal_cache.get(id(scene))
        if entry is None or entry[0] is not scene:
            shapes = scene.to_coal()
            centres, radii = np.zeros((len(shapes), 3)), np.zeros(len(shapes))
            for k, (_, shape, T) in enumerate(shapes):
                shape.computeLocalAABB()
                centres[k] = T.transform(np.asarray(shape.aabb_center, dtype=float))
                radii[k] = float(shape.aabb_radius)
            entry = (scene, (shapes, centres, radii))
            self._coal_cache[id(scene)] = entry
        return entry[1]

    def reachable_by(
        self, centre: np.ndarray, radius: float, name: str | None, scene: Scene
    ) -> tuple[str, ...]:
        """Arms with an IK grasp of a fruit whose configuration is collision-free.

        The fruit (scene object ``name``) may touch the end-effector; the other arm is at
        its drop pose. Arguments as :meth:`ee_reachable_by`.
        """
        key = (id(scene), name, tuple(np.round(np.asarray(centre, dtype=float), 9)), radius)
        hit = self._reach_cache.get(key)
        if hit is not None and hit[0] is scene:  # the entry holds its scene: no id reuse
            return hit[1]
        out = []
        margin = self.params.motion.twist_joint_margin_rad
        for arm in ARMS:
            info = self.robot.arm(arm)
            allowed: tuple[tuple[str, str], ...] = ()
            if name is not None and name in set(scene.names):
                allowed = ((name, f"{arm}_ee"),)
            self.switch.use(scene, frozenset(), allowed)
            sols = self._grasp_solutions(info, centre, radius)
            if sols.size == 0:
                continue
            q_other = self.q_drop[other_arm(arm)]
            qs = np.stack(
                [
                    full_configuration(self.robot, arm, with_twist_start(s, info, margin), q_other)
                    for s in sols
                ]
            )
            if bool(np.any(self.switch.backend.is_free(qs))):
                out.append(arm)
        self._reach_cache[key] = (scene, tuple(out))
        return tuple(out)

    def _pick_configurations(
        self, arm: str, centre: np.ndarray, radius: float
    ) -> tuple[np.ndarray, list[tuple[int, int]]]:
        """Full configurations of every IK branch's grasp and pre-grasps, and their labels.

        Labels ``(branch, k)``: ``k = 0`` the grasp, ``k >= 1`` the pre-grasp at the k-th gap
        the executive tries (``approach_m``, then ``approach_fallbacks_m``); wrist_3 at the
        twist start, the other arm at its drop pose, only rows within the joint limits.
        """
        from harvest_plan.robot.ik import nearest_equivalent, ur_ik

        info = self.robot.arm(arm)
        mp = self.params.motion
        T = grasp_poses_from_below(centre, radius, info.ee_length_m, [0.0], mp.grasp_tip_offset_m)[
            0
        ]
        gaps = (mp.approach_m, *mp.approach_fallbacks_m)
        poses = np.repeat(T[None], 1 + len(gaps), axis=0)
        for k, gap in enumerate(gaps):
            poses[k + 1, 2, 3] -= radius + gap + mp.grasp_tip_offset_m
        sols = ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, poses))
        lo, hi = info.group.lower, info.group.upper
        q_other = self.q_drop[other_arm(arm)]
        margin = mp.twist_joint_margin_rad
        qs: list[np.ndarray] = []
        rows: list[tuple[int, int]] = []
        grasps = nearest_equivalent(sols[0], np.zeros(6), lo, hi)
        for j in range(sols.shape[1]):
            q_g = grasps[j]
            if np.isnan(q_g).any():
                continue
            pre = nearest_equivalent(sols[1:, j], q_g, lo, hi)  # elementwise: one call
            for k in range(len(poses)):
                q = q_g if k == 0 else pre[k - 1]
                if np.isnan(q).any():
                    continue
                q_full = full_configuration(
                    self.robot, arm, with_twist_start(q, info, margin), q_other
                )
                qs.append(q_full)
                rows.append((j, k))
        return np.array(qs).reshape(-1, self.robot.model.nq), rows

    @staticmethod
    def _some_branch(rows: list[tuple[int, int]], free: np.ndarray) -> bool:
        """Whether some branch has a free grasp and a free pre-grasp at some gap."""
        grasp_ok = {j for (j, k), f in zip(rows, free, strict=True) if k == 0 and f}
        return any(f and k > 0 and j in grasp_ok for (j, k), f in zip(rows, free, strict=True))

    def _robot_free(
        self, arm: str, centre: np.ndarray, radius: float
    ) -> tuple[np.ndarray, list[tuple[int, int]], np.ndarray]:
        """:meth:`_pick_configurations` and which are free of the robot itself (cached)."""
        c = np.asarray(centre, dtype=float).reshape(3)
        key = (arm, tuple(np.round(c, 4)), round(float(radius), 4))
        hit = self._robot_cache.get(key)
        if hit is None:
            qs, rows = self._pick_configurations(arm, c, float(radius))
            free = np.zeros(len(rows), dtype=bool)
            if len(qs):
                self.switch.use_robot_only()
                free = np.asarray(self.switch.backend.is_free(qs), dtype=bool)
            hit = self._robot_cache[key] = (qs, rows, free)
        return hit

    def robot_allows(self, arm: str, centre: np.ndarray, radius: float) -> bool:
        """Whether some IK branch of ``arm``'s pick of a fruit is free of the robot itself.

        A branch passes when its grasp and its pre-grasp at one of the gaps the executive
        tries (``approach_m``, then ``approach_fallbacks_m``), both with wrist_3 at the twist
        start, are within the joint limits and collide with nothing of the robot (its links,
        its body, the other arm at its drop pose); no scene. A necessary condition of every
        pick of that fruit by that arm from this platform pose (the executive also needs the
        insertion line, the twist and the scene): a low fruit just above the UR3's base, for
        one, folds every pre-grasp into the arm's own pedestal there, yet a stop 0.2 m away
        picks it. Cached per (arm, centre to 0.1 mm, radius); ``centre`` (3,) ``world`` m,
        ``radius`` m.
        """
        _, rows, free = self._robot_free(arm, centre, radius)
        return self._some_branch(rows, free)

    def scene_allows(self, arm: str, centre: np.ndarray, radius: float, scene: Scene) -> bool:
        """:meth:`robot_allows`, with the pre-grasps free in ``scene`` too.

        The fruit itself is an obstacle at the pre-grasp, as in the executive, which checks
        the same configurations against the same planning scene: a neighbour of the fruit
        in the map that blocks every pre-grasp from this platform pose makes the pick
        impossible here. One scene variant, so the backend keeps its scene across fruit.
        """
        return len(self._free_pregrasps(arm, centre, radius, scene)) > 0

    def straight_approach(
        self, arm: str, centre: np.ndarray, radius: float, scene: Scene, n_samples: int = 24
    ) -> bool:
        """Whether a straight joint motion from the drop pose reaches a free pre-grasp.

        The pre-grasps of :meth:`scene_allows`, each joint at its value nearest the drop
        pose; the line is checked at ``n_samples`` evenly spaced configurations in
        ``scene`` (a predictor of the executive's ``direct`` approach, not a proof: the
        executive validates densely).
        """
        from harvest_plan.robot.ik import nearest_equivalent

        pre = self._free_pregrasps(arm, centre, radius, scene)
        if not len(pre):
            return False
        idx = self.robot.groups[arm].q_indices
        info = self.robot.arm(arm)
        q_drop = self.q_drop[arm]
        s = np.linspace(0.0, 1.0, n_samples)[:, None]
        ends = nearest_equivalent(pre[:, idx], q_drop, info.group.lower, info.group.upper)
        for q, q_end in zip(pre, ends, strict=True):
            if np.isnan(q_end).any():
                continue
            line = np.repeat(q[None], n_samples, axis=0)
            line[:, idx] = q_drop + s * (q_end - q_drop)
            # Every 4th sample first: a blocked line is mostly told by those alone; the
            # verdict is still "all samples free".
            coarse = np.zeros(n_samples, dtype=bool)
            coarse[::4] = True
            if not bool(np.all(self.switch.backend.is_free(line[coarse]))):
                continue
            rest = line[~coarse]
            if not len(rest) or bool(np.all(self.switch.backend.is_free(rest))):
                return True
        return False

    def _free_pregrasps(
        self, arm: str, centre: np.ndarray, radius: float, scene: Scene
    ) -> np.ndarray:
        """Full pre-grasp configurations free of the robot and of ``scene``, on good branches."""
        qs, rows, free = self._robot_free(arm, centre, radius)
        grasp_ok = {j for (j, k), f in zip(rows, free, strict=True) if k == 0 and f}
        todo = [i for i, (j, k) in enumerate(rows) if k > 0 and free[i] and j in grasp_ok]
        if not todo:
            return qs[:0]
        self.switch.use(scene, frozenset(), ())
        ok = np.asarray(self.switch.backend.is_free(qs[todo]), dtype=bool)
        return qs[np.array(todo)[ok]]
