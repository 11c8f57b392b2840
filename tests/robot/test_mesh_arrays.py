from __future__ import annotations

import coal
import numpy as np

from harvest_plan.robot.mesh_arrays import bvh_arrays


def test_bvh_arrays_give_the_mesh_as_it_was_built() -> None:
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    F = np.array([[0, 1, 2], [0, 1, 3], [1, 2, 3], [0, 2, 3]], dtype=np.int64)
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(F), len(V))
    m.addVertices(V)
    m.addTriangles(F)
    m.endModel()
    got_V, got_F = bvh_arrays(m)
    assert got_V.dtype == np.float64 and got_F.dtype == np.int64
    assert np.array_equal(got_V, V) and np.array_equal(got_F, F)
