from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.executive.fruit_map import MapRecord
from harvest_plan.executive.stop_planner import Option, plan_stops
from harvest_plan.executive.unseen_load import (
    UNSEEN_PREFIX,
    frontier_m,
    reach_along_row_m,
    unseen_options,
)


def _rec(name: str, x: float) -> MapRecord:
    return MapRecord(name, np.array([x, 0.0, 1.0]), 0.04, 1.0, False)


def test_the_frontier_is_the_farthest_fruit_seen() -> None:
    assert frontier_m([]) is None
    assert frontier_m([_rec("a", 0.3), _rec("b", 1.1), _rec("c", 0.7)]) == 1.1


def test_copies_move_the_window_behind_the_frontier_and_its_options_ahead() -> None:
    # Candidates at x = 0.0, 0.1, ..., 1.0 (11); frontier 0.8; window 0.4 (4 grid steps).
    live = [_rec("near", 0.2), _rec("a", 0.5), _rec("b", 0.8)]
    options = {
        "near": [Option(0, "upper", 9.0)],
        "a": [Option(1, "upper", 7.0), Option(5, "lower", 8.0)],
        "b": [Option(4, "lower", 6.0), Option(9, "upper", 5.0)],
    }
    out = unseen_options(
        live, options, frontier=0.8, row_end_m=2.0, n_candidates=11, window_m=0.4, grid_m=0.1
    )
    # "near" is outside the window; b's second copy has no stop left; a's second copy does.
    assert out == {
        f"{UNSEEN_PREFIX}1:a": [Option(5, "upper", 7.0), Option(9, "lower", 8.0)],
        f"{UNSEEN_PREFIX}1:b": [Option(8, "lower", 6.0)],
        f"{UNSEEN_PREFIX}2:a": [Option(9, "upper", 7.0)],
    }


def test_no_copies_beyond_the_row_end() -> None:
    live = [_rec("a", 0.5), _rec("b", 0.8)]
    options = {"a": [Option(1, "upper", 7.0)], "b": [Option(2, "upper", 6.0)]}
    out = unseen_options(
        live, options, frontier=0.8, row_end_m=1.0, n_candidates=11, window_m=0.4, grid_m=0.1
    )
    assert list(out) == [f"{UNSEEN_PREFIX}1:a"]  # b + 0.4 = 1.2 m lies past the end
    assert (
        unseen_options(
            live, options, frontier=0.8, row_end_m=0.8, n_candidates=11, window_m=0.4, grid_m=0.1
        )
        == {}
    )


def test_expected_fruit_keep_a_fruit_from_being_put_off_to_a_crowded_later_stop() -> None:
    # Fruit f can go to stop 0 (10 s) or stop 4 (4 s); stop 4 must open anyway for g and k.
    # On the map alone stop 4's upper arm has 4 s to spare, so the plan puts f off to it
    # (21 s against 22 s); with four expected fruit (8 s each) at stop 4 it keeps f at
    # stop 0 (50 s against 53 s).
    options = {
        "f": [Option(0, "upper", 10.0), Option(4, "upper", 4.0)],
        "g": [Option(4, "upper", 8.0)],
        "h": [Option(0, "lower", 9.0)],
        "k": [Option(4, "lower", 12.0)],
    }
    alone = plan_stops(options, 5, 2.0, forced_open=[0])
    assert alone.assignment["f"] == (4, "upper")
    expected = {f"{UNSEEN_PREFIX}1:{i}": [Option(4, "upper", 8.0)] for i in range(4)}
    priced = plan_stops({**options, **expected}, 5, 2.0, forced_open=[0])
    assert priced.assignment["f"] == (0, "upper")


def test_the_reach_along_the_row_is_the_farthest_option() -> None:
    live = [_rec("a", 0.5), _rec("b", 0.8), _rec("c", 2.0)]
    options = {
        "a": [Option(0, "upper", 7.0), Option(9, "lower", 8.0)],
        "b": [Option(4, "lower", 6.0)],
    }
    cands = np.round(np.arange(0.0, 1.01, 0.1), 9)
    assert reach_along_row_m(live, options, cands) == pytest.approx(0.5)  # a from 0.0 m
    assert reach_along_row_m(live, {}, cands) == 0.0
