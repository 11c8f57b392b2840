"""Playback times of a run (harvest_plan.executive.timeline.playback_times)."""

from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.executive.timeline import playback_times


@pytest.mark.parametrize("end_s", [362.0237, 1.0, 0.125, 10.0 + 1e-12, 0.3])
def test_playback_times_end_where_the_run_ends(end_s: float) -> None:
    dt = 0.125
    t = playback_times(end_s, dt)
    assert t[0] == 0.0 and t[-1] == end_s
    steps = np.diff(t)
    assert np.all(steps > 0.0) and np.all(
        steps <= dt + 2e-9
    )  # a grid time within 1 ns of the end merges into it
    # every grid time before the end is there
    assert len(t) == int(np.ceil(end_s / dt - 1e-9)) + 1
