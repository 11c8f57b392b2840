import json

import cv2
import numpy as np
import pytest

from perception import (
    PerceptionInputError,
    load_camera,
    load_depth,
    load_extrinsics,
    load_intrinsics_json,
    load_rgb,
    look_at,
    save_depth_png,
)


def test_rgb_png_and_jpeg_are_rgb_order(tmp_path):
    img = np.zeros((10, 12, 3), np.uint8)
    img[..., 0] = 200  # red
    for name in ("a.png", "a.jpg"):
        cv2.imwrite(str(tmp_path / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        out = load_rgb(tmp_path / name)
        assert out.shape == (10, 12, 3) and out.dtype == np.uint8
        assert out[..., 0].mean() > 150 and out[..., 2].mean() < 50


def test_depth_png_millimetres_roundtrip(tmp_path):
    d = np.array([[0.0, 0.5], [1.234, np.nan]], np.float32)
    save_depth_png(tmp_path / "d.png", d)
    raw = cv2.imread(str(tmp_path / "d.png"), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw[1, 0] == 1234
    out = load_depth(tmp_path / "d.png")
    np.testing.assert_allclose(out, [[0.0, 0.5], [1.234, 0.0]], atol=1e-6)


def test_depth_npy_npz_metres(tmp_path):
    d = np.array([[0.7, np.nan], [-1.0, 2.0]])
    np.save(tmp_path / "d.npy", d)
    np.savez(tmp_path / "d.npz", depth=d, other=d)
    for name in ("d.npy", "d.npz"):
        np.testing.assert_allclose(load_depth(tmp_path / name), [[0.7, 0.0], [0.0, 2.0]], atol=1e-6)


def test_depth_8bit_png_raises(tmp_path):
    cv2.imwrite(str(tmp_path / "d8.png"), np.zeros((4, 4), np.uint8))
    with pytest.raises(PerceptionInputError, match="16-bit"):
        load_depth(tmp_path / "d8.png")


def test_missing_files_raise(tmp_path):
    for fn in (load_rgb, load_depth, load_intrinsics_json, load_extrinsics):
        with pytest.raises(PerceptionInputError, match="not found"):
            fn(tmp_path / "nope.png")


def test_pyrealsense_intrinsics_json(tmp_path):
    d = {
        "width": 640,
        "height": 480,
        "ppx": 321.5,
        "ppy": 238.2,
        "fx": 610.1,
        "fy": 609.8,
        "model": "inverse_brown_conrady",
        "coeffs": [0.0, 0.0, 0.0, 0.0, 0.0],
    }
    (tmp_path / "i.json").write_text(json.dumps({"color": d}))
    k = load_intrinsics_json(tmp_path / "i.json")
    assert (k.cx, k.cy, k.fx, k.fy, k.model) == (
        321.5,
        238.2,
        610.1,
        609.8,
        "inverse_brown_conrady",
    )
    (tmp_path / "bad.json").write_text(json.dumps({"width": 640}))
    with pytest.raises(PerceptionInputError, match="ppx"):
        load_intrinsics_json(tmp_path / "bad.json")


def test_extrinsics_formats(tmp_path):
    T = look_at((0.1, 0.2, 1.0), (0.1, 0.9, 1.6))
    (tmp_path / "t.json").write_text(json.dumps({"T_arm_cam": T.tolist()}))
    np.save(tmp_path / "t.npy", T)
    np.savetxt(tmp_path / "t.txt", T)
    (tmp_path / "t.yaml").write_text("T_arm_cam: " + json.dumps(T.tolist()))
    for name in ("t.json", "t.npy", "t.txt", "t.yaml"):
        np.testing.assert_allclose(load_extrinsics(tmp_path / name), T, atol=1e-12)
    (tmp_path / "i.json").write_text(
        json.dumps({"width": 64, "height": 48, "ppx": 32, "ppy": 24, "fx": 60, "fy": 60})
    )
    cam = load_camera(tmp_path / "i.json", tmp_path / "t.json", name="cam_side_optical")
    assert cam.name == "cam_side_optical" and cam.intrinsics.width == 64
    (tmp_path / "bad.json").write_text(json.dumps({"T_arm_cam": (2 * np.eye(4)).tolist()}))
    with pytest.raises(PerceptionInputError):
        load_extrinsics(tmp_path / "bad.json")


def test_float_millimetre_depth_file_is_refused(tmp_path):
    mm = np.random.default_rng(0).integers(300, 1500, (48, 64))
    np.save(tmp_path / "mm.npy", mm.astype(np.float32))  # float mm was read as 300-1499 m
    with pytest.raises(PerceptionInputError, match=r"mm\.npy.*millimetres"):
        load_depth(tmp_path / "mm.npy")
    np.save(tmp_path / "u16.npy", mm.astype(np.uint16))
    np.testing.assert_allclose(load_depth(tmp_path / "u16.npy"), mm / 1000.0, rtol=1e-6)


def test_depth_scale_applies_to_integer_depth_only(tmp_path):
    np.save(tmp_path / "m.npy", np.full((4, 4), 1.5, np.float32))
    with pytest.raises(PerceptionInputError, match="depth_scale_m applies to uint16"):
        load_depth(tmp_path / "m.npy", depth_scale_m=1.0)
    with pytest.raises(PerceptionInputError, match="depth_scale_m"):
        load_depth(tmp_path / "m.npy", depth_scale_m=0.001)  # given, even at the default
    np.save(tmp_path / "u.npy", np.full((4, 4), 1500, np.uint16))
    np.testing.assert_allclose(load_depth(tmp_path / "u.npy", depth_scale_m=0.001), 1.5)


@pytest.mark.parametrize(
    "name, arr, match",
    [
        ("empty.npy", np.zeros((0, 64), np.float32), "non-empty"),
        ("zero.npy", np.zeros((8, 8), np.uint16), "no valid pixel"),
        ("nan.npy", np.full((8, 8), np.nan, np.float32), "no valid pixel"),
        ("big.npy", np.full((4, 4), 1e39), "float32"),
    ],
)
def test_depth_files_check_depth_refuses_are_refused(tmp_path, name, arr, match):
    np.save(tmp_path / name, arr)
    with pytest.raises(PerceptionInputError, match=match) as e:
        load_depth(tmp_path / name)
    assert name in str(e.value)


def test_all_zero_depth_png_is_refused(tmp_path):
    cv2.imwrite(str(tmp_path / "z.png"), np.zeros((8, 8), np.uint16))
    with pytest.raises(PerceptionInputError, match="z.png.*no valid pixel"):
        load_depth(tmp_path / "z.png")


@pytest.mark.parametrize("path", [None, 3, b"d.png", ["d.png"]])
def test_paths_of_the_wrong_type_raise(path):
    for fn in (load_rgb, load_depth, load_intrinsics_json, load_extrinsics):
        with pytest.raises(PerceptionInputError, match="path must be a str"):
            fn(path)


def test_a_folder_is_reported_as_a_folder(tmp_path):
    (tmp_path / "d.png").mkdir()
    for fn in (load_rgb, load_depth, load_intrinsics_json, load_extrinsics):
        with pytest.raises(PerceptionInputError, match="is a folder"):
            fn(tmp_path / "d.png")


def test_empty_npy_and_deeply_nested_json_calibration(tmp_path):
    (tmp_path / "t.npy").write_bytes(b"")  # EOFError
    with pytest.raises(PerceptionInputError, match="T_arm_cam"):
        load_extrinsics(tmp_path / "t.npy")
    (tmp_path / "deep.json").write_text("[" * 100000 + "]" * 100000)  # RecursionError
    with pytest.raises(PerceptionInputError, match="deep.json"):
        load_intrinsics_json(tmp_path / "deep.json")
    with pytest.raises(PerceptionInputError, match="deep.json"):
        load_extrinsics(tmp_path / "deep.json")


def test_big_endian_depth_arrays_read_as_their_values(tmp_path):
    mm = np.full((4, 5), 1500, dtype=">u2")
    np.save(tmp_path / "be.npy", mm)
    np.testing.assert_allclose(load_depth(tmp_path / "be.npy"), 1.5)
    np.save(tmp_path / "bef.npy", np.full((4, 5), 1.25, dtype=">f8"))
    np.testing.assert_allclose(load_depth(tmp_path / "bef.npy"), 1.25)


@pytest.mark.parametrize(
    "eye, target, up",
    [([0, 0], [1, 0, 0], [0, 0, 1]), ([0, 0, np.nan], [1, 0, 0], [0, 0, 1]),
     ([0, 0, 0], "x", [0, 0, 1]), ([0, 0, 0], [1, 0, 0], [0, 1])],
)  # fmt: skip
def test_look_at_refuses_bad_vectors(eye, target, up):
    with pytest.raises(PerceptionInputError, match=r"look_at: (eye|target|up) must be 3"):
        look_at(eye, target, up)


def test_intrinsics_dict_reads_depth_scale_and_refuses_skew() -> None:
    from perception.io import intrinsics_from_dict

    base = {"width": 640, "height": 480, "fx": 615.0, "fy": 615.0, "ppx": 319.5, "ppy": 239.5}
    assert intrinsics_from_dict({**base, "depth_scale": 0.0001}).depth_scale_m == 0.0001
    assert intrinsics_from_dict(base).depth_scale_m == 0.001
    with pytest.raises(PerceptionInputError, match="skew 15.0 is not modelled"):
        intrinsics_from_dict({**base, "skew": 15.0})
