import numpy as np
import pytest

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.scene.orchard import FRUIT_RADIUS_M, Orchard, OrchardParams, generate_orchard
from harvest_plan.scene.scene import Capsule, Cylinder, Sphere

CASES = [(0, 30, "pear"), (1, 60, "apple"), (2, 120, "mixed"), (7, 45, "pear")]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"seed{c[0]}-{c[1]}-{c[2]}")
def orchard(request) -> Orchard:
    seed, n, kind = request.param
    return generate_orchard(seed=seed, n_fruits=n, kind=kind)


def _segment_distance(p, a, b):
    d = b - a
    t = np.clip(((p - a) @ d) / (d @ d), 0.0, 1.0)
    return np.linalg.norm(a + t * d - p)


def test_count_kinds_and_radii(orchard):
    p = orchard.params
    assert orchard.n_fruits == p.n_fruits
    assert orchard.fruit_centre.shape == (p.n_fruits, 3)
    for kind, r in zip(orchard.fruit_kind, orchard.fruit_radius, strict=True):
        assert p.kind in ("mixed", kind)
        lo, hi = FRUIT_RADIUS_M[str(kind)]
        assert lo <= r <= hi


def test_fruits_do_not_interpenetrate(orchard):
    c, r = orchard.fruit_centre, orchard.fruit_radius
    gap = np.linalg.norm(c[:, None] - c[None], axis=2) - (r[:, None] + r[None])
    np.fill_diagonal(gap, np.inf)
    assert gap.min() >= -1e-9


