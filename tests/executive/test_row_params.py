from __future__ import annotations

import math

import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.executive.occupancy import OccupancyParams
from harvest_plan.executive.row_params import (
    MAX_ROW_STOPS,
    MAX_TRAVEL_POSE_TRIES,
    MIN_GRID_M,
    RowHarvestParams,
)


def test_the_defaults_are_valid_and_price_no_extra_stop_overhead() -> None:
    rp = RowHarvestParams()
    assert rp.stop_overhead_s == 0.0
    assert rp.grid_m > 0 and rp.max_stops >= 1
    assert isinstance(rp.occupancy, OccupancyParams)


def test_the_bounds_themselves_and_no_occupancy_are_accepted() -> None:
    RowHarvestParams(
        grid_m=MIN_GRID_M,
        max_stops=MAX_ROW_STOPS,
        travel_pose_tries=MAX_TRAVEL_POSE_TRIES,
        occupancy=None,
        unseen_window_m=None,
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("grid_m", 0.0),
        ("grid_m", -0.1),
        ("max_step_m", math.nan),
        ("view_half_width_m", math.inf),
        ("same_fruit_m", "0.05"),
        ("match_m", 0.0),
        ("horizon_m", -1.0),
        ("fruit_padding_m", -0.001),
        ("stop_overhead_s", -5.0),
        ("stop_overhead_s", math.nan),
        ("max_stops", 0),
        ("max_stops", 2.0),
        ("travel_pose_tries", 0),
        ("reperceive", 1),
        ("scene_checked_options", "yes"),
        ("unseen_window_m", 0.0),
        ("unseen_window_m", math.nan),
        ("grid_m", 1e-9),
        ("grid_m", MIN_GRID_M / 2),
        ("max_stops", MAX_ROW_STOPS + 1),
        ("travel_pose_tries", MAX_TRAVEL_POSE_TRIES + 1),
        ("platform", None),
        ("platform", "x"),
        ("occupancy", "x"),
        ("occupancy", {}),
        ("costs", None),
        ("costs", "x"),
    ],
)
def test_a_bad_row_parameter_is_named_in_the_error(field: str, value: object) -> None:
    with pytest.raises(InvalidInputError, match=f"RowHarvestParams.{field}"):
        RowHarvestParams(**{field: value})  # type: ignore[arg-type]
