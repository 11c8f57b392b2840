"""Shared fixtures: the dual-arm robot is loaded once per session (meshes take ~1 s)."""

from __future__ import annotations

import pytest

from harvest_plan.dual_arm import DualArmRobot


@pytest.fixture(scope="session")
def dual_arm() -> DualArmRobot:
    return DualArmRobot.default()
