r"""Seeded problem sets shaped like MotionBenchMaker's, written in robowflex's YAML dialect.

Scenarios (every obstacle a box; sizes and placements jittered per problem, seeded):

* ``shelf_small``, ``shelf_tall``, ``shelf_thin``: a bookshelf in front of the arm (two,
  four or five boards; the thin shelf has 1 cm boards and narrow compartments); the goal puts
  the tool into a compartment, approaching horizontally;
* ``cage``: a closed box with two front bars; the tool reaches in between them;
* ``box``: an open-top box; the tool reaches in from above;
* ``table_pick``: a table with legs; the tool comes down onto its top;
* ``table_under_pick``: the tool reaches under a table top, horizontally.

Robots: ``ur5_gripper`` (example-robot-data's UR5 with a generated two-finger gripper of
boxes on ``tool0``; :func:`ur5_gripper_urdf`), ``ur5_mesh_gripper`` (the same gripper as
meshes, written beside the URDF: mesh checks, as with a vendor gripper) and
``dual_arm`` (the package's robot, its ``upper`` arm). Scenes are laid out in a frame at
the arm's base, z up, x pointing where the arm reaches at its home configuration.

Each problem: goal = the collision-free IK solution (closed form or numerical,
:func:`harvest_plan.planning.pose_goal.goal_from_pose`) nearest to the start for a target
pose sampled in the scenario's goal region; start = the home configuration jittered by up to
0.2 rad per joint and checked collision-free (exact meshes). Samples that fail either are
redrawn (at most 50 per problem); with ``verify_time_s`` a problem is also redrawn unless
RRT-Connect solves it in that time (start and goal in one free region). Output:
``DIR/<scenario>/sceneNNNN.yaml`` and ``requestNNNN.yaml`` (joint goals), readable by
``bench --problems moveit:DIR``, plus ``robot.urdf``/``robot.srdf`` (and ``meshes/``) for
the generated UR5.

Command line::

    python -m harvest_plan.bench.moveit_problem_sets --robot ur5_gripper --n 10 --seed 0 \\
        --out problems/ur5
"""

from __future__ import annotations

import logging
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan._argparse import HelpFormatter, OneLineErrorParser
from harvest_plan._io import write_text_atomic
from harvest_plan._validation import as_float, as_int, ensure_output_dir
from harvest_plan.exceptions import HarvestPlanError, InvalidInputError
from harvest_plan.scene.yaml_input import dump_yaml

__all__ = [
    "ROBOTS",
    "SCENARIOS",
    "ProblemSetRobot",
    "generate_problem_set",
    "main",
    "ur5_gripper_urdf",
]

logger = logging.getLogger(__name__)

_Box = tuple[str, tuple[float, float, float], tuple[float, float, float]]  # name, size, centre

UR5_HOME = (0.0, -1.9, 1.9, -1.57, -1.57, 0.0)

_BOX = '<geometry><box size="{}"/></geometry>'
_MESH = '<geometry><mesh filename="meshes/{}.stl"/></geometry>'
_GRIPPER_PARTS = (  # link, parent, xyz of the link in its parent, box size (none: a frame)
    ("gripper_palm", "tool0", "0 0 0.02", "0.09 0.04 0.04"),
    ("gripper_finger_left", "gripper_palm", "0.035 0 0.05", "0.012 0.02 0.06"),
    ("gripper_finger_right", "gripper_palm", "-0.035 0 0.05", "0.012 0.02 0.06"),
    ("gripper_tip", "gripper_palm", "0 0 0.08", ""),
)


def _gripper_xml(meshes: bool = False) -> str:
    out = []
    for link, parent, xyz, size in _GRIPPER_PARTS:
        shape = _MESH.format(link.removeprefix("gripper_")) if meshes else _BOX.format(size)
        geom = f"<collision>{shape}</collision>" if size else ""
        out.append(f'  <link name="{link}">{geom}</link>')
        out.append(
            f'  <joint name="{parent}-{link}" type="fixed"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{xyz}" rpy="0 0 0"/></joint>'
        )
    return "\n".join(out) + "\n"


