"""URDFs the model cannot represent are refused at load, naming the link/joint and attribute."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from harvest_plan.exceptions import HarvestPlanError, InvalidInputError, RobotModelError
from harvest_plan.planning.planner import plan
from harvest_plan.robot.robot import Robot
from harvest_plan.robot.urdf_check import MAX_URDF_COLLISIONS, MAX_URDF_LINKS
from harvest_plan.scene.scene import Box, Scene

from ._urdf import LIMIT, chain, joint, link

BAD_GEOMETRY = [
    ('<box size="nan 0.1 0.1"/>', "size"),
    ('<box size="-1 0.1 0.1"/>', "size"),
    ('<box size="0.1 0.1"/>', "size"),
    ('<box size="0 0.1 0.1"/>', "size"),
    ('<box size="inf 0.1 0.1"/>', "size"),
    ('<sphere radius="abc"/>', "radius"),
    ('<sphere radius="0"/>', "radius"),
    ("<sphere/>", "radius"),
    ('<cylinder radius="0.1" length="nan"/>', "length"),
    ('<cylinder radius="-0.1" length="0.2"/>', "radius"),
    ('<mesh filename="x.stl" scale="nan nan nan"/>', "scale"),
    ('<mesh filename="x.stl" scale="0 0 0"/>', "scale"),
    ('<mesh filename="x.stl" scale="1 0 1"/>', "scale"),  # (a negative one mirrors: valid)
    ('<mesh scale="1 1 1"/>', "filename"),
]


@pytest.mark.parametrize(("geom", "attr"), BAD_GEOMETRY)
def test_bad_geometry_is_refused_naming_link_and_attribute(geom: str, attr: str) -> None:
    with pytest.raises(RobotModelError) as e:
        Robot(chain(2, geom))
    assert "link 'l0'" in str(e.value) and attr in str(e.value)


def test_empty_or_two_shape_geometry_is_refused() -> None:
    with pytest.raises(RobotModelError, match="exactly one"):
        Robot(chain(1, ""))
    with pytest.raises(RobotModelError, match="exactly one"):
        Robot(chain(1, '<box size="1 1 1"/><sphere radius="1"/>'))


@pytest.mark.parametrize(
    ("limit", "attr"),
    [
        ('<limit lower="nan" upper="1" velocity="1" effort="1"/>', "lower"),
        ('<limit lower="-1" upper="inf" velocity="1" effort="1"/>', "upper"),
        ('<limit lower="1" upper="-1" velocity="1" effort="1"/>', "lower"),
        ('<limit lower="-1" upper="1" velocity="-2" effort="1"/>', "velocity"),
        ('<limit lower="-1" upper="1" velocity="1" effort="-1"/>', "effort"),
        ('<limit lower="x" upper="1" velocity="1" effort="1"/>', "lower"),
        ("", "limit"),
        ('<limit lower="-1" upper="1" effort="1"/>', "velocity"),
        ('<limit lower="-1" upper="1" velocity="1"/>', "effort"),
    ],
)
def test_bad_limits_are_refused_naming_joint_and_attribute(limit: str, attr: str) -> None:
    with pytest.raises(RobotModelError) as e:
        Robot(chain(2, limit=limit))
    assert "joint 'j0'" in str(e.value) and attr in str(e.value)


def test_bad_origin_and_axis_are_refused() -> None:
    bad_origin = chain(1).replace('xyz="0 0 0.1"', 'xyz="0 nan 0.1"', 1)
    with pytest.raises(RobotModelError, match=r"joint 'j0' <origin> xyz"):
        Robot(bad_origin)
    zero_axis = chain(1).replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>')
    with pytest.raises(RobotModelError, match=r"joint 'j0' <axis> xyz has length 0; .*not zero"):
        Robot(zero_axis)


def test_a_link_with_two_parents_is_refused() -> None:
    # Pinocchio loaded this as joints [j1, j3, j3]: j2 vanished and c's geometry doubled.
    xml = (
        '<robot name="t">' + link("a") + link("b") + link("c")
        + joint("j1", "a", "b") + joint("j2", "b", "c") + joint("j3", "a", "c") + "</robot>"
    )  # fmt: skip
    with pytest.raises(RobotModelError, match=r"link 'c' has two parent joints \('j2' and 'j3'\)"):
        Robot(xml)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        (link("a") + link("a"), "link name 'a' is used twice"),
        (link("a") + link("b") + link("c") + joint("j", "a", "b") + joint("j", "b", "c"),
         "joint name 'j' is used twice"),
        (link("a") + link("b") + joint("j", "a", "b") + joint("k", "b", "a"), "loop"),
        (link("a") + link("b") + link("c") + joint("j", "a", "b") + joint("k", "c", "c"),
         "to itself"),
        (link("a") + link("b") + link("c") + joint("j", "b", "c") + joint("k", "c", "b"), "loop"),
        (link("a") + link("b") + link("c") + joint("j", "a", "b"), "no parent joint"),
        (link("a") + joint("j", "a", "ghost"), "names no link"),
        (link("a") + link("b") + joint("j", "a", "b", jtype="hinge"), "type"),
        ('<link/>', "no name"),
        ("", "no <link>"),
    ],
)  # fmt: skip
def test_tree_structure_is_checked(body: str, match: str) -> None:
    with pytest.raises(RobotModelError, match=match):
        Robot(f'<robot name="t">{body}</robot>')


def test_too_many_links_are_refused_before_pinocchio() -> None:
    with pytest.raises(RobotModelError, match=f"at most {MAX_URDF_LINKS} links"):
        Robot(chain(MAX_URDF_LINKS))  # MAX + 1 links
    assert Robot(chain(3)).model.nq == 3


def test_too_many_collision_objects_are_refused() -> None:
    box = '<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>'
    many = f'<link name="a">{box * 300}</link><link name="b">{box * 300}</link>'
    xml = f'<robot name="t">{many}{joint("j", "a", "b")}</robot>'
    with pytest.raises(
        RobotModelError, match=f"600 <collision> elements; at most {MAX_URDF_COLLISIONS}"
    ):
        Robot(xml)


def test_a_5000_link_chain_gives_an_error_not_a_crash(tmp_path: Path) -> None:
    """Pinocchio crashed (SIGSEGV) on this; now the loader refuses it with one error line."""
    urdf = tmp_path / "long.urdf"
    urdf.write_text(chain(5000))
    code = (
        "import sys\nfrom harvest_plan.robot.robot import Robot\n"
        "from harvest_plan.exceptions import RobotModelError\n"
        f"try:\n    Robot.from_urdf({str(urdf)!r})\n"
        "except RobotModelError as e:\n    print('refused:', e)\n    sys.exit(3)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert run.returncode == 3, run.stderr[-2000:]
    assert "5001 links" in run.stdout


def test_invalid_utf8_and_not_xml_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_bytes(chain(1).encode().replace(b'name="l0"', b'name="l\xff0"'))
    with pytest.raises(RobotModelError, match=r"not UTF-8.*byte"):
        Robot.from_urdf(bad)
    bad.write_text("<robot><link name='a'></robot>")
    with pytest.raises(RobotModelError, match="not valid XML"):
        Robot.from_urdf(bad)
    bad.write_text("<sdf/>")
    with pytest.raises(RobotModelError, match="root element must be <robot>"):
        Robot.from_urdf(bad)
    with pytest.raises(RobotModelError, match="cannot read URDF"):
        Robot.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(RobotModelError, match="must be a str"):
        Robot(b"<robot/>")  # type: ignore[arg-type]


def test_refused_geometry_would_have_been_dropped() -> None:
    """The repro: a NaN box used to load with *no* collision object (paths went through it)."""
    good = Robot(chain(1, '<box size="0.1 0.1 0.1"/>'))
    assert len(good.collision_model.geometryObjects) == 2
    with pytest.raises(RobotModelError):
        Robot(chain(1, '<box size="nan 0.1 0.1"/>'))


@given(
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not x > 0 or x != x),
        st.text(alphabet="abc-+e.", min_size=1, max_size=5),
    )
)
def test_any_non_positive_or_non_numeric_radius_is_refused(value: object) -> None:
    text = repr(value) if isinstance(value, float) else str(value)
    try:
        ok = float(text) > 0 and np.isfinite(float(text))
    except ValueError:
        ok = False
    if ok:  # a string such as "1e-1" that is a valid positive number
        return
    with pytest.raises(RobotModelError, match="radius"):
        Robot(chain(1, f'<sphere radius="{text}"/>'))


def test_primitive_only_urdf_plans_with_the_default_fast_model() -> None:
    """Issue 20 item 9: primitives stay exact in the fast model, so it exists without meshes."""
    robot = Robot(chain(3))
    wall = np.eye(4)
    wall[:3, 3] = (0.3, 0.0, 0.2)  # beside the chain, clear of start and goal
    scene = Scene((Box("wall", (0.02, 0.3, 0.1), wall),))
    res = plan(robot, "all", scene, np.zeros(3), np.array([-0.8, -0.3, -0.3]), seed=0)
    assert res.success and res.validated, res.message
    assert res.path.shape[1] == 3


def test_a_refused_urdf_is_a_harvest_plan_error() -> None:
    with pytest.raises(HarvestPlanError):
        Robot(chain(1, '<sphere radius="abc"/>'))


def test_a_bad_dual_arm_layout_is_refused_when_built() -> None:
    from harvest_plan.robot.urdf_builder import DualArmLayout, build_dual_arm_urdf

    with pytest.raises(RobotModelError, match=r"link 'body'.*size"):
        build_dual_arm_urdf(DualArmLayout(body_size_m=(0.8, float("nan"), 1.1)))
    with pytest.raises(RobotModelError, match=r"link 'upper_ee'.*radius"):
        build_dual_arm_urdf(DualArmLayout(ee_radius_m=-0.06))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_samples": 0}, "n_samples"),
        ({"n_samples": 10.5}, "n_samples"),
        ({"n_distance_samples": -1}, "n_distance_samples"),
        ({"never_margin_m": float("nan")}, "never_margin_m"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_collision_matrix_sampling_is_refused(kwargs: dict[str, object], field: str) -> None:
    from harvest_plan.exceptions import InvalidInputError
    from harvest_plan.robot.collision_matrix import compute_disabled_pairs

    with pytest.raises(InvalidInputError, match=field):
        compute_disabled_pairs(Robot(chain(2)), **kwargs)  # type: ignore[arg-type]


def test_bad_package_dirs_and_groups_are_refused() -> None:
    with pytest.raises(RobotModelError, match="package_dirs must be a list"):
        Robot(chain(1), package_dirs="/opt/share")  # type: ignore[arg-type]
    with pytest.raises(RobotModelError, match="group 'arm' must be a list of joint names"):
        Robot(chain(2), groups={"arm": "j0"})
    with pytest.raises(RobotModelError, match="no joint 'j9'"):
        Robot(chain(2), groups={"arm": ["j0", "j9"]})


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"", "the file is empty (0 bytes)"),
        (bytes(range(256)) * 2, "it is not a mesh file Assimp can read"),
    ],
)
def test_an_unreadable_mesh_names_the_link_and_file_in_plain_words(
    tmp_path: Path, content: bytes, why: str
) -> None:
    mesh = tmp_path / "part.stl"
    mesh.write_bytes(content)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(chain(2).replace('<box size="0.05 0.05 0.05"/>', '<mesh filename="part.stl"/>'))
    with pytest.raises(RobotModelError) as e:
        Robot.from_urdf(urdf)
    msg = str(e.value)
    assert f"links ['l0', 'l1', 'l2'] <collision> mesh {mesh} could not be read: {why}" in msg
    assert "assimp.cpp" not in msg and "in function" not in msg
    assert "assimp.cpp" in str(e.value.__cause__)  # Coal's own text is kept as the cause


def test_a_missing_mesh_names_the_link_and_the_folders_searched() -> None:
    xml = chain(1).replace('<box size="0.05 0.05 0.05"/>', '<mesh filename="package://no/a.stl"/>')
    with pytest.raises(RobotModelError) as e:
        Robot(xml, package_dirs=["/opt/none"])
    assert "links ['l0', 'l1'] <collision> mesh 'package://no/a.stl' was not found" in str(e.value)
    assert "['/opt/none']" in str(e.value)


def test_a_joint_without_range_loads_but_is_refused_in_a_planned_group() -> None:
    from harvest_plan.planning.planner import Planner

    robot = Robot(chain(2, limit='<limit lower="0" upper="0" velocity="1" effort="1"/>'), [])
    planner = Planner(robot, fast=False)
    with pytest.raises(InvalidInputError, match=r"\['j0', 'j1'\] of group 'all' have no range"):
        planner.plan("all", [0.0, 0.0], [0.0, 0.0], seed=0, collision="exact")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        # an axis whose length under- or overflows would load as a joint that never moves
        (('<axis xyz="0 1 0"/>', '<axis xyz="1e-200 0 0"/>'), r"<axis> xyz has length 1e-200"),
        (
            ('<axis xyz="0 1 0"/>', '<axis xyz="1e300 1e300 0"/>'),
            r"<axis> xyz has length 1.41e\+300",
        ),
        ((LIMIT, LIMIT.replace('lower="-1"', 'lower="-1e308"')), r"lower = -1e\+308 is beyond"),
        # numbers urdfdom does not read (it would drop the element)
        (('size="0.05 0.05 0.05"', 'size="0_05 0.05 0.05"'), "plain decimal numbers"),
        (('size="0.05 0.05 0.05"', 'size="０.05 0.05 0.05"'), "plain decimal numbers"),
        (('<box size="0.05 0.05 0.05"/>', '<capsule radius="0.05" length="0.1"/>'), "<capsule>"),
        (
            ('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><mimic joint="j1" multiplier="two"/>'),
            r"<mimic> multiplier must hold plain decimal",
        ),
    ],
)
def test_values_urdfdom_misreads_are_refused(edit: tuple[str, str], match: str) -> None:
    text = chain(2)
    assert edit[0] in text
    with pytest.raises(RobotModelError, match=match):
        Robot(text.replace(edit[0], edit[1], 1))


def test_xml_entities_and_deep_nesting_are_refused() -> None:
    text = chain(1).replace('size="0.05 0.05 0.05"', 'size="&s;"', 1)
    doc = '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY s "0.05 0.05 0.05">]>' + text
    with pytest.raises(RobotModelError, match="declares XML entities"):
        Robot(doc)
    deep = chain(1).replace("</robot>", "<x>" * 200 + "</x>" * 200 + "</robot>")
    with pytest.raises(RobotModelError, match="nests elements 201 deep"):
        Robot(deep)


def test_a_collision_urdfdom_drops_is_refused_not_lost() -> None:
    # a space after a scalar: Python's float reads it, urdfdom drops the <collision>
    text = chain(1).replace('<box size="0.05 0.05 0.05"/>', '<sphere radius="0.05 "/>')
    with pytest.raises(
        RobotModelError, match=r"link 'l0' has 1 <collision> element\(s\) but the model built 0"
    ):
        Robot(text)


def test_a_mesh_with_nan_vertices_is_refused_naming_link_and_file(tmp_path: Path) -> None:
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    text = chain(1).replace(
        '<box size="0.05 0.05 0.05"/>', f'<mesh filename="{tmp_path / "bad.obj"}"/>'
    )
    with pytest.raises(RobotModelError, match=r"link 'l0'.*bad\.obj\) has vertices that are NaN"):
        Robot(text)


def test_a_joint_named_like_its_link_does_not_confuse_frame_lookups() -> None:
    text = chain(1).replace('joint name="j0"', 'joint name="l1"')
    robot = Robot(text)
    T = robot.frame_pose("l1", robot.neutral())
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.1])


def test_a_robot_with_nothing_to_plan_is_a_clear_error() -> None:
    fixed = chain(1).replace('type="revolute"', 'type="fixed"')
    robot = Robot(fixed)
    with pytest.raises(InvalidInputError, match="group 'all' has no joint to plan"):
        plan(robot, "all", Scene(()), [], [], time_limit_s=0.1)
