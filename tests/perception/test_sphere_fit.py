import numpy as np
import pytest

from perception import PerceptionInputError, fit_sphere_lsq, fit_sphere_ransac


def cap_points(c, r, n, rng, half_angle=1.0):
    th = rng.uniform(0, half_angle, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    d = np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), -np.cos(th)])
    return np.asarray(c) + r * d


def test_lsq_exact_on_cap():
    rng = np.random.default_rng(0)
    p = cap_points((0.1, -0.2, 1.0), 0.04, 200, rng)
    c, r = fit_sphere_lsq(p)
    np.testing.assert_allclose(c, (0.1, -0.2, 1.0), atol=1e-9)
    assert r == pytest.approx(0.04, abs=1e-9)
    with pytest.raises(PerceptionInputError):
        fit_sphere_lsq(p[:3])


def test_ransac_ignores_outliers():
    rng = np.random.default_rng(1)
    p = cap_points((0.0, 0.0, 1.0), 0.045, 300, rng) + rng.normal(0, 0.001, (300, 3))
    leaf = np.column_stack(
        [rng.uniform(-0.03, 0.03, 100), rng.uniform(-0.03, 0.03, 100), np.full(100, 0.9)]
    )
    fit = fit_sphere_ransac(np.vstack([p, leaf]), tolerance_m=0.003, rng=np.random.default_rng(0))
    assert fit is not None
    assert np.linalg.norm(fit.centre - (0, 0, 1.0)) < 0.003
    assert fit.radius_m == pytest.approx(0.045, abs=0.003)
    assert fit.inliers[300:].mean() < 0.1
    # the plain least-squares fit is pulled away by the leaf points
    c, _ = fit_sphere_lsq(np.vstack([p, leaf]))
    assert np.linalg.norm(c - (0, 0, 1.0)) > 0.005


def test_ransac_radius_limits_and_degenerate():
    rng = np.random.default_rng(2)
    big = cap_points((0, 0, 1.0), 0.2, 200, rng)
    assert fit_sphere_ransac(big, radius_limits_m=(0.02, 0.08)) is None
    plane = np.column_stack(
        [rng.uniform(-0.05, 0.05, 100), rng.uniform(-0.05, 0.05, 100), np.ones(100)]
    )
    assert fit_sphere_ransac(plane) is None
    with pytest.raises(PerceptionInputError, match="4 points"):
        fit_sphere_ransac(np.zeros((3, 3)))


def _degenerate_point_sets():
    rng = np.random.default_rng(5)
    line = np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)])
    plane = np.column_stack([rng.uniform(-0.04, 0.04, (100, 2)), np.ones(100)])
    t = np.linspace(0, 6, 50)
    circle = np.column_stack([0.04 * np.cos(t), 0.04 * np.sin(t), np.ones(50)])
    same = np.tile([[0.1, 0.2, 1.0]], (4, 1))
    return [line, plane, circle, same]


@pytest.mark.parametrize("points", _degenerate_point_sets())
def test_degenerate_points_give_no_sphere(points):
    # collinear, coplanar and identical points have no unique sphere: the least-squares fit
    # used to return a finite minimum-norm "sphere" for them (r = 0.29 m on a line)
    c, r = fit_sphere_lsq(points)
    assert np.isnan(r) and np.all(np.isnan(c))
    assert fit_sphere_ransac(np.tile(points, (2, 1))) is None