def _write_gripper_meshes(folder: Path) -> None:
    """Write the mesh gripper's STL files (trimesh), each in its link's frame.

    A 64-sided palm cylinder as wide as the box palm and two ellipsoid fingers (3-times
    subdivided icosahedra) within the box fingers: 2.8k triangles, a vendor gripper's order.
    """
    import trimesh  # a yourdfpy dependency

    folder.mkdir(parents=True, exist_ok=True)
    palm = trimesh.creation.cylinder(radius=0.045, height=0.04, sections=64)
    finger = trimesh.creation.icosphere(subdivisions=3)
    finger.apply_scale((0.006, 0.01, 0.03))
    palm.export(folder / "palm.stl")
    for side in ("left", "right"):
        finger.export(folder / f"finger_{side}.stl")


def ur5_gripper_urdf(meshes: bool = False) -> tuple[str, str]:
    """(URDF text, SRDF text) of example-robot-data's UR5 with a two-finger gripper on tool0.

    The gripper (a palm and two fingers, 10 cm from ``tool0`` to ``gripper_tip``) is rigidly
    attached, so it is never checked against ``wrist_3_link``; the SRDF is
    example-robot-data's ``ur5.srdf``. Its parts are boxes, or with ``meshes`` the STL
    files ``meshes/{palm,finger_left,finger_right}.stl`` beside the URDF
    (:func:`_write_gripper_meshes`; mesh-against-mesh tests, as a vendor gripper's).
    """
    from harvest_plan.paths import example_robot_data_share

    d = Path(example_robot_data_share()) / "example-robot-data" / "robots" / "ur_description"
    urdf = (d / "urdf" / "ur5_robot.urdf").read_text()
    end = urdf.rindex("</robot>")
    return (
        urdf[:end] + _gripper_xml(meshes) + urdf[end:],
        (d / "srdf" / "ur5.srdf").read_text(),
    )


@dataclass(frozen=True)
class ProblemSetRobot:
    """A robot of the problem sets: how to load it and which arm plans.

    Attributes:
        name: Robot name (``ur5_gripper``, ``dual_arm``).
        group: Planned joint group or None (every joint).
        link: Goal link (the tool tip).
        base_frame: Frame the scenario is laid out from.
        home: (dof,) home configuration of the planned joints, rad.
        reach_m: Scale of the scenarios (the arm's reach), m.
    """

    name: str
    group: str | None
    link: str
    base_frame: str
    home: tuple[float, ...]
    reach_m: float


ROBOTS = {
    "ur5_gripper": ProblemSetRobot("ur5_gripper", None, "gripper_tip", "base_link", UR5_HOME, 0.85),
    "ur5_mesh_gripper": ProblemSetRobot(
        "ur5_mesh_gripper", None, "gripper_tip", "base_link", UR5_HOME, 0.85
    ),
    "dual_arm": ProblemSetRobot("dual_arm", "upper", "upper_ee_tip", "upper_base_link", (), 0.85),
}


# ------------------------------------------------------------------------ scenarios
def _shelf(rng: np.random.Generator, reach: float, boards: int, thick: float, width: float,
           height: float) -> tuple[list[_Box], np.ndarray, np.ndarray]:  # fmt: skip
    x = reach * rng.uniform(0.6, 0.72)
    y = rng.uniform(-0.1, 0.1)
    depth = 0.3
    z0 = -0.25 + rng.uniform(-0.03, 0.03)
    boxes: list[_Box] = []
    gap = height / boards
    for i in range(boards + 1):
        boxes.append((f"board{i}", (depth, width, thick), (x, y, z0 + i * gap)))
    for side in (-1, 1):
        boxes.append(
            (f"side{side:+d}", (depth, thick, height), (x, y + side * width / 2, z0 + height / 2))
        )
    boxes.append(("back", (thick, width, height), (x + depth / 2, y, z0 + height / 2)))
    levels = [z0 + (i + 0.5) * gap for i in range(boards) if -0.1 < z0 + (i + 0.5) * gap < 0.6]
    z = float(rng.choice(levels)) if levels else z0 + 0.5 * gap
    target = np.array(
        [x - depth / 2 + rng.uniform(0.08, 0.15), y + rng.uniform(-0.1, 0.1) * width, z]
    )
    return boxes, target, np.array([1.0, 0.0, 0.0])


