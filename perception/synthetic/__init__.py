"""Synthetic labelled RGB-D data: canopy sampler, ray-cast renderer, default camera poses."""

from perception.synthetic.canopy import Canopy, sample_canopy
from perception.synthetic.poses import default_camera_poses, jitter_pose
from perception.synthetic.render import (
    LIGHTINGS,
    FruitGroundTruth,
    Lighting,
    RenderedFrame,
    add_depth_noise,
    render_rgbd,
)

__all__ = [
    "Canopy",
    "FruitGroundTruth",
    "LIGHTINGS",
    "Lighting",
    "RenderedFrame",
    "add_depth_noise",
    "default_camera_poses",
    "jitter_pose",
    "render_rgbd",
    "sample_canopy",
]
