"""Loaders for real camera data: RGB images, aligned depth maps, intrinsics and extrinsics.

* RGB: PNG or JPEG (any OpenCV-readable file), returned in RGB order, uint8.
* Depth: 16-bit PNG or uint16 ``.npy`` / ``.npz`` in units of ``depth_scale_m`` (default
  millimetres, the RealSense convention, 0 = no depth), or float ``.npy`` / ``.npz`` in metres
  (the same units per dtype as :func:`perception.localise.check_depth`); returned as float32
  metres with 0 for missing depth.
* Intrinsics: JSON with the field names of ``pyrealsense2.intrinsics``
  (``width``, ``height``, ``ppx``, ``ppy``, ``fx``, ``fy``, ``model``, ``coeffs``).
* Extrinsics: ``T_arm_cam`` 4×4 from JSON (a ``T_arm_cam`` key or a bare nested list), YAML,
  ``.npy`` or ``.txt`` (16 numbers).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception._validation import as_float
from perception.camera import Camera, CameraIntrinsics, check_transform
from perception.errors import PerceptionInputError

#: Most pixels of an image file that is decoded (OpenCV's own limit, ``CV_IO_MAX_IMAGE_PIXELS``).
MAX_IMAGE_PIXELS = 1 << 30


def _exists(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_file():
        raise PerceptionInputError(f"file not found: {p}")
    return p


def _imread(p: Path, flags: int) -> np.ndarray | None:
    """``cv2.imread`` with OpenCV's errors (e.g. over :data:`MAX_IMAGE_PIXELS`) as ours."""
    try:
        return cv2.imread(str(p), flags)
    except cv2.error as e:
        msg = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
        raise PerceptionInputError(
            f"cannot decode image {p} (at most {MAX_IMAGE_PIXELS} pixels are read): {msg[:200]}"
        ) from None


def load_rgb(path: str | Path) -> np.ndarray:
    """Read a colour image file and return it as (H, W, 3) uint8 in RGB order.

    Raises:
        PerceptionInputError: Missing or unreadable file.
    """
    p = _exists(path)
    img = _imread(p, cv2.IMREAD_COLOR)
    if img is None or img.size == 0:
        raise PerceptionInputError(f"cannot decode {p} as an image (PNG/JPEG expected)")
    return np.ascontiguousarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))


def load_depth(path: str | Path, depth_scale_m: float = 0.001) -> np.ndarray:
    """Read an aligned depth map and return it as (H, W) float32 metres (0 = no depth).

    Args:
        path: A 16-bit PNG or a uint16 ``.npy`` / ``.npz`` array (units of ``depth_scale_m``,
            default millimetres), or a float ``.npy`` / ``.npz`` array in metres (``.npz``:
            key ``depth`` or its only array).
        depth_scale_m: Metres per uint16 unit (RealSense ``depth_scale``; 0.001 for mm),
            finite and > 0.

    Raises:
        PerceptionInputError: Missing file, an 8-bit PNG (depth needs 16 bits), an array that
            is neither uint16 nor float, not 2-D, or a bad ``depth_scale_m``.
    """
    scale = as_float("depth_scale_m", depth_scale_m, low=0.0, low_open=True)
    p = _exists(path)
    suffix = p.suffix.lower()
    if suffix in (".npy", ".npz"):
        try:
            data: Any = np.load(str(p), allow_pickle=False)
            if suffix == ".npz" and hasattr(data, "keys"):
                keys = list(data.keys())
                if "depth" in keys:
                    arr = data["depth"]
                elif len(keys) == 1:
                    arr = data[keys[0]]
                else:
                    raise PerceptionInputError(
                        f"{p} holds arrays {keys}; name the depth array 'depth'"
                    )
            else:
                arr = data
            arr = np.asarray(arr)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
            if isinstance(e, PerceptionInputError):
                raise
            raise PerceptionInputError(f"cannot read depth array {p}: {e}") from e
        if arr.dtype == np.uint16:
            depth = arr.astype(np.float32) * np.float32(scale)
        elif np.issubdtype(arr.dtype, np.floating):
            depth = arr.astype(np.float32)
        else:
            raise PerceptionInputError(
                f"depth array in {p} is {arr.dtype}; store float metres or uint16 units of "
                "depth_scale_m (millimetres by default)"
            )
    else:
        raw = _imread(p, cv2.IMREAD_UNCHANGED)
        if raw is None:
            raise PerceptionInputError(f"cannot decode {p} as a depth image")
        if raw.dtype != np.uint16:
            raise PerceptionInputError(
                f"{p} is {raw.dtype}; a depth PNG must be single-channel 16-bit (millimetres)"
            )
        if raw.ndim != 2:
            raise PerceptionInputError(f"{p} has {raw.shape[2]} channels; depth needs one")
        depth = raw.astype(np.float32) * np.float32(scale)
    if depth.ndim != 2:
        raise PerceptionInputError(f"depth in {p} must be 2-D (H, W), got shape {depth.shape}")
    return np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype(np.float32)


