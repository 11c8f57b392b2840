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
    assert fit_sphere_ransac(np.zeros((3, 3))) is None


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
