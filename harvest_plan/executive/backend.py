"""Collision checking and planning behind the harvest executive.

:class:`PlanningBackend` is what :class:`harvest_plan.executive.executive.HarvestExecutive` needs
from a
planner: exact collision verdicts against one scene at a time, dense path validation and
group planning with the other joints fixed. :class:`PlannerBackend` provides it over the
compiled core (:class:`harvest_plan.planning.planner.Planner`); tests or other planners can supply
their own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from harvest_plan.exceptions import HarvestPlanError
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.robot import JointGroup
from harvest_plan.scene.scene import Scene

__all__ = ["BackendPlan", "PlannerBackend", "PlanningBackend"]


@dataclass(frozen=True)
class BackendPlan:
    """What a backend's planner returns.

    Attributes:
        solved: A path was found.
        path: ``(n, dof)`` group waypoints, rad (empty when not solved).
        planning_time_s: Planner wall time, s.
        validated: The path passed the exact-model check.
        status: Planner status name.
    """

    solved: bool
    path: np.ndarray
    planning_time_s: float
    validated: bool
    status: str


class PlanningBackend(Protocol):
    """Collision checking and planning against one scene at a time (exact verdicts)."""

    def set_scene(self, scene: Scene) -> None:
        """Replace the scene (objects in ``world`` and allowed object–link contacts)."""

    def is_free(self, q: np.ndarray) -> np.ndarray:
        """``(m,)`` bool: full configurations ``(m, nq)`` free of any contact (exact)."""

    def contacts(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Name pairs in contact at one full configuration ``(nq,)`` (exact)."""

    def validate(
        self, group: JointGroup, path: np.ndarray, q_fixed: np.ndarray, step_rad: float
    ) -> tuple[bool, str]:
        """Dense exact check of a group path with the other joints at ``q_fixed``."""

    def clearance(self, group: JointGroup, q: np.ndarray, cap_m: float) -> np.ndarray:
        """``(m,)`` exact clearance of the links ``group`` moves to the scene, m.

        To the nearest scene object they may not touch, capped at ``cap_m``, at full
        configurations ``(m, nq)``.
        """

    def plan(
        self,
        group: JointGroup,
        start: np.ndarray,
        goal: np.ndarray,
        q_fixed: np.ndarray,
        planner: str,
        time_limit_s: float,
        seed: int,
        max_checks: int | None = None,
    ) -> BackendPlan:
        """Plan a group motion with the other joints at ``q_fixed``.

        ``max_checks`` bounds the planner by collision checks as well as by time (see
        :class:`harvest_plan.planning.options.PlanOptions`).
        """


class PlannerBackend:
    """:class:`PlanningBackend` over :class:`harvest_plan.planning.planner.Planner` (compiled core).

    Args:
        robot: The robot.
        collision: Collision model the planner plans with (``"fast"`` capsules or
            ``"exact"``); every verdict here and every returned path is exact-validated.
        planner: An existing :class:`~harvest_plan.planning.planner.Planner` to reuse.
    """

    def __init__(
        self, robot: DualArmRobot, collision: str = "fast", planner: object = None
    ) -> None:
        from harvest_plan.planning.planner import Planner

        self.robot = robot
        self.collision = collision
        self.planner = planner if planner is not None else Planner(robot, fast=collision == "fast")

    def set_scene(self, scene: Scene) -> None:
        """Replace the scene of later calls."""
        self.planner.set_scene(scene)  # type: ignore[attr-defined]

    def is_free(self, q: np.ndarray) -> np.ndarray:
        """``(m,)`` exact collision-free verdicts of ``(m, nq)`` configurations."""
        q2 = np.atleast_2d(np.asarray(q, dtype=float))
        if q2.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        verdicts = self.planner.is_free(q2, "exact")  # type: ignore[attr-defined]
        return np.array(verdicts, dtype=np.bool_).reshape(-1)

    def contacts(self, q: np.ndarray) -> list[tuple[str, str]]:
        """The first contact at ``q`` (exact) as ``(link, link or object)`` names."""
        hit = self.planner.first_collision(np.asarray(q, dtype=float))  # type: ignore[attr-defined]
        return [] if hit is None else [(str(hit.link), str(hit.other))]

    def clearance(self, group: JointGroup, q: np.ndarray, cap_m: float) -> np.ndarray:
        """``(m,)`` exact-mesh clearance of the group's links to the scene, m (capped).

        With a capsule model, its distances first: the capsules contain the meshes, so
        where they are at least ``cap_m`` away the meshes are too; the meshes are measured
        only at the other rows.
        """
        q2 = np.atleast_2d(np.asarray(q, dtype=float))
        if q2.shape[0] == 0:
            return np.zeros(0)
        joints = list(group.joint_names)
        planner: Any = self.planner

        def measured(model: str, rows: np.ndarray) -> np.ndarray:
            return np.asarray(planner.clearance(rows, model, cap_m, None, joints), dtype=np.float64)

        if not getattr(planner, "has_fast", False):
            return measured("exact", q2)
        d = measured("fast", q2)
        near = d < cap_m
        if np.any(near):
            d[near] = measured("exact", q2[near])
        return d

    def validate(
        self, group: JointGroup, path: np.ndarray, q_fixed: np.ndarray, step_rad: float
    ) -> tuple[bool, str]:
        """Dense exact check of a group path."""
        ok, msg, _ = self.planner.validate_path(  # type: ignore[attr-defined]
            list(group.joint_names), np.atleast_2d(path), q_fixed=q_fixed, step_rad=step_rad
        )
        return bool(ok), str(msg)

    def plan(
        self,
        group: JointGroup,
        start: np.ndarray,
        goal: np.ndarray,
        q_fixed: np.ndarray,
        planner: str,
        time_limit_s: float,
        seed: int,
        max_checks: int | None = None,
    ) -> BackendPlan:
        """Plan with the compiled core; start/goal errors become an unsolved plan."""
        from harvest_plan.planning.options import PlanOptions

        try:
            res = self.planner.plan(  # type: ignore[attr-defined]
                list(group.joint_names),
                start,
                goal,
                planner=planner,
                time_limit_s=time_limit_s,
                seed=int(seed) % (2**32),
                collision=self.collision,
                q_fixed=q_fixed,
                # The executive re-validates every motion at its own sweep bound
                # (CyclePlanner.validate), so the planner's second sweep pass is left out.
                options=PlanOptions.harvest(max_checks=max_checks, max_sweep_m=None),
            )
        except HarvestPlanError as e:
            return BackendPlan(
                False, np.zeros((0, group.dof)), 0.0, False, f"{type(e).__name__}: {e}"
            )
        return BackendPlan(
            bool(res.success),
            np.asarray(res.path),
            float(res.planning_time_s),
            bool(res.validated),
            res.status.name,
        )
