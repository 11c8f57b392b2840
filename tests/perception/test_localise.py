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
from perception.localise import MAX_DEPTH_M, check_depth
from perception.synthetic import default_camera_poses, render_rgbd, sample_canopy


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
    half_diag2 = 320.0**2 + 240.0**2  # Eq. 5 times the squared half-diagonal
    assert centre_score(320, 240, 640, 480) == pytest.approx(4.0 * half_diag2)  # guarded
    assert centre_score(323, 244, 640, 480) == pytest.approx(half_diag2 / 25)
    assert centre_score(0, 0, 640, 480) < centre_score(100, 100, 640, 480)
    assert centre_score(0, 0, 640, 480) == pytest.approx(1.0)  # a corner scores 1


def test_centre_scores_compare_across_image_sizes():
    # 89 % of the way to the corner of a 160x120 image against 8 % of a 4K one: the 4K
    # camera saw the fruit nearer its centre and must win the merge.
    low = centre_score(80 + 0.89 * 80, 60 + 0.89 * 60, 160, 120)
    high = centre_score(1920 + 0.08 * 1920, 1080 + 0.08 * 1080, 3840, 2160)
    assert high > low
    # The same view at two resolutions scores the same.
    assert centre_score(400, 300, 640, 480) == pytest.approx(centre_score(800, 600, 1280, 960))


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


def _same_observations(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.box_xyxy == y.box_xyxy
        np.testing.assert_array_equal(x.centre_m, y.centre_m)
        assert x.radius_m == y.radius_m and x.n_points == y.n_points


def test_each_fruit_depends_only_on_its_own_box():
    # One generator was shared by all detections of a call, so a fruit's RANSAC sample (and
    # whether it was found at all) changed with the detections before it in the list.
    cam = Camera(T_arm_cam=default_camera_poses()["cam_below_1_optical"], name="c")
    f = render_rgbd(sample_canopy(0), cam, seed=0)
    gt = f.gt
    vis = np.flatnonzero(np.isfinite(gt.boxes_xyxy[:, 0]) & (gt.visible_fraction > 0.5))[:6]
    dets = [Detection(tuple(float(v) for v in gt.boxes_xyxy[i]), 0.8) for i in vis]
    assert len(dets) >= 4
    alone = [o for d in dets for o in localise(f.rgb, f.depth_m, [d], cam)]
    _same_observations(alone, localise(f.rgb, f.depth_m, dets, cam))
    _same_observations(alone, localise(f.rgb, f.depth_m, dets[::-1], cam)[::-1])
    _same_observations(alone[1:], localise(f.rgb, f.depth_m, dets[1:], cam))


def test_float_millimetre_depth_is_refused(make_canopy, up_camera):
    f = render_rgbd(make_canopy((0.0, 0.0, 0.8)), up_camera, seed=3)
    with pytest.raises(PerceptionInputError, match="millimetres"):
        localise(f.rgb, f.depth_m * 1000.0, [_gt_detection(f)], up_camera)
    with pytest.raises(PerceptionInputError, match="MAX_DEPTH_M"):
        check_depth(np.full((4, 4), 1.5 * MAX_DEPTH_M, np.float32))
    np.testing.assert_allclose(check_depth(np.full((4, 4), 0.9 * MAX_DEPTH_M)), 0.9 * MAX_DEPTH_M)
    big = np.full((4, 4), 1.0)
    big[0, 0] = 1e39  # beyond float32: it became inf, i.e. silently no depth
    with pytest.raises(PerceptionInputError, match="float32"):
        check_depth(big)


@pytest.mark.parametrize(
    "detections, camera, config, match",
    [
        (None, "ok", None, "detections"),
        (Detection((0.0, 0.0, 10.0, 10.0), 1.0), "ok", None, "list"),
        (5, "ok", None, "detections"),
        ([], None, None, "camera"),
        ([], "ok", {"min_points": 4}, "LocaliserConfig"),
    ],
)
def test_bad_localise_arguments_raise(up_camera, detections, camera, config, match):
    rgb, depth = np.zeros((480, 640, 3), np.uint8), np.ones((480, 640), np.float32)
    cam = up_camera if camera == "ok" else camera
    with pytest.raises(PerceptionInputError, match=match):
        localise(rgb, depth, detections, cam, config)


def test_detections_may_be_any_iterable(up_camera):
    rgb, depth = np.zeros((480, 640, 3), np.uint8), np.ones((480, 640), np.float32)
    assert localise(rgb, depth, iter([]), up_camera) == []
    assert localise(rgb, depth, (), up_camera) == []


def test_ransac_iterations_are_bounded():
    from perception.localise import MAX_CONFIG_RANSAC_ITERATIONS

    assert LocaliserConfig(ransac_iterations=MAX_CONFIG_RANSAC_ITERATIONS)
    with pytest.raises(PerceptionInputError, match="ransac_iterations"):
        LocaliserConfig(ransac_iterations=MAX_CONFIG_RANSAC_ITERATIONS + 1)


def test_observe_and_perceive_refuse_a_missing_detector_and_malformed_frames():
    from perception import observe, perceive

    rgb = np.zeros((48, 64, 3), np.uint8)
    depth = np.ones((48, 64), np.float32)
    with pytest.raises(PerceptionInputError, match="detector must have a detect"):
        observe(rgb, depth, None, None)
    with pytest.raises(
        PerceptionInputError, match=r"frames\[0\] must be an \(rgb, depth, camera\)"
    ):
        perceive([(rgb, depth)], None)
    with pytest.raises(PerceptionInputError, match="frames must be a sequence"):
        perceive(None, None)


def test_uint16_depth_is_read_in_the_cameras_depth_units(make_canopy, up_camera):
    from perception import Camera, CameraIntrinsics, ColorDetector, observe

    f = render_rgbd(make_canopy(centre=(0.02, -0.01, 0.6), radius=0.035), up_camera, seed=1)
    raw = np.round(f.depth_m / 0.0005).astype(np.uint16)  # a sensor set to 0.5 mm units
    cam = Camera(CameraIntrinsics(depth_scale_m=0.0005), np.eye(4), "half_mm")
    (obs,) = observe(f.rgb, raw, cam, ColorDetector())
    np.testing.assert_allclose(obs.centre_m, [0.02, -0.01, 0.6], atol=3e-3)
    assert obs.radius_m == pytest.approx(0.035, abs=3e-3)


def test_perceive_skips_a_frame_without_depth_and_names_a_bad_one(make_canopy, up_camera, caplog):
    import logging

    from perception import Camera, ColorDetector, NoValidDepthError, observe, perceive

    f = render_rgbd(make_canopy(centre=(0.0, 0.0, 0.8)), up_camera, seed=2)
    sky = Camera(T_arm_cam=np.eye(4), name="sky")
    no_depth = np.zeros_like(f.depth_m)
    with pytest.raises(NoValidDepthError):
        observe(f.rgb, no_depth, sky, ColorDetector())  # alone, it is an error
    with caplog.at_level(logging.WARNING):
        fruit = perceive([(f.rgb, f.depth_m, up_camera), (f.rgb, no_depth, sky)], ColorDetector())
    assert len(fruit) == 1 and fruit[0].camera == "test_cam"
    assert "frames[1] (camera 'sky'): no valid depth pixel; frame skipped" in caplog.text
    with pytest.raises(PerceptionInputError, match=r"frames\[1\] \(camera 'sky'\): depth size"):
        perceive([(f.rgb, f.depth_m, up_camera), (f.rgb, f.depth_m[:10], sky)], ColorDetector())
