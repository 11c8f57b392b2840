"""The fast model's joint tables (src/cpp/joint_table.hpp, pair_tables.cpp): a mesh-checked pair
whose relative pose depends on one or two revolute joints is decided by a bit per cell of those
joints' grid, set only where the pair is proven apart everywhere in the cell."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from harvest_plan.planning.planner import Planner


def _collides(gm, gd, a: int, b: int) -> bool:
    req = coal.CollisionRequest()
    req.enable_contact = True  # as the core asks a mesh against a shape (NarrowTest::mesh_shape)
    res = coal.CollisionResult()
    Ta = coal.Transform3s(gd.oMg[a].rotation, gd.oMg[a].translation)
    Tb = coal.Transform3s(gd.oMg[b].rotation, gd.oMg[b].translation)
    ga, gb = gm.geometryObjects[a].geometry, gm.geometryObjects[b].geometry
    return coal.collide(ga, Ta, gb, Tb, req, res) > 0


class _Pair:
    """Pair (ia, ib) of the robot's exact geometry, placed with joints iq at x, the others at
    the neutral configuration."""

    def __init__(self, robot, gm, gd, data, ia: int, ib: int, iq: list[int]) -> None:
        self.robot, self.gm, self.gd, self.data = robot, gm, gd, data
        self.ia, self.ib, self.iq = ia, ib, iq
        self.q0 = pin.neutral(robot.model)

    def place(self, x: np.ndarray) -> np.ndarray:
        q = self.q0.copy()
        q[self.iq] = x
        pin.updateGeometryPlacements(self.robot.model, self.data, self.gm, self.gd, q)
        return q

    def hits(self, x: np.ndarray) -> bool:
        self.place(x)
        return _collides(self.gm, self.gd, self.ia, self.ib)


def test_the_dual_arm_tables_cover_its_forearm_and_wrist_pairs(dual_arm):
    planner = Planner(dual_arm)
    tables = {
        (a, b): (joints, cells, n_set) for a, b, joints, cells, n_set in planner.world.joint_tables
    }
    # The ee is a cylinder on the wrist-3 axis: wrist 3 turns it into itself, so its table with
    # the forearm has two joints, not three.
    for arm in ("upper", "lower"):
        joints, cells, n_set = tables[(f"{arm}_forearm_link_0", f"{arm}_ee_0")]
        assert joints == [f"{arm}_wrist_1_joint", f"{arm}_wrist_2_joint"]
        assert cells > 10000 and 0.5 < n_set / cells < 1.0
    joints, cells, n_set = tables[("upper_forearm_link_0", "upper_wrist_2_link_0")]
    assert joints == ["upper_wrist_1_joint", "upper_wrist_2_joint"]
    assert n_set / cells > 0.8
    # The wrist-3 mesh is not a solid of revolution: no table of three joints is made.
    assert ("upper_forearm_link_0", "upper_wrist_3_link_0") not in tables
    # Outside the grid (NaN) a table proves nothing; a pair without one says so.
    q = pin.neutral(dual_arm.model)
    q[dual_arm.model.joints[dual_arm.model.getJointId("upper_wrist_1_joint")].idx_q] = np.nan
    assert (
        planner.world.joint_table_apart("upper_forearm_link_0", "upper_wrist_2_link_0", q) is False
    )
    assert planner.world.joint_table_apart("upper_forearm_link_0", "lower_ee_0", q) is None
    # Outside the joint's range a full-turn grid is not wrapped either (1e12 rad would wrap
    # with an error larger than the cells' margin).
    q[dual_arm.model.joints[dual_arm.model.getJointId("upper_wrist_1_joint")].idx_q] = 1e12
    assert (
        planner.world.joint_table_apart("upper_forearm_link_0", "upper_wrist_2_link_0", q) is False
    )


@pytest.mark.parametrize("robot_name", ["dual_arm", "ur5_gripper"])
def test_a_table_never_calls_a_colliding_pair_apart(robot_name, dual_arm, tmp_path):
    """Every table against Coal's mesh test: uniform states over the table's joints, and states
    bisected onto the contact boundary (the cells a loose bound would get wrong)."""
    if robot_name == "dual_arm":
        robot = dual_arm
    else:
        from benchmarks.throughput_scenes import ur5_gripper_robot

        robot = ur5_gripper_robot(tmp_path / "gripper")
    planner = Planner(robot)
    tables = planner.world.joint_tables
    assert tables
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    data = robot.model.createData()
    names = [g.name for g in gm.geometryObjects]
    rng = np.random.default_rng(3)
    n_apart = n_near = 0
    for a, b, joints, _, _ in tables:
        ia, ib = names.index(a), names.index(b)
        iq = [robot.model.joints[robot.model.getJointId(j)].idx_q for j in joints]
        lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        pair = _Pair(robot, gm, gd, data, ia, ib, iq)
        hits = pair.hits
        X = rng.uniform(np.maximum(lo[iq], -7.0), np.minimum(hi[iq], 7.0), size=(400, len(iq)))
        colliding = [x for x in X if hits(x)]
        free = [x for x in X if not hits(x)]
        samples = list(X)
        # Bisect between a colliding and a free state to land within ~1e-6 rad of contact.
        for k in range(min(len(colliding), len(free), 60)):
            c, f = colliding[k], free[k]
            for _ in range(30):
                m = 0.5 * (c + f)
                c, f = (m, f) if hits(m) else (c, m)
            samples += [c, f]
            n_near += 1
        for x in samples:
            q = pair.place(x)
            apart = planner.world.joint_table_apart(a, b, q)
            assert apart is not None
            if apart:
                n_apart += 1
                assert not _collides(gm, gd, ia, ib), (a, b, x)
    assert n_near > 20 and n_apart > 100


def _tables_in_a_child(cache: Path) -> str:
    code = (
        "from harvest_plan.planning.planner import Planner\n"
        "from benchmarks.throughput_scenes import ur5_gripper_robot\n"
        f"p = Planner(ur5_gripper_robot({str(cache / 'gripper')!r}))\n"
        "print(sorted(p.world.joint_tables))\n"
    )
    env = dict(os.environ, HARVEST_PLAN_CACHE_DIR=str(cache))
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    return out.stdout


def test_tables_are_saved_and_a_corrupt_file_is_built_again(tmp_path):
    first = _tables_in_a_child(tmp_path)
    files = sorted((tmp_path / "sphere_trees").glob("joint_table_v*.bin"))
    assert files and "wrist" in first
    saved = {f: f.read_bytes() for f in files}
    assert _tables_in_a_child(tmp_path) == first  # loaded
    for f in files:  # flip one byte of every table: the checksum refuses them
        b = bytearray(saved[f])
        b[len(b) // 2] ^= 0xFF
        f.write_bytes(bytes(b))
    assert _tables_in_a_child(tmp_path) == first  # built again, the same
    assert {f: f.read_bytes() for f in files} == saved  # and written again
