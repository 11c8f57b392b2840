"""Perception refuses bad images, depth, intrinsics, boxes and weights with its own error."""

from __future__ import annotations

import functools
import json
import math
import struct
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import harvest_plan
from perception import (
    Camera,
    CameraIntrinsics,
    Detection,
    PerceptionError,
    PerceptionInputError,
    SSDDetector,
    WeightsNotFoundError,
    load_depth,
    load_intrinsics_json,
    load_rgb,
    localise,
)
from perception.ssd_detector import DEFAULT_WEIGHTS, load_net


def _png(path: Path, width: int, height: int) -> Path:
    """A PNG whose header declares ``width`` x ``height`` (its pixel data is not needed)."""

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        return struct.pack(">I", len(data)) + tag + data + crc

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))
        + chunk(b"IEND", b"")
    )  # fmt: skip
    return path


def test_a_png_over_2_30_pixels_is_refused(tmp_path: Path) -> None:
    png = _png(tmp_path / "huge.png", 40000, 40000)
    with pytest.raises(PerceptionInputError, match="pixels"):
        load_rgb(png)
    with pytest.raises(PerceptionInputError, match="pixels"):
        load_depth(png)


@pytest.mark.parametrize("scale", [-0.001, 0.0, math.nan, math.inf, "0.001", None])
def test_bad_depth_scale_is_refused(tmp_path: Path, scale: object) -> None:
    path = tmp_path / "d.npy"
    np.save(path, np.full((4, 4), 1000, np.uint16))
    with pytest.raises(PerceptionInputError, match="depth_scale_m"):
        load_depth(path, depth_scale_m=scale)  # type: ignore[arg-type]


def test_depth_units_follow_the_dtype_in_files_and_arrays(tmp_path: Path) -> None:
    """uint16 is in depth_scale_m units (mm by default) everywhere, floats are metres."""
    mm = np.full((4, 4), 1500, np.uint16)
    np.save(tmp_path / "mm.npy", mm)
    np.save(tmp_path / "m.npy", np.full((4, 4), 1.5, np.float32))
    np.testing.assert_allclose(load_depth(tmp_path / "mm.npy"), 1.5)
    np.testing.assert_allclose(load_depth(tmp_path / "m.npy"), 1.5)
    np.testing.assert_allclose(load_depth(tmp_path / "mm.npy", depth_scale_m=1e-4), 0.15)
    from perception.localise import check_depth

    np.testing.assert_allclose(check_depth(mm), 1.5)
    np.save(tmp_path / "i.npy", np.full((4, 4), 1500, np.int64))
    with pytest.raises(PerceptionInputError, match="int64"):
        load_depth(tmp_path / "i.npy")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"width": "abc"}, "width"),
        ({"width": 640.7}, "width"),
        ({"height": 0}, "height"),
        ({"width": True}, "width"),
        ({"fx": None}, "fx"),
        ({"fy": math.nan}, "fy"),
        ({"fx": -600.0}, "fx"),
        ({"cx": math.inf}, "cx"),
        ({"coeffs": (0.0, 0.0, 0.0)}, "coeffs"),
        ({"coeffs": (0.0, 0.0, 0.0, 0.0, math.nan)}, "coeffs[4]"),
        ({"coeffs": "00000"}, "coeffs"),
        ({"model": 3}, "model"),
    ],
)
def test_bad_intrinsics_are_refused(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(PerceptionInputError, match=field.replace("[", r"\[")):
        CameraIntrinsics(**kwargs)  # type: ignore[arg-type]


def test_intrinsics_json_is_not_truncated(tmp_path: Path) -> None:
    d = {"width": 640.7, "height": 480, "ppx": 320, "ppy": 240, "fx": 600, "fy": 600}
    (tmp_path / "k.json").write_text(json.dumps(d))
    with pytest.raises(PerceptionInputError, match="width"):
        load_intrinsics_json(tmp_path / "k.json")
    (tmp_path / "k.json").write_bytes(b'{"width": "\xff"}')
    with pytest.raises(PerceptionInputError, match="UTF-8"):
        load_intrinsics_json(tmp_path / "k.json")


def test_a_huge_box_is_clipped_to_the_image() -> None:
    """A ±2e5 px box ran the Hough search for more than 90 s; clipped, it is one image."""
    rgb = np.zeros((120, 160, 3), np.uint8)
    depth = np.ones((120, 160), np.float32)
    cam = Camera(CameraIntrinsics().scaled(160, 120))
    t0 = time.perf_counter()
    out = localise(rgb, depth, [Detection((-2e5, -2e5, 2e5, 2e5), 0.5)], cam)
    assert time.perf_counter() - t0 < 30.0  # a hang guard, not a speed target
    assert all(0 <= o.box_xyxy[0] < o.box_xyxy[2] <= 160 for o in out)


def test_bad_detections_are_refused() -> None:
    rgb = np.zeros((120, 160, 3), np.uint8)
    depth = np.ones((120, 160), np.float32)
    cam = Camera(CameraIntrinsics().scaled(160, 120))
    with pytest.raises(PerceptionInputError, match=r"detections\[0\].box_xyxy"):
        localise(rgb, depth, [Detection(("a", 0, 1, 1), 0.5)], cam)  # type: ignore[arg-type]
    with pytest.raises(PerceptionInputError, match=r"detections\[0\].score"):
        localise(rgb, depth, [Detection((0, 0, 10, 10), math.nan)], cam)
    with pytest.raises(PerceptionInputError, match=r"detections\[0\]"):
        localise(rgb, depth, [object()], cam)  # type: ignore[list-item]


def test_corrupt_and_incomplete_weights_give_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x80\x04not a pickle at all")
    with pytest.raises(WeightsNotFoundError, match="corrupt"):
        load_net(bad)
    ckpt = torch.load(str(DEFAULT_WEIGHTS), map_location="cpu", weights_only=True)
    for drop in ("anchors", "state_dict"):
        partial = {k: v for k, v in ckpt.items() if k != drop}
        torch.save(partial, tmp_path / "partial.pt")
        with pytest.raises(WeightsNotFoundError, match=drop):
            load_net(tmp_path / "partial.pt")
    assert issubclass(WeightsNotFoundError, PerceptionError)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"score_threshold": -1.0}, "score_threshold"),
        ({"score_threshold": math.nan}, "score_threshold"),
        ({"score_threshold": 1.5}, "score_threshold"),
        ({"nms_iou": 2.0}, "nms_iou"),
        ({"vote_iou": -0.1}, "vote_iou"),
        ({"max_detections": 0}, "max_detections"),
        ({"max_detections": 1.5}, "max_detections"),
        ({"num_threads": 0}, "num_threads"),
    ],
)
def test_bad_detector_settings_are_refused(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(PerceptionInputError, match=field):
        SSDDetector(**kwargs)  # type: ignore[arg-type]


@functools.cache
def _net() -> object:
    return load_net(DEFAULT_WEIGHTS)[0]


@settings(deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not 0.0 <= x <= 1.0))
def test_any_threshold_outside_0_1_is_refused(x: float) -> None:
    _net()
    with pytest.raises(PerceptionInputError, match="score_threshold"):
        SSDDetector.from_net(_net(), score_threshold=x)  # type: ignore[arg-type]