def test_some_clusters_touch(orchard):
    c, r = orchard.fruit_centre, orchard.fruit_radius
    gap = np.linalg.norm(c[:, None] - c[None], axis=2) - (r[:, None] + r[None])
    np.fill_diagonal(gap, np.inf)
    touching = np.sum(np.abs(gap) < 1e-6) // 2
    assert touching >= max(2, orchard.n_fruits // 20)


def test_fruits_hang_below_their_branch_on_a_stem(orchard):
    p = orchard.params
    for c, r, j, top in zip(
        orchard.fruit_centre,
        orchard.fruit_radius,
        orchard.fruit_branch,
        orchard.fruit_stem_top,
        strict=True,
    ):
        a, b, rb = orchard.branch_p0[j], orchard.branch_p1[j], orchard.branch_radius[j]
        assert orchard.branch_kind[j] in ("lateral", "spur")
        # stem is vertical: the top of the fruit is straight below the stem top
        np.testing.assert_allclose(c[:2], top[:2], atol=1e-12)
        stem = top[2] - (c[2] + r)
        assert p.stem_m[0] - 1e-12 <= stem <= p.stem_m[1] + 1e-12
        # the stem top lies on the branch surface, directly below its axis
        assert _segment_distance(top, a, b) == pytest.approx(rb, abs=1e-9)
        # and the fruit itself is clear of the branch it hangs from
        assert _segment_distance(c, a, b) - rb - r >= 0.5 * stem


def test_fruits_clear_of_other_geometry(orchard):
    p = orchard.params
    segs = [
        (orchard.branch_p0, orchard.branch_p1, orchard.branch_radius),
        (orchard.wire_p0, orchard.wire_p1, orchard.wire_radius),
        (orchard.post_p0, orchard.post_p1, orchard.post_radius),
    ]
    closest = []
    for i, (c, r) in enumerate(zip(orchard.fruit_centre, orchard.fruit_radius, strict=True)):
        gaps = []
        for k, (p0, p1, rad) in enumerate(segs):
            for j in range(len(rad)):
                if k == 0 and j == orchard.fruit_branch[i]:
                    continue
                gaps.append(_segment_distance(c, p0[j], p1[j]) - rad[j] - r)
        assert min(gaps) >= p.clearance_m - 1e-9
        closest.append(min(gaps))
    # "some close to branches": a few fruits within 2 cm of a branch they do not hang from
    assert np.sum(np.array(closest) < 0.02) >= 1


def test_fruits_in_band(orchard):
    p = orchard.params
    c = orchard.fruit_centre
    assert np.all((c[:, 2] >= p.band_z_m[0]) & (c[:, 2] <= p.band_z_m[1]))
    x0, x1 = p.x_extent_m
    assert np.all((c[:, 0] >= x0) & (c[:, 0] <= x1))
    lo, hi = sorted(p.canopy_y_m)
    assert np.all((c[:, 1] >= lo - 0.16) & (c[:, 1] <= hi + 0.01))  # spurs reach 0.15 m out
    assert np.all(c[:, 1] > 0.2)  # in front of the robot body


def test_leaves_are_unit_discs_outside_fruit(orchard):
    n = np.linalg.norm(orchard.leaf_normal, axis=1)
    np.testing.assert_allclose(n, 1.0)
    d = np.linalg.norm(orchard.leaf_centre[:, None] - orchard.fruit_centre[None], axis=2)
    assert np.all(d > orchard.fruit_radius[None])
    assert len(orchard.leaf_radius) == orchard.params.n_leaves


def test_deterministic_per_seed():
    a, b = generate_orchard(seed=3), generate_orchard(seed=3)
    c = generate_orchard(seed=4)
    for key, value in a.to_dict().items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(value, b.to_dict()[key])
    assert not np.array_equal(a.fruit_centre, c.fruit_centre)


def test_to_scene_names_and_shapes():
    o = generate_orchard(seed=0, n_fruits=40)
    scene = o.to_scene()
    fruits = [obj for obj in scene.objects if obj.name.startswith("fruit_")]
    assert len(fruits) == 40 and all(isinstance(f, Sphere) for f in fruits)
    np.testing.assert_allclose(scene.get("fruit_5").position, o.fruit_centre[5])
    branches = [obj for obj in scene.objects if obj.name.startswith("branch_")]
    assert len(branches) == len(o.branch_radius)
    assert all(isinstance(b, Capsule) for b in branches)
    cyl = o.to_scene(segment_shape="cylinder", include=("posts",))
    assert len(cyl) == len(o.post_radius) and all(isinstance(x, Cylinder) for x in cyl.objects)
    post = cyl.get("post_0")
    top = post.position + 0.5 * post.length_m * post.pose[:3, 2]
    bottom = post.position - 0.5 * post.length_m * post.pose[:3, 2]
    ends = sorted([tuple(top), tuple(bottom)], key=lambda v: v[2])
    np.testing.assert_allclose(ends[0], o.post_p0[0], atol=1e-12)
    np.testing.assert_allclose(ends[1], o.post_p1[0], atol=1e-12)
    with pytest.raises(InvalidInputError):
        o.to_scene(include=("trees",))


def test_to_dict_is_plain():
    d = generate_orchard(seed=1).to_dict()
    assert {"fruit_centre", "fruit_radius", "branch_p0", "leaf_normal", "seed"} <= set(d)
    for value in d.values():
        assert isinstance(value, np.ndarray | int | str)
    d["fruit_centre"][0, 0] = 99.0  # a copy: writable, does not alias the orchard


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n_fruits": 10},
        {"n_fruits": 200},
        {"kind": "plum"},
        {"band_z_m": (1.0, 0.5)},
        {"cluster_fraction": 2.0},
    ],
)
def test_invalid_params_raise(kwargs):
    with pytest.raises(InvalidInputError):
        OrchardParams(**kwargs)


def test_unknown_override_raises():
    with pytest.raises(InvalidInputError, match="unknown orchard parameters"):
        generate_orchard(seeds=1)


def test_arrays_read_only():
    o = generate_orchard(seed=0)
    with pytest.raises(ValueError):
        o.fruit_centre[0, 0] = 1.0


