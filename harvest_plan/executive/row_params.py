"""What a row harvest is given: its parameters and what each stop's perception returns."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from harvest_plan._validation import as_bool, as_float, as_int, short
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.executive.cycle_cost import CycleCostParams
from harvest_plan.executive.fruit_map import Observation
from harvest_plan.executive.occupancy import OccupancyParams
from harvest_plan.scene.row import PlatformParams

__all__ = [
    "ARM_REACH_X_M",
    "MAX_ROW_STOPS",
    "MAX_TRAVEL_POSE_TRIES",
    "MIN_GRID_M",
    "Perceiver",
    "RowHarvestParams",
    "StopObservation",
]

ARM_REACH_X_M = 0.9
"""How far along the row from the platform's x either arm can grasp a fruit, m: a bound on
both arms' reach (the UR5's is ~0.85 m), used to skip fruit no stop at x could take."""

MIN_GRID_M = 0.01
"""Smallest accepted ``RowHarvestParams.grid_m``, m: the candidate stops (one per ``grid_m``
of row, each priced for every fruit and arm) stay at most 100 per metre."""

MAX_ROW_STOPS = 10_000
"""Largest accepted ``RowHarvestParams.max_stops``."""

MAX_TRAVEL_POSE_TRIES = 1_000
"""Largest accepted ``RowHarvestParams.travel_pose_tries``."""


@dataclass(frozen=True)
class StopObservation:
    """What one capture at one stop found (robot ``world`` frame of that stop).

    Attributes:
        targets: Fruit the detector accepts.
        uncertain: Fruit found only by low-scoring detections (avoided, not picked).
        wall_s: Wall time of the perception, s.
        points_world: (n, 3) depth points of the capture, ``world`` m (``None``: no cloud,
            no occupancy layer at this stop).
    """

    targets: list[Observation]
    uncertain: list[Observation] = field(default_factory=list)
    wall_s: float = 0.0
    points_world: np.ndarray | None = None


Perceiver = Callable[[float, frozenset[int]], StopObservation]
"""``perceive(x_platform_m, picked row fruit indices) → StopObservation``."""


@dataclass(frozen=True)
class RowHarvestParams:
    """Parameters of a row harvest (lengths m, times s).

    Bounds (checked on construction, :class:`~harvest_plan.exceptions.InvalidInputError`
    naming the field otherwise): ``grid_m`` >= :data:`MIN_GRID_M`; ``max_step_m``,
    ``view_half_width_m``, ``same_fruit_m`` and ``match_m`` > 0; ``horizon_m``,
    ``fruit_padding_m`` and ``stop_overhead_s`` >= 0; ``unseen_window_m`` >= ``grid_m / 2``;
    ``max_stops`` in [1, :data:`MAX_ROW_STOPS`]; ``travel_pose_tries`` in
    [1, :data:`MAX_TRAVEL_POSE_TRIES`]; every number finite.

    Attributes:
        platform: The platform's motion and capture times.
        grid_m: Spacing of the candidate stops, m.
        horizon_m: Candidate stops reach this far ahead of the platform, m.
        max_step_m: Largest move while the row's rest is unseen, m (the cameras see about
            ±0.8 m along x; the arms reach about ±0.5 m, so a fruit first seen after a step
            of 1 m is still within reach of a later stop).
        view_half_width_m: Crop of each stop's scene along x, m.
        reperceive: Look again after a stop's picks (step 4 of the module docs).
        max_stops: Safety bound on the number of stops.
        same_fruit_m: The map's same-fruit distance, m (perception's 0.05 m rule).
        match_m: A map fruit is the real fruit whose centre is nearest within this, m.
        fruit_padding_m: Map fruit are planning obstacles with their radius grown by
            this, m (the target itself may touch its cup). 5 mm by default: across stops a
            fruit's estimate comes from the best single look, and the arms graze neighbours
            within the localisation error; seed 1 (2.7 m, perception, ``--planning-time
            0.5``): 0 mm 50/52 harvested with 4 contacts (3 arm-fruit), 5 mm 50/52 with 1
            (an end-effector–branch graze, the executive's, not the map's).
        occupancy: The occupancy layer from the depth clouds
            (:mod:`~harvest_plan.executive.occupancy`); ``None`` turns it off. The default
            takes the fruit-coloured pixels only: on seed 2 (2.7 m, perception) a fruit the
            detector missed (751 depth points on it from one camera) was hit without it;
            with it, 1–22 boxes per stop. With every pixel (``points="all"``) each leaf
            voxel is an obstacle too: 477–624 boxes per stop, and on seed 0 (1.8 m) 33 of
            44 reachable fruit harvested with 2 contacts.
        travel_pose_tries: Free travel poses tried, best first, until the arms' moves to
            one plan (:mod:`~harvest_plan.executive.travel_pose`).
        scene_checked_options: A stop's option for a fruit also needs a grasp and pre-grasp
            free in that stop's known scene (the map's neighbours of the fruit included;
            :meth:`~harvest_plan.executive.executive.HarvestExecutive.scene_allows`).
        costs: How the stop planner prices each (fruit, stop, arm) option: the cycle's
            proven floor plus the arm's learned excess
            (:mod:`~harvest_plan.executive.cycle_cost`).
        stop_overhead_s: What opening a stop costs beyond the platform's extra braking and
            accelerating, settling and captures, as the stop planner prices it, s: the time
            a stop loses that the plan cannot see (its first cycle's planning, stowing
            before the move, the arms ending apart because executed cycles differ from
            their estimates, and the fruit that the cameras see only from later stops,
            which crowd the later stops the plan puts fruit off to). Measured over seeds
            in ``docs/tuning.md``.
        unseen_window_m: The stop planner also prices the fruit expected beyond the
            farthest fruit seen so far: copies of the live fruit seen within this distance
            behind it, moved ahead by it until the row's end
            (:mod:`~harvest_plan.executive.unseen_load`), m; ``None``: only the map's fruit.
    """

    platform: PlatformParams = field(default_factory=PlatformParams)
    grid_m: float = 0.1
    horizon_m: float = 1.0
    max_step_m: float = 1.0
    view_half_width_m: float = 1.6
    reperceive: bool = True
    max_stops: int = 50
    same_fruit_m: float = 0.05
    match_m: float = 0.05
    occupancy: OccupancyParams | None = field(default_factory=OccupancyParams)
    fruit_padding_m: float = 0.005
    travel_pose_tries: int = 3
    scene_checked_options: bool = True
    costs: CycleCostParams = field(default_factory=CycleCostParams)
    stop_overhead_s: float = 0.0
    unseen_window_m: float | None = 0.4

    def __post_init__(self) -> None:
        for name, cls, optional in (
            ("platform", PlatformParams, False),
            ("occupancy", OccupancyParams, True),
            ("costs", CycleCostParams, False),
        ):
            value = getattr(self, name)
            if not (isinstance(value, cls) or (optional and value is None)):
                want = cls.__name__ + (" or None" if optional else "")
                raise InvalidInputError(
                    f"RowHarvestParams.{name} must be {want}, got "
                    f"{type(value).__name__} {short(value)}"
                )
        as_float("RowHarvestParams.grid_m", self.grid_m, low=MIN_GRID_M)
        for name in ("max_step_m", "view_half_width_m", "same_fruit_m", "match_m"):
            as_float(f"RowHarvestParams.{name}", getattr(self, name), low=0.0, low_open=True)
        for name in ("horizon_m", "fruit_padding_m", "stop_overhead_s"):
            as_float(f"RowHarvestParams.{name}", getattr(self, name), low=0.0)
        if self.unseen_window_m is not None:
            as_float(
                "RowHarvestParams.unseen_window_m",
                self.unseen_window_m,
                low=self.grid_m / 2,
            )
        as_int("RowHarvestParams.max_stops", self.max_stops, low=1, high=MAX_ROW_STOPS)
        as_int(
            "RowHarvestParams.travel_pose_tries",
            self.travel_pose_tries,
            low=1,
            high=MAX_TRAVEL_POSE_TRIES,
        )
        as_bool("RowHarvestParams.reperceive", self.reperceive)
        as_bool("RowHarvestParams.scene_checked_options", self.scene_checked_options)
