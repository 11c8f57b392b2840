import numpy as np
import pytest

from perception import Camera, look_at
from perception.synthetic import Canopy


def one_fruit_canopy(centre=(0.0, 0.0, 1.0), radius=0.045, leaf=None):
    d = {
        "fruit_centre": np.array([centre], float),
        "fruit_radius": np.array([radius]),
        "fruit_kind": np.array(["apple"]),
    }
    if leaf is not None:
        c, r = leaf
        d.update(
            leaf_centre=np.array([c], float),
            leaf_normal=np.array([[0.0, 0.0, 1.0]]),
            leaf_radius=np.array([r]),
        )
    return Canopy.from_dict(d)


@pytest.fixture
def make_canopy():
    """Factory of one-fruit canopies (optional leaf disc ``(centre, radius)`` facing +z)."""
    return one_fruit_canopy


@pytest.fixture
def up_camera():
    """Camera at the origin looking along +z (optical frame = arm frame)."""
    return Camera(T_arm_cam=np.eye(4), name="test_cam")


@pytest.fixture
def side_camera():
    return Camera(T_arm_cam=look_at((0.0, -0.8, 1.0), (0.0, 0.0, 1.0)), name="side")
