"""The public API: every name in ``__all__`` imports, and no name users import today goes away."""

from __future__ import annotations

import pytest

import harvest_plan

#: Names importable from harvest_plan before the subpackage layout (issue 15); each must stay.
STABLE_NAMES = (
    "ArmInfo Box Capsule CapsuleModel CollisionChecker Cylinder DemoConfig DualArmRobot "
    "ExecutiveParams FruitRecord GraspPlan HarvestExecutive HarvestMotionParams HarvestPlanError "
    "HarvestProblem HarvestReport HarvestRun IKResult InvalidGoalError InvalidInputError "
    "InvalidStartError JointGroup JointLimitError Orchard OrchardParams PerceptionInputError "
    "PlanOptions PlanResult PlanStatus Planner PlannerError Robot RobotModelError Scene "
    "SceneError Sphere Target Trajectory UnreachablePoseError __version__ available_planners "
    "fit_capsules generate_orchard load_problems plan plan_harvest_motion planner_parameters "
    "run_demo save_problems solve_grasp standard_problems time_parameterize ur_fk ur_ik "
    "write_preview"
).split()


def test_every_public_name_imports() -> None:
    assert harvest_plan.__all__ == sorted(harvest_plan.__all__)
    for name in harvest_plan.__all__:
        assert getattr(harvest_plan, name) is not None, name


@pytest.mark.parametrize("name", STABLE_NAMES)
def test_names_users_import_stay_public(name: str) -> None:
    assert name in harvest_plan.__all__
    exec(f"from harvest_plan import {name}", {})  # the form users write


def test_public_names_are_defined_in_a_subpackage_module() -> None:
    for name in harvest_plan.__all__:
        if name in ("__version__", "PerceptionInputError"):  # see the next test
            continue
        module = getattr(getattr(harvest_plan, name), "__module__", "")
        assert module.startswith("harvest_plan.") and module.count(".") >= 1, (name, module)


def test_perception_input_error_is_perceptions_one_class() -> None:
    """perception raises its own class; harvest_plan's name must be that class (issue 20.15)."""
    import perception

    assert harvest_plan.PerceptionInputError is perception.PerceptionInputError
    from harvest_plan.exceptions import PerceptionInputError

    assert PerceptionInputError is perception.PerceptionInputError


def test_unknown_name_raises_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no_such_name"):
        harvest_plan.no_such_name  # noqa: B018
