import logging
from pathlib import Path

import numpy as np
import pytest
import yaml

from harvest_plan.exceptions import SceneError
from harvest_plan.scene.moveit_io import (
    load_moveit_scene,
    save_moveit_scene,
    scene_from_moveit_dict,
    scene_to_moveit_dict,
)
from harvest_plan.scene.scene import (
    ANY_LINK,
    KIND_BOX,
    KIND_CAPSULE,
    KIND_CYLINDER,
    KIND_MESH,
    KIND_SPHERE,
    MAX_MESH_TRIANGLES,
    Box,
    Capsule,
    Cylinder,
    Mesh,
    Scene,
    Sphere,
)

DATA = Path(__file__).resolve().parents[1] / "data"


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _translate(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _scene() -> Scene:
    return Scene(
        (
            Sphere.at("fruit_0", [0.1, 0.6, 1.4], 0.045),
            Box("body", (0.6, 0.4, 1.0), _translate(0.0, 0.0, 0.5)),
            Cylinder.between("post", [1.0, 0.9, 0.0], [1.0, 0.7, 2.0], 0.04),
            Capsule.between("branch", [-1.0, 0.7, 1.5], [1.0, 0.7, 1.5], 0.02),
        ),
        allowed=frozenset({("fruit_0", "upper_ee"), ("branch", ANY_LINK)}),
    )


def test_segment_constructors_put_axis_between_end_points():
    p0, p1 = np.array([1.0, 0.9, 0.0]), np.array([1.0, 0.7, 2.0])
    cyl = Cylinder.between("post", p0, p1, 0.04)
    axis = cyl.pose[:3, 2]
    centre = cyl.pose[:3, 3]
    assert cyl.length_m == pytest.approx(np.linalg.norm(p1 - p0))
    np.testing.assert_allclose(centre + 0.5 * cyl.length_m * axis, p1, atol=1e-12)
    np.testing.assert_allclose(centre - 0.5 * cyl.length_m * axis, p0, atol=1e-12)
    R = cyl.pose[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_to_arrays_layout():
    arrays = _scene().to_arrays()
    np.testing.assert_array_equal(
        arrays["kind"], [KIND_SPHERE, KIND_BOX, KIND_CYLINDER, KIND_CAPSULE]
    )
    assert arrays["kind"].dtype == np.int32
    assert arrays["size"].shape == (4, 3) and arrays["pose"].shape == (4, 4, 4)
    np.testing.assert_allclose(arrays["size"][0], [0.045, 0.0, 0.0])
    np.testing.assert_allclose(arrays["size"][1], [0.6, 0.4, 1.0])
    assert arrays["size"][2, 0] == 0.04 and arrays["size"][3, 1] == pytest.approx(2.0)
    np.testing.assert_allclose(arrays["pose"][0][:3, 3], [0.1, 0.6, 1.4])
    assert arrays["names"] == ["fruit_0", "body", "post", "branch"]


def test_empty_scene_arrays_have_right_shapes():
    arrays = Scene().to_arrays()
    assert arrays["kind"].shape == (0,) and arrays["size"].shape == (0, 3)
    assert arrays["pose"].shape == (0, 4, 4)


def test_without_and_with_objects():
    scene = _scene()
    fewer = scene.without(["fruit_0"])
    assert fewer.names == ["body", "post", "branch"]
    assert all(obj != "fruit_0" for obj, _ in fewer.allowed)
    more = fewer.with_objects([Sphere.at("fruit_9", [0, 0.7, 1.2], 0.04)])
    assert more.names[-1] == "fruit_9" and len(more) == 4
    assert len(scene) == 4  # the original is untouched
    with pytest.raises(SceneError, match="no such objects"):
        scene.without(["fruit_typo"])
    with pytest.raises(SceneError, match="duplicate"):
        scene.with_objects([Sphere.at("body", [0, 0, 0], 0.1)])


def test_without_an_id_removes_its_numbered_shapes_only():
    parts = [Sphere.at(n, [0, 0, 0], 0.1) for n in ("tree/0", "tree/1", "tree/a", "treehouse")]
    assert Scene(parts).without(["tree"]).names == ["tree/a", "treehouse"]


def test_allowed_pairs_expand_wildcard():
    pairs = _scene().allowed_pairs(["upper_ee", "lower_ee"])
    assert pairs == sorted(
        [("branch", "lower_ee"), ("branch", "upper_ee"), ("fruit_0", "upper_ee")]
    )
    with pytest.raises(SceneError, match="not in the scene"):
        Scene((Sphere.at("a", [0, 0, 0], 0.1),), frozenset({("b", "link")}))


@pytest.mark.parametrize(
    "make",
    [
        lambda: Sphere("s", -0.1),
        lambda: Sphere("s", float("nan")),
        lambda: Box("b", (0.1, 0.2)),  # type: ignore[arg-type]
        lambda: Box("b", (0.1, 0.0, 0.2)),
        lambda: Cylinder("c", 0.1, 0.0),
        lambda: Sphere("s", 0.1, np.full((4, 4), np.nan)),
        lambda: Sphere("s", 0.1, np.diag([2.0, 1.0, 1.0, 1.0])),
        lambda: Sphere("s", 0.1, np.eye(3)),
        lambda: Sphere("", 0.1),
        lambda: Scene(("not a primitive",)),  # type: ignore[arg-type]
    ],
)
def test_malformed_primitives_raise(make):
    with pytest.raises(SceneError):
        make()


def test_primitives_are_immutable():
    s = Sphere.at("s", [0, 0, 1], 0.1)
    with pytest.raises(ValueError):
        s.pose[0, 3] = 5.0
    with pytest.raises(AttributeError):
        s.radius_m = 0.2  # type: ignore[misc]


def test_a_translated_copy_moves_only_its_position():
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [1.0, 2.0, 3.0]
    box = Box("b", (0.1, 0.2, 0.3), T)
    moved = box.translated((-0.5, 0.0, 0.25), "b@1")
    assert moved.name == "b@1" and moved.size_m == box.size_m
    assert np.array_equal(moved.pose[:3, :3], T[:3, :3])
    assert np.allclose(moved.pose[:3, 3], [0.5, 2.0, 3.25])
    assert np.allclose(box.pose[:3, 3], [1.0, 2.0, 3.0])  # the original is untouched
    assert box.name == "b" and type(moved) is Box
    assert box.translated((0.0, 0.0, 0.0)) == box
    with pytest.raises(ValueError):
        moved.pose[0, 3] = 5.0
    with pytest.raises(SceneError, match="offset"):
        box.translated((np.nan, 0.0, 0.0))
    with pytest.raises(SceneError, match="offset"):
        box.translated((1.0, 0.0))
    with pytest.raises(SceneError, match="names"):
        box.translated((1.0, 0.0, 0.0), "")


def test_moveit_yaml_fixture(caplog):
    with caplog.at_level(logging.WARNING):
        scene = load_moveit_scene(DATA / "moveit_scene.yaml")
    assert "normalised" in caplog.text
    assert scene.names == ["crate/0", "crate/1", "fruit", "net", "pole"]
    T_world_table = _translate(1.0, 0.5, 0.7) @ _rz(np.pi / 2)
    box = scene.get("crate/0")
    assert isinstance(box, Box) and box.size_m == (0.4, 0.3, 0.2)
    np.testing.assert_allclose(box.pose, T_world_table @ _translate(0.2, 0.0, 0.1), atol=1e-9)
    cyl = scene.get("crate/1")
    assert isinstance(cyl, Cylinder)
    assert (cyl.radius_m, cyl.length_m) == (0.02, 0.5)  # dimensions are [height, radius]
    np.testing.assert_allclose(cyl.position, [0.9, 0.7, 0.7], atol=1e-9)
    np.testing.assert_allclose(cyl.pose[:3, 2], [1.0, 0.0, 0.0], atol=1e-9)
    fruit = scene.get("fruit")
    assert isinstance(fruit, Sphere) and fruit.radius_m == 0.045
    np.testing.assert_allclose(fruit.position, [0.3, 0.8, 1.5])
    np.testing.assert_allclose(scene.get("net").position, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(scene.get("pole").position, [1.0, 0.5, 0.8], atol=1e-9)
    assert scene.allowed == frozenset({("fruit", "upper_ee"), ("net", ANY_LINK)})


def test_yaml_round_trip(tmp_path):
    scene = load_moveit_scene(DATA / "moveit_scene.yaml")
    path = tmp_path / "out.yaml"
    save_moveit_scene(scene, path)
    again = load_moveit_scene(path)
    assert again.names == scene.names and again.allowed == scene.allowed
    for a, b in zip(scene.objects, again.objects, strict=True):
        assert type(a) is type(b)
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)
        assert a._dims() == pytest.approx(b._dims())


def test_capsule_written_as_its_exact_union():
    scene = Scene((Capsule.between("branch", [0, 0, 1], [1, 0, 1], 0.02),))
    again = scene_from_moveit_dict(scene_to_moveit_dict(scene))
    assert again.names == ["branch/0", "branch/1", "branch/2"]
    cyl, s0, s1 = again.objects
    assert isinstance(cyl, Cylinder) and cyl.length_m == pytest.approx(1.0)
    ends = sorted([s0.position[0], s1.position[0]])
    np.testing.assert_allclose(ends, [0.0, 1.0], atol=1e-12)
    assert again.without(["branch"]).names == []


def _one(prim: dict, **extra) -> dict:
    obj = {"id": "o", "header": {"frame_id": "world"}, "primitives": [prim], **extra}
    return {"world": {"collision_objects": [obj]}}


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_one({"type": 4, "dimensions": [1.0, 0.1]}), "CONE is not supported"),
        (_one({"type": "TORUS", "dimensions": [1.0]}), "unknown primitive type"),
        (_one({"type": 1, "dimensions": [1.0, 0.1]}), "needs 3 dimensions"),
        (_one({"type": 2, "dimensions": [float("nan")]}), "NaN"),
        (_one({"type": 2, "dimensions": [-0.1]}), "> 0"),
        (
            _one({"type": 2, "dimensions": [0.1]}, pose={"orientation": {"x": 1, "w": 1}}),
            "norm",
        ),
        (_one({"type": 2, "dimensions": [0.1]}, header={"frame_id": "map"}), "unknown frame_id"),
        (_one({"type": 2, "dimensions": [0.1]}, operation=7), "unknown operation"),
        (
            _one({"type": 2, "dimensions": [0.1]}, primitive_poses=[{}, {}]),
            "primitive_poses",
        ),
        (
            {
                "world": {"collision_objects": []},
                "allowed_collision_matrix": {"entry_names": ["a"], "entry_values": []},
            },
            "entry_values",
        ),
        ({"robot_state": {"attached_collision_objects": [{"link_name": "x"}]}}, "attached"),
    ],
)
def test_malformed_moveit_input_raises(data, match):
    with pytest.raises(SceneError, match=match):
        scene_from_moveit_dict(data)


