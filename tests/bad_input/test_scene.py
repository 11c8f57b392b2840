"""Scene primitives refuse casts: booleans, strings, NaN, non-rigid poses (SceneError)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harvest_plan.exceptions import SceneError
from harvest_plan.scene.scene import Box, Capsule, Cylinder, Sphere


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Box("b", (True, True, True)), "size_m"),  # was a 1 m box
        (lambda: Box("b", "abc"), "size_m"),
        (lambda: Box("b", (0.1, 0.1)), "size_m"),
        (lambda: Box("b", (0.1, math.nan, 0.1)), "size_m"),
        (lambda: Box("b", (0.1, -0.1, 0.1)), "size_m"),
        (lambda: Sphere("s", "0.1"), "radius_m"),
        (lambda: Sphere("s", True), "radius_m"),
        (lambda: Sphere("s", 0.0), "radius_m"),
        (lambda: Cylinder("c", 0.1, math.inf), "length_m"),
        (lambda: Capsule("c", 0.1, -1.0), "length_m"),
        (lambda: Sphere("s", 0.1, "pose"), "pose"),
        (lambda: Sphere("s", 0.1, np.diag([1.0, 1.0, -1.0, 1.0])), "pose"),
        (lambda: Sphere("s", 0.1, np.full((4, 4), np.nan)), "pose"),
        (lambda: Sphere("s", 0.1, np.eye(3)), "pose"),
        (lambda: Sphere("", 0.1), "names"),
    ],
)
def test_bad_primitives_are_refused(make, field: str) -> None:
    with pytest.raises(SceneError, match=field):
        make()


def test_valid_primitives_are_unchanged() -> None:
    b = Box("b", [1, 2, 3])
    assert b.size_m == (1.0, 2.0, 3.0) and not b.pose.flags.writeable
    assert Capsule("c", 0.1, 0.0).length_m == 0.0


@pytest.mark.parametrize(
    ("objects", "needle"),
    [
        (Sphere.at("ball", [0.0, 0.0, 0.0], 0.1), "got a single Sphere 'ball'"),
        (Box("b", (0.1, 0.1, 0.1)), "got a single Box 'b'"),
        (3, "got int"),
        (None, "got NoneType"),
        ("ball", "got str"),
        ({"ball": 1}, "got dict"),
    ],
)
def test_scene_takes_an_iterable_of_objects(objects: object, needle: str) -> None:
    from harvest_plan.scene.scene import Scene

    with pytest.raises(SceneError, match="Scene takes an iterable of objects") as exc:
        Scene(objects)  # type: ignore[arg-type]
    assert needle in str(exc.value)
    assert len(Scene(iter([Sphere.at("ball", [0.0, 0.0, 0.0], 0.1)]))) == 1
