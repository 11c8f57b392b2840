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
