from __future__ import annotations

import numpy as np

from harvest_plan.executive.fruit_map import FruitMap, Observation


def obs(x: float, score: float, r: float = 0.04) -> Observation:
    return Observation(np.array([x, 0.6, 1.2]), r, score)


def test_observations_within_5_cm_across_stops_are_one_fruit_and_the_best_score_wins() -> None:
    m = FruitMap()
    m.fuse(0, 0.0, [obs(0.50, 0.6)])
    # From a stop 0.4 m further the same fruit is at x = 0.12 in the robot frame (+3 cm).
    created = m.fuse(1, 0.4, [obs(0.13, 0.9, 0.045)])
    assert created == [] and len(m) == 1
    rec = m.records[0]
    assert rec.seen_at == [0, 1] and rec.score == 0.9 and rec.radius_m == 0.045
    assert np.allclose(rec.centre_row, [0.53, 0.6, 1.2])
    m.fuse(2, 0.4, [obs(0.10, 0.5)])  # a worse look does not move it
    assert np.allclose(rec.centre_row, [0.53, 0.6, 1.2]) and rec.seen_at == [0, 1, 2]


def test_farther_than_5_cm_is_another_fruit_and_a_picked_one_is_gone() -> None:
    m = FruitMap()
    m.fuse(0, 0.0, [obs(0.50, 0.6), obs(0.56, 0.6)])
    assert len(m) == 2
    m.mark_picked("map_0", 0)
    new = m.fuse(1, 0.0, [obs(0.51, 0.7)])  # seen where a picked fruit was: another fruit
    assert [r.name for r in new] == ["map_2"]
    assert m.get("map_0").history == [(0, "seen"), (0, "picked")]


def test_uncertain_fruit_never_replace_a_certain_estimate_and_are_confirmed_later() -> None:
    m = FruitMap()
    m.fuse(0, 0.0, [obs(0.5, 0.9)])
    m.fuse(0, 0.0, [obs(0.52, 0.95)], uncertain=True)
    assert m.records[0].score == 0.9 and not m.records[0].uncertain
    m.fuse(0, 0.0, [obs(1.0, 0.2)], uncertain=True)
    assert m.records[1].uncertain and m.live_records(certain_only=True) == [m.records[0]]
    m.fuse(1, 0.0, [obs(1.01, 0.1)])
    assert not m.records[1].uncertain and (1, "confirmed") in m.records[1].history
