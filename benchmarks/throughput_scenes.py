"""Cage- and shelf-like UR5 problems with a gripper-like mesh tool, built here (seeded).

Shared by ``benchmarks.bench_throughput`` and the conservativeness test. Nothing here comes
from a benchmark's instances: the tool, the bars and the boards are generated.

* The tool: a palm (a 32-sided cylinder mesh) on ``tool0`` and two fingers (ellipsoid meshes of
  ~500 triangles each), written as ASCII STL files next to a copy of example-robot-data's UR5
  URDF; the fingers sit on ``wrist_3_link`` (fixed joints), as a parallel gripper's would.
* The cage: a 0.36 m box of 12 mm bars (vertical posts, rings, two cross bars on the top) in
  front of the robot; the tool must enter through the 0.2 m openings between the bars.
* The shelf: two side walls, three boards; goals put the tool between two boards.

Starts are random exact-free configurations with the tool outside the obstacle; goals are
random exact-free configurations with the tool point inside (rejection sampling, seeded).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harvest_plan.paths import example_robot_data_share
from harvest_plan.robot.collision_matrix import adjacent_link_pairs
from harvest_plan.robot.dual_arm import ARM_JOINTS
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.scene import Box, Cylinder, Primitive, Scene

UR5_URDF = (
    example_robot_data_share() / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
)


def _write_stl(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    lines = ["solid m"]
    for f in F:
        a, b, c = V[f]
        n = np.cross(b - a, c - a)
        n = n / (np.linalg.norm(n) or 1.0)
        lines.append(f"facet normal {n[0]:.6e} {n[1]:.6e} {n[2]:.6e}")
        lines.append("outer loop")
        for p in (a, b, c):
            lines.append(f"vertex {p[0]:.6e} {p[1]:.6e} {p[2]:.6e}")
        lines.append("endloop")
        lines.append("endfacet")
    lines.append("endsolid m")
    path.write_text("\n".join(lines) + "\n")


def _ellipsoid(rx: float, ry: float, rz: float, nu: int = 24, nv: int = 12) -> tuple:
    V = [[0.0, 0.0, rz]]
    for i in range(1, nv):
        th = np.pi * i / nv
        for j in range(nu):
            ph = 2 * np.pi * j / nu
            V.append([rx * np.sin(th) * np.cos(ph), ry * np.sin(th) * np.sin(ph), rz * np.cos(th)])
    V.append([0.0, 0.0, -rz])
    F = []
    for j in range(nu):
        F.append([0, 1 + j, 1 + (j + 1) % nu])
    for i in range(nv - 2):
        r0, r1 = 1 + i * nu, 1 + (i + 1) * nu
        for j in range(nu):
            a, b = r0 + j, r0 + (j + 1) % nu
            c, d = r1 + j, r1 + (j + 1) % nu
            F += [[a, c, d], [a, d, b]]
    last = len(V) - 1
    r0 = 1 + (nv - 2) * nu
    for j in range(nu):
        F.append([last, r0 + (j + 1) % nu, r0 + j])
    return np.array(V), np.array(F)


def _cylinder(r: float, h: float, n: int = 32) -> tuple:
    ang = 2 * np.pi * np.arange(n) / n
    ring = np.c_[r * np.cos(ang), r * np.sin(ang)]
    V = np.vstack([np.c_[ring, np.zeros(n)], np.c_[ring, np.full(n, h)], [[0, 0, 0], [0, 0, h]]])
    F = []
    for j in range(n):
        k = (j + 1) % n
        F += [[j, k, n + k], [j, n + k, n + j], [2 * n, k, j], [2 * n + 1, n + j, n + k]]
    return V, np.array(F)


_TOOL = """
  <link name="palm"><collision><geometry><mesh filename="{d}/palm.stl"/></geometry></collision>
  </link>
  <joint name="tool0-palm" type="fixed"><parent link="tool0"/><child link="palm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="left_finger"><collision><origin xyz="0 0 0.035"/>
    <geometry><mesh filename="{d}/finger.stl"/></geometry></collision></link>
  <joint name="palm-left" type="fixed"><parent link="palm"/><child link="left_finger"/>
    <origin xyz="0.028 0 0.075" rpy="0 0 0"/></joint>
  <link name="right_finger"><collision><origin xyz="0 0 0.035"/>
    <geometry><mesh filename="{d}/finger.stl"/></geometry></collision></link>
  <joint name="palm-right" type="fixed"><parent link="palm"/><child link="right_finger"/>
    <origin xyz="-0.028 0 0.075" rpy="0 0 0"/></joint>
