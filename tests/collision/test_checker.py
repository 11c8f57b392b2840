import warnings

import numpy as np
import pytest

from harvest_plan.collision.capsules import fit_capsules
from harvest_plan.collision.checker import CollisionChecker, disable_cached_gjk_guess
from harvest_plan.exceptions import SceneError
from harvest_plan.harvest.problems import HOME_TIP_WORLD, arm_configuration_tool_up
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import ANY_LINK, Scene, Sphere


@pytest.fixture(scope="module")
def dual() -> DualArmRobot:
    return DualArmRobot.default()


@pytest.fixture(scope="module")
def q_home(dual) -> np.ndarray:
    homes = [arm_configuration_tool_up(dual, a, HOME_TIP_WORLD[a]) for a in ("upper", "lower")]
    return dual.full_configuration(dual.groups["both"], np.concatenate(homes))


@pytest.mark.parametrize("fast", [False, True])
def test_allowed_pairs_are_skipped(dual, q_home, fast):
    model = fit_capsules(dual, per_link=1) if fast else None
    assert not CollisionChecker(dual, None, model).in_collision(q_home)
    tip = dual.frame_pose("upper_ee_tip", q_home)[:3, 3]
    scene = Scene((Sphere.at("target", tip, 0.02),))
    checker = CollisionChecker(dual, scene, model)
    assert checker.in_collision(q_home)
    assert not CollisionChecker(
        dual, scene.with_allowed([("target", "upper_ee")]), model
    ).in_collision(q_home)
    checker.set_allowed([("target", ANY_LINK)])
    assert not checker.in_collision(q_home)
    checker.set_allowed([])
    assert checker.in_collision(q_home)
    checker.set_allowed([("target", "lower_ee")])  # the wrong arm's tool: still in contact
    assert checker.in_collision(q_home)
    with pytest.raises(SceneError, match="no such object"):
        checker.set_allowed([("fruit_typo", "upper_ee")])


def test_cached_gjk_guess_is_off(dual):
    scene = Scene((Sphere.at("s", [0.0, 0.8, 1.5], 0.05),))
    checker = CollisionChecker(dual, scene, fit_capsules(dual, per_link=1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for data in (checker._main_data, checker._wrap_data, checker._exact_data):
            assert len(data.collisionRequests) > 0
            assert not any(r.enable_cached_gjk_guess for r in data.collisionRequests)


def test_disable_cached_gjk_guess_on_fresh_data(dual):
    import pinocchio as pin

    data = pin.GeometryData(dual.collision_model)
    disable_cached_gjk_guess(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        assert not any(r.enable_cached_gjk_guess for r in data.collisionRequests)
