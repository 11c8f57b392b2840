from __future__ import annotations

import numpy as np

from harvest_plan.executive.occupancy import OccupancyParams, occupancy_boxes


def _blob(c, n=200, r=0.03, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    return np.asarray(c) + r * d / np.linalg.norm(d, axis=1, keepdims=True)


def test_an_unknown_blob_becomes_boxes_and_a_known_fruit_stays_free() -> None:
    p = OccupancyParams()
    missed, known = _blob([0.2, 0.6, 1.2]), _blob([-0.2, 0.6, 1.2], seed=1)
    boxes = occupancy_boxes(
        np.vstack([missed, known]),
        p,
        np.array([[-0.2, 0.6, 1.2]]),
        np.array([0.03]),
        np.zeros((0, 3)),
        np.zeros((0, 3)),
        np.zeros(0),
    )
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
    boxes = occupancy_boxes(
        np.vstack([wire, ground]),
        p,
        np.zeros((0, 3)),
        np.zeros(0),
        np.array([[-1.0, 0.7, 1.0]]),
        np.array([[1.0, 0.7, 1.0]]),
        np.array([0.003]),
    )
    assert boxes == []
