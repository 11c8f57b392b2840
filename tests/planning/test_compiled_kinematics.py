"""The core's compiled forward kinematics (src/cpp/chain_kinematics.hpp) against Pinocchio's."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan import _core
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.orchard import generate_orchard

# Every joint kind the compiled kinematics takes: revolute about a principal axis and about an
# unaligned one, continuous (Pinocchio's unbounded revolute, q = (cos, sin)), prismatic along
# a principal and an unaligned axis; rotated fixed placements; a branch (two children of one
# link), so the table must follow parents and not the joint order alone.
_KINDS_URDF = """<robot name="kinds">
  <link name="base"/>
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="e"/>
  <link name="f"/><link name="g"/>
  <joint name="rz" type="revolute">
    <parent link="base"/><child link="a"/><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.7"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="tilted" type="revolute">
    <parent link="a"/><child link="b"/><origin xyz="0 0.4 0.05" rpy="-1.1 0.4 0.2"/>
    <axis xyz="0.3 0.5 0.8"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="spin" type="continuous">
    <parent link="b"/><child link="c"/><origin xyz="0.2 0 0" rpy="0 0.5 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="c"/><child link="d"/><origin xyz="0 0 0.1" rpy="0.2 0.1 -0.3"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="slide_tilted" type="prismatic">
    <parent link="d"/><child link="e"/><origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0.6 0 0.8"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="branch_x" type="revolute">
    <parent link="a"/><child link="f"/><origin xyz="-0.3 0 0.2" rpy="0.9 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="branch_y" type="revolute">
    <parent link="f"/><child link="g"/><origin xyz="0 0 0.25" rpy="0 0 1.2"/>
    <axis xyz="0 -1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>"""

_PLANAR_URDF = """<robot name="planar">
  <link name="base"/><link name="cart"/><link name="arm"/>
  <joint name="floor" type="planar">
    <parent link="base"/><child link="cart"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="cart"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>"""


def _world(urdf: str) -> _core.World:
    return _core.World(urdf, [], [], [], [], np.zeros((0, 4, 4)), np.zeros(0), np.zeros(0))


def _kinds_configurations(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random q of the kinds robot: angles in ±3 rad, continuous joints as (cos, sin),
    prismatic joints in ±0.5 m, at the q indices of Pinocchio's own model."""
    model = pin.buildModelFromXML(_KINDS_URDF)
    q = np.zeros((n, model.nq))
    for j in range(1, model.njoints):
        jm, iq = model.joints[j], model.joints[j].idx_q
        kind = jm.shortname()
        if jm.nq == 2:  # continuous
            theta = rng.uniform(-np.pi, np.pi, n)
            q[:, iq], q[:, iq + 1] = np.cos(theta), np.sin(theta)
        elif kind.startswith("JointModelP"):
            q[:, iq] = rng.uniform(-0.5, 0.5, n)
        else:
            q[:, iq] = rng.uniform(-3, 3, n)
    return q


def test_every_one_axis_joint_kind_matches_pinocchio():
    world = _world(_KINDS_URDF)
    assert world.compiled_kinematics
    kinds = sorted(j.shortname() for j in pin.buildModelFromXML(_KINDS_URDF).joints[1:])
    assert kinds == [
        "JointModelPY",
        "JointModelPrismaticUnaligned",
        "JointModelRUBX",
        "JointModelRX",
        "JointModelRZ",
        "JointModelRevoluteUnaligned",
        "JointModelRevoluteUnaligned",
    ]  # every kind the table takes (Pinocchio reads the axis "0 -1 0" as unaligned)
    rng = np.random.default_rng(3)
    worst = 0.0
    for q in _kinds_configurations(300, rng):
        compiled = world.joint_placements(q, compiled=True)
        reference = world.joint_placements(q, compiled=False)
        assert compiled.shape == (7, 16)
        worst = max(worst, float(np.abs(compiled - reference).max()))
    assert worst < 1e-12
    # Not vacuous: the placements do depend on q (each joint moves its child somewhere else).
    q0, q1 = _kinds_configurations(2, rng)
    moved = np.abs(world.joint_placements(q0) - world.joint_placements(q1)).reshape(7, 16)
    assert (moved.max(axis=1) > 1e-3).all()


def test_dual_arm_placements_match_pinocchio():
    robot = DualArmRobot.default()
    world = Planner(robot).world
    assert world.compiled_kinematics
    lo, hi = np.asarray(robot.model.lowerPositionLimit), np.asarray(robot.model.upperPositionLimit)
    rng = np.random.default_rng(0)
    for q in rng.uniform(lo, hi, size=(200, robot.model.nq)):
        d = world.joint_placements(q, compiled=True) - world.joint_placements(q, compiled=False)
        assert np.abs(d).max() < 1e-12


def test_other_joint_kinds_use_pinocchio():
    world = _world(_PLANAR_URDF)
    assert not world.compiled_kinematics
    q = np.zeros(world.nq)
    q[2] = 1.0  # planar q = (x, y, cos, sin)
    with pytest.raises(ValueError, match="not compiled"):
        world.joint_placements(q, compiled=True)
    assert world.joint_placements(q, compiled=False).shape == (2, 16)


def test_verdicts_are_the_same_with_either_kinematics():
    """Whole robot and one arm (the restricted checker keeps the still arm's placements from
    its first check): compiled and Pinocchio kinematics give the same verdicts."""
    robot = DualArmRobot.default()
    planner = Planner(robot)
    handle = planner._make_handle(generate_orchard(n_fruits=30, seed=2).to_scene())
    lo, hi = planner._limits()
    rng = np.random.default_rng(5)
    Q = rng.uniform(lo, hi, size=(3000, robot.model.nq))
    upper = [int(i) for i in robot.groups["upper"].q_indices]
    Qr = Q.copy()
    others = [i for i in range(robot.model.nq) if i not in upper]
    Qr[:, others] = robot.neutral()[others]  # rows of a restricted checker share the rest
    for model, method in (("fast", "culled"), ("exact", "broad")):
        for rows, moving in ((Q, []), (Qr, upper)):
            rows = np.ascontiguousarray(rows)
            on, _ = planner.world.time_checks(rows, model, method, handle, moving=moving)
            off, _ = planner.world.time_checks(
                rows, model, method, handle, moving=moving, compiled_kinematics=False
            )
            on, off = np.asarray(on), np.asarray(off)
            assert 0.02 < on.mean() < 0.98  # both verdicts occur
            assert (on == off).all(), (model, len(moving))
