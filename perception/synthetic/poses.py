"""Default camera poses like the robot's four RGB-D cameras, as plain 4×4 matrices.

Poses are ``T_arm_cam`` in the frame of :func:`perception.synthetic.canopy.sample_canopy`
(z up, x along the alley, y towards the trellis): two cameras look straight up from below the
canopy, one diagonally up, one sideways — the layout of the reference robot. They stand in for
the URDF frames ``cam_below_1_optical``, ``cam_below_2_optical``, ``cam_diagonal_optical`` and
``cam_side_optical`` (perception does not read the URDF).
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.camera import look_at


def default_camera_poses() -> dict[str, np.ndarray]:
    """Return the four default ``T_arm_cam`` poses (4×4, metres) keyed by URDF frame name."""
    return {
        "cam_below_1_optical": look_at((-0.22, 0.72, 1.0), (-0.22, 0.73, 1.8), up=(1, 0, 0)),
        "cam_below_2_optical": look_at((0.22, 0.82, 1.0), (0.22, 0.83, 1.8), up=(1, 0, 0)),
        "cam_diagonal_optical": look_at((0.0, 0.15, 1.05), (0.0, 0.8, 1.65)),
        "cam_side_optical": look_at((0.0, -0.05, 1.55), (0.0, 0.8, 1.6)),
    }


def jitter_pose(
    T: np.ndarray, rng: np.random.Generator, trans_m: float = 0.12, rot_rad: float = 0.2
) -> np.ndarray:
    """Perturb a pose by a uniform translation (±``trans_m``) and a random rotation.

    Args:
        T: (4, 4) pose to perturb.
        rng: Random generator.
        trans_m: Maximum translation per axis, m.
        rot_rad: Maximum rotation angle about a random axis, rad.

    Returns:
        (4, 4) perturbed pose (rotation applied in the camera's own frame).
    """
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R, _ = cv2.Rodrigues((axis * rng.uniform(0, rot_rad)).reshape(3, 1))
    out = np.array(T, dtype=np.float64)
    out[:3, :3] = out[:3, :3] @ R
    out[:3, 3] += rng.uniform(-trans_m, trans_m, 3)
    return out
