from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.scene.orchard import _point_segment_distance
from harvest_plan.scene.row import PlatformParams, RowParams, generate_row


@pytest.fixture(scope="module")
def row():
    return generate_row(seed=1, length_m=3.6)


def test_a_row_is_bays_of_posts_trees_wires_and_fruit(row) -> None:
    assert row.params.n_bays == 2 and np.allclose(row.bay_x_m, [0.0, 1.8, 3.6])
    g = row.geometry
    assert sorted(np.round(g.post_p0[:, 0], 6)) == [0.0, 1.8, 3.6]  # the last post closes it
    assert np.sum(g.branch_kind == "trunk") >= 4
    # Wires are cut at the bay ends: they never overlap along x.
    assert g.wire_p0[:, 0].min() < 0 and g.wire_p1[:, 0].max() > 3.6
    assert 80 <= row.n_fruits <= 90
    assert np.all((g.fruit_centre[:, 0] >= 0) & (g.fruit_centre[:, 0] <= 3.6))


def test_fruit_keep_their_clearance_across_bay_joints(row) -> None:
    g = row.geometry
    clearance = row.geometry.params.clearance_m
    for i, (c, r) in enumerate(zip(g.fruit_centre, g.fruit_radius, strict=True)):
        d = _point_segment_distance(c, g.branch_p0, g.branch_p1) - g.branch_radius - r
        d[g.fruit_branch[i]] = np.inf
        assert d.min() >= clearance - 1e-9
        others = np.delete(np.arange(row.n_fruits), i)
        dc = np.linalg.norm(g.fruit_centre[others] - c, axis=1) - g.fruit_radius[others] - r
        assert dc.min() >= -1e-9


def test_the_same_seed_gives_the_same_row_and_another_seed_another() -> None:
    a, b, c = generate_row(seed=4, length_m=1.8), generate_row(seed=4, length_m=1.8), None
    assert np.array_equal(a.geometry.fruit_centre, b.geometry.fruit_centre)
    c = generate_row(seed=5, length_m=1.8)
    assert a.n_fruits != c.n_fruits or not np.allclose(
        a.geometry.fruit_centre, c.geometry.fruit_centre
    )


def test_a_view_is_the_row_shifted_into_the_robot_frame(row) -> None:
    view, idx = row.view(1.0, half_width_m=0.5)
    assert np.allclose(view.fruit_centre, row.geometry.fruit_centre[idx] - [1.0, 0.0, 0.0])
    assert np.all(np.abs(view.fruit_centre[:, 0]) <= 0.5)
    scene = row.stop_scene(1.0, exclude_fruit=frozenset({int(idx[0])}), half_width_m=0.5)
    names = set(scene.names)
    assert f"fruit_{idx[0]}" not in names and f"fruit_{idx[1]}" in names


def test_platform_travel_is_a_trapezoid() -> None:
    pp = PlatformParams(speed_m_s=0.5, acceleration_m_s2=0.5)
    assert pp.travel_time_s(0.0) == 0.0
    assert pp.travel_time_s(1.0) == pytest.approx(1.0 / 0.5 + 0.5 / 0.5)  # cruise reached
    assert pp.travel_time_s(0.25) == pytest.approx(2.0 * np.sqrt(0.25 / 0.5))  # triangle
    T = pp.travel_time_s(1.0)
    x = pp.position_at(2.0, 3.0, np.array([0.0, T / 2, T, T + 1]))
    assert np.allclose(x, [2.0, 2.5, 3.0, 3.0])
    xs = pp.position_at(0.0, 1.0, np.linspace(0, T, 50))
    assert np.all(np.diff(xs) >= 0) and np.max(np.diff(xs) / (T / 49)) <= 0.5 + 1e-6


@pytest.mark.parametrize(
    "kwargs",
    [{"length_m": -1.0}, {"fruit_per_m": 200.0}, {"orchard": {"seed": 3}}, {"orchard": {"x": 1}}],
)
def test_bad_row_parameters_are_refused(kwargs) -> None:
    with pytest.raises(InvalidInputError):
        generate_row(
            RowParams(**kwargs) if "orchard" in kwargs else None,
            **({} if "orchard" in kwargs else kwargs),
        )


