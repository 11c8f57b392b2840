"""MoveIt's plain-text scene geometry (``.scene``): both format versions, round trips, bad input."""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan.exceptions import SceneError
from harvest_plan.scene.moveit_io import load_moveit_scene, save_moveit_scene
from harvest_plan.scene.moveit_text import scene_from_moveit_text, scene_to_moveit_text
from harvest_plan.scene.scene import Box, Capsule, Cylinder, Mesh, Scene, Sphere

# The newer format, as MoveIt's saveGeometryToStream writes it: a table of two shapes in an
# object turned 90 degrees about z, a subframe and a colour, then a sphere and a mesh.
NEWER = """kitchen
* table
0 0.5 0.7
0 0 0.7071067811865476 0.7071067811865476
2
box
1.2 0.8 0.04
0 0 0
0 0 0 1
0 0 0 0
cylinder
0.05 0.7
0.5 0.3 -0.35
0 0 0 1
0.5 0.5 0.5 1
1
handle
0.1 0 0
0 0 0 1
* ball
1 2 3
0 0 0 1
1
sphere
0.1
0 0 0
0 0 0 1
0 0 0 0
0
* tri
0 0 0
0 0 0 1
1
mesh
3 1
0 0 0
1 0 0
0 1 0
0 1 2
0 0 1
0 0 0 1
0 0 0 0
0
.
"""

# The older format (no object pose, no subframes): shape poses are in world.
OLDER = """old
* post
1
cylinder
0.02 1.5
0.3 -0.2 0.75
0 0 0 1
0 0 0 0
* wall
1
box
0.1 2 1
1 0 .5
0 0 0 1
0 0 0 0
.
"""


def _rot_z(deg: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(0.0, 0.0, np.radians(deg))


def test_the_newer_format_places_every_shape_in_its_object():
    scene = scene_from_moveit_text(NEWER)
    assert scene.names == ["table/0", "table/1", "ball", "tri"]
    board, leg, ball, tri = scene.objects
    assert isinstance(board, Box) and board.size_m == (1.2, 0.8, 0.04)
    np.testing.assert_allclose(board.position, [0.0, 0.5, 0.7], atol=1e-12)
    np.testing.assert_allclose(board.pose[:3, :3], _rot_z(90), atol=1e-12)
    # MoveIt's text order for a cylinder is radius, then length (the message's is the reverse).
    assert isinstance(leg, Cylinder) and (leg.radius_m, leg.length_m) == (0.05, 0.7)
    # (0.5, 0.3, -0.35) in the object frame, turned 90 degrees about z: (-0.3, 0.5, -0.35).
    np.testing.assert_allclose(leg.position, [-0.3, 1.0, 0.35], atol=1e-12)
    assert isinstance(ball, Sphere) and ball.radius_m == 0.1
    np.testing.assert_allclose(ball.position, [1.0, 2.0, 3.0])
    assert isinstance(tri, Mesh) and tri.triangles.tolist() == [[0, 1, 2]]
    np.testing.assert_allclose(tri.position, [0.0, 0.0, 1.0])


def test_the_older_format_reads_shape_poses_in_world():
    scene = scene_from_moveit_text(OLDER)
    post, wall = scene.objects
    assert (post.name, wall.name) == ("post", "wall")
    assert isinstance(post, Cylinder) and (post.radius_m, post.length_m) == (0.02, 1.5)
    np.testing.assert_allclose(post.position, [0.3, -0.2, 0.75])
    np.testing.assert_allclose(wall.position, [1.0, 0.0, 0.5])


def test_a_scene_file_reads_as_the_same_scene_as_its_yaml_message(tmp_path):
    path = tmp_path / "kitchen.scene"
    path.write_text(NEWER)
    from_text = load_moveit_scene(path)
    save_moveit_scene(from_text, tmp_path / "kitchen.yaml")
    from_yaml = load_moveit_scene(tmp_path / "kitchen.yaml")
    assert from_yaml.names == from_text.names
    for a, b in zip(from_text.objects, from_yaml.objects, strict=True):
        assert type(a) is type(b) and a._dims() == b._dims()
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)


def test_every_primitive_round_trips_through_a_scene_file(tmp_path):
    T = np.eye(4)
    T[:3, :3] = _rot_z(30) @ pin.rpy.rpyToMatrix(0.2, -0.4, 0.0)
    T[:3, 3] = [0.3, -1.25, 2.0]
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    F = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])
    scene = Scene(
        (
            Box("crate", (0.4, 0.3, 0.2), T),
            Sphere("melon", 0.123456789, T),
            Cylinder("pipe", radius_m=0.05, length_m=1.5, pose=T),
            Mesh("wedge", V * 0.1, F, T),
            Capsule("rod", radius_m=0.02, length_m=0.4, pose=T),
        )
    )
    path = tmp_path / "all.scene"
    save_moveit_scene(scene, path)
    back = load_moveit_scene(path)
    # A capsule has no MoveIt shape: it is written as a cylinder and its two end spheres.
    assert back.names == ["crate", "melon", "pipe", "wedge", "rod/0", "rod/1", "rod/2"]
    for a, b in zip(scene.objects[:4], back.objects[:4], strict=True):
        assert type(a) is type(b) and a._dims() == b._dims()
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)
    np.testing.assert_array_equal(back.get("wedge").vertices_m, V * 0.1)
    rod_axis = T[:3, 2]
    np.testing.assert_allclose(back.get("rod/1").position, T[:3, 3] - 0.2 * rod_axis, atol=1e-12)
    np.testing.assert_allclose(back.get("rod/2").position, T[:3, 3] + 0.2 * rod_axis, atol=1e-12)


