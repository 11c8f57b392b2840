from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.executive.occupancy import OccupancyParams, occupancy_obstacles
from harvest_plan.scene.scene import Box, Sphere


def _blob(c, n=200, r=0.03, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    return np.asarray(c) + r * d / np.linalg.norm(d, axis=1, keepdims=True)


def test_an_unknown_blob_becomes_boxes_and_a_known_fruit_stays_free() -> None:
    p = OccupancyParams()
    missed, known = _blob([0.2, 0.6, 1.2]), _blob([-0.2, 0.6, 1.2], seed=1)
    boxes = occupancy_obstacles(
        np.vstack([missed, known]),
        p,
        np.array([[-0.2, 0.6, 1.2]]),
        np.array([0.03]),
        np.zeros((0, 3)),
        np.zeros((0, 3)),
        np.zeros(0),
    )
    boxes = [b for b in boxes if isinstance(b, Box)]
    assert boxes
    centres = np.array([b.pose[:3, 3] for b in boxes])
    assert np.all(np.linalg.norm(centres - [0.2, 0.6, 1.2], axis=1) < 0.08)
    # Every point of the missed fruit lies in some box (the boxes cover what was seen).
    lo, hi = centres - p.voxel_m / 2, centres + p.voxel_m / 2
    dense = np.floor(missed / p.voxel_m)
    keys, counts = np.unique(dense, axis=0, return_counts=True)
    for key in keys[counts >= p.min_points]:
        c = (key + 0.5) * p.voxel_m
        assert np.any(np.all((c >= lo - 1e-9) & (c <= hi + 1e-9), axis=1))


def test_points_on_a_modelled_segment_or_the_ground_are_explained() -> None:
    p = OccupancyParams()
    xs = np.linspace(-0.3, 0.3, 400)
    wire = np.column_stack([xs, np.full_like(xs, 0.7), np.full_like(xs, 1.0)])
    ground = np.column_stack([xs, np.full_like(xs, 0.7), np.zeros_like(xs)])
    boxes = occupancy_obstacles(
        np.vstack([wire, ground]),
        p,
        np.zeros((0, 3)),
        np.zeros(0),
        np.array([[-1.0, 0.7, 1.0]]),
        np.array([[1.0, 0.7, 1.0]]),
        np.array([0.003]),
    )
    assert boxes == []


def _cap(c, r=0.045, n=600, seed=0):
    """Points of the half of a sphere that faces a camera on the -x side."""
    d = _blob([0.0, 0.0, 0.0], n=n, r=1.0, seed=seed)
    d = d[d[:, 0] < 0.0]
    return np.asarray(c) + r * d


def _obstacles(points, p=None):
    none = np.zeros((0, 3))
    return occupancy_obstacles(
        points, p or OccupancyParams(), none, np.zeros(0), none, none, np.zeros(0)
    )


def test_the_visible_half_of_a_missed_fruit_gives_its_whole_sphere() -> None:
    c = np.array([0.2, 0.6, 1.2])
    obst = _obstacles(_cap(c))
    spheres = [o for o in obst if isinstance(o, Sphere)]
    assert len(spheres) == 1 and len(obst) > 1  # the boxes stay
    s = spheres[0]
    assert np.linalg.norm(s.pose[:3, 3] - c) < 1e-3
    assert s.radius_m == pytest.approx(0.045 + OccupancyParams().margin_m, abs=1e-3)
    # The far half, which no camera saw and no box covers, is inside the sphere.
    far = c + np.array([0.045, 0.0, 0.0])
    assert np.linalg.norm(far - s.pose[:3, 3]) < s.radius_m
    off = _obstacles(_cap(c), OccupancyParams(blob_spheres=False))
    assert off and not any(isinstance(o, Sphere) for o in off)


def test_a_flat_patch_or_two_touching_fruit_fit_no_sphere() -> None:
    rng = np.random.default_rng(3)
    leaf = np.column_stack(
        [np.full(800, 0.2), rng.uniform(0.5, 0.62, 800), rng.uniform(1.1, 1.22, 800)]
    )
    pair = np.vstack([_cap([0.2, 0.6, 1.2]), _cap([0.2, 0.6 + 0.085, 1.2], seed=1)])
    for pts in (leaf, pair):
        obst = _obstacles(pts)
        assert obst and not any(isinstance(o, Sphere) for o in obst)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("blob_radius_m", (0.05, 0.02)),
        ("blob_radius_m", (0.0, 0.05)),
        ("blob_radius_m", 0.05),
        ("blob_max_rms_m", 0.0),
        ("blob_min_points", 3),
        ("blob_spheres", "yes"),
    ],
)
def test_a_bad_blob_parameter_is_named(field: str, value: object) -> None:
    with pytest.raises(InvalidInputError, match=field):
        OccupancyParams(**{field: value})  # type: ignore[arg-type]
