"""Shared fixtures of the planning tests: a UR5 with crude capsules and a wall beside it."""

from __future__ import annotations

import numpy as np
import pytest
from planning_support import crude_capsules, ur5_robot

from harvest_plan.planning.planner import Planner
from harvest_plan.scene.scene import Box, Scene


@pytest.fixture(scope="module")
def ur5():
    return ur5_robot()


@pytest.fixture(scope="module")
def ur5_planner(ur5):
    return Planner(ur5, capsules=crude_capsules(ur5))


@pytest.fixture(scope="module")
def wall() -> Scene:
    """A wall in the x-z half plane x > 0.3 m: between pan = -1 and pan = +1 (not behind)."""
    T = np.eye(4)
    T[:3, 3] = (0.75, 0.0, 0.15)
    return Scene((Box("wall", (0.9, 0.04, 0.9), T),))
