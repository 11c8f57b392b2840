import numpy as np
import pytest

from perception import Camera, CameraIntrinsics, PerceptionInputError, look_at
from perception.camera import check_transform


def test_d435_defaults():
    k = CameraIntrinsics()
    assert (k.width, k.height) == (640, 480)
    assert k.K[0, 0] == k.fx and k.K[1, 2] == k.cy


def test_back_project_inverts_eq3():
    k = CameraIntrinsics()
    rng = np.random.default_rng(0)
    X = np.column_stack(
        [rng.uniform(-0.3, 0.3, 50), rng.uniform(-0.2, 0.2, 50), rng.uniform(0.3, 2, 50)]
    )
    uv = k.project(X)
    # Eq. 3: d [u v 1]^T = K X
    lhs = X[:, 2:3] * np.column_stack([uv, np.ones(50)])
    np.testing.assert_allclose(lhs, X @ k.K.T, atol=1e-9)
    np.testing.assert_allclose(k.back_project(uv[:, 0], uv[:, 1], X[:, 2]), X, atol=1e-12)


def test_project_behind_camera_is_nan():
    uv = CameraIntrinsics().project([[0.0, 0.0, -1.0]])
    assert np.all(np.isnan(uv))


def test_scaled_keeps_rays():
    k = CameraIntrinsics()
    s = k.scaled(320, 240)
    X = np.array([[0.1, -0.05, 1.0]])
    np.testing.assert_allclose((k.project(X) + 0.5) / 2, s.project(X) + 0.5, atol=1e-9)


@pytest.mark.parametrize("kw", [{"fx": -1.0}, {"width": 0}, {"cy": float("nan")}])
def test_bad_intrinsics_raise(kw):
    with pytest.raises(PerceptionInputError):
        CameraIntrinsics(**kw)


def test_look_at_optical_frame():
    eye, target = np.array([0.1, 0.2, 1.0]), np.array([0.1, 0.9, 1.5])
    T = look_at(eye, target)
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    z = (target - eye) / np.linalg.norm(target - eye)
    np.testing.assert_allclose(R[:, 2], z, atol=1e-12)
    assert R[2, 1] < 0  # image y (down) points against world up
    cam = Camera(T_arm_cam=T)
    p_cam = cam.arm_to_cam(target)[0]
    np.testing.assert_allclose(p_cam[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(cam.cam_to_arm(p_cam)[0], target, atol=1e-12)


def test_looking_straight_up_is_valid():
    T = look_at((0, 0, 1), (0, 0, 2))
    check_transform(T)


@pytest.mark.parametrize(
    "T", [np.eye(3), np.diag([1.0, 1.0, -1.0, 1.0]), np.full((4, 4), np.nan), 2 * np.eye(4)]
)
def test_non_rigid_transform_raises(T):
    with pytest.raises(PerceptionInputError):
        Camera(T_arm_cam=T)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"intrinsics": None}, "intrinsics must be a CameraIntrinsics"),
        ({"intrinsics": {"fx": 1}}, "intrinsics_from_dict"),
        ({"name": None}, "name must be a str"),
        ({"name": 5}, "name must be a str"),
    ],
)
def test_bad_camera_fields_raise(kw, match):
    with pytest.raises(PerceptionInputError, match=match):
        Camera(**kw)


def _brown(x: float, y: float, k1: float, k2: float, p1: float, p2: float, k3: float):
    """Brown-Conrady distortion of normalised coordinates, written out (OpenCV's model)."""
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    return (
        x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
        y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y,
    )


@pytest.mark.parametrize("model", ["brown_conrady", "kannala_brandt4"])
def test_distortion_is_applied_both_ways(model: str) -> None:
    coeffs = (
        (-0.15, 0.04, 0.001, -0.002, 0.0)
        if model == "brown_conrady"
        else (0.1, -0.02, 0.01, 0.0, 0.0)
    )
    k = CameraIntrinsics(model=model, coeffs=coeffs)
    assert k.distorted
    rng = np.random.default_rng(1)
    X = np.column_stack(
        [rng.uniform(-0.4, 0.4, 40), rng.uniform(-0.3, 0.3, 40), rng.uniform(0.4, 1.5, 40)]
    )
    uv = k.project(X)
    back = k.back_project(uv[:, 0], uv[:, 1], X[:, 2])
    np.testing.assert_allclose(back, X, atol=1e-6)
    if model == "brown_conrady":  # against the model written out, not OpenCV
        xd, yd = _brown(X[0, 0] / X[0, 2], X[0, 1] / X[0, 2], *coeffs)
        np.testing.assert_allclose(uv[0], [k.fx * xd + k.cx, k.fy * yd + k.cy], atol=1e-9)
    # an undistorted camera projects differently away from the centre
    assert np.abs(CameraIntrinsics().project(X) - uv).max() > 1.0


def test_distortion_that_is_not_applied_is_refused() -> None:
    with pytest.raises(PerceptionInputError, match="'my_lens' .* is not applied here"):
        CameraIntrinsics(model="my_lens", coeffs=(0.1, 0, 0, 0, 0))
    with pytest.raises(PerceptionInputError, match="fisheye model has 4 coefficients"):
        CameraIntrinsics(model="kannala_brandt4", coeffs=(0.1, 0, 0, 0, 0.2))
    assert not CameraIntrinsics(model="my_lens").distorted  # zero coefficients: no lens model


def test_depth_scale_is_checked_and_kept_when_scaled() -> None:
    k = CameraIntrinsics(depth_scale_m=0.0001)
    assert k.scaled(320, 240).depth_scale_m == 0.0001
    for bad in (0.0, -1e-3, 2.0, float("nan")):
        with pytest.raises(PerceptionInputError, match="depth_scale_m"):
            CameraIntrinsics(depth_scale_m=bad)


def test_pixels_the_lens_model_cannot_invert_give_nan_not_a_wrong_ray() -> None:
    k = CameraIntrinsics(
        fx=300.0, fy=300.0, model="brown_conrady", coeffs=(-0.4, 0.15, 0, 0, -0.02)
    )
    uu, vv = np.meshgrid(np.arange(0, 640, 8.0), np.arange(0, 480, 8.0))
    X = k.back_project(uu.ravel(), vv.ravel(), np.ones(uu.size))
    good = np.isfinite(X).all(axis=1)
    assert 0 < (~good).sum() < good.sum()  # the far corners only
    np.testing.assert_allclose(
        k.project(X[good]), np.column_stack([uu.ravel(), vv.ravel()])[good], atol=1e-3
    )
