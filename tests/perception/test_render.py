import numpy as np
import pytest

from perception import Camera, PerceptionInputError, look_at
from perception.synthetic import (
    Canopy,
    add_depth_noise,
    default_camera_poses,
    render_rgbd,
    sample_canopy,
)


def test_single_sphere_depth_and_ground_truth(up_camera, make_canopy):
    can = make_canopy((0.0, 0.0, 1.0), 0.05)
    f = render_rgbd(can, up_camera, depth_noise=False)
    k = up_camera.intrinsics
    assert f.rgb.shape == (480, 640, 3) and f.rgb.dtype == np.uint8
    # Ray through the principal point hits the sphere at z = 1 - r.
    assert f.depth_true_m[int(k.cy), int(k.cx)] == pytest.approx(0.95, abs=2e-3)
    assert f.gt.visible_fraction[0] == pytest.approx(1.0)
    box = f.gt.boxes_xyxy[0]
    r_px = k.fx * 0.05 / np.sqrt(1.0 - 0.05**2)
    assert box[2] - box[0] == pytest.approx(2 * r_px, abs=2.5)
    assert f.object_index[int(k.cy), int(k.cx)] == 0
    assert f.depth_true_m[0, 0] == 0.0 and f.object_index[0, 0] == -1


def test_leaf_in_front_occludes(up_camera, make_canopy):
    free = render_rgbd(make_canopy(), up_camera)
    hidden = render_rgbd(make_canopy(leaf=((0.02, 0.0, 0.8), 0.04)), up_camera)
    assert hidden.gt.visible_fraction[0] < 0.8 * free.gt.visible_fraction[0]
    assert (hidden.object_index == -2).any()


def test_fruit_outside_view_is_invisible(up_camera, make_canopy):
    f = render_rgbd(make_canopy((0.0, 0.0, -1.0)), up_camera)
    assert f.gt.visible_fraction[0] == 0.0 and np.all(np.isnan(f.gt.boxes_xyxy[0]))


def test_depth_noise_grows_with_distance_squared():
    rng = np.random.default_rng(0)
    sig = []
    for z in (0.5, 2.0):
        d = add_depth_noise(np.full((200, 200), z, np.float32), rng)
        v = d[d > 0]
        sig.append(v.std())
        assert abs(v.mean() - z) < 1e-3
    assert 8 < sig[1] / sig[0] < 32  # ∝ z²: ×16 expected


def test_depth_holes_at_edges():
    z = np.full((50, 50), 1.0, np.float32)
    z[:, 25:] = 2.0
    d = add_depth_noise(z, np.random.default_rng(1), dropout_prob=0.0)
    assert (d[:, 23:27] == 0).mean() > 0.2
    assert (d[:, :20] == 0).mean() == 0.0


def test_deterministic_and_lighting_differs():
    can = sample_canopy(3)
    cam = Camera(T_arm_cam=default_camera_poses()["cam_diagonal_optical"])
    a = render_rgbd(can, cam, lighting="front", seed=5)
    b = render_rgbd(can, cam, lighting="front", seed=5)
    c = render_rgbd(can, cam, lighting="back", seed=5)
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_array_equal(a.depth_m, b.depth_m)
    bg = a.object_index == -1
    assert c.rgb[bg].mean() > a.rgb[bg].mean() + 20  # back light: bright sky
    np.testing.assert_array_equal(a.object_index, c.object_index)
    with pytest.raises(PerceptionInputError):
        render_rgbd(can, cam, lighting="noon")  # type: ignore[arg-type]


def test_canopy_dict_roundtrip_and_orchard_keys():
    can = sample_canopy(4)
    again = Canopy.from_dict(can.to_dict())
    np.testing.assert_array_equal(again.fruit_centres, can.fruit_centres)
    assert again.fruit_kind == can.fruit_kind
    nested = Canopy.from_dict(
        {
            "fruits": {"centres": can.fruit_centres, "radii": can.fruit_radii},
            "leaves": {
                "centre": can.leaf_centres,
                "normal": can.leaf_normals,
                "radius": can.leaf_radii,
            },
        }
    )
    assert nested.n_fruits == can.n_fruits and nested.branch_radii.shape == (0,)
    orchard_like = {
        **can.to_dict(),
        "post_p0": np.zeros((1, 3)),
        "post_p1": np.ones((1, 3)),
        "post_radius": np.array([0.03]),
        "seed": 1,
        "kind": "pear",
    }
    assert Canopy.from_dict(orchard_like).structure_radii.shape == (1,)


def test_canopy_bad_arrays_raise():
    with pytest.raises(PerceptionInputError):
        Canopy.from_dict({"fruit_centre": np.zeros((2, 3)), "fruit_radius": np.ones(3)})
    with pytest.raises(PerceptionInputError):
        Canopy.from_dict({"fruit_centre": np.zeros((1, 2)), "fruit_radius": np.ones(1)})
    with pytest.raises(PerceptionInputError):
        Canopy.from_dict({"fruit_centre": np.zeros((1, 3)), "fruit_radius": -np.ones(1)})


def test_sampler_fruits_do_not_overlap():
    for seed in range(3):
        can = sample_canopy(seed)
        c, r = can.fruit_centres, can.fruit_radii
        d = np.linalg.norm(c[:, None] - c[None], axis=2) + np.eye(len(r)) * 10
        assert np.all(d > r[:, None] + r[None, :])


def test_real_orchard_dict_loads_and_renders():
    # The benchmark's --scene orchard path: the planner's orchard passed in as plain data.
    from harvest_plan.scene.orchard import OrchardParams, generate_orchard

    orch = generate_orchard(OrchardParams(seed=11, n_fruits=40, kind="mixed", n_leaves=60))
    can = Canopy.from_dict(orch.to_dict())
    assert can.n_fruits == orch.n_fruits
    np.testing.assert_array_equal(can.fruit_centres, orch.fruit_centre)
    np.testing.assert_array_equal(can.fruit_branch, orch.fruit_branch)
    assert can.branch_radii.shape[0] == orch.branch_radius.shape[0]
    assert can.leaf_radii.shape[0] == orch.leaf_radius.shape[0]
    n_structure = orch.post_radius.shape[0] + orch.wire_radius.shape[0]
    assert can.structure_radii.shape[0] == n_structure
    assert set(can.fruit_kind) <= {"pear", "apple"}
    # Looking up from below the canopy band (like the URDF's cam_below frames) sees fruit.
    cam = Camera(T_arm_cam=look_at((0.0, 0.5, 0.35), (0.0, 0.5, 1.5), up=(1, 0, 0)))
    f = render_rgbd(can, cam, lighting="back", seed=2)
    seen = f.gt.visible_fraction >= 0.3
    assert seen.sum() >= 3
    ids = np.unique(f.object_index[f.object_index >= 0])
    assert set(ids) == set(np.flatnonzero(f.gt.visible_px > 0))
