"""Pinhole camera model: intrinsics, back-projection (paper Eq. 3) and extrinsics (Eq. 4).

Lens distortion (OpenCV's radial-tangential and fisheye models) is applied when the intrinsics
give non-zero coefficients, so the pixels are those of the camera's own (distorted) image.

Frames: the camera optical frame has z forward, x right, y down (metres). ``T_arm_cam``
(4×4, float64) maps optical-frame points to the arm frame: ``p_arm = T_arm_cam @ p_cam``.
Pixel coordinates ``(u, v)`` are column, row with ``(0, 0)`` at the centre of the top-left
pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from perception._validation import as_float, as_int, short
from perception.errors import PerceptionInputError

#: RealSense D435 colour stream at 640×480 (typical factory calibration, metres/pixels).
D435_WIDTH = 640
D435_HEIGHT = 480
D435_FX = 615.0
D435_FY = 615.0
D435_CX = 319.5
D435_CY = 239.5


#: Distortion coefficients of a camera model (pyrealsense2 always gives 5).
N_DISTORTION_COEFFS = 5

#: Distortion models applied when their coefficients are not all zero: OpenCV's radial-tangential
#: model (coefficients k1 k2 p1 p2 k3, as pyrealsense2 gives ``brown_conrady``) and its fisheye
#: model (k1 k2 k3 k4, the fifth 0: ``kannala_brandt4``).
RADIAL_TANGENTIAL_MODELS = ("brown_conrady", "plumb_bob", "radtan", "opencv")
FISHEYE_MODELS = ("kannala_brandt4", "equidistant", "fisheye")

#: Largest reprojection error of an undistorted pixel, px; a larger one gives NaN.
_MAX_REPROJECTION_PX = 1e-3

#: Metres per unit of uint16 depth by default (RealSense D400: 1 mm).
DEFAULT_DEPTH_SCALE_M = 0.001

#: Largest image side accepted, px (2^15: OpenCV's own image limit is 2^30 pixels).
MAX_IMAGE_SIDE_PX = 32768


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (defaults: Intel RealSense D435 colour at 640×480).

    Attributes:
        width: Image width, px.
        height: Image height, px.
        fx: Focal length along u, px.
        fy: Focal length along v, px.
        cx: Principal point column, px.
        cy: Principal point row, px.
        model: Distortion model name as pyrealsense2 spells it. With all ``coeffs`` zero the
            image is undistorted and the name is not used; otherwise it must be one of
            :data:`RADIAL_TANGENTIAL_MODELS` or :data:`FISHEYE_MODELS`, applied with OpenCV
            in :meth:`back_project` and :meth:`project` (pixels are the distorted image's).
        coeffs: Distortion coefficients (5 values, pyrealsense2 order).
        depth_scale_m: Metres per unit of a uint16 depth image of this camera (float depth
            is metres), m.

    Raises:
        PerceptionInputError: width/height not integers in [1, 32768], fx/fy not finite and
            > 0, cx/cy not finite, coeffs not 5 finite numbers, non-zero coeffs of a model
            that is not applied (undistort such images first), or depth_scale_m not in
            (0, 1] m.
    """

    width: int = D435_WIDTH
    height: int = D435_HEIGHT
    fx: float = D435_FX
    fy: float = D435_FY
    cx: float = D435_CX
    cy: float = D435_CY
    model: str = "none"
    coeffs: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    depth_scale_m: float = DEFAULT_DEPTH_SCALE_M

    def __post_init__(self) -> None:
        width = as_int("width", self.width, low=1, high=MAX_IMAGE_SIDE_PX)
        height = as_int("height", self.height, low=1, high=MAX_IMAGE_SIDE_PX)
        for name in ("fx", "fy"):
            as_float(name, getattr(self, name), low=0.0, low_open=True)
        for name in ("cx", "cy"):
            as_float(name, getattr(self, name))
        if not isinstance(self.model, str):
            raise PerceptionInputError(
                f"model must be a distortion model name (str), got {type(self.model).__name__}"
            )
        if isinstance(self.coeffs, str | bytes) or not hasattr(self.coeffs, "__len__"):
            raise PerceptionInputError(
                f"coeffs must be {N_DISTORTION_COEFFS} numbers, got {short(self.coeffs)}"
            )
        if len(self.coeffs) != N_DISTORTION_COEFFS:
            raise PerceptionInputError(
                f"coeffs must hold {N_DISTORTION_COEFFS} distortion coefficients (pyrealsense2 "
                f"order), got {len(self.coeffs)}"
            )
        coeffs = tuple(as_float(f"coeffs[{i}]", c) for i, c in enumerate(self.coeffs))
        if any(coeffs) and self.model not in (*RADIAL_TANGENTIAL_MODELS, *FISHEYE_MODELS):
            raise PerceptionInputError(
                f"distortion model {short(self.model)} with coefficients {coeffs} is not applied "
                f"here (applied: {', '.join(RADIAL_TANGENTIAL_MODELS + FISHEYE_MODELS)}); "
                "undistort the images first (cv2.undistort) and give zero coefficients"
            )
        if self.model in FISHEYE_MODELS and coeffs[4] != 0.0:
            raise PerceptionInputError(
                f"the fisheye model has 4 coefficients (k1..k4); the fifth must be 0, got {coeffs}"
            )
        as_float("depth_scale_m", self.depth_scale_m, low=0.0, low_open=True, high=1.0)
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "height", height)
        for name in ("fx", "fy", "cx", "cy"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "coeffs", coeffs)
        object.__setattr__(self, "depth_scale_m", float(self.depth_scale_m))

    @property
    def distorted(self) -> bool:
        """Whether :meth:`back_project` and :meth:`project` apply lens distortion."""
        return any(self.coeffs)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - standard name of the intrinsic matrix
        """(3, 3) intrinsic matrix, px."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """Return the intrinsics of the same camera resampled to ``width`` × ``height`` px."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width=width,
            height=height,
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
            model=self.model,
            coeffs=self.coeffs,
            depth_scale_m=self.depth_scale_m,
        )

    def back_project(
        self, u: npt.ArrayLike, v: npt.ArrayLike, depth_m: npt.ArrayLike
    ) -> np.ndarray:
        """Invert Eq. 3, ``d·[u v 1]ᵀ = K·X``: pixels with depth to optical-frame points.

        With a lens model the pixel is undistorted first; a pixel where the model cannot be
        inverted gives NaN.

        Args:
            u: (n,) pixel columns, px.
            v: (n,) pixel rows, px.
            depth_m: (n,) depth along the optical axis (z), m.

        Returns:
            (n, 3) points in the camera optical frame, m.
        """
        u_a = np.asarray(u, dtype=np.float64)
        v_a = np.asarray(v, dtype=np.float64)
        z = np.asarray(depth_m, dtype=np.float64)
        if not self.distorted:
            x = (u_a - self.cx) * z / self.fx
            y = (v_a - self.cy) * z / self.fy
            return np.stack([x, y, z], axis=-1)
        import cv2

        uv = np.stack(np.broadcast_arrays(u_a, v_a), axis=-1).reshape(-1, 1, 2)
        stop = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
        if self.model in FISHEYE_MODELS:
            D = np.array(self.coeffs[:4])
            xy = cv2.fisheye.undistortPoints(uv, self.K, D, None, None, None, stop)
        else:
            xy = _undistort_radtan(uv.reshape(-1, 2), self)
        xy = xy.reshape(-1, 2)
        # where the model cannot be inverted (far corners of a strong lens, a fisheye beyond
        # 90 degrees) the iteration ends elsewhere: such pixels give NaN, not a wrong ray
        back = self.project(np.column_stack([xy, np.ones(len(xy))]))
        bad = ~(np.abs(back - uv.reshape(-1, 2)) <= _MAX_REPROJECTION_PX).all(axis=1)
        xy[bad] = np.nan
        xy = xy.reshape(*np.shape(u_a), 2) if np.ndim(u_a) else xy.reshape(2)
        return np.stack([xy[..., 0] * z, xy[..., 1] * z, z], axis=-1)

    def project(self, points_cam: npt.ArrayLike) -> np.ndarray:
        """Project optical-frame points (m) to pixels; points at z ≤ 0 give NaN.

        Args:
            points_cam: (n, 3) points in the camera optical frame, m.

        Returns:
            (n, 2) pixel coordinates ``(u, v)``, px.
        """
        p = np.atleast_2d(np.asarray(points_cam, dtype=np.float64))
        z = p[:, 2]
        if self.distorted:
            import cv2

            uv = np.full((len(p), 2), np.nan)
            front = z > 0
            if front.any():
                q = p[front].reshape(-1, 1, 3)
                zero = np.zeros(3)
                if self.model in FISHEYE_MODELS:
                    img, _ = cv2.fisheye.projectPoints(
                        q, zero, zero, self.K, np.array(self.coeffs[:4])
                    )
                else:
                    img, _ = cv2.projectPoints(q, zero, zero, self.K, np.array(self.coeffs))
                uv[front] = img.reshape(-1, 2)
            return uv
        with np.errstate(divide="ignore", invalid="ignore"):
            zs = np.where(z > 0, z, np.nan)
            uv = np.stack([self.fx * p[:, 0] / zs + self.cx, self.fy * p[:, 1] / zs + self.cy], 1)
        return uv


