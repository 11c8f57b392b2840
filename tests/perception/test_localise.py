import numpy as np
import pytest

from perception import (
    Camera,
    CameraIntrinsics,
    Detection,
    LocaliserConfig,
    PerceptionInputError,
    centre_score,
    localise,
    look_at,
)
from perception.synthetic import render_rgbd


def _gt_detection(frame, i=0):
    return Detection(tuple(float(v) for v in frame.gt.boxes_xyxy[i]), 0.9)


@pytest.mark.parametrize("centre", [(0.0, 0.0, 0.8), (0.12, -0.05, 1.1)])
def test_localises_single_fruit_in_arm_frame(make_canopy, centre):
    T = look_at((0.3, -0.5, 0.2), centre)
    cam = Camera(T_arm_cam=T, name="cam_x")
    T_inv = np.linalg.inv(T)
    centre_cam = T_inv[:3, :3] @ np.array(centre) + T_inv[:3, 3]
    # canopy given in the arm frame
    can = make_canopy(tuple(T[:3, :3] @ centre_cam + T[:3, 3]), 0.045)
    f = render_rgbd(can, cam, seed=1)
    obs = localise(f.rgb, f.depth_m, [_gt_detection(f)], cam)
    assert len(obs) == 1
    o = obs[0]
    assert np.linalg.norm(o.centre_m - np.array(centre)) < 0.006
    assert abs(o.radius_m - 0.045) < 0.004
    assert o.camera == "cam_x" and o.n_points > 20 and np.isfinite(o.score)


def test_partially_hidden_fruit_radius(make_canopy, up_camera):
    can = make_canopy((0.0, 0.0, 0.9), 0.045, leaf=((0.035, 0.0, 0.8), 0.04))
    f = render_rgbd(can, up_camera, seed=2)
    assert 0.3 < f.gt.visible_fraction[0] < 0.95
    obs = localise(f.rgb, f.depth_m, [_gt_detection(f)], up_camera)
    assert len(obs) == 1
    assert np.linalg.norm(obs[0].centre_m - (0, 0, 0.9)) < 0.008


def test_leaf_over_the_fruit_centre_does_not_hide_the_fruit(make_canopy, up_camera):
    # A leaf disc in front of the middle of the fruit: only a crescent of fruit is seen, so
    # most depth pixels of the detection box (and of any circle inside it) are the leaf's.
    can = make_canopy((0.0, 0.0, 0.8), 0.04, leaf=((0.012, 0.0, 0.74), 0.036))
    f = render_rgbd(can, up_camera, seed=3)
    assert 0.2 < f.gt.visible_fraction[0] < 0.5
    box = tuple(float(v) for v in f.gt.full_boxes_xyxy[0])
    x0, y0, x1, y1 = (int(v) for v in box)
    leaf_px = np.abs(f.depth_m[y0:y1, x0:x1] - 0.74) < 0.01
    assert leaf_px.mean() > 0.5
    obs = localise(f.rgb, f.depth_m, [Detection(box, 0.9)], up_camera)
    assert len(obs) == 1
    assert np.linalg.norm(obs[0].centre_m - (0.0, 0.0, 0.8)) < 0.006
    assert abs(obs[0].radius_m - 0.04) < 0.004


def test_centre_score_eq5():
    assert centre_score(320, 240, 640, 480) == pytest.approx(4.0)  # guarded at the centre
    assert centre_score(323, 244, 640, 480) == pytest.approx(1 / 25)
    assert centre_score(0, 0, 640, 480) < centre_score(100, 100, 640, 480)


def test_no_detections_is_empty(make_canopy, up_camera):
    f = render_rgbd(make_canopy(), up_camera)
    assert localise(f.rgb, f.depth_m, [], up_camera) == []


def test_box_without_depth_gives_no_fruit(make_canopy, up_camera):
    f = render_rgbd(make_canopy(leaf=((0.25, 0.15, 1.2), 0.05)), up_camera)
    depth = f.depth_m.copy()
    x0, y0, x1, y1 = f.gt.boxes_xyxy[0].astype(int)
    depth[y0:y1, x0:x1] = 0.0
    assert localise(f.rgb, depth, [_gt_detection(f)], up_camera) == []
    # a box on the empty sky
    assert localise(f.rgb, f.depth_m, [Detection((0.0, 0.0, 40.0, 40.0), 0.9)], up_camera) == []
    # degenerate and non-finite boxes
    bad = [Detection((10.0, 10.0, 10.0, 30.0), 0.5), Detection((np.nan, 0.0, 5.0, 5.0), 0.5)]
    assert localise(f.rgb, f.depth_m, bad, up_camera) == []


def test_plane_inside_box_gives_no_fruit(up_camera):
    rgb = np.full((480, 640, 3), 90, np.uint8)
    depth = np.full((480, 640), 1.0, np.float32)  # a wall: no sphere within radius limits
    out = localise(rgb, depth, [Detection((300.0, 220.0, 340.0, 260.0), 0.9)], up_camera)
    assert out == []


@pytest.mark.parametrize(
    "rgb, depth, match",
    [
        (np.zeros((0, 0, 3), np.uint8), np.ones((0, 0), np.float32), "empty"),
        (np.zeros((480, 640, 3), np.float32), np.ones((480, 640), np.float32), "uint8"),
        (np.zeros((480, 640), np.uint8), np.ones((480, 640), np.float32), "shape"),
        (np.zeros((480, 640, 4), np.uint8), np.ones((480, 640), np.float32), "shape"),
        (np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640), np.float32), "no valid"),
        (np.zeros((480, 640, 3), np.uint8), np.full((480, 640), np.nan, np.float32), "no valid"),
        (np.zeros((480, 640, 3), np.uint8), np.ones((240, 320), np.float32), "differs"),
        (np.zeros((480, 640, 3), np.uint8), np.ones((480, 640), np.int32), "uint16"),
        (np.zeros((480, 640, 3), np.uint8), np.ones((480, 640, 1), np.float32), "H, W"),
    ],
)
def test_bad_input_raises(up_camera, rgb, depth, match):
    with pytest.raises(PerceptionInputError, match=match):
        localise(rgb, depth, [Detection((0.0, 0.0, 10.0, 10.0), 1.0)], up_camera)


def test_intrinsics_must_match_image():
    cam = Camera(CameraIntrinsics().scaled(320, 240))
    with pytest.raises(PerceptionInputError, match="intrinsics"):
        localise(np.zeros((480, 640, 3), np.uint8), np.ones((480, 640), np.float32), [], cam)


def test_uint16_millimetre_depth_accepted(make_canopy, up_camera):
    f = render_rgbd(make_canopy((0.0, 0.0, 0.8)), up_camera, seed=3)
    mm = np.round(f.depth_m * 1000).astype(np.uint16)
    a = localise(f.rgb, f.depth_m, [_gt_detection(f)], up_camera)
    b = localise(f.rgb, mm, [_gt_detection(f)], up_camera)
    assert len(a) == len(b) == 1
    np.testing.assert_allclose(a[0].centre_m, b[0].centre_m, atol=2e-3)


def test_config_radius_limits_reject(make_canopy, up_camera):
    f = render_rgbd(make_canopy((0.0, 0.0, 0.8), 0.05), up_camera, seed=4)
    cfg = LocaliserConfig(radius_limits_m=(0.01, 0.03))
    assert localise(f.rgb, f.depth_m, [_gt_detection(f)], up_camera, cfg) == []
