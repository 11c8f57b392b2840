"""harvest_plan: collision-free harvest motion planning for a dual-arm fruit-harvesting robot.

A UR5 (upper canopy) and a UR3 (lower canopy) on one body pick pears and apples on a joint
V-shaped trellis. The package holds the robot model (Pinocchio + Coal, from URDF), the
closed-form UR inverse kinematics, planning scenes, OMPL planning (T-RRT and baselines,
compiled core), the harvest executive and the ``harvest-plan`` CLI.

Public names are imported lazily, so ``import harvest_plan`` stays cheap and a name's
module is loaded on first use. Units: metres, radians, seconds.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> defining module.
_EXPORTS: dict[str, str] = {
    "ArmInfo": "harvest_plan.dual_arm",
    "Box": "harvest_plan.scene",
    "Capsule": "harvest_plan.scene",
    "CapsuleModel": "harvest_plan.capsules",
    "CollisionChecker": "harvest_plan.collision_checker",
    "Cylinder": "harvest_plan.scene",
    "DemoConfig": "harvest_plan.demo",
    "DualArmRobot": "harvest_plan.dual_arm",
    "ExecutiveParams": "harvest_plan.executive",
    "FruitRecord": "harvest_plan.report",
    "GraspPlan": "harvest_plan.grasp",
    "HarvestExecutive": "harvest_plan.executive",
    "HarvestMotionParams": "harvest_plan.harvest_motion",
    "HarvestPlanError": "harvest_plan.exceptions",
    "HarvestProblem": "harvest_plan.problems",
    "HarvestReport": "harvest_plan.report",
    "HarvestRun": "harvest_plan.executive",
    "IKResult": "harvest_plan.ik",
    "InvalidGoalError": "harvest_plan.exceptions",
    "InvalidInputError": "harvest_plan.exceptions",
    "InvalidStartError": "harvest_plan.exceptions",
    "JointGroup": "harvest_plan.robot",
    "JointLimitError": "harvest_plan.exceptions",
    "Orchard": "harvest_plan.orchard",
    "OrchardParams": "harvest_plan.orchard",
    "PerceptionInputError": "harvest_plan.exceptions",
    "PlanOptions": "harvest_plan.planners",
    "PlanResult": "harvest_plan.planning",
    "PlanStatus": "harvest_plan.planning",
    "Planner": "harvest_plan.planning",
    "PlannerError": "harvest_plan.exceptions",
    "Robot": "harvest_plan.robot",
    "RobotModelError": "harvest_plan.exceptions",
    "Scene": "harvest_plan.scene",
    "SceneError": "harvest_plan.exceptions",
    "Sphere": "harvest_plan.scene",
    "Target": "harvest_plan.executive",
    "Trajectory": "harvest_plan.timing",
    "UnreachablePoseError": "harvest_plan.exceptions",
    "available_planners": "harvest_plan.planners",
    "fit_capsules": "harvest_plan.capsules",
    "generate_orchard": "harvest_plan.orchard",
    "load_problems": "harvest_plan.problems",
    "plan": "harvest_plan.planning",
    "plan_harvest_motion": "harvest_plan.harvest_motion",
    "planner_parameters": "harvest_plan.planners",
    "run_demo": "harvest_plan.demo",
    "save_problems": "harvest_plan.problems",
    "solve_grasp": "harvest_plan.grasp",
    "standard_problems": "harvest_plan.problems",
    "time_parameterize": "harvest_plan.timing",
    "ur_fk": "harvest_plan.ik",
    "ur_ik": "harvest_plan.ik",
    "write_preview": "harvest_plan.preview",
}

__all__ = [
    "ArmInfo",
    "Box",
    "Capsule",
    "CapsuleModel",
    "CollisionChecker",
    "Cylinder",
    "DemoConfig",
    "DualArmRobot",
    "ExecutiveParams",
    "FruitRecord",
    "GraspPlan",
    "HarvestExecutive",
    "HarvestMotionParams",
    "HarvestPlanError",
    "HarvestProblem",
    "HarvestReport",
    "HarvestRun",
    "IKResult",
    "InvalidGoalError",
    "InvalidInputError",
    "InvalidStartError",
    "JointGroup",
    "JointLimitError",
    "Orchard",
    "OrchardParams",
    "PerceptionInputError",
    "PlanOptions",
    "PlanResult",
    "PlanStatus",
    "Planner",
    "PlannerError",
    "Robot",
    "RobotModelError",
    "Scene",
    "SceneError",
    "Sphere",
    "Target",
    "Trajectory",
    "UnreachablePoseError",
    "__version__",
    "available_planners",
    "fit_capsules",
    "generate_orchard",
    "load_problems",
    "plan",
    "plan_harvest_motion",
    "planner_parameters",
    "run_demo",
    "save_problems",
    "solve_grasp",
    "standard_problems",
    "time_parameterize",
    "ur_fk",
    "ur_ik",
    "write_preview",
]

if TYPE_CHECKING:
    from harvest_plan.capsules import CapsuleModel, fit_capsules
    from harvest_plan.collision_checker import CollisionChecker
    from harvest_plan.demo import DemoConfig, run_demo
    from harvest_plan.dual_arm import ArmInfo, DualArmRobot
    from harvest_plan.exceptions import (
        HarvestPlanError,
        InvalidGoalError,
        InvalidInputError,
        InvalidStartError,
        JointLimitError,
        PerceptionInputError,
        PlannerError,
        RobotModelError,
        SceneError,
        UnreachablePoseError,
    )
    from harvest_plan.executive import ExecutiveParams, HarvestExecutive, HarvestRun, Target
    from harvest_plan.grasp import GraspPlan, solve_grasp
    from harvest_plan.harvest_motion import HarvestMotionParams, plan_harvest_motion
    from harvest_plan.ik import IKResult, ur_fk, ur_ik
    from harvest_plan.orchard import Orchard, OrchardParams, generate_orchard
    from harvest_plan.planners import PlanOptions, available_planners, planner_parameters
    from harvest_plan.planning import Planner, PlanResult, PlanStatus, plan
    from harvest_plan.preview import write_preview
    from harvest_plan.problems import (
        HarvestProblem,
        load_problems,
        save_problems,
        standard_problems,
    )
    from harvest_plan.report import FruitRecord, HarvestReport
    from harvest_plan.robot import JointGroup, Robot
    from harvest_plan.scene import Box, Capsule, Cylinder, Scene, Sphere
    from harvest_plan.timing import Trajectory, time_parameterize


def __getattr__(name: str) -> Any:
    """Import a public name's module on first access."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'harvest_plan' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
