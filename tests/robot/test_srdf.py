"""SRDF ``<group>`` elements as joint groups (harvest_plan/robot/srdf.py)."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from harvest_plan.exceptions import RobotModelError
from harvest_plan.robot.robot import Robot
from harvest_plan.robot.srdf import read_srdf_groups, srdf_group_names

LIMIT = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'
BOX = '<collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>'


def _urdf() -> str:
    """base -a- l1 -b- l2 -fixed- l3 -c- l4 -d- f1, with e mimicking d to f2."""
    links = "".join(f'<link name="{n}">{BOX}</link>' for n in ("base", "l1", "l2", "l3", "l4"))
    links += f'<link name="f1">{BOX}</link><link name="f2">{BOX}</link>'

    def j(name: str, parent: str, child: str, kind: str = "revolute", extra: str = "") -> str:
        return (
            f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>{LIMIT if kind != "fixed" else ""}'
            f"{extra}</joint>"
        )

    joints = (
        j("a", "base", "l1") + j("b", "l1", "l2") + j("fix", "l2", "l3", "fixed")
        + j("c", "l3", "l4") + j("d", "l4", "f1")
        + j("e", "l4", "f2", extra='<mimic joint="d"/>')
    )  # fmt: skip
    return f'<robot name="r">{links}{joints}</robot>'


SRDF = """<robot name="r">
  <group name="arm"><chain base_link="base" tip_link="l4"/></group>
  <group name="wrist"><link name="l4"/><joint name="b"/></group>
  <group name="hand"><joint name="d"/><joint name="e"/></group>
  <group name="arm_and_hand"><group name="arm"/><group name="hand"/></group>
</robot>"""


def test_each_element_kind_gives_its_joints_in_urdf_order(tmp_path: Path) -> None:
    (tmp_path / "r.srdf").write_text(SRDF)
    assert read_srdf_groups(tmp_path / "r.srdf", _urdf()) == {
        "arm": ["a", "b", "fix", "c"],
        "wrist": ["b", "c"],
        "hand": ["d", "e"],
        "arm_and_hand": ["a", "b", "fix", "c", "d", "e"],
    }


def test_a_robot_plans_the_srdf_groups_moving_joints(tmp_path: Path, caplog) -> None:
    (tmp_path / "r.urdf").write_text(_urdf())
    (tmp_path / "r.srdf").write_text(SRDF)
    with caplog.at_level(logging.INFO, logger="harvest_plan.robot.robot"):
        robot = Robot.from_urdf(tmp_path / "r.urdf", srdf_path=tmp_path / "r.srdf",
                                groups={"wrist": ["c"]})  # fmt: skip
    assert robot.groups["arm"].joint_names == ("a", "b", "c")  # the fixed joint dropped
    assert robot.groups["wrist"].joint_names == ("c",)  # the caller's group wins
    assert robot.groups["arm_and_hand"].joint_names == ("a", "b", "c")  # the driver d left out
    assert "hand" not in robot.groups  # only a mimic driver and its follower
    text = caplog.text
    assert "SRDF group 'hand' has no joint a planner can move" in text
    assert "SRDF group 'arm_and_hand': mimic joints and drivers ['d', 'e'] are left out" in text


@pytest.mark.parametrize(
    ("group", "match"),
    [
        ('<group name="g"><joint name="zz"/></group>', "group 'g' names no joint 'zz'"),
        ('<group name="g"><link name="zz"/></group>', "group 'g' names no link 'zz'"),
        ('<group name="g"><group name="zz"/></group>', "group 'g' names no group 'zz'"),
        ('<group name="g"><group name="g"/></group>', "group 'g' contains itself"),
        (
            '<group name="g"><chain base_link="l4" tip_link="l1"/></group>',
            "chain tip 'l1' is not below its base 'l4'",
        ),
        (
            '<group name="g"><chain base_link="bse" tip_link="l1"/></group>',
            "chain base_link 'bse' is not a link of the URDF",
        ),
    ],
)
def test_a_group_naming_what_is_not_there_is_refused(tmp_path: Path, group, match) -> None:
    (tmp_path / "r.srdf").write_text(f'<robot name="r">{group}</robot>')
    with pytest.raises(RobotModelError, match=match):
        read_srdf_groups(tmp_path / "r.srdf", _urdf())


def test_a_robot_leaves_a_group_naming_what_is_not_there_out_and_refuses_it_by_name(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    # example-robot-data's baxter SRDF: group 'whole_body' names 'baxter/head_pan', which its
    # URDF lacks; the robot and its other groups must still load
    (tmp_path / "r.urdf").write_text(_urdf())
    (tmp_path / "r.srdf").write_text(
        '<robot name="r"><group name="arm"><joint name="a"/><joint name="b"/></group>'
        '<group name="body"><joint name="a"/><joint name="ghost/pan"/></group>'
        '<group name="both"><group name="arm"/><group name="body"/></group></robot>'
    )
    with caplog.at_level(logging.WARNING, logger="harvest_plan.robot"):
        robot = Robot.from_urdf(tmp_path / "r.urdf", srdf_path=tmp_path / "r.srdf")
    assert robot.groups["arm"].joint_names == ("a", "b")
    assert "body" not in robot.groups and "both" not in robot.groups
    assert "SRDF group 'body' is not loaded" in caplog.text and "'ghost/pan'" in caplog.text
    for name in ("body", "both"):  # 'both' contains the broken group
        with pytest.raises(RobotModelError, match=f"SRDF group '{name}' was not loaded: .*"
                           "names no joint 'ghost/pan'"):  # fmt: skip
            robot.group(name)
    with pytest.raises(RobotModelError, match="unknown joint group 'nope'"):
        robot.group("nope")


def test_group_names_in_file_order(tmp_path: Path) -> None:
    (tmp_path / "r.srdf").write_text(SRDF)
    assert srdf_group_names(tmp_path / "r.srdf") == ("arm", "wrist", "hand", "arm_and_hand")
    with pytest.raises(RobotModelError, match="cannot read SRDF"):
        srdf_group_names(tmp_path / "missing.srdf")


def test_a_group_naming_the_srdf_virtual_joint_skips_it(tmp_path: Path) -> None:
    # MoveIt's usual form: the group lists the world-to-root joint the SRDF declares
    (tmp_path / "r.srdf").write_text(
        '<robot name="r"><virtual_joint name="world_joint" type="fixed" parent_frame="world" '
        'child_link="base"/><group name="g"><joint name="world_joint"/><joint name="a"/>'
        "</group></robot>"
    )
    assert read_srdf_groups(tmp_path / "r.srdf", _urdf()) == {"g": ["a"]}