def _shelf_small(rng: np.random.Generator, reach: float) -> Any:
    return _shelf(rng, reach, 2, 0.02, 0.7, 0.8)


def _shelf_tall(rng: np.random.Generator, reach: float) -> Any:
    return _shelf(rng, reach, 4, 0.02, 0.8, 1.3)


def _shelf_thin(rng: np.random.Generator, reach: float) -> Any:
    return _shelf(rng, reach, 5, 0.01, 0.6, 1.1)


def _cage(rng: np.random.Generator, reach: float) -> Any:
    x = reach * rng.uniform(0.62, 0.7)
    z = 0.1 + rng.uniform(-0.05, 0.05)
    s = 0.5
    t = 0.03
    boxes: list[_Box] = [
        ("floor", (s, s, t), (x + s / 2, 0.0, z - s / 2)),
        ("cap", (s, s, t), (x + s / 2, 0.0, z + s / 2)),
        ("left", (s, t, s), (x + s / 2, -s / 2, z)),
        ("right", (s, t, s), (x + s / 2, s / 2, z)),
        ("back", (t, s, s), (x + s, 0.0, z)),
        ("bar_low", (t, s, t), (x, 0.0, z - 0.12)),
        ("bar_high", (t, s, t), (x, 0.0, z + 0.12)),
    ]
    target = np.array([x + rng.uniform(0.1, 0.18), rng.uniform(-0.08, 0.08), z])
    return boxes, target, np.array([1.0, 0.0, 0.0])


def _box(rng: np.random.Generator, reach: float) -> Any:
    x = reach * rng.uniform(0.5, 0.6)
    y = rng.uniform(-0.15, 0.15)
    z_floor = -0.3 + rng.uniform(-0.03, 0.03)
    w, h, t = 0.4, 0.3, 0.015
    boxes: list[_Box] = [
        ("bottom", (w, w, t), (x, y, z_floor)),
        ("wall_near", (t, w, h), (x - w / 2, y, z_floor + h / 2)),
        ("wall_far", (t, w, h), (x + w / 2, y, z_floor + h / 2)),
        ("wall_left", (w, t, h), (x, y - w / 2, z_floor + h / 2)),
        ("wall_right", (w, t, h), (x, y + w / 2, z_floor + h / 2)),
    ]
    target = np.array([x + rng.uniform(-0.06, 0.06), y + rng.uniform(-0.06, 0.06),
                       z_floor + rng.uniform(0.1, 0.18)])  # fmt: skip
    return boxes, target, np.array([0.0, 0.0, -1.0])


def _table(rng: np.random.Generator, reach: float, z_top: float) -> list[_Box]:
    x = reach * rng.uniform(0.55, 0.65)
    L, W, t = 0.6, 1.0, 0.03
    corners = ((-1, -1), (-1, 1), (1, -1), (1, 1))
    legs: list[_Box] = [
        (f"leg{i}", (0.04, 0.04, z_top + 0.6), (x + sx * (L / 2 - 0.03), sy * (W / 2 - 0.03), 0.0))
        for i, (sx, sy) in enumerate(corners)
    ]
    legs = [(n, size, (c[0], c[1], (z_top - 0.6) / 2)) for n, size, c in legs]
    return [("top", (L, W, t), (x, 0.0, z_top)), *legs]


