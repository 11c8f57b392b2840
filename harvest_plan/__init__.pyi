"""Type stub and the one list of harvest_plan's public names.

``harvest_plan/__init__.py`` reads this file with ``lazy_loader.attach_stub``: each name's module
is imported on first use, and type checkers read the same imports.
"""

__version__: str

from .app.demo import DemoConfig as DemoConfig
from .app.demo import RowDemoConfig as RowDemoConfig
from .app.demo import run_demo as run_demo
from .app.demo import run_row_demo as run_row_demo
from .app.preview import PreviewRun as PreviewRun
from .app.preview import preview_html as preview_html
from .app.preview import write_preview as write_preview
from .collision.capsules import CapsuleModel as CapsuleModel
from .collision.capsules import fit_capsules as fit_capsules
from .collision.checker import CollisionChecker as CollisionChecker
from .exceptions import HarvestPlanError as HarvestPlanError
from .exceptions import InvalidGoalError as InvalidGoalError
from .exceptions import InvalidInputError as InvalidInputError
from .exceptions import InvalidStartError as InvalidStartError
from .exceptions import JointLimitError as JointLimitError
from .exceptions import PerceptionInputError as PerceptionInputError
from .exceptions import PlannerError as PlannerError
from .exceptions import RobotModelError as RobotModelError
from .exceptions import SceneError as SceneError
from .exceptions import UnreachablePoseError as UnreachablePoseError
from .executive.executive import ExecutiveParams as ExecutiveParams
from .executive.executive import HarvestExecutive as HarvestExecutive
from .executive.executive import HarvestRun as HarvestRun
from .executive.executive import Target as Target
from .executive.report import FruitRecord as FruitRecord
from .executive.report import HarvestReport as HarvestReport
from .executive.row_executive import RowHarvester as RowHarvester
from .executive.row_params import RowHarvestParams as RowHarvestParams
from .executive.row_report import RowReport as RowReport
from .harvest.grasp import GraspPlan as GraspPlan
from .harvest.grasp import solve_grasp as solve_grasp
from .harvest.motion import HarvestMotionParams as HarvestMotionParams
from .harvest.motion import plan_harvest_motion as plan_harvest_motion
from .harvest.problems import HarvestProblem as HarvestProblem
from .harvest.problems import load_problems as load_problems
from .harvest.problems import save_problems as save_problems
from .harvest.problems import standard_problems as standard_problems
from .planning.cartesian import CartesianResult as CartesianResult
from .planning.cartesian import CartesianStatus as CartesianStatus
from .planning.cartesian import plan_cartesian as plan_cartesian
from .planning.options import HARVEST_PLAN_OPTIONS as HARVEST_PLAN_OPTIONS
from .planning.options import PlanOptions as PlanOptions
from .planning.options import available_planners as available_planners
from .planning.options import planner_parameters as planner_parameters
from .planning.planner import Planner as Planner
from .planning.planner import PlanResult as PlanResult
from .planning.planner import PlanStatus as PlanStatus
from .planning.planner import plan as plan
from .planning.timing import JointLimits as JointLimits
from .planning.timing import Trajectory as Trajectory
from .planning.timing import time_parameterize as time_parameterize
from .robot.dual_arm import ArmInfo as ArmInfo
from .robot.dual_arm import DualArmRobot as DualArmRobot
from .robot.ik import IKResult as IKResult
from .robot.ik import tool_pose_in_base as tool_pose_in_base
from .robot.ik import ur_fk as ur_fk
from .robot.ik import ur_ik as ur_ik
from .robot.numerical_ik import numerical_ik as numerical_ik
from .robot.robot import JointGroup as JointGroup
from .robot.robot import Robot as Robot
from .scene.mesh_files import load_mesh as load_mesh
from .scene.moveit_io import load_moveit_scene as load_moveit_scene
from .scene.moveit_io import save_moveit_scene as save_moveit_scene
from .scene.moveit_request import PlanRequest as PlanRequest
from .scene.moveit_request import load_moveit_request as load_moveit_request
from .scene.orchard import Orchard as Orchard
from .scene.orchard import OrchardParams as OrchardParams
from .scene.orchard import generate_orchard as generate_orchard
from .scene.row import PlatformParams as PlatformParams
from .scene.row import Row as Row
from .scene.row import RowParams as RowParams
from .scene.row import generate_row as generate_row
from .scene.scene import Box as Box
from .scene.scene import Capsule as Capsule
from .scene.scene import Cylinder as Cylinder
from .scene.scene import Mesh as Mesh
from .scene.scene import Scene as Scene
from .scene.scene import Sphere as Sphere