def test_an_id_read_again_replaces_the_object_or_moves_it_when_it_has_no_shapes():
    text = NEWER.replace(
        "\n.\n",
        "\n* ball\n0 0 0\n0 0 0 1\n1\nsphere\n0.2\n0 0 0\n0 0 0 1\n0 0 0 0\n0\n"
        "* tri\n5 0 0\n0 0 0 1\n0\n0\n.\n",
    )
    scene = scene_from_moveit_text(text)
    assert scene.names == ["table/0", "table/1", "tri", "ball"]
    assert scene.get("ball").radius_m == 0.2
    np.testing.assert_allclose(scene.get("tri").position, [5.0, 0.0, 1.0])


def test_text_after_the_end_marker_is_ignored_with_a_warning(caplog):
    with caplog.at_level(logging.WARNING):
        scene = scene_from_moveit_text(OLDER + "* extra\n1\nsphere\n1\n")
    assert scene.names == ["post", "wall"]
    assert "after the end marker" in caplog.text


def _swap(old: str, new: str, text: str = NEWER) -> str:
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty scene file"),
        ("* table\n0 0 0\n0 0 0 1\n0\n0\n.\n", "line 1 must be the scene's name"),
        (NEWER[: NEWER.rindex(".")], "the file ends where an object"),
        (_swap("1.2 0.8 0.04", "1.2 nan 0.04"), "line 7: .*value 2 of 3 is 'nan'"),
        (_swap("1.2 0.8 0.04", "1.2 1e999 0.04"), "line 7: .*not a finite decimal"),
        (_swap("1.2 0.8 0.04", "1.2 0.8 0,04"), "line 7: .*'0,04'"),
        (_swap("1.2 0.8 0.04", "1.2 0.8 1e300"), "line 7: .*'1e300', beyond"),
        (_swap("\n2\nbox", "\n-2\nbox"), "line 5: the shape count .* whole number"),
        (_swap("\n2\nbox", "\n2.0\nbox"), "line 5: the shape count .* whole number"),
        (_swap("\nbox\n", "\nBOX\n"), "line 6: .*unknown shape type 'BOX'"),
        (_swap("\nbox\n1.2 0.8 0.04", "\ncone\n0.1 0.4"), "line 6: .*cones are not supported"),
        (_swap("\nbox\n1.2 0.8 0.04", "\nplane\n0 0 1 0"), "line 6: .*planes are not supported"),
        (_swap("sphere\n0.1", "sphere\n-0.1"), "line 24: the sphere: object 'ball'.*radius"),
        (_swap("0 1 2\n", "0 1 3\n"), "line 34: the mesh: object 'tri'.*index 3"),
        (_swap("3 1\n", "3 2\n"), "the file ends where the colour .* of the mesh"),
        (_swap("0 0 0.7071067811865476 0.7071067811865476", "0 0 1 1"), "line 4: .*norm 1.414"),
        (_swap("* ball", "*"), "line 20: an object without an id"),
        (_swap("* ball", "+ ball"), "line 20: expected an object .* got '\\+'"),
        (_swap("* ball", "* table/0"), "duplicate object name 'table/0'"),
    ],
)
def test_bad_scene_text_names_its_line(text, match):
    with pytest.raises(SceneError, match=match):
        scene_from_moveit_text(text, source="bad.scene")


def test_a_missing_scene_file_and_a_folder_are_named(tmp_path):
    with pytest.raises(SceneError, match="cannot read planning scene .*nope.scene"):
        load_moveit_scene(tmp_path / "nope.scene")
    (tmp_path / "dir.scene").mkdir()
    with pytest.raises(SceneError, match="is a folder"):
        load_moveit_scene(tmp_path / "dir.scene")


def test_the_writer_refuses_what_the_format_cannot_hold(tmp_path):
    box = Box("crate", (0.4, 0.3, 0.2))
    with pytest.raises(SceneError, match="cannot hold; save it as YAML"):
        scene_to_moveit_text(Scene((box,), frozenset({("crate", "tool0")})))
    with pytest.raises(SceneError, match="would not read back"):
        scene_to_moveit_text(Scene((Box("crate ", (0.4, 0.3, 0.2)),)))
    with pytest.raises(SceneError, match="YAML dialect"):
        save_moveit_scene(Scene((box,)), tmp_path / "x.scene", dialect="robowflex")
    assert not (tmp_path / "x.scene").exists()