def _table_pick(rng: np.random.Generator, reach: float) -> Any:
    z_top = -0.2 + rng.uniform(-0.05, 0.05)
    boxes = _table(rng, reach, z_top)
    x = boxes[0][2][0]
    boxes.append(
        (
            "object",
            (0.05, 0.05, 0.1),
            (x + 0.1 + rng.uniform(0, 0.1), rng.uniform(-0.3, 0.3), z_top + 0.065),
        )
    )
    target = np.array(
        [
            x - 0.05 + rng.uniform(-0.08, 0.08),
            rng.uniform(-0.25, 0.25),
            z_top + rng.uniform(0.06, 0.12),
        ]
    )
    return boxes, target, np.array([0.0, 0.0, -1.0])


def _table_under_pick(rng: np.random.Generator, reach: float) -> Any:
    z_top = 0.25 + rng.uniform(-0.05, 0.05)
    boxes = _table(rng, reach, z_top)
    x = boxes[0][2][0]
    target = np.array(
        [x - 0.2 + rng.uniform(0.0, 0.08), rng.uniform(-0.25, 0.25), z_top - rng.uniform(0.12, 0.2)]
    )
    return boxes, target, np.array([1.0, 0.0, 0.0])


SCENARIOS: dict[str, Callable[[np.random.Generator, float], Any]] = {
    "shelf_small": _shelf_small,
    "shelf_tall": _shelf_tall,
    "shelf_thin": _shelf_thin,
    "cage": _cage,
    "box": _box,
    "table_pick": _table_pick,
    "table_under_pick": _table_under_pick,
}


def _approach_pose(target: np.ndarray, z_axis: np.ndarray, roll: float) -> np.ndarray:
    z = z_axis / np.linalg.norm(z_axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = math.cos(roll), math.sin(roll)
    R = np.column_stack([c * x + s * y, -s * x + c * y, z])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = target
    return T


def _layout_frame(robot: Any, spec: ProblemSetRobot, q_home_full: np.ndarray) -> np.ndarray:
    """World pose of the scenario frame: at the arm base, z up, x towards the home tool."""
    T_base = robot.frame_pose(spec.base_frame, q_home_full)
    tip = robot.frame_pose(spec.link, q_home_full)[:3, 3]
    d = tip - T_base[:3, 3]
    d[2] = 0.0
    x = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else np.array([1.0, 0.0, 0.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0]])
    T[:3, 3] = T_base[:3, 3]
    return T


def _load_robot(name: str, out: Path) -> tuple[Any, Path, Path | None]:
    from harvest_plan.paths import urdf_dir
    from harvest_plan.robot.dual_arm import DualArmRobot
    from harvest_plan.robot.robot import Robot

    if name == "dual_arm":
        d = urdf_dir()
        return DualArmRobot.default(), d / "dual_arm.urdf", d / "dual_arm.srdf"
    meshes = name == "ur5_mesh_gripper"
    urdf, srdf = ur5_gripper_urdf(meshes)
    out.mkdir(parents=True, exist_ok=True)
    if meshes:
        _write_gripper_meshes(out / "meshes")
    write_text_atomic(out / "robot.urdf", urdf)
    write_text_atomic(out / "robot.srdf", srdf)
    return (
        Robot.from_urdf(out / "robot.urdf", srdf_path=out / "robot.srdf"),
        out / "robot.urdf",
        out / "robot.srdf",
    )


def _request(
    joints: Sequence[str], q_all: dict[str, float], goal: np.ndarray, group: str | None
) -> dict[str, Any]:
    req: dict[str, Any] = {
        "start_state": {
            "joint_state": {"name": list(q_all), "position": [float(v) for v in q_all.values()]}
        },
        "goal_constraints": [
            {
                "joint_constraints": [
                    {
                        "joint_name": j,
                        "position": float(v),
                        "tolerance_above": 1e-3,
                        "tolerance_below": 1e-3,
                    }
                    for j, v in zip(joints, goal, strict=True)
                ]
            }
        ],
        "planner_id": "TRRT",
        "allowed_planning_time": 5.0,
    }
    if group:
        req["group_name"] = group
    return req