"""

TOOL_POINT = np.array([0.0, 0.0, 0.13])  # between the finger tips, in tool0, m


def ur5_gripper_robot(directory: str | Path | None = None) -> Robot:
    """example-robot-data's UR5 with the generated mesh gripper, group ``arm``."""
    d = Path(directory or tempfile.mkdtemp(prefix="hp_gripper_"))
    d.mkdir(parents=True, exist_ok=True)
    _write_stl(d / "palm.stl", *_cylinder(0.045, 0.075))
    _write_stl(d / "finger.stl", *_ellipsoid(0.011, 0.016, 0.036))
    xml = UR5_URDF.read_text().replace("</robot>", _TOOL.format(d=d) + "</robot>")
    path = d / "ur5_gripper.urdf"
    path.write_text(xml)
    raw = Robot.from_urdf(path)
    return Robot(
        raw.urdf_xml,
        raw.package_dirs,
        disabled_link_pairs=adjacent_link_pairs(raw),
        groups={"arm": list(ARM_JOINTS)},
        urdf_path=path,
    )


@dataclass(frozen=True)
class Problem:
    """One planning problem: scene, start and goal (rad) of group ``arm``, planner seed."""

    kind: str
    scene: Scene
    start: np.ndarray
    goal: np.ndarray
    seed: int


def cage_scene(rng: np.random.Generator) -> tuple[Scene, np.ndarray, float]:
    """Bars around a 0.36 m box in front of the robot; returns (scene, centre, half size)."""
    c = np.array([rng.uniform(0.45, 0.6), rng.uniform(-0.25, 0.25), rng.uniform(0.2, 0.45)])
    h, r = 0.18, 0.006
    objs: list[Primitive] = []
    corners = [(-h, -h), (-h, h), (h, -h), (h, h)]
    for i, (x, y) in enumerate(corners):
        objs.append(Cylinder.between(f"post{i}", c + [x, y, -h], c + [x, y, h], r))
    k = 0
    for z in (-h, 0.0, h):
        for (x0, y0), (x1, y1) in (
            (corners[0], corners[1]),
            (corners[1], corners[3]),
            (corners[3], corners[2]),
            (corners[2], corners[0]),
        ):
            objs.append(Cylinder.between(f"ring{k}", c + [x0, y0, z], c + [x1, y1, z], r))
            k += 1
    objs.append(Cylinder.between("top_x", c + [-h, 0, h], c + [h, 0, h], r))
    objs.append(Cylinder.between("top_y", c + [0, -h, h], c + [0, h, h], r))
    objs.append(Box("floor", (0.5, 0.5, 0.02), _T(c + [0, 0, -h - 0.011])))
    return Scene(tuple(objs)), c, h


def _T(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def shelf_scene(rng: np.random.Generator) -> tuple[Scene, np.ndarray, float]:
    """Two walls and three boards 0.25 m apart; returns (scene, centre of a bay, half size)."""
    c = np.array([rng.uniform(0.5, 0.65), rng.uniform(-0.3, 0.3), rng.uniform(0.1, 0.3)])
    w, d, gap = 0.5, 0.3, 0.25
    objs = []
    for i, z in enumerate((-gap / 2, gap / 2, 1.5 * gap)):
        objs.append(Box(f"board{i}", (d, w, 0.015), _T(c + [0, 0, z])))
    for i, y in enumerate((-w / 2, w / 2)):
        objs.append(Box(f"wall{i}", (d, 0.015, 2 * gap + 0.015), _T(c + [0, y, gap / 2])))
    objs.append(Box("back", (0.015, w, 2 * gap), _T(c + [d / 2, 0, gap / 2])))
    return Scene(tuple(objs)), c, 0.09


def make_problems(robot: Robot, kind: str, n: int, seed: int) -> list[Problem]:
    """``n`` seeded problems of one kind (``cage`` or ``shelf``) for ``ur5_gripper_robot``."""
    from harvest_plan.planning.planner import Planner

    rng = np.random.default_rng(seed)
    grp = robot.groups["arm"]
    out: list[Problem] = []
    planner = Planner(robot, fast=False)
    while len(out) < n:
        scene, c, h = (cage_scene if kind == "cage" else shelf_scene)(rng)
        planner.set_scene(scene)

        def draw(inside: bool, scene: Scene = scene, c: np.ndarray = c, h: float = h) -> np.ndarray:
            for _ in range(400):
                Q = rng.uniform(grp.lower, grp.upper, size=(256, grp.dof))
                keep = []
                for q in Q:
                    T = robot.frame_pose("tool0", robot.full_configuration(grp, q))
                    p = T[:3, :3] @ TOOL_POINT + T[:3, 3]
                    ins = bool(np.all(np.abs(p - c) < h - 0.03))
                    far = bool(np.any(np.abs(p - c) > h + 0.15))
                    keep.append(ins if inside else far)
                cand = Q[np.asarray(keep, dtype=bool)]
                if len(cand):
                    free = np.asarray(planner.is_free(np.atleast_2d(cand), collision="exact"))
                    if free.any():
                        return cand[int(np.argmax(free))]
            raise RuntimeError(f"no {'inside' if inside else 'outside'} configuration found")

        out.append(Problem(kind, scene, draw(False), draw(True), int(rng.integers(1 << 31))))
    return out
