"""The core's compiled forward kinematics (src/cpp/chain_kinematics.hpp) against Pinocchio's."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan import _core
from harvest_plan.planning.planner import Planner
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.orchard import generate_orchard

# Every joint kind the compiled kinematics takes (revolute and prismatic about each axis of
# the joint frame; Pinocchio's RX, RY, RZ, PX, PY, PZ) with rotated fixed placements, and a
# branch (two children of one link), so the table must follow parents, not the joint order.
_KINDS_URDF = """<robot name="kinds">
  <link name="base"/>
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="e"/>
  <link name="f"/><link name="g"/>
  <joint name="rz" type="revolute">
    <parent link="base"/><child link="a"/><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.7"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="rx" type="revolute">
    <parent link="a"/><child link="b"/><origin xyz="0 0.4 0.05" rpy="-1.1 0.4 0.2"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="py" type="prismatic">
    <parent link="b"/><child link="c"/><origin xyz="0.2 0 0" rpy="0 0.5 0"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="px" type="prismatic">
    <parent link="c"/><child link="d"/><origin xyz="0 0 0.1" rpy="0.2 0.1 -0.3"/>
    <axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="pz" type="prismatic">
    <parent link="d"/><child link="e"/><origin xyz="0.05 0 0" rpy="0 0 0.4"/>
    <axis xyz="0 0 1"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="branch_ry" type="revolute">
    <parent link="a"/><child link="f"/><origin xyz="-0.3 0 0.2" rpy="0.9 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="branch_rz" type="revolute">
    <parent link="f"/><child link="g"/><origin xyz="0 0 0.25" rpy="0 0 1.2"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>"""

# Joints the table does not take: about an unaligned axis, continuous (q = (cos, sin)), planar.
_OTHER_URDFS = {
    "unaligned": """<robot name="u"><link name="base"/><link name="a"/>
  <joint name="tilted" type="revolute"><parent link="base"/><child link="a"/>
    <axis xyz="0.3 0.5 0.8"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>""",
    "continuous": """<robot name="c"><link name="base"/><link name="a"/>
  <joint name="spin" type="continuous"><parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/></joint>
</robot>""",
}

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
    """Random q of the kinds robot: angles in ±3 rad, prismatic joints in ±0.5 m, at the q
    indices of Pinocchio's own model."""
    model = pin.buildModelFromXML(_KINDS_URDF)
    q = np.zeros((n, model.nq))
    for j in range(1, model.njoints):
        iq = model.joints[j].idx_q
        prismatic = model.joints[j].shortname().startswith("JointModelP")
        q[:, iq] = rng.uniform(-0.5, 0.5, n) if prismatic else rng.uniform(-3, 3, n)
    return q


def test_every_frame_axis_joint_gives_pinocchios_placements_bit_for_bit():
    world = _world(_KINDS_URDF)
    assert world.compiled_kinematics
    kinds = sorted(j.shortname() for j in pin.buildModelFromXML(_KINDS_URDF).joints[1:])
    assert kinds == [
        "JointModelPX",
        "JointModelPY",
        "JointModelPZ",
        "JointModelRX",
        "JointModelRY",
        "JointModelRZ",
        "JointModelRZ",
    ]
    rng = np.random.default_rng(3)
    for q in _kinds_configurations(300, rng):
        compiled = world.joint_placements(q, compiled=True)
        assert compiled.shape == (7, 16)
        assert np.array_equal(compiled, world.joint_placements(q, compiled=False))
    # Not vacuous: the placements do depend on q (each joint moves its child somewhere else).
    q0, q1 = _kinds_configurations(2, rng)
    moved = np.abs(world.joint_placements(q0) - world.joint_placements(q1))
    assert (moved.max(axis=1) > 1e-3).all()


def test_dual_arm_placements_match_pinocchio():
    robot = DualArmRobot.default()
    world = Planner(robot).world
    assert world.compiled_kinematics
    lo, hi = np.asarray(robot.model.lowerPositionLimit), np.asarray(robot.model.upperPositionLimit)
    rng = np.random.default_rng(0)
    for q in rng.uniform(lo, hi, size=(500, robot.model.nq)):
        compiled = world.joint_placements(q, compiled=True)
        assert np.array_equal(compiled, world.joint_placements(q, compiled=False))


@pytest.mark.parametrize("kind", sorted(_OTHER_URDFS))
def test_other_joint_kinds_use_pinocchio(kind):
    world = _world(_OTHER_URDFS[kind])
    assert not world.compiled_kinematics
    q = np.zeros(world.nq)
    q[0] = 1.0  # continuous: q = (cos, sin) = (1, 0)
    with pytest.raises(ValueError, match="not compiled"):
        world.joint_placements(q, compiled=True)
    assert world.joint_placements(q, compiled=False).shape == (1, 16)


def test_planar_joint_uses_pinocchio():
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
