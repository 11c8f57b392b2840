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
import os
import zipfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception._validation import as_float, short
from perception.camera import DEFAULT_DEPTH_SCALE_M, Camera, CameraIntrinsics, check_transform
from perception.errors import PerceptionInputError
from perception.localise import FLOAT_DEPTH_HINT, float_depth_f32, valid_depth_m

#: Most pixels of an image file that is decoded (OpenCV's own limit, ``CV_IO_MAX_IMAGE_PIXELS``).
MAX_IMAGE_PIXELS = 1 << 30


class _DefaultScale:
    """Marks ``depth_scale_m`` as not given (millimetres for uint16 depth)."""

    def __repr__(self) -> str:
        return f"{DEFAULT_DEPTH_SCALE_M} (uint16 only)"


_DEFAULT_SCALE: Any = _DefaultScale()


def _exists(path: object) -> Path:
    """``path`` (str or path-like) as a Path to an existing regular file."""
    if not isinstance(path, str | os.PathLike):
        raise PerceptionInputError(
            f"path must be a str or pathlib.Path, got {type(path).__name__} {short(path)}"
        )
    p = Path(path)
    if p.is_dir():
        raise PerceptionInputError(f"{p} is a folder, not a file; name the file in it")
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


def load_depth(path: str | Path, depth_scale_m: float = _DEFAULT_SCALE) -> np.ndarray:
    """Read an aligned depth map and return it as (H, W) float32 metres (0 = no depth).

    Args:
        path: A 16-bit PNG or a uint16 ``.npy`` / ``.npz`` array (units of ``depth_scale_m``,
            default millimetres), or a float ``.npy`` / ``.npz`` array in metres (``.npz``:
            key ``depth`` or its only array).
        depth_scale_m: Metres per uint16 unit (RealSense ``depth_scale``), finite and > 0;
            not given: :data:`DEFAULT_DEPTH_SCALE_M` (millimetres). Pass the camera's own
            (``camera.intrinsics.depth_scale_m``, read from its intrinsics JSON): the map
            returned is metres, so the camera's scale no longer applies to it. Integer depth
            only: float depth is metres, and giving a scale for it is an error.

    Raises:
        PerceptionInputError: Missing file or a folder, an 8-bit PNG (depth needs 16 bits), an
            array that is neither uint16 nor float, not 2-D or empty, a bad ``depth_scale_m``
            or one given for float depth, or depth that
            :func:`perception.localise.check_depth` refuses (no valid pixel, float values
            beyond float32, a median over ``MAX_DEPTH_M``: float millimetres).
    """
    given = depth_scale_m is not _DEFAULT_SCALE
    scale = (
        as_float("depth_scale_m", depth_scale_m, low=0.0, low_open=True)
        if given
        else DEFAULT_DEPTH_SCALE_M
    )
    p = _exists(path)
    raw = _read_depth_array(p) if p.suffix.lower() in (".npy", ".npz") else _read_depth_png(p)
    if raw.ndim != 2 or raw.size == 0:
        raise PerceptionInputError(
            f"depth in {p} must be a non-empty 2-D (H, W) array, got shape {raw.shape}"
        )
    try:
        if raw.dtype == np.uint16:
            units = f"uint16 depth is read in units of depth_scale_m = {scale} m; check it"
            return valid_depth_m(raw.astype(np.float32) * np.float32(scale), units)
        if given:
            raise PerceptionInputError(
                f"depth_scale_m applies to uint16 depth only; this file holds {raw.dtype} "
                "depth, which must be metres (drop depth_scale_m)"
            )
        return valid_depth_m(float_depth_f32(raw), FLOAT_DEPTH_HINT)
    except PerceptionInputError as e:
        raise type(e)(f"{p}: {e}") from None


