"""The record of a row harvest as it happens: its stops, timelines and platform moves."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harvest_plan.executive.arm_configuration import configurations_at
from harvest_plan.executive.executive import HarvestRun
from harvest_plan.executive.fruit_map import FruitMap
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.report import Contact
from harvest_plan.executive.row_params import RowHarvestParams
from harvest_plan.executive.timeline import ArmTimeline, playback_times
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.row import Row

__all__ = ["RowRun", "RowStop"]


@dataclass
class RowStop:
    """One stop of the run.

    Attributes:
        index: Stop number (0 first).
        x_m: Platform position along the row, m.
        arrive_s: When the platform stopped, s (row clock).
        travel_in_s: Travel time to get here, s.
        perceive_s: Settling and captures here, s (arms parked).
        work_start_s: When the arms started here, s.
        leave_s: When the last arm finished here, s.
        runs: The executive runs here (first pass, and the pass after re-perception).
        targets: Map fruit given to this stop.
        n_new_after_look: New certain map fruit found by re-perception.
        n_expected_unseen: Expected fruit beyond the map's frontier that this stop's plan
            priced (:mod:`~harvest_plan.executive.unseen_load`).
        wall_s: Wall time spent at this stop (perception, planning, audit), s.
        points: The latest depth cloud here (``world``), or ``None``.
        n_occupied: Occupancy obstacles (boxes and blob spheres) of the last pass here.
        occupancy_wall_s: Wall time building the occupancy layer here, s.
        stow_s: Arm motion to a travel pose before leaving and back to the drop poses
            after arriving (the ``stow`` and ``unstow`` segments here, one arm after the
            other), s.
        travel_note: Why the arms left this stop parked although the planning scene
            expects a contact on the way (empty otherwise).
    """

    index: int
    x_m: float
    arrive_s: float
    travel_in_s: float
    perceive_s: float = 0.0
    work_start_s: float = 0.0
    leave_s: float = 0.0
    runs: list[tuple[float, HarvestRun]] = field(default_factory=list)
    targets: list[str] = field(default_factory=list)
    n_new_after_look: int = 0
    n_expected_unseen: int = 0
    wall_s: float = 0.0
    points: np.ndarray | None = None
    n_occupied: int = 0
    occupancy_wall_s: float = 0.0
    stow_s: float = 0.0
    travel_note: str = ""


@dataclass
class RowRun:
    """The whole row harvest (simulated times on the row clock, s).

    Attributes:
        row: The row.
        robot: The robot.
        params: Executive parameters.
        row_params: Row-harvest parameters.
        stops: The stops in order.
        fruit_map: The fused map.
        timelines: Per arm, the row timeline (robot frame joint values).
        platform: ``(t0_s, t1_s, x0_m, x1_m)`` moves of the platform.
        picked: Row fruit index → ``(stop, arm, time s, map name)``.
        contacts: Audit contacts (with the row clock's times).
        n_audit_samples: Configurations the audits checked.
        truth_of: Map name → row fruit index it was matched to.
        attempts: Map name → ``(stop, outcome, reason)`` of every attempt.
        wall_s: Wall time of the run, s.
        stage_wall_s: Wall time per stage (perceive, plan, execute, audit), s.
    """

    row: Row
    robot: DualArmRobot
    params: ExecutiveParams
    row_params: RowHarvestParams
    stops: list[RowStop]
    fruit_map: FruitMap
    timelines: dict[str, ArmTimeline]
    platform: list[tuple[float, float, float, float]]
    picked: dict[int, tuple[int, str, float, str]]
    contacts: list[Contact]
    n_audit_samples: int
    truth_of: dict[str, int]
    attempts: dict[str, list[tuple[int, str, str]]]
    wall_s: float = 0.0
    stage_wall_s: dict[str, float] = field(default_factory=dict)

    @property
    def makespan_s(self) -> float:
        """End of the last stop's work, s."""
        return self.stops[-1].leave_s if self.stops else 0.0

    def platform_x_at(self, t_s: np.ndarray) -> np.ndarray:
        """Platform x at row-clock times, m."""
        t = np.asarray(t_s, dtype=float)
        x = np.full(t.shape, self.stops[0].x_m if self.stops else 0.0)
        pp = self.row_params.platform
        for t0, _t1, x0, x1 in self.platform:
            x = np.where(t >= t0, pp.position_at(x0, x1, t - t0), x)
        return x

    def sample(self, dt_s: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t (m,), q (m, nq), T_row_world (m, 4, 4))`` every ``dt_s`` over the run."""
        t = playback_times(max(self.makespan_s, dt_s), dt_s)
        q = configurations_at(self.robot, self.timelines, t)
        poses = np.tile(np.eye(4), (t.size, 1, 1))
        poses[:, 0, 3] = self.platform_x_at(t)
        return t, q, poses