def test_one_perception_input_error_class() -> None:
    """Issue 20.15: catching harvest_plan's name catches what perception raises."""
    assert harvest_plan.PerceptionInputError is PerceptionInputError
    with pytest.raises(harvest_plan.PerceptionInputError):
        CameraIntrinsics(width=0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"radius_limits_m": (0.05, 0.01)}, r"radius_limits_m\[1\]"),
        ({"radius_limits_m": (0.0, 0.01)}, r"radius_limits_m\[0\]"),
        ({"radius_limits_m": 0.05}, "radius_limits_m"),
        ({"inlier_tolerance_m": math.nan}, "inlier_tolerance_m"),
        ({"ransac_iterations": 0}, "ransac_iterations"),
        ({"circle_shrink": 1.5}, "circle_shrink"),
        ({"min_points": 2}, "min_points"),
        ({"max_points": 5}, "max_points"),
        ({"layered_min_score": -1.0}, "layered_min_score"),
    ],
)
def test_bad_localiser_config_is_refused(kwargs: dict[str, object], field: str) -> None:
    from perception import LocaliserConfig

    with pytest.raises(PerceptionInputError, match=field):
        LocaliserConfig(**kwargs)  # type: ignore[arg-type]


def test_bad_merge_and_order_arguments() -> None:
    from perception import merge_observations, order_for_harvest

    with pytest.raises(PerceptionInputError, match="distance_m"):
        merge_observations([], distance_m=math.nan)
    with pytest.raises(PerceptionInputError, match="x_threshold_m"):
        order_for_harvest([], x_threshold_m=-1.0)


@pytest.mark.parametrize(
    ("name", "data"),
    [
        ("d.npz", b"PK\x03\x04truncated zip"),
        ("d.npy", b"\x93NUMPY garbage"),
        ("d.npy", b""),
        ("d.png", b"\x89PNG\r\n\x1a\n broken"),
    ],
)
def test_corrupt_depth_files_are_refused(tmp_path: Path, name: str, data: bytes) -> None:
    (tmp_path / name).write_bytes(data)
    with pytest.raises(PerceptionInputError, match=name):
        load_depth(tmp_path / name)


def test_depth_npz_with_many_arrays_and_object_arrays(tmp_path: Path) -> None:
    np.savez(tmp_path / "two.npz", a=np.ones((2, 2)), b=np.ones((2, 2)))
    with pytest.raises(PerceptionInputError, match="'depth'"):
        load_depth(tmp_path / "two.npz")
    np.save(tmp_path / "obj.npy", np.array([{"x": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(PerceptionInputError, match="obj.npy"):
        load_depth(tmp_path / "obj.npy")
