"""Shared fixtures: the dual-arm robot is loaded once per session (meshes take ~1 s)."""

from __future__ import annotations

import pytest
from hypothesis import settings

from harvest_plan.robot.dual_arm import DualArmRobot

# Property tests draw the same examples on every run (CI must not be flaky); the example
# database is off so a local run cannot differ from a clean clone.
settings.register_profile("harvest_plan", derandomize=True, database=None)
settings.load_profile("harvest_plan")


@pytest.fixture(scope="session")
def dual_arm() -> DualArmRobot:
    return DualArmRobot.default()
