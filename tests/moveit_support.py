"""A two-joint robot and MoveIt request text shared by the MoveIt-file tests."""

from __future__ import annotations

#: Two revolute joints (limits ±1 rad), a 0.2 m box on each moving link.
TWO_JOINT_URDF = (
    '<robot name="two"><link name="l0"/>'
    '<link name="l1"><collision><geometry><box size="0.05 0.05 0.2"/></geometry></collision></link>'
    '<link name="l2"><collision><geometry><box size="0.05 0.05 0.2"/></geometry></collision></link>'
    '<joint name="j0" type="revolute"><parent link="l0"/><child link="l1"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    '<joint name="j1" type="revolute"><parent link="l1"/><child link="l2"/>'
    '<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
)


def two_joint_request(
    start: tuple[float, float] = (0.0, 0.0), goal: tuple[float, float] = (0.5, 0.5), extra: str = ""
) -> str:
    """A MoveIt request YAML from ``start`` to the joint goal ``goal`` (rad), plus ``extra``."""
    return (
        f"start_state:\n  joint_state:\n    name: [j0, j1]\n    position: {list(start)}\n"
        "goal_constraints:\n  - joint_constraints:\n"
        f"      - {{joint_name: j0, position: {goal[0]}}}\n"
        f"      - {{joint_name: j1, position: {goal[1]}}}\n" + extra
    )
