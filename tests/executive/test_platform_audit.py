"""The platform's travel audit: the parked robot against what it passes."""

from __future__ import annotations

import pytest

from harvest_plan.executive.backend import PlannerBackend
from harvest_plan.executive.platform_audit import audit_platform_move
from harvest_plan.scene.scene import Scene, Sphere


@pytest.fixture(scope="module")
def backend(dual_arm):
    return PlannerBackend(dual_arm)


def _ahead(dual_arm, dx: float) -> Scene:
    """A 1 cm sphere ``dx`` ahead (+x) of the upper end-effector at home."""
    p = dual_arm.frame_pose("upper_ee", dual_arm.home())[:3, 3]
    return Scene((Sphere.at("fruit_7", p + [dx, 0.0, 0.0], 0.01),))


def test_a_fruit_on_the_way_is_hit_and_timed(dual_arm, backend) -> None:
    q = dual_arm.home()
    hits = audit_platform_move(
        dual_arm, backend, _ahead(dual_arm, 0.3), q, 0.5, lambda d: 10.0 + d, 0.002
    )
    assert [(c.kind, c.pair[1], c.phase) for c in hits] == [("arm-fruit", "fruit_7", "travel")]
    assert hits[0].pair[0].startswith("upper_")
    assert 10.0 < hits[0].t_s < 10.5  # on the way, not at the start


def test_a_move_that_stops_short_is_free(dual_arm, backend) -> None:
    q = dual_arm.home()
    scene = _ahead(dual_arm, 0.3)
    assert audit_platform_move(dual_arm, backend, scene, q, 0.1, float, 0.002) == []
    assert audit_platform_move(dual_arm, backend, Scene(()), q, 0.5, float, 0.002) == []
    # Behind the robot: the platform moves away from it.
    behind = _ahead(dual_arm, -0.3)
    assert audit_platform_move(dual_arm, backend, behind, q, 0.5, float, 0.002) == []


def test_every_object_on_the_way_is_reported_once(dual_arm, backend) -> None:
    q = dual_arm.home()
    p = dual_arm.frame_pose("upper_ee", q)[:3, 3]
    scene = Scene(
        (
            Sphere.at("fruit_7", p + [0.3, 0.0, 0.0], 0.01),
            Sphere.at("fruit_8", p + [0.2, 0.0, 0.0], 0.01),
        )
    )
    hits = audit_platform_move(dual_arm, backend, scene, q, 0.5, float, 0.002)
    assert [c.pair[1] for c in hits] == ["fruit_8", "fruit_7"]  # first met first
    assert hits[1].t_s - hits[0].t_s == pytest.approx(0.1, abs=0.005)  # 10 cm apart