@pytest.mark.parametrize(
    "points, match",
    [
        (np.arange(12.0).reshape(6, 2), "shape"),  # was reshaped to 4 points of 3
        (np.arange(12.0), "shape"),
        (np.ones((30, 4)), "shape"),
        (np.zeros((0, 3)), "4 points"),
        (np.array([[0.0, 0.0, np.nan]] + [[1.0, 2.0, 3.0]] * 5), "finite"),
        (np.array([[0.0, 0.0, np.inf]] * 6), "finite"),
        ([["1", "2", "3"]] * 4, "real numbers"),
        (np.ones((5, 3), bool), "real numbers"),
        ([[1, 2, 3], [1, 2]], "numbers"),
        (None, "array"),
    ],
)
def test_points_must_be_n_by_3_finite(points, match):
    with pytest.raises(PerceptionInputError, match=match):
        fit_sphere_lsq(points)
    with pytest.raises(PerceptionInputError, match=match):
        fit_sphere_ransac(points)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"rng": 3}, "rng"),
        ({"rng": np.random.RandomState(0)}, "rng"),
        ({"iterations": 0}, "iterations"),
        ({"iterations": 2.5}, "iterations"),
        ({"iterations": 10**9}, "iterations"),
        ({"tolerance_m": -1.0}, "tolerance_m"),
        ({"tolerance_m": float("nan")}, "tolerance_m"),
        ({"radius_limits_m": (0.08, 0.02)}, r"radius_limits_m\[1\]"),
        ({"radius_limits_m": (0.0, 0.02)}, r"radius_limits_m\[0\]"),
        ({"radius_limits_m": (float("nan"), 0.08)}, r"radius_limits_m\[0\]"),
        ({"radius_limits_m": 0.05}, "radius_limits_m"),
    ],
)
def test_bad_ransac_arguments_raise(kw, match):
    p = cap_points((0.0, 0.0, 1.0), 0.04, 50, np.random.default_rng(0))
    with pytest.raises(PerceptionInputError, match=match):
        fit_sphere_ransac(p, **kw)


def test_ransac_many_iterations_same_result_in_blocks(monkeypatch):
    # inlier counting runs in blocks of hypotheses (memory); the result must not depend on it
    from perception import sphere_fit

    p = cap_points((0.0, 0.0, 1.0), 0.04, 200, np.random.default_rng(3))
    a = fit_sphere_ransac(p, iterations=500, rng=np.random.default_rng(1))
    monkeypatch.setattr(sphere_fit, "_DIST_BLOCK", 7 * 200)
    b = fit_sphere_ransac(p, iterations=500, rng=np.random.default_rng(1))
    assert a is not None and b is not None
    np.testing.assert_array_equal(a.centre, b.centre)


def test_ray_fit_removes_the_far_cap_bias_of_the_orthogonal_fit():
    # A 4 cm sphere 1.4 m from the camera, its central cap seen with depth noise along the
    # rays (σ = 5 mm, the D435-like model there). The orthogonal fit's centre comes several
    # millimetres too close; the fit along the rays does not.
    from perception.sphere_fit import refine_sphere_along_rays

    rng = np.random.default_rng(0)
    r, z, sigma = 0.04, 1.4, 0.0051
    geo, ray = [], []
    for _ in range(20):
        rho = 0.85 * r * np.sqrt(rng.random(600))
        phi = 2 * np.pi * rng.random(600)
        x, y = rho * np.cos(phi), rho * np.sin(phi)
        z_true = z - np.sqrt(r * r - x * x - y * y)
        z_meas = z_true + sigma * rng.standard_normal(600)
        p = np.stack([x, y, z_true], 1) * (z_meas / z_true)[:, None]  # moved along the ray
        fit = fit_sphere_ransac(p, tolerance_m=0.012, radius_limits_m=(0.025, 0.075), rng=rng)
        assert fit is not None
        out = refine_sphere_along_rays(p, fit.centre, fit.radius_m)
        assert out is not None
        geo.append(fit.centre[2] - z)
        ray.append(out[0][2] - z)
    assert np.median(geo) < -0.004  # the bias this fit removes
    assert abs(np.median(ray)) < 0.001


def test_ray_fit_needs_rays_that_hit():
    from perception.sphere_fit import refine_sphere_along_rays

    p = np.array([[0.5, 0.5, 1.0]] * 10)  # rays far off a sphere on the optical axis
    assert refine_sphere_along_rays(p, np.array([0.0, 0.0, 1.0]), 0.04) is None
    assert refine_sphere_along_rays(p[:3], np.array([0.0, 0.0, 1.0]), 0.04) is None
