from __future__ import annotations

import numpy as np

from harvest_plan.executive.backend import PlannerBackend
from harvest_plan.executive.executive import ExecutiveParams, HarvestExecutive
from harvest_plan.scene.scene import Scene


def test_grasp_solutions_kept_per_fruit_are_those_of_that_fruit(dual_arm) -> None:
    """Asked again, or after another fruit, arm or radius: that query's own IK solutions."""
    backend = PlannerBackend(dual_arm)
    reach = HarvestExecutive(dual_arm, Scene(()), backend, ExecutiveParams(seed=1))._reach
    asks = [
        ("upper", np.array([0.0, 0.7, 1.5]), 0.045),
        ("upper", np.array([0.05, 0.7, 1.5]), 0.045),
        ("upper", np.array([0.0, 0.7, 1.5]), 0.03),  # the same grasp pose: same solutions
        ("lower", np.array([0.0, 0.4, 0.7]), 0.045),
        ("upper", np.array([0.0, 0.4, 0.7]), 0.045),  # where the lower arm was asked
    ]
    first = []
    for arm, c, r in asks * 2:
        got = reach._grasp_solutions(dual_arm.arm(arm), c, r)
        fresh = HarvestExecutive(dual_arm, Scene(()), backend, ExecutiveParams(seed=1))._reach
        assert np.array_equal(got, fresh._grasp_solutions(dual_arm.arm(arm), c.copy(), r))
        assert not got.flags.writeable  # callers cannot change what is kept
        first.append(got)
    sols = [s for k, s in enumerate(first[: len(asks)]) if k != 2]
    assert all(len(s) for s in sols)
    assert all(
        s.shape != t.shape or not np.allclose(s, t)
        for i, s in enumerate(sols)
        for t in sols[i + 1 :]
    )