def _undistort_radtan(uv: np.ndarray, k: CameraIntrinsics) -> np.ndarray:
    """(n, 2) normalised undistorted coordinates of (n, 2) pixels, radial-tangential model.

    OpenCV's ``undistortPoints`` (5 fixed-point steps) as the start, then fixed-point steps of
    the same model until they move less than 1e-12 (at most 50): 5 steps leave up to 2 µm
    at a metre near the corners of a strongly distorted lens.
    """
    import cv2

    k1, k2, p1, p2, k3 = k.coeffs
    xd = (uv[:, 0] - k.cx) / k.fx
    yd = (uv[:, 1] - k.cy) / k.fy
    xy = cv2.undistortPoints(uv.reshape(-1, 1, 2), k.K, np.array(k.coeffs)).reshape(-1, 2)
    x, y = xy[:, 0].copy(), xy[:, 1].copy()
    for _ in range(50):
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
        dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        xn, yn = (xd - dx) / radial, (yd - dy) / radial
        step = max(float(np.abs(xn - x).max(initial=0.0)), float(np.abs(yn - y).max(initial=0.0)))
        x, y = xn, yn
        if step < 1e-12:
            break
    return np.stack([x, y], axis=-1)


def _identity() -> np.ndarray:
    return np.eye(4)