def test_stop_scenes_kept_by_the_row_match_freshly_built_ones(row) -> None:
    """Each (x, parts, crop, shape, picked) asked for again or after another: its own scene."""
    from dataclasses import replace

    asks = [
        (1.0, ("posts", "wires", "branches", "fruits"), frozenset(), 1.6, "capsule"),
        (1.3, ("posts", "wires", "branches", "fruits"), frozenset(), 1.6, "capsule"),
        (1.0, ("posts", "wires", "branches"), frozenset(), 1.6, "capsule"),
        (1.0, ("posts", "wires", "branches", "fruits"), frozenset({3, 4, 40}), 1.6, "capsule"),
        (1.0, ("posts", "wires", "branches", "fruits"), frozenset(), 0.5, "capsule"),
        (1.0, ("posts", "wires", "branches", "fruits"), frozenset(), 1.6, "cylinder"),
        (1.0, ("wires",), frozenset(), 1.6, "capsule"),
    ]
    seen = []
    for x, include, gone, half, shape in asks * 2:
        got = row.stop_scene(
            x, include=include, exclude_fruit=gone, half_width_m=half, segment_shape=shape
        )
        fresh = replace(row).stop_scene(  # a copy starts with nothing kept
            x, include=include, exclude_fruit=gone, half_width_m=half, segment_shape=shape
        )
        assert got == fresh
        assert all(got is not s for s in seen)  # a new Scene object every time
        seen.append(got)
    first = seen[: len(asks)]
    assert all(a != b for i, a in enumerate(first) for b in first[i + 1 :])  # each its own


def test_default_params_validate_and_seeded_row_is_unchanged() -> None:
    """Values captured before the input checks were added: valid input gives the same row."""
    assert RowParams() == RowParams(seed=0)
    r = generate_row()
    assert (r.n_fruits, len(r.geometry.branch_p0)) == (89, 126)
    assert r.geometry.fruit_centre[0].tolist() == [
        1.6844889046682472,
        0.5311538461538461,
        1.8869261098994796,
    ]
    assert r.geometry.fruit_centre[-1].tolist() == [
        3.3343693602488087,
        0.8757692307692307,
        0.6022222876264022,
    ]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"orchard": None}, "orchard"),
        ({"orchard": "x"}, "orchard"),
        ({"orchard": {1: 2}}, "orchard"),
        ({"orchard": {"clearance_m": float("nan")}}, "clearance_m"),
        ({"orchard": {"n_leaves": 2.5}}, "n_leaves"),
        ({"kind": "banana"}, "kind"),
        ({"kind": 5}, "kind"),
    ],
)
def test_bad_row_fields_are_refused_at_construction(kwargs, field) -> None:
    with pytest.raises(InvalidInputError, match=field):
        RowParams(**kwargs)
    with pytest.raises(InvalidInputError, match=field):
        generate_row(**kwargs)


@pytest.mark.parametrize("params", ["x", {}, 3])
def test_generate_row_params_must_be_row_params(params) -> None:
    with pytest.raises(InvalidInputError, match="params must be a RowParams"):
        generate_row(params)


@pytest.mark.parametrize("i", ["a", -1, 10**6, 1.0, True, None])
def test_fruit_name_refuses_what_is_not_a_fruit_index(row, i) -> None:
    with pytest.raises(InvalidInputError, match="i must"):
        row.fruit_name(i)


def test_fruit_name_takes_numpy_indices(row) -> None:
    assert row.fruit_name(np.int64(3)) == "fruit_3"
    assert row.fruit_name(row.n_fruits - 1) == f"fruit_{row.n_fruits - 1}"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"x_platform_m": float("nan")}, "x_platform_m"),
        ({"x_platform_m": "1"}, "x_platform_m"),
        ({"half_width_m": -1.0}, "half_width_m"),
        ({"half_width_m": float("nan")}, "half_width_m"),
    ],
)
def test_view_and_stop_scene_refuse_bad_positions(row, kwargs, field) -> None:
    args = {"x_platform_m": 1.0, **kwargs}
    with pytest.raises(InvalidInputError, match=field):
        row.view(**args)
    with pytest.raises(InvalidInputError, match=field):
        row.stop_scene(**args)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((0.0, 1.0, "a"), "t_s"),
        ((0.0, 1.0, [0.0, float("nan")]), "t_s"),
        ((0.0, 1.0, None), "t_s"),
        (("0", 1.0, [0.0]), "x0_m"),
        ((0.0, float("inf"), [0.0]), "x1_m"),
    ],
)
def test_position_at_refuses_bad_arguments(args, field) -> None:
    with pytest.raises(InvalidInputError, match=field):
        PlatformParams().position_at(*args)