def test_zero_quaternion_is_identity_and_operations(caplog):
    data = {
        "world": {
            "collision_objects": [
                {
                    "id": "a",
                    "pose": {
                        "position": {"x": 1.0},
                        "orientation": {"x": 0, "y": 0, "z": 0, "w": 0},
                    },
                    "primitives": [{"type": 2, "dimensions": [0.1]}],
                },
                {
                    "id": "a",
                    "operation": "APPEND",
                    "pose": {"position": {"x": 2.0}},
                    "primitives": [{"type": 2, "dimensions": [0.2]}],
                },
                {"id": "a", "operation": "MOVE", "pose": {"position": {"x": 5.0}}},
            ]
        }
    }
    with caplog.at_level(logging.WARNING):
        scene = scene_from_moveit_dict(data)
    assert "all-zero quaternion" in caplog.text
    assert scene.names == ["a/0", "a/1"]
    np.testing.assert_allclose(scene.get("a/0").position, [5.0, 0.0, 0.0])
    # APPEND to an existing object puts its shapes in that object's frame and does not use
    # the message's pose (MoveIt's World::addToObject), with a warning; MOVE moves both.
    assert "APPEND to an existing object keeps its pose" in caplog.text
    np.testing.assert_allclose(scene.get("a/1").position, [5.0, 0.0, 0.0])