def check_transform(T: npt.ArrayLike, name: str = "T_arm_cam") -> np.ndarray:
    """Validate a 4×4 rigid transform and return it as a read-only float64 array.

    Raises:
        PerceptionInputError: Wrong shape, non-finite values, last row not ``[0 0 0 1]`` or
            a rotation block that is not orthonormal with determinant +1 (tolerance 1e-6).
    """
    if isinstance(T, str | bytes | dict) or T is None:
        raise PerceptionInputError(f"{name} must be a 4x4 matrix, got {type(T).__name__}")
    try:
        M = np.array(T, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise PerceptionInputError(f"{name} must be a 4x4 matrix of numbers: {e}") from None
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise PerceptionInputError(f"{name} must be a finite 4x4 matrix, got shape {M.shape}")
    R = M[:3, :3]
    if not np.allclose(M[3], [0, 0, 0, 1], atol=1e-9) or not np.allclose(
        R.T @ R, np.eye(3), atol=1e-6
    ):
        raise PerceptionInputError(
            f"{name} must be a rigid transform (orthonormal rotation, last row [0 0 0 1])"
        )
    if np.linalg.det(R) < 0:
        raise PerceptionInputError(f"{name} rotation has determinant -1 (a reflection)")
    M.setflags(write=False)
    return M


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera: intrinsics plus its pose ``T_arm_cam`` in the arm frame.

    Attributes:
        intrinsics: Pinhole intrinsics.
        T_arm_cam: (4, 4) transform from the camera optical frame to the arm frame.
        name: Camera identifier (e.g. ``"cam_below_1_optical"``), copied into observations.

    Raises:
        PerceptionInputError: ``intrinsics`` not a :class:`CameraIntrinsics` (build one from
            a dict with :func:`perception.io.intrinsics_from_dict`), ``T_arm_cam`` not a
            rigid 4×4 transform, or ``name`` not a str.
    """

    intrinsics: CameraIntrinsics = field(default_factory=CameraIntrinsics)
    T_arm_cam: np.ndarray = field(default_factory=_identity)  # noqa: N815 - frame notation
    name: str = "camera"

    def __post_init__(self) -> None:
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise PerceptionInputError(
                f"intrinsics must be a CameraIntrinsics, got {type(self.intrinsics).__name__} "
                f"{short(self.intrinsics)}; build one from a dict with intrinsics_from_dict()"
            )
        if not isinstance(self.name, str):
            raise PerceptionInputError(
                f"camera name must be a str, got {type(self.name).__name__} {short(self.name)}"
            )
        object.__setattr__(self, "T_arm_cam", check_transform(self.T_arm_cam))

    def cam_to_arm(self, points_cam: npt.ArrayLike) -> np.ndarray:
        """Eq. 4: map (n, 3) optical-frame points (m) to the arm frame (m)."""
        p = np.atleast_2d(np.asarray(points_cam, dtype=np.float64))
        return p @ self.T_arm_cam[:3, :3].T + self.T_arm_cam[:3, 3]

    def arm_to_cam(self, points_arm: npt.ArrayLike) -> np.ndarray:
        """Map (n, 3) arm-frame points (m) to the optical frame (m)."""
        p = np.atleast_2d(np.asarray(points_arm, dtype=np.float64))
        R, t = self.T_arm_cam[:3, :3], self.T_arm_cam[:3, 3]
        return (p - t) @ R


def _point3(name: str, value: npt.ArrayLike) -> np.ndarray:
    """(3,) finite float64 of ``value`` for :func:`look_at`."""
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise PerceptionInputError(f"look_at: {name} must be 3 numbers, got {short(value)}") from e
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise PerceptionInputError(f"look_at: {name} must be 3 finite numbers, got {short(value)}")
    return v


def look_at(
    eye: npt.ArrayLike, target: npt.ArrayLike, up: npt.ArrayLike = (0.0, 0.0, 1.0)
) -> np.ndarray:
    """Build ``T_frame_cam`` for an optical frame at ``eye`` looking at ``target``.

    Args:
        eye: (3,) camera position in the parent frame, m.
        target: (3,) point the optical axis (z) passes through, m.
        up: (3,) direction that appears upwards in the image (−y of the optical frame);
            if nearly parallel to the view direction, another axis is chosen.

    Returns:
        (4, 4) transform from the optical frame to the parent frame.
    """
    e, t, u = (_point3(name, v) for name, v in (("eye", eye), ("target", target), ("up", up)))
    z = t - e
    n = np.linalg.norm(z)
    if n < 1e-12:
        raise PerceptionInputError("look_at: eye and target coincide; move the target")
    z /= n
    for cand in (u, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        x = np.cross(z, cand)
        if np.linalg.norm(x) > 1e-6:
            break
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, e
    return T
