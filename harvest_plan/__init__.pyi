"""Type stub and the one list of harvest_plan's public names.

``harvest_plan/__init__.py`` reads this file with ``lazy_loader.attach_stub``: each name's module
is imported on first use, and type checkers read the same imports.
"""

__version__: str

from .app.demo import (
    DemoConfig as DemoConfig,
    run_demo as run_demo,
)
from .app.preview import (
    write_preview as write_preview,
)
from .collision.capsules import (
    CapsuleModel as CapsuleModel,
    fit_capsules as fit_capsules,
)
from .collision.checker import (
    CollisionChecker as CollisionChecker,
)
from .exceptions import (
    HarvestPlanError as HarvestPlanError,
    InvalidGoalError as InvalidGoalError,
    InvalidInputError as InvalidInputError,
    InvalidStartError as InvalidStartError,
    JointLimitError as JointLimitError,
    PerceptionInputError as PerceptionInputError,
    PlannerError as PlannerError,
    RobotModelError as RobotModelError,
    SceneError as SceneError,
    UnreachablePoseError as UnreachablePoseError,
)
from .executive.executive import (
    ExecutiveParams as ExecutiveParams,
    HarvestExecutive as HarvestExecutive,
    HarvestRun as HarvestRun,
    Target as Target,
)
from .executive.report import (
    FruitRecord as FruitRecord,
    HarvestReport as HarvestReport,
)
from .harvest.grasp import (
    GraspPlan as GraspPlan,
    solve_grasp as solve_grasp,
)
from .harvest.motion import (
    HarvestMotionParams as HarvestMotionParams,
    plan_harvest_motion as plan_harvest_motion,
)
from .harvest.problems import (
    HarvestProblem as HarvestProblem,
    load_problems as load_problems,
    save_problems as save_problems,
    standard_problems as standard_problems,
)
from .planning.cartesian import (
    CartesianResult as CartesianResult,
    CartesianStatus as CartesianStatus,
    plan_cartesian as plan_cartesian,
)
from .planning.options import (
    HARVEST_PLAN_OPTIONS as HARVEST_PLAN_OPTIONS,
    PlanOptions as PlanOptions,
    available_planners as available_planners,
    planner_parameters as planner_parameters,
)
from .planning.planner import (
    PlanResult as PlanResult,
    PlanStatus as PlanStatus,
    Planner as Planner,
    plan as plan,
)
from .planning.timing import (
    Trajectory as Trajectory,
    time_parameterize as time_parameterize,
)
from .robot.dual_arm import (
    ArmInfo as ArmInfo,
    DualArmRobot as DualArmRobot,
)
from .robot.ik import (
    IKResult as IKResult,
    tool_pose_in_base as tool_pose_in_base,
    ur_fk as ur_fk,
    ur_ik as ur_ik,
)
from .robot.numerical_ik import (
    numerical_ik as numerical_ik,
)
from .robot.robot import (
    JointGroup as JointGroup,
    Robot as Robot,
)
from .scene.moveit_io import (
    load_moveit_scene as load_moveit_scene,
    save_moveit_scene as save_moveit_scene,
)
from .scene.moveit_request import (
    PlanRequest as PlanRequest,
    load_moveit_request as load_moveit_request,
)
from .scene.orchard import (
    Orchard as Orchard,
    OrchardParams as OrchardParams,
    generate_orchard as generate_orchard,
)
from .scene.scene import (
    Box as Box,
    Capsule as Capsule,
    Cylinder as Cylinder,
    Scene as Scene,
    Sphere as Sphere,
)