def test_not_yaml_raises(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: [unclosed")
    with pytest.raises(SceneError, match="not valid YAML"):
        load_moveit_scene(bad)
    with pytest.raises(SceneError, match="cannot read"):
        load_moveit_scene(tmp_path / "missing.yaml")


def test_fixture_is_a_plain_planning_scene_message():
    data = yaml.safe_load((DATA / "moveit_scene.yaml").read_text())
    assert {"world", "allowed_collision_matrix", "fixed_frame_transforms"} <= set(data)


def test_translated_copies_are_translated_per_row():
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [1.0, 2.0, 3.0]
    offsets = np.array([[-0.1, 0.0, 0.0], [0.3, -0.7, 1e-9], [0.0, 0.0, 0.0]])
    for obj in (
        Box("b", (0.1, 0.2, 0.3), T),
        Capsule("c", 0.02, 0.4, T),
        Sphere.at("s", T[:3, 3], 0.1),
    ):
        names = [f"{obj.name}@{k}" for k in range(len(offsets))]
        copies = obj.translated_copies(offsets, names)
        for copy, off, name in zip(copies, offsets, names, strict=True):
            one = obj.translated(off, name)
            assert copy == one and type(copy) is type(obj) and np.array_equal(copy.pose, one.pose)
            assert vars(copy).keys() == vars(one).keys()
            with pytest.raises(ValueError):
                copy.pose[0, 3] = 5.0
        assert copies[0].pose is not copies[1].pose and obj.name == names[0].split("@")[0]
        assert np.array_equal(obj.pose[:3, 3], T[:3, 3])  # the original is untouched
    box = Box("b", (0.1, 0.2, 0.3), T)
    with pytest.raises(SceneError, match="offsets"):
        box.translated_copies([[np.inf, 0.0, 0.0]], ["x"])
    with pytest.raises(SceneError, match="offsets"):
        box.translated_copies([1.0, 0.0, 0.0], ["x"])
    with pytest.raises(SceneError, match="names"):
        box.translated_copies(offsets, ["a", "b"])
    with pytest.raises(SceneError, match="names"):
        box.translated_copies(offsets[:1], [""])


def test_pure_translations_are_checked_as_any_pose():
    """Pure translations (as_rigid_transform checks them exactly) and poses that are not rigid."""
    from harvest_plan._validation import as_rigid_transform
    from harvest_plan.scene.scene import _check_pose

    T = np.eye(4)
    T[:3, 3] = [0.1, -2.0, 3.5]
    for pose in (T, T.astype(np.float32), T.tolist()):
        got = _check_pose("s", pose)
        assert got.dtype == np.float64 and not got.flags.writeable
        assert np.array_equal(got, as_rigid_transform("p", pose))
        assert got is not pose
    assert np.array_equal(Sphere.at("s", T[:3, 3], 0.1).pose, T)
    for bad in ([np.nan, 0.0, 0.0], [np.inf, 0.0, 0.0]):
        with pytest.raises(SceneError, match="NaN or inf"):
            Sphere.at("s", bad, 0.1)
    for k in ((3, 3), (3, 0), (0, 1)):
        skewed = T.copy()
        skewed[k] += 0.5  # not rigid (a scaled or sheared rotation, or a wrong last row)
        with pytest.raises(SceneError, match="rigid"):
            Sphere("s", 0.1, skewed)


TRI_V = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]


def test_mesh_arrays_are_checked_read_only_and_exported_for_the_core():
    T = _translate(0.5, 0.0, 0.2)
    m = Mesh("plate", TRI_V, [[0, 1, 2]], T)
    assert m.vertices_m.dtype == np.float64 and m.triangles.dtype == np.int32
    assert not m.vertices_m.flags.writeable and not m.triangles.flags.writeable
    assert m.bounding_radius_m == pytest.approx(0.1)
    moved = m.translated([0.0, 1.0, 0.0], name="plate2")
    assert moved.name == "plate2" and moved.vertices_m is m.vertices_m
    np.testing.assert_allclose(moved.position, [0.5, 1.0, 0.2])
    assert m == Mesh("plate", np.array(TRI_V), np.array([[0, 1, 2]]), T)
    assert m != Mesh("plate", TRI_V, [[0, 2, 1]], T)
    arrays = Scene([Sphere("s", 0.1), m]).to_arrays()
    assert arrays["kind"].tolist() == [KIND_SPHERE, KIND_MESH]
    ((index, V, F),) = arrays["meshes"]
    assert index == 1 and V is m.vertices_m and F is m.triangles


@pytest.mark.parametrize(
    "vertices, triangles, match",
    [
        (TRI_V, [], r"shape \(n, 3\)|at least one triangle"),
        (TRI_V, [[0, 1, 3]], r"index 3 outside \[0, 3\)"),
        (TRI_V, [[0, 1, 1.5]], r"integer vertex indices"),
        (TRI_V, [[0, 1, 1]], r"zero area"),
        ([[0, 0, np.inf], *TRI_V[1:]], [[0, 1, 2]], r"NaN or inf"),
        ([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], r"vertices_m must have shape \(n, 3\)"),
        (TRI_V, [[True, False, True]], r"got a boolean"),
        (TRI_V, [[0, 1, True]], r"got a boolean"),
        ("abc", [[0, 1, 2]], r"array of numbers"),
    ],
)
def test_bad_meshes_are_refused(vertices, triangles, match):
    with pytest.raises(SceneError, match=match):
        Mesh("m", vertices, triangles)


def test_a_mesh_over_the_triangle_cap_is_refused_before_any_work(monkeypatch):
    import harvest_plan.scene.scene as scene_module

    monkeypatch.setattr(scene_module, "MAX_MESH_TRIANGLES", 1)
    with pytest.raises(SceneError, match=r"2 triangles, more than MAX_MESH_TRIANGLES = 1"):
        Mesh("m", TRI_V, [[0, 1, 2], [0, 2, 1]])
    assert MAX_MESH_TRIANGLES >= 1_000_000  # real scans and CAD parts fit


def test_placed_names_and_places_a_shape_checking_name_and_pose_only():
    m = Mesh("m", TRI_V, [[0, 1, 2]])
    T = _translate(1.0, 0.0, 0.0)
    p = m.placed("board/1", T)
    assert p.name == "board/1" and np.array_equal(p.pose, T) and not p.pose.flags.writeable
    assert p.vertices_m is m.vertices_m and p.triangles is m.triangles  # not copied or rechecked
    with pytest.raises(SceneError, match="non-empty strings other than"):
        m.placed("*", T)
    with pytest.raises(SceneError, match="pose"):
        m.placed("x", np.full((4, 4), np.nan))
