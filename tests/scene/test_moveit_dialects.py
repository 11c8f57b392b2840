"""MoveIt scene input in both dialects (ROS mappings, robowflex lists) and its bad-input edges."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from harvest_plan._validation import MAX_MESSAGE_CHARS
from harvest_plan.exceptions import HarvestPlanError, SceneError
from harvest_plan.scene.moveit_io import load_moveit_scene, robot_frames, scene_from_moveit_dict
from harvest_plan.scene.scene import ANY_LINK, Box, Cylinder, Scene
from harvest_plan.scene.yaml_input import parse_yaml_documents

DATA = Path(__file__).resolve().parents[1] / "data"


def test_robowflex_file_loads_with_lists_and_mixed_mappings():
    scene = load_moveit_scene(DATA / "robowflex_scene.yaml")
    assert scene.names == ["Cube1", "board"]
    cube = scene.get("Cube1")
    assert isinstance(cube, Box) and cube.size_m == (0.07, 0.07, 0.07)
    np.testing.assert_allclose(cube.position, [0.8, 0.0, 0.52])
    board = scene.get("board")
    assert isinstance(board, Cylinder) and (board.length_m, board.radius_m) == (0.5, 0.02)
    # shelf_frame: 0.7 m along x, turned 90 deg about z; the primitive is 0.1 m along its x.
    np.testing.assert_allclose(board.position, [0.7, 0.1, 1.0], atol=1e-12)
    # plain-list ACM rows: Cube1 may touch shoulder_link; link-link entries are ignored.
    assert scene.allowed == frozenset({("Cube1", "shoulder_link")})
    assert ("Cube1", ANY_LINK) not in scene.allowed


def _doc() -> dict:
    return parse_yaml_documents((DATA / "robowflex_scene.yaml").read_text())[0]


def _bad(mutate) -> dict:
    d = copy.deepcopy(_doc())
    mutate(d)
    return d


def _obj(d: dict, i: int = 0) -> dict:
    return d["world"]["collision_objects"][i]


def _set(path, value):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return f


@pytest.mark.parametrize(
    ("mutate", "where"),
    [
        # a fixed frame named world moving world objects
        (
            _set(["fixed_frame_transforms", 0, "transform", "translation"], [0, 0, 1]),
            r"fixed_frame_transforms\[0\].*redefine the planning frame",
        ),
        # quoted ACM booleans
        (
            _set(["allowed_collision_matrix", "entry_values", 0], ["false", "true", "false"]),
            r"allowed_collision_matrix\.entry_values\[0\]\[0\] must be True or False",
        ),
        (
            _set(["allowed_collision_matrix", "entry_values", 1], {"enabled": [1, 0, 1]}),
            r"allowed_collision_matrix\.entry_values\[1\]\[0\] must be True or False",
        ),
        # casts: primitive type 1.7, boolean dimensions, operation 1.5
        (
            _set(["world", "collision_objects", 0, "primitives", 0, "type"], 1.7),
            r"world\.collision_objects\[0\]\.primitives\[0\]\.type must be an integer",
        ),
        (
            _set(["world", "collision_objects", 0, "primitives", 0, "dimensions"], [True] * 3),
            r"world\.collision_objects\[0\]\.primitives\[0\]\.dimensions\[0\] must be a number",
        ),
        (
            _set(["world", "collision_objects", 0, "operation"], 1.5),
            r"world\.collision_objects\[0\]\.operation must be an integer",
        ),
        # a near-zero quaternion is not identity
        (
            _set(["world", "collision_objects", 0, "pose", "orientation"], [1e-200, 0, 0, 0]),
            r"world\.collision_objects\[0\]\.pose\.orientation: quaternion .* norm",
        ),
        # the error names the file's own key (translation, not position)
        (
            _set(["fixed_frame_transforms", 1, "transform", "translation"], [0.7, 0.0]),
            r"fixed_frame_transforms\[1\]\.transform\.translation: expected 3 numbers",
        ),
        (
            _set(["fixed_frame_transforms", 1, "transform", "translation"], {"x": 1, "q": 2}),
            r"fixed_frame_transforms\[1\]\.transform\.translation: unknown keys",
        ),
        (
            _set(["world", "collision_objects", 0, "id"], ["a"] * 10_000),
            r"world\.collision_objects\[0\]\.id: expected a string",
        ),
        (
            _set(["world", "collision_objects", 1, "header", "frame_id"], "base_link"),
            r"world\.collision_objects\[1\]\.header\.frame_id .*unknown frame_id 'base_link'",
        ),
        (
            _set(["world", "collision_objects", 0, "meshes"], [{"vertices": [[0, 0, 0]]}]),
            r"world\.collision_objects\[0\]\.meshes\[0\]: a mesh needs at least one triangle",
        ),
        (
            _set(["world", "collision_objects", 0, "planes"], [{"coef": [0, 0, 1, 0]}]),
            r"world\.collision_objects\[0\]\.planes .*not supported",
        ),
        (
            _set(["fixed_frame_transforms", 1, "child_frame_id"], "world"),
            r"fixed_frame_transforms\[1\].*redefine",
        ),
        (
            lambda d: d["fixed_frame_transforms"].append(
                copy.deepcopy(d["fixed_frame_transforms"][1])
            ),
            r"fixed_frame_transforms\[2\]: frame 'shelf_frame' is defined twice",
        ),
    ],
)
def test_bad_scene_values_are_refused_naming_the_key(mutate, where):
    with pytest.raises(SceneError, match=where) as info:
        scene_from_moveit_dict(_bad(mutate))
    assert len(str(info.value)) < 4 * MAX_MESSAGE_CHARS + 400


def test_one_e_minus_five_is_a_number_not_a_string():
    scene = scene_from_moveit_dict(
        parse_yaml_documents(
            "world: {collision_objects: [{id: s, "
            "primitives: [{type: sphere, dimensions: [1e-2]}]}]}"
        )[0]
    )
    assert scene.get("s").radius_m == pytest.approx(0.01)


def test_robot_links_are_frames_when_a_robot_is_given():
    from harvest_plan.robot.dual_arm import DualArmRobot

    robot = DualArmRobot.default()
    d = _doc()
    d["world"]["collision_objects"][0]["header"] = {"frame_id": "upper_base_link"}
    with pytest.raises(SceneError, match="unknown frame_id 'upper_base_link'"):
        scene_from_moveit_dict(d)
    scene = scene_from_moveit_dict(d, robot=robot)
    T = robot.frame_pose("upper_base_link", robot.neutral())
    np.testing.assert_allclose(scene.get("Cube1").position, T[:3, :3] @ [0.8, 0, 0.52] + T[:3, 3])


def test_errors_are_harvest_plan_errors():
    assert issubclass(SceneError, HarvestPlanError)


def test_robowflex_writer_round_trips(tmp_path):
    scene = load_moveit_scene(DATA / "moveit_scene.yaml")
    path = tmp_path / "rw.yaml"
    from harvest_plan.scene.moveit_io import save_moveit_scene

    save_moveit_scene(scene, path, dialect="robowflex")
    text = path.read_text()
    assert "position: [" in text and "type: box" in text and "enabled" not in text
    again = load_moveit_scene(path)
    assert again.names == scene.names and again.allowed == scene.allowed
    for a, b in zip(scene.objects, again.objects, strict=True):
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)


def test_moving_link_frames_use_the_scene_robot_state(dual_arm):
    q = dual_arm.home()
    names = list(dual_arm.groups["all"].joint_names)
    d = _doc()
    d["robot_state"] = {"joint_state": {"name": names, "position": q.tolist()}}
    d["world"]["collision_objects"][0]["header"] = {"frame_id": "upper_tool0"}
    scene = scene_from_moveit_dict(d, robot=dual_arm)
    T = dual_arm.frame_pose("upper_tool0", q)
    np.testing.assert_allclose(
        scene.get("Cube1").position, T[:3, :3] @ [0.8, 0, 0.52] + T[:3, 3], atol=1e-12
    )
    d["robot_state"] = {"joint_state": {"name": names[:3], "position": q[:3].tolist()}}
    with pytest.raises(SceneError, match="'upper_tool0' is a moving link .* lacks joints"):
        scene_from_moveit_dict(d, robot=dual_arm)
    d["robot_state"] = {"joint_state": {"name": names, "position": [9.0] * len(names)}}
    with pytest.raises(SceneError, match="'upper_tool0' is a moving link .* not usable"):
        scene_from_moveit_dict(d, robot=dual_arm)
    d["robot_state"] = {"joint_state": {"name": names, "position": [0.0]}}
    with pytest.raises(SceneError, match="joint_state: 12 names but 1 positions"):
        scene_from_moveit_dict(d, robot=dual_arm)


def test_robowflex_default_entries_with_lost_names_are_ignored_conservatively(caplog):
    d = _doc()
    acm = d["allowed_collision_matrix"]
    acm["default_entry_names"] = list(acm["entry_names"])
    acm["default_entry_values"] = [True]
    scene = scene_from_moveit_dict(d)
    assert "defaults are ignored" in caplog.text
    assert scene.allowed == frozenset({("Cube1", "shoulder_link")})
    acm["default_entry_names"] = ["x", "y"]
    with pytest.raises(SceneError, match="2 default_entry_names but 1 default_entry_values"):
        scene_from_moveit_dict(d)


def _acm_scene(entries: dict, defaults: dict) -> dict:
    """Two boxes ``a`` and ``b`` with an ACM of ``entries`` {(x, y): bool} and ``defaults``."""
    names = sorted({n for pair in entries for n in pair})
    rows = [[entries.get((x, y), entries.get((y, x), False)) for y in names] for x in names]
    box = {"primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}]}
    return {
        "world": {"collision_objects": [{"id": "a", **box}, {"id": "b", **box}]},
        "allowed_collision_matrix": {
            "entry_names": names,
            "entry_values": rows,
            "default_entry_names": list(defaults),
            "default_entry_values": list(defaults.values()),
        },
    }


def test_acm_defaults_combine_as_in_moveit(dual_arm, caplog):
    links = set(robot_frames(dual_arm, dual_arm.neutral()))
    # An object's default true lets it touch every link, unless a link's default is false
    # (MoveIt: false wins when both have defaults) or an explicit entry says false.
    d = _acm_scene(
        {("a", "upper_ee"): False}, {"a": True, "lower_ee": False, "upper_wrist_3_link": True}
    )
    allowed = scene_from_moveit_dict(d, robot=dual_arm).allowed
    a_links = {link for obj, link in allowed if obj == "a"}
    assert a_links == links - {"upper_ee", "lower_ee"}
    # A link's default true lets every object whose default is not false touch it.
    assert {link for obj, link in allowed if obj == "b"} == {"upper_wrist_3_link"}
    # Without the robot the links cannot be listed: refused, never widened to every link.
    with pytest.raises(SceneError, match="object 'a' has default_entry true with exceptions"):
        scene_from_moveit_dict(d)
    # No exceptions: one entry for every link.
    d = _acm_scene({("a", "upper_ee"): True}, {"a": True})
    assert scene_from_moveit_dict(d).allowed == {("a", ANY_LINK)}
    # An object default false beats a link default true; an explicit true beats both.
    d = _acm_scene({("b", "upper_ee"): True}, {"b": False, "upper_ee": True})
    assert scene_from_moveit_dict(d, robot=dual_arm).allowed == {
        ("a", "upper_ee"),
        ("b", "upper_ee"),
    }
    d = _acm_scene({("a", "upper_eee"): True}, {})
    with caplog.at_level("WARNING"):
        assert scene_from_moveit_dict(d, robot=dual_arm).allowed == {("a", "upper_eee")}
    assert "'upper_eee'] name neither an object of the scene nor a robot link" in caplog.text


def test_objects_and_their_subframes_are_frames_and_a_leading_slash_is_dropped(dual_arm):
    box = {"primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}]}
    turn = {"orientation": [0, 0, 0.7071067811865476, 0.7071067811865476]}
    d = {
        "world": {
            "collision_objects": [
                {
                    "id": "table",
                    "pose": {"position": [1, 0, 0.5], **turn},
                    "subframe_names": ["corner"],
                    "subframe_poses": [{"position": [0.2, 0.1, 0]}],
                    **box,
                },
                {
                    "id": "cup",
                    "header": {"frame_id": "table"},
                    "pose": {"position": [0.1, 0, 0]},
                    **box,
                },
                {"id": "lid", "header": {"frame_id": "table/corner"}, **box},
                {"id": "foot", "header": {"frame_id": "/upper_base_link"}, **box},
                {"id": "bolt", "operation": "\0", "header": {"frame_id": "/world"}, **box},
                {"id": "nut", "operation": "b'\\x00'", **box},
            ]
        }
    }
    scene = scene_from_moveit_dict(d, robot=dual_arm)
    # in the table's frame, turned 90 degrees about z: x becomes y
    np.testing.assert_allclose(scene.get("cup").position, [1.0, 0.1, 0.5], atol=1e-12)
    np.testing.assert_allclose(scene.get("lid").position, [0.9, 0.2, 0.5], atol=1e-12)
    T = dual_arm.frame_pose("upper_base_link", dual_arm.neutral())
    np.testing.assert_allclose(scene.get("foot").position, T[:3, 3], atol=1e-12)
    assert {"bolt", "nut"} <= set(scene.names)
    d["world"]["collision_objects"][2]["header"] = {"frame_id": "table/edge"}
    with pytest.raises(SceneError, match=r"collision_objects\[2\].*unknown frame_id 'table/edge'"):
        scene_from_moveit_dict(d, robot=dual_arm)


def test_a_position_beyond_a_thousand_kilometres_is_refused_naming_the_key():
    d = _doc()
    d["world"]["collision_objects"][0]["pose"]["position"] = [1e308, 0, 0]
    with pytest.raises(SceneError, match=r"collision_objects\[0\]\.pose\.position: .*beyond"):
        scene_from_moveit_dict(d)


def test_a_file_that_is_no_planning_scene_is_refused_not_read_as_an_empty_world(tmp_path):
    path = tmp_path / "request0001.yaml"
    path.write_text(
        "start_state: {joint_state: {name: [a], position: [0]}}\ngoal_constraints: []\n"
    )
    with pytest.raises(
        SceneError, match="request0001.yaml: not a planning scene.*MotionPlanRequest"
    ):
        load_moveit_scene(path)
    assert len(scene_from_moveit_dict({})) == 0  # an empty mapping is an empty scene


def _box_obj(oid: str, **extra) -> dict:
    return {"id": oid, "primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}], **extra}


def test_frame_lookup_follows_moveit_robot_then_objects_then_fixed_frames():
    d = {
        "fixed_frame_transforms": [
            {"child_frame_id": "f", "transform": {"translation": [5, 0, 0]}}
        ],
        "world": {
            "collision_objects": [
                _box_obj("f", pose={"position": [1, 0, 0]}),
                _box_obj("x", header={"frame_id": "f"}),
                _box_obj("y", header={"frame_id": "//f"}),
            ]
        },
    }
    scene = scene_from_moveit_dict(d)
    # an object named like a fixed frame wins (PlanningScene::getFrameTransform's order)
    np.testing.assert_allclose(scene.get("x").position, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(scene.get("y").position, [1.0, 0.0, 0.0])  # every / dropped


def test_subframes_split_at_the_first_slash_and_append_replaces_them():
    sub = {"subframe_names": ["b/c"], "subframe_poses": [{"position": [0, 0, 1]}]}
    d = {
        "world": {
            "collision_objects": [
                _box_obj("a", **sub),
                _box_obj("p", header={"frame_id": "a/b/c"}),
                _box_obj("a", operation="APPEND"),
                _box_obj("q", header={"frame_id": "a/b/c"}),
            ]
        }
    }
    with pytest.raises(SceneError, match=r"collision_objects\[3\].*unknown frame_id 'a/b/c'"):
        scene_from_moveit_dict(d)
    del d["world"]["collision_objects"][3]
    np.testing.assert_allclose(scene_from_moveit_dict(d).get("p").position, [0.0, 0.0, 1.0])


def test_only_the_acm_entries_above_the_diagonal_count(caplog):
    d = _acm_scene({}, {})
    d["allowed_collision_matrix"] = {
        "entry_names": ["a", "l1"],
        "entry_values": [[False, False], [True, False]],  # true below the diagonal only
    }
    with caplog.at_level("WARNING"):
        assert scene_from_moveit_dict(d).allowed == frozenset()
    assert "only the entries above the diagonal count" in caplog.text
    d["allowed_collision_matrix"]["entry_values"] = [[False, True], [False, False]]
    assert scene_from_moveit_dict(d).allowed == {("a", "l1")}


def test_a_malformed_robot_state_is_ignored_by_the_scene_reader_not_by_a_query(tmp_path):
    from harvest_plan.scene.moveit_io import load_moveit_scene_and_state

    path = tmp_path / "s.yaml"
    path.write_text(
        "robot_state: {joint_state: {name: [j1, j2], position: []}}\n"
        "world: {collision_objects: [{id: a, primitives: [{type: box, dimensions: [1, 1, 1]}]}]}\n"
    )
    assert load_moveit_scene(path).names == ["a"]  # as MoveIt: the state is logged, not used
    with pytest.raises(SceneError, match="2 names but 0 positions"):
        load_moveit_scene_and_state(path)


def test_the_yaml_writer_quotes_ids_a_yaml_reader_would_take_for_numbers(tmp_path):
    from harvest_plan.scene.moveit_io import save_moveit_scene

    names = ["-.5", "+.5", "1.5e5", "0o17", "1e5", "1:30", "010", "0x1F"]
    scene = Scene(tuple(Box(n, (0.1, 0.1, 0.1)) for n in names))
    for dialect in ("ros", "robowflex"):
        save_moveit_scene(scene, tmp_path / f"{dialect}.yaml", dialect=dialect)
        assert load_moveit_scene(tmp_path / f"{dialect}.yaml").names == names


def test_fixed_frames_in_moveits_own_form_are_read(dual_arm):
    # Transforms::copyTransforms writes child_frame_id = the planning frame and names the
    # frame in header.frame_id, with its pose as the transform
    d = {
        "fixed_frame_transforms": [
            {"header": {"frame_id": "world"}, "child_frame_id": "world"},  # the no-op entry
            {
                "header": {"frame_id": "table"},
                "child_frame_id": "world",
                "transform": {"translation": [1.0, 2.0, 0.5]},
            },
        ],
        "world": {"collision_objects": [_box_obj("cup", header={"frame_id": "table"})]},
    }
    np.testing.assert_allclose(scene_from_moveit_dict(d).get("cup").position, [1.0, 2.0, 0.5])
    # a robot without a world joint: its root link is the planning frame (MoveIt writes its
    # identity entry), which is no second definition of that link
    root = str(dual_arm.model.frames[1].name)
    d["fixed_frame_transforms"][0] = {"header": {"frame_id": root}, "child_frame_id": root}
    assert scene_from_moveit_dict(d, robot=dual_arm).names == ["cup"]
    d["fixed_frame_transforms"][1]["header"] = {"frame_id": "upper_base_link"}
    with pytest.raises(SceneError, match="'upper_base_link' is defined twice, at different poses"):
        scene_from_moveit_dict(d, robot=dual_arm)


def test_a_frame_defined_in_both_forms_is_refused_in_either_order_and_only_world_is_planning():
    tf_form = {"header": {"frame_id": "world"}, "child_frame_id": "table",
               "transform": {"translation": [1, 0, 0]}}  # fmt: skip
    moveit_form = {"header": {"frame_id": "table"}, "child_frame_id": "world",
                   "transform": {"translation": [0, 5, 0]}}  # fmt: skip
    for order in ([tf_form, moveit_form], [moveit_form, tf_form]):
        with pytest.raises(SceneError, match="'table' is defined twice"):
            scene_from_moveit_dict({"fixed_frame_transforms": order})
    # a frame at the world's pose that is not the planning frame is a tf parent, not MoveIt's
    base = {"header": {"frame_id": "world"}, "child_frame_id": "base"}
    on_base = {"header": {"frame_id": "base"}, "child_frame_id": "table",
               "transform": {"translation": [0, 0, 2]}}  # fmt: skip
    d = {
        "fixed_frame_transforms": [base, on_base],
        "world": {"collision_objects": [_box_obj("cup", header={"frame_id": "table"})]},
    }
    np.testing.assert_allclose(scene_from_moveit_dict(d).get("cup").position, [0.0, 0.0, 2.0])
