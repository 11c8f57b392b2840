"""The shared validation layer (harvest_plan._validation) and atomic writes (harvest_plan._io)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from harvest_plan._io import write_json_atomic, write_text_atomic
from harvest_plan._validation import (
    MAX_TIME_LIMIT_S,
    as_array,
    as_bool,
    as_choice,
    as_float,
    as_int,
    as_rigid_transform,
    as_time_limit,
    ensure_output_dir,
    short,
)
from harvest_plan.exceptions import InvalidInputError, PlannerError


@pytest.mark.parametrize("bad", [True, "1.0", None, [1.0], math.nan, math.inf, -math.inf])
def test_as_float_refuses_non_numbers_and_non_finite(bad) -> None:
    with pytest.raises(InvalidInputError, match="speed"):
        as_float("speed", bad)


def test_as_float_ranges_and_numpy_scalars() -> None:
    assert as_float("x", np.float32(0.5), low=0.0, high=1.0) == 0.5
    assert as_float("x", np.int64(3)) == 3.0
    with pytest.raises(InvalidInputError, match=r"x must be > 0"):
        as_float("x", 0.0, low=0.0, low_open=True)
    with pytest.raises(InvalidInputError, match=r"x must be <= 1"):
        as_float("x", 1.5, high=1.0)
    assert as_float("x", math.inf, allow_inf=True) == math.inf
    with pytest.raises(PlannerError):
        as_float("x", "a", error=PlannerError)


@pytest.mark.parametrize("bad", [1.0, 2.5, True, "3", None, np.float64(4.0)])
def test_as_int_refuses_floats_bools_and_strings(bad) -> None:
    with pytest.raises(InvalidInputError, match="seed"):
        as_int("seed", bad)


def test_as_int_takes_numpy_integers_in_range() -> None:
    assert as_int("n", np.int64(100), low=1) == 100
    with pytest.raises(InvalidInputError, match="n must be >= 1"):
        as_int("n", 0, low=1)


def test_as_bool_takes_real_booleans_only() -> None:
    assert as_bool("simplify", np.bool_(True)) is True
    for bad in ("no", "false", 0, 1, None):
        with pytest.raises(InvalidInputError, match="simplify"):
            as_bool("simplify", bad)


def test_as_choice_lists_the_valid_names() -> None:
    assert as_choice("planner", "RRT", {"RRT", "TRRT"}) == "RRT"
    with pytest.raises(InvalidInputError, match=r"\['RRT', 'TRRT'\]"):
        as_choice("planner", "FOO", {"RRT", "TRRT"})


@pytest.mark.parametrize(
    "bad",
    [
        "abc",
        {"a": 1},
        [[1.0, 2.0], [3.0]],
        [1.0, "x", 3.0],
        None,
        [True, False, True],
        np.array([1.0, 2.0, 3.0]) + 0j,  # cast to real, numpy only warns
    ],
)
def test_as_array_refuses_strings_dicts_ragged_and_non_numeric(bad) -> None:
    with pytest.raises(InvalidInputError, match="start"):
        as_array("start", bad, (3,))


def test_as_array_shapes_and_finiteness() -> None:
    assert as_array("q", [1, 2, 3], (3,)).dtype == np.float64
    assert as_array("P", np.zeros((5, 3)), (None, 3)).shape == (5, 3)
    with pytest.raises(InvalidInputError, match=r"shape \(n, 3\)"):
        as_array("P", np.zeros((5, 2)), (None, 3))
    with pytest.raises(InvalidInputError, match="NaN"):
        as_array("q", [1.0, math.nan], (2,))
    assert np.isnan(as_array("q", [math.nan], (1,), finite=False)[0])


def test_as_rigid_transform() -> None:
    T = np.eye(4)
    T[:3, 3] = (1.0, 2.0, 3.0)
    assert np.array_equal(as_rigid_transform("T", T), T)
    S = np.diag([2.0, 1.0, 1.0, 1.0])
    with pytest.raises(InvalidInputError, match="rigid"):
        as_rigid_transform("T", S)
    M = np.diag([-1.0, 1.0, 1.0, 1.0])  # a reflection
    with pytest.raises(InvalidInputError, match="rigid"):
        as_rigid_transform("T", M)


def test_time_limits_are_bounded_above_and_positive() -> None:
    assert as_time_limit("t", 5) == 5.0
    for bad in (0.0, -1.0, 1e10, math.nan, "1"):
        with pytest.raises(InvalidInputError, match="t"):
            as_time_limit("t", bad)
    assert as_time_limit("t", MAX_TIME_LIMIT_S) == MAX_TIME_LIMIT_S


def test_short_bounds_what_a_message_quotes() -> None:
    assert len(short("x" * 10_000)) <= 200
    assert len(short(list(range(100_000)))) <= 200


def test_output_dir_created_or_refused(tmp_path) -> None:
    out = ensure_output_dir("--out", tmp_path / "a" / "b")
    assert out.is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InvalidInputError, match="--out"):
        ensure_output_dir("--out", blocker / "sub")


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path) -> None:
    path = tmp_path / "report.json"
    write_json_atomic(path, {"n": 1})
    with pytest.raises(ValueError):
        write_json_atomic(path, {"n": math.nan})  # strict JSON: nothing written
    assert json.loads(path.read_text()) == {"n": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]  # no temp file left
    write_text_atomic(path, "new")
    assert path.read_text() == "new"


def test_atomic_write_gives_the_umask_mode(tmp_path) -> None:
    import os

    old = os.umask(0o022)
    try:
        path = write_text_atomic(tmp_path / "preview.html", "x")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644


@pytest.mark.parametrize("bad", [[1.0, True], [[0, 1], [2, False]], ((0.5,), (np.bool_(True),))])
def test_as_array_refuses_a_boolean_among_numbers(bad) -> None:
    # NumPy would read it as 1 or 0 without a word
    with pytest.raises(InvalidInputError, match="x must hold numbers, got a boolean"):
        as_array("x", bad)
    assert as_array("x", [[0, 1], [2, 3]]).shape == (2, 2)