def save_depth_png(path: str | Path, depth_m: np.ndarray) -> None:
    """Write (H, W) depth in metres as a 16-bit PNG in millimetres (0 = no depth)."""
    d = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0)
    mm = np.clip(np.round(d * 1000.0), 0, 65535).astype(np.uint16)
    if not cv2.imwrite(str(path), mm):
        raise PerceptionInputError(f"cannot write {path}")


def intrinsics_from_dict(d: dict[str, Any]) -> CameraIntrinsics:
    """Build intrinsics from pyrealsense2 field names (``ppx``/``ppy``; ``cx``/``cy`` accepted)."""
    try:
        fields = {
            "width": d["width"],
            "height": d["height"],
            "fx": d["fx"],
            "fy": d["fy"],
            "cx": d["ppx"] if "ppx" in d else d["cx"],
            "cy": d["ppy"] if "ppy" in d else d["cy"],
        }
    except (KeyError, TypeError) as e:
        raise PerceptionInputError(
            f"intrinsics need width, height, ppx, ppy, fx, fy (pyrealsense2 names): {e!r}"
        ) from e
    model = d.get("model", "none")
    coeffs = d.get("coeffs", (0.0,) * 5)
    if not isinstance(coeffs, list | tuple):
        raise PerceptionInputError(f"intrinsics coeffs must be a list of 5 numbers, got {coeffs!r}")
    return CameraIntrinsics(**fields, model=model, coeffs=tuple(coeffs))


def load_intrinsics_json(path: str | Path) -> CameraIntrinsics:
    """Read intrinsics saved with pyrealsense2 field names from a JSON file.

    The object may be at the top level or under a ``"color"`` / ``"intrinsics"`` key.
    """
    p = _exists(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except ValueError as e:  # UnicodeDecodeError included
        raise PerceptionInputError(f"{p} is not valid UTF-8 JSON: {e}") from e
    if isinstance(d, dict):
        for key in ("intrinsics", "color"):
            if key in d and isinstance(d[key], dict):
                d = d[key]
    if not isinstance(d, dict):
        raise PerceptionInputError(f"{p} must hold a JSON object of intrinsics")
    return intrinsics_from_dict(d)


def load_extrinsics(path: str | Path) -> np.ndarray:
    """Read a calibrated ``T_arm_cam`` (4×4, metres) from JSON, YAML, ``.npy`` or ``.txt``.

    JSON/YAML may hold the matrix directly or under a ``T_arm_cam`` key.
    """
    p = _exists(path)
    suffix = p.suffix.lower()
    try:
        if suffix == ".npy":
            M: Any = np.load(str(p), allow_pickle=False)
        elif suffix == ".txt":
            M = np.loadtxt(str(p)).reshape(4, 4)
        elif suffix in (".yaml", ".yml"):
            import yaml

            try:
                M = yaml.safe_load(p.read_text(encoding="utf-8"))
            except yaml.YAMLError as e:
                raise ValueError(f"not valid YAML: {str(e)[:200]}") from None
        else:
            M = json.loads(p.read_text(encoding="utf-8"))
        if isinstance(M, dict):
            M = M["T_arm_cam"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise PerceptionInputError(
            f"cannot read T_arm_cam from {p}: {e!r}; store a 4x4 matrix or {{'T_arm_cam': ...}}"
        ) from e
    return check_transform(M, f"T_arm_cam in {p}")


def load_camera(
    intrinsics_json: str | Path, extrinsics: str | Path | None = None, name: str = "camera"
) -> Camera:
    """Build a :class:`Camera` from an intrinsics JSON and an optional ``T_arm_cam`` file."""
    intr = load_intrinsics_json(intrinsics_json)
    T = load_extrinsics(extrinsics) if extrinsics is not None else np.eye(4)
    return Camera(intr, T, name)
