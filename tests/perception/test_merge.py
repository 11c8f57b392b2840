import numpy as np
import pytest

from perception import FruitObservation, PerceptionInputError, merge_observations, order_for_harvest


def ob(x, y=0.0, z=1.0, score=1.0, cam="c"):
    return FruitObservation(centre_m=(x, y, z), radius_m=0.04, score=score, camera=cam)


def test_same_fruit_higher_score_wins():
    a = [ob(0.0, score=0.1, cam="a"), ob(0.3, score=0.5, cam="a")]
    b = [ob(0.01, score=0.9, cam="b"), ob(0.31, score=0.2, cam="b"), ob(1.0, cam="b")]
    m = merge_observations([a, b])
    assert len(m) == 3
    assert m[0].camera == "b" and m[1].camera == "a" and m[2].centre_m[0] == 1.0


def test_threshold_is_inclusive_and_parameter():
    a, b = [ob(0.0)], [ob(0.05, score=2.0)]
    assert len(merge_observations([a, b])) == 1
    assert len(merge_observations([a, b], distance_m=0.049)) == 2
    with pytest.raises(PerceptionInputError):
        merge_observations([a], distance_m=0.0)


def test_any_number_of_cameras_and_empty():
    assert merge_observations([]) == []
    assert merge_observations([[], []]) == []
    rng = np.random.default_rng(0)
    truth = np.column_stack([np.arange(10) * 0.2, np.zeros(10), np.ones(10)])
    cams = [
        [ob(*(c + rng.normal(0, 0.005, 3)), score=rng.random()) for c in truth] for _ in range(7)
    ]
    m = merge_observations(cams)
    assert len(m) == 10
    # each merged fruit is the best-scored of its group
    for fruit in m:
        i = int(np.argmin(np.linalg.norm(truth - fruit.centre_m, axis=1)))
        assert fruit.score == max(c[i].score for c in cams)


def test_order_by_x_then_lower_first_on_same_branch():
    f = [ob(0.5, z=1.5), ob(-0.3, z=1.2), ob(0.52, z=1.1), ob(0.1, z=1.0)]
    out = order_for_harvest(f, x_threshold_m=0.05)
    assert [o.centre_m[0] for o in out] == [-0.3, 0.1, 0.52, 0.5]
    # on different branches the X order stands
    out = order_for_harvest(f, x_threshold_m=0.05, branch_ids=[0, 1, 2, 3])
    assert [o.centre_m[0] for o in out] == [-0.3, 0.1, 0.5, 0.52]
    out = order_for_harvest(f, approach_from_negative_x=False, x_threshold_m=0.0)
    assert [o.centre_m[0] for o in out] == [0.52, 0.5, 0.1, -0.3]
    assert order_for_harvest([]) == []
    with pytest.raises(PerceptionInputError):
        order_for_harvest(f, branch_ids=[0, 1])


def test_order_is_a_permutation():
    rng = np.random.default_rng(3)
    f = [ob(*rng.uniform(-1, 1, 3)) for _ in range(30)]
    out = order_for_harvest(f, x_threshold_m=0.2)
    assert sorted(id(o) for o in out) == sorted(id(o) for o in f)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"centre_m": (np.nan, 0.0, 0.0)}, "centre_m"),
        ({"centre_m": (0.0, 0.0)}, "centre_m"),
        ({"centre_m": None}, "centre_m"),
        ({"radius_m": -1.0}, "radius_m"),
        ({"radius_m": 0.0}, "radius_m"),
        ({"radius_m": np.nan}, "radius_m"),
        ({"score": np.inf}, "score"),
        ({"score": np.nan}, "score"),
        ({"score": "9"}, "score"),
        ({"camera": None}, "camera"),
    ],
)
def test_bad_observation_fields_raise(kw, match):
    fields = {"centre_m": (0.0, 0.0, 1.0), "radius_m": 0.04, "score": 1.0} | kw
    with pytest.raises(PerceptionInputError, match=match):
        FruitObservation(**fields)


@pytest.mark.parametrize("per_camera", [None, [ob(0.0), ob(1.0)], ob(0.0), [[ob(0.0), 3]]])
def test_merge_needs_lists_of_observations(per_camera):
    with pytest.raises(PerceptionInputError, match="per_camera"):
        merge_observations(per_camera)


def test_order_needs_observations():
    with pytest.raises(PerceptionInputError, match="fruits"):
        order_for_harvest([1, 2])
    with pytest.raises(PerceptionInputError, match="fruits"):
        order_for_harvest(None)
    assert len(order_for_harvest(iter([ob(0.0), ob(1.0)]))) == 2