def generate_problem_set(
    robot_name: str,
    out_dir: str | Path,
    *,
    n_per_scenario: int = 10,
    seed: int = 0,
    scenarios: Sequence[str] | None = None,
    verify_time_s: float = 0.0,
) -> dict[str, int]:
    """Write a problem set (layout: module docstring).

    Args:
        robot_name: A key of :data:`ROBOTS` (``"ur5_gripper"``, ``"ur5_mesh_gripper"``,
            ``"dual_arm"``).
        out_dir: Output folder (one sub-folder per scenario).
        n_per_scenario: Problems per scenario.
        seed: Seed of the whole set (same seed: same files).
        scenarios: Scenario names (default: all of :data:`SCENARIOS`).
        verify_time_s: When > 0, keep only problems that RRT-Connect (seeded, fast model,
            exact-validated) solves within this many seconds: start and goal then lie in
            one free region. 0 keeps every problem with collision-free endpoints.

    Returns:
        Problems written per scenario (fewer than asked where samples kept failing).

    Raises:
        InvalidInputError: unknown robot or scenario.
    """
    from harvest_plan.planning.planner import Planner
    from harvest_plan.planning.pose_goal import goal_from_pose
    from harvest_plan.scene.moveit_io import save_moveit_scene
    from harvest_plan.scene.scene import Box, Scene

    if robot_name not in ROBOTS:
        raise InvalidInputError(f"robot must be one of {sorted(ROBOTS)}, got {robot_name!r}")
    names = list(scenarios or SCENARIOS)
    bad = [s for s in names if s not in SCENARIOS]
    if bad:
        raise InvalidInputError(f"unknown scenarios {bad}; valid: {sorted(SCENARIOS)}")
    spec = ROBOTS[robot_name]
    out = Path(out_dir)
    robot, _, srdf = _load_robot(robot_name, out)
    grp = robot.groups[spec.group] if spec.group else robot.groups["all"]
    # group_name only where the set's SRDF declares it: a reader given these files (URDF +
    # SRDF) refuses a group it cannot find (the joint goals name the planned joints anyway)
    from harvest_plan.robot.srdf import srdf_group_names

    group_name = spec.group if srdf and spec.group in srdf_group_names(srdf) else None
    if spec.group:
        q_home_full = robot.home()
        home = q_home_full[grp.q_indices].copy()
    else:
        home = np.array(spec.home)
        q_home_full = robot.neutral()
        q_home_full[grp.q_indices] = home
    T_layout = _layout_frame(robot, spec, q_home_full)
    planner = Planner(robot, fast=False, q_fixed=q_home_full)
    verifier = Planner(robot, q_fixed=q_home_full) if verify_time_s > 0 else None
    counts: dict[str, int] = {}
    for scenario in names:
        folder = out / scenario
        folder.mkdir(parents=True, exist_ok=True)
        rng = np.random.default_rng([seed, list(SCENARIOS).index(scenario)])
        written = 0
        for k in range(n_per_scenario):
            for _attempt in range(50):
                boxes, target, approach = SCENARIOS[scenario](rng, spec.reach_m)
                objs = []
                for name, size, centre in boxes:
                    T = T_layout.copy()
                    T[:3, 3] = T_layout[:3, :3] @ np.asarray(centre) + T_layout[:3, 3]
                    objs.append(Box(name, size, T))
                scene = Scene(tuple(objs))
                T_goal = _approach_pose(
                    T_layout[:3, :3] @ target + T_layout[:3, 3],
                    T_layout[:3, :3] @ approach,
                    float(rng.uniform(-math.pi, math.pi)),
                )
                start = np.clip(home + rng.uniform(-0.2, 0.2, size=len(home)), grp.lower, grp.upper)
                full = q_home_full.copy()
                full[grp.q_indices] = start
                if not planner.is_free(full, "exact", scene=scene):
                    continue
                try:
                    goal = goal_from_pose(
                        planner, list(grp.joint_names), T_goal, spec.link, start,
                        q_fixed=q_home_full, scene=scene, seed=k, n_restarts=10,
                    )  # fmt: skip
                except HarvestPlanError:
                    continue
                if verifier is not None:
                    check = verifier.plan(
                        list(grp.joint_names), start, goal, planner="RRTConnect",
                        time_limit_s=verify_time_s, seed=k, q_fixed=q_home_full, scene=scene,
                    )  # fmt: skip
                    if not check.success:
                        continue
                break
            else:
                logger.warning("%s/%d: no valid sample in 50 tries; skipped", scenario, k)
                continue
            number = f"{written + 1:04d}"
            save_moveit_scene(scene, folder / f"scene{number}.yaml", dialect="robowflex")
            q_all = {
                j: float(full[robot.group([j]).q_indices[0]])
                for j in robot.groups["all"].joint_names
            }
            text = dump_yaml(
                _request(grp.joint_names, q_all, goal, group_name),
                sort_keys=False,
                default_flow_style=None,
            )
            write_text_atomic(folder / f"request{number}.yaml", text)
            written += 1
        counts[scenario] = written
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (see the module docstring).

    Returns:
        0 when the set was written; 2 after one ``<prog>: error: ...`` line for a bad option.
    """
    prog = "python -m harvest_plan.bench.moveit_problem_sets"
    ap = OneLineErrorParser(
        prog=prog,
        description="Write seeded MotionBenchMaker-like problem sets (shelves, cage, box, "
        "tables; every obstacle a box) as robowflex sceneNNNN.yaml/requestNNNN.yaml pairs, "
        "one folder per scenario, for 'harvest-plan bench --problems moveit:OUT'.",
        formatter_class=HelpFormatter,
    )
    ap.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    ap.add_argument("--robot", choices=sorted(ROBOTS), default="ur5_gripper", help="the arm")
    ap.add_argument("--n", type=int, default=10, help="problems per scenario, 1 to 1000")
    ap.add_argument("--seed", type=int, default=0, help="seed of the whole set")
    ap.add_argument(
        "--scenarios", default="",
        help=f"comma-separated, of {', '.join(SCENARIOS)} (default: all)",
    )  # fmt: skip
    ap.add_argument(
        "--verify", type=float, default=0.0,
        help="keep only problems RRT-Connect solves within this many s (default 0: off)",
    )  # fmt: skip
    ap.add_argument(
        "--out", type=Path, required=True, help="output folder; required (default: none)"
    )
    ns = ap.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if ns.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    scen = [s for s in ns.scenarios.split(",") if s] or None
    try:
        as_int("--n", ns.n, low=1, high=1000)
        as_int("--seed", ns.seed, low=0, high=2**32 - 1)
        as_float("--verify", ns.verify, low=0.0, high=1.0e6)
        ensure_output_dir("--out", ns.out)
        counts = generate_problem_set(
            ns.robot, ns.out, n_per_scenario=ns.n, seed=ns.seed, scenarios=scen,
            verify_time_s=ns.verify,
        )  # fmt: skip
    except HarvestPlanError as e:
        print(f"{prog}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    for k, v in counts.items():
        print(f"{k}: {v} problem{'' if v == 1 else 's'}")
    robot_args = (
        f"--urdf {ns.out / 'robot.urdf'} --srdf {ns.out / 'robot.srdf'}"
        if ns.robot != "dual_arm"
        else "--urdf urdf/dual_arm.urdf --srdf urdf/dual_arm.srdf"
    )
    print(f"bench: harvest-plan bench --problems moveit:{ns.out} {robot_args}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