def test_default_params_validate_and_seeded_scene_is_unchanged():
    """Values captured before the input checks were added: valid input gives the same scene."""
    assert OrchardParams() == OrchardParams(seed=0)
    o = generate_orchard(seed=0)
    assert (o.n_fruits, len(o.branch_p0), len(o.leaf_centre)) == (60, 68, 300)
    assert o.fruit_centre[0].tolist() == [
        -0.8989956533306954,
        0.650609304119526,
        1.0591082101597147,
    ]
    assert o.fruit_centre[-1].tolist() == [
        -0.04689475249389574,
        0.8757692307692307,
        0.6245437640158633,
    ]
    m = generate_orchard(seed=2, n_fruits=120, kind="apple")
    assert (m.n_fruits, len(m.branch_p0)) == (120, 99)
    assert m.fruit_centre[-1].tolist() == [
        1.4046730170585995,
        0.646025641025641,
        1.4757288891164313,
    ]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": "a"}, "seed"),
        ({"seed": True}, "seed"),
        ({"n_fruits": "60"}, "n_fruits"),
        ({"n_fruits": None}, "n_fruits"),
        ({"n_fruits": 60.5}, "n_fruits"),
        ({"n_fruits": np.float64(60.0)}, "n_fruits"),
        ({"kind": None}, "kind"),
        ({"n_laterals": "4"}, "n_laterals"),
        ({"n_laterals": 2.5}, "n_laterals"),
        ({"n_laterals": 10**6}, "n_laterals"),
        ({"n_leaves": float("nan")}, "n_leaves"),
        ({"n_leaves": 2.5}, "n_leaves"),
        ({"n_leaves": 10**7}, "n_leaves"),
        ({"cluster_fraction": "0.3"}, "cluster_fraction"),
        ({"near_branch_fraction": float("nan")}, "near_branch_fraction"),
        ({"x_range_m": "ab"}, "x_range_m"),
        ({"x_range_m": (0.0, 1e9)}, "x_range_m"),
        ({"x_range_m": (0.0, float("nan"))}, "x_range_m"),
        ({"x_range_m": (5.0, 1.0)}, "x_range_m"),
        ({"x_range_m": (0.0, 1.0, 2.0)}, "x_range_m"),
        ({"canopy_y_m": "x"}, "canopy_y_m"),
        ({"canopy_y_m": (-5.0, -5.0)}, "canopy_y_m"),
        ({"canopy_y_m": (float("nan"), 0.5)}, "canopy_y_m"),
        ({"band_z_m": (0.3, 100.0)}, "band_z_m"),
        ({"band_z_m": (0.1, 1.0)}, "band_z_m"),
        ({"tree_spacing_m": float("nan")}, "tree_spacing_m"),
        ({"tree_spacing_m": float("inf")}, "tree_spacing_m"),
        ({"spurs_per_m": float("nan")}, "spurs_per_m"),
        ({"spurs_per_m": float("inf")}, "spurs_per_m"),
        ({"post_x_m": 5}, "post_x_m"),
        ({"post_x_m": (float("nan"),)}, "post_x_m"),
        ({"post_x_m": ()}, "post_x_m"),
        ({"post_x_m": "ab"}, "post_x_m"),
        ({"stem_m": (-1.0, 0.01)}, "stem_m"),
        ({"stem_m": (0.0, 10.0)}, "stem_m"),
        ({"clearance_m": float("nan")}, "clearance_m"),
        ({"clearance_m": -0.1}, "clearance_m"),
    ],
)
def test_bad_fields_are_refused_by_name(kwargs, field):
    with pytest.raises(InvalidInputError, match=field):
        OrchardParams(**kwargs)
    with pytest.raises(InvalidInputError, match=field):
        generate_orchard(**kwargs)


@pytest.mark.parametrize("params", ["x", {}, 3])
def test_params_must_be_orchard_params(params):
    with pytest.raises(InvalidInputError, match="params must be an OrchardParams"):
        generate_orchard(params)


def test_too_many_spurs_are_refused_before_any_work():
    with pytest.raises(InvalidInputError, match="spurs"):
        generate_orchard(x_range_m=(0.0, 200.0), n_laterals=20, spurs_per_m=30.0)


def test_list_pairs_and_numpy_integers_are_accepted():
    a = generate_orchard(seed=np.int64(3), n_fruits=np.int64(40), x_range_m=[-1.0, 1.0])
    b = generate_orchard(seed=3, n_fruits=40, x_range_m=(-1.0, 1.0))
    assert np.array_equal(a.fruit_centre, b.fruit_centre)
