from __future__ import annotations

import numpy as np

from harvest_plan.planning.shortcut import shortcut_path


def _zigzag() -> np.ndarray:
    return np.array([[0.0, 0.0], [1.0, 1.0], [2.0, -1.0], [3.0, 1.0], [4.0, 0.0]])


def test_free_space_path_collapses_to_its_ends() -> None:
    path = _zigzag()
    out = shortcut_path(path, lambda a, b: True, iterations=10, seed=0)
    np.testing.assert_allclose(out, path[[0, -1]])


def test_rejected_segments_keep_the_path() -> None:
    path = _zigzag()
    out = shortcut_path(path, lambda a, b: False, iterations=10, seed=0)
    np.testing.assert_allclose(out, path)


def test_no_iterations_or_two_points_return_the_input() -> None:
    path = _zigzag()
    assert shortcut_path(path, lambda a, b: True, iterations=0, seed=0) is path
    two = path[:2]
    assert shortcut_path(two, lambda a, b: True, iterations=5, seed=0) is two


def test_seeded_and_endpoints_kept() -> None:
    path = _zigzag()

    def ok(a: np.ndarray, b: np.ndarray) -> bool:  # nothing may cross y > 0.8
        return bool(max(a[1], b[1]) <= 0.8)

    out1 = shortcut_path(path, ok, iterations=20, seed=3)
    out2 = shortcut_path(path, ok, iterations=20, seed=3)
    np.testing.assert_array_equal(out1, out2)
    np.testing.assert_allclose(out1[0], path[0])
    np.testing.assert_allclose(out1[-1], path[-1])