def _read_depth_array(p: Path) -> np.ndarray:
    """The uint16 or float array of a depth ``.npy`` / ``.npz`` file."""
    try:
        data: Any = np.load(str(p), allow_pickle=False)
        if p.suffix.lower() == ".npz" and hasattr(data, "keys"):
            keys = list(data.keys())
            if "depth" in keys:
                arr = data["depth"]
            elif len(keys) == 1:
                arr = data[keys[0]]
            else:
                raise PerceptionInputError(f"{p} holds arrays {keys}; name the depth array 'depth'")
        else:
            arr = data
        arr = np.asarray(arr)
        if arr.dtype.byteorder == ">":  # a big-endian writer's uint16 or float: same values
            arr = arr.astype(arr.dtype.newbyteorder("="))
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        if isinstance(e, PerceptionInputError):
            raise
        raise PerceptionInputError(f"cannot read depth array {p}: {e}") from e
    if arr.dtype != np.uint16 and not np.issubdtype(arr.dtype, np.floating):
        raise PerceptionInputError(
            f"depth array in {p} is {arr.dtype}; store float metres or uint16 units of "
            "depth_scale_m (millimetres by default)"
        )
    return arr


def _read_depth_png(p: Path) -> np.ndarray:
    """The single-channel uint16 image of a depth image file."""
    raw = _imread(p, cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise PerceptionInputError(f"cannot decode {p} as a depth image")
    if raw.dtype != np.uint16:
        raise PerceptionInputError(
            f"{p} is {raw.dtype}; a depth PNG must be single-channel 16-bit (millimetres)"
        )
    if raw.ndim != 2:
        raise PerceptionInputError(f"{p} has {raw.shape[2]} channels; depth needs one")
    return raw


def save_depth_png(path: str | Path, depth_m: np.ndarray) -> None:
    """Write (H, W) depth in metres as a 16-bit PNG in millimetres (0 = no depth)."""
    d = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0)
    mm = np.clip(np.round(d * 1000.0), 0, 65535).astype(np.uint16)
    if not cv2.imwrite(str(path), mm):
        raise PerceptionInputError(f"cannot write {path}")


def intrinsics_from_dict(d: dict[str, Any]) -> CameraIntrinsics:
    """Build intrinsics from pyrealsense2 field names (``ppx``/``ppy``; ``cx``/``cy`` accepted).

    Optional: ``model`` and ``coeffs`` (distortion), ``depth_scale`` (metres per uint16 depth
    unit, as the depth sensor's ``get_depth_scale()`` gives it; default 0.001). A non-zero
    ``skew`` is refused: the pinhole model here has none.
    """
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
    skew = d.get("skew", 0.0)
    if not isinstance(skew, int | float) or isinstance(skew, bool) or skew != 0:
        raise PerceptionInputError(
            f"intrinsics skew {skew!r} is not modelled (the pinhole model here has none); give "
            "0, or resample the images without skew"
        )
    scale = d.get("depth_scale", DEFAULT_DEPTH_SCALE_M)
    return CameraIntrinsics(**fields, model=model, coeffs=tuple(coeffs), depth_scale_m=scale)


def load_intrinsics_json(path: str | Path) -> CameraIntrinsics:
    """Read intrinsics saved with pyrealsense2 field names from a JSON file.

    The object may be at the top level or under a ``"color"`` / ``"intrinsics"`` key.
    """
    p = _exists(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except ValueError as e:  # UnicodeDecodeError included
        raise PerceptionInputError(f"{p} is not valid UTF-8 JSON: {e}") from e
    except RecursionError:
        raise PerceptionInputError(f"{p} nests JSON too deeply to be intrinsics") from None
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
    except (OSError, ValueError, KeyError, TypeError, EOFError, RecursionError) as e:
        raise PerceptionInputError(
            f"cannot read T_arm_cam from {p}: {short(e)}; store a 4x4 matrix or "
            "{'T_arm_cam': ...}"
        ) from None
    return check_transform(M, f"T_arm_cam in {p}")


def load_camera(
    intrinsics_json: str | Path, extrinsics: str | Path | None = None, name: str = "camera"
) -> Camera:
    """Build a :class:`Camera` from an intrinsics JSON and an optional ``T_arm_cam`` file."""
    intr = load_intrinsics_json(intrinsics_json)
    T = load_extrinsics(extrinsics) if extrinsics is not None else np.eye(4)
    return Camera(intr, T, name)
