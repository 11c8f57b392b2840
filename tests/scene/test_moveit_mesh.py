"""MoveIt ``shape_msgs/Mesh`` objects: inline (both dialects), mesh files, round trips, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from harvest_plan.exceptions import SceneError
from harvest_plan.scene.moveit_io import (
    load_moveit_scene,
    save_moveit_scene,
    scene_from_moveit_dict,
)
from harvest_plan.scene.moveit_mesh import mesh_from_message
from harvest_plan.scene.scene import Box, Mesh, Scene

TETRA_V = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]
TETRA_T = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]


def _world(*objects: dict) -> dict:
    return {"world": {"collision_objects": list(objects)}}


def test_inline_meshes_read_the_same_in_both_dialects_with_their_poses():
    robowflex = {"vertices": TETRA_V, "triangles": TETRA_T}
    ros = {
        "vertices": [dict(zip("xyz", v, strict=True)) for v in TETRA_V],
        "triangles": [{"vertex_indices": t} for t in TETRA_T],
    }
    poses = {
        "pose": {"position": [1.0, 0.0, 0.0], "orientation": [0, 0, 0, 1]},
        "mesh_poses": [{"position": [0.0, 0.5, 0.0], "orientation": [0, 0, 0, 1]}],
    }
    a = scene_from_moveit_dict(_world({"id": "t", "meshes": [robowflex], **poses}))
    b = scene_from_moveit_dict(_world({"id": "t", "meshes": [ros], **poses}))
    assert a == b
    (mesh,) = a.objects
    assert isinstance(mesh, Mesh) and mesh.name == "t"
    np.testing.assert_array_equal(mesh.vertices_m, TETRA_V)
    np.testing.assert_array_equal(mesh.triangles, TETRA_T)
    np.testing.assert_allclose(mesh.pose[:3, 3], [1.0, 0.5, 0.0])


def test_an_object_of_primitives_and_meshes_names_its_shapes_primitives_first():
    obj = {
        "id": "shelf",
        "primitives": [{"type": "box", "dimensions": [0.1, 0.2, 0.3]}],
        "meshes": [{"vertices": TETRA_V, "triangles": TETRA_T}],
    }
    scene = scene_from_moveit_dict(_world(obj))
    assert scene.names == ["shelf/0", "shelf/1"]
    assert isinstance(scene.objects[0], Box) and isinstance(scene.objects[1], Mesh)
    assert scene.without(["shelf"]).names == []


def _write_stl(path: Path) -> trimesh.Trimesh:
    path.parent.mkdir(parents=True, exist_ok=True)
    tm = trimesh.creation.box(extents=(0.2, 0.4, 0.6))
    tm.export(path)
    return tm


def test_resources_resolve_from_the_scene_folder_and_package_dirs_and_scale(tmp_path):
    tm = _write_stl(tmp_path / "pkgs" / "my_pkg" / "meshes" / "crate.stl")
    scene_dir = tmp_path / "pkgs" / "my_pkg" / "scenes"
    scene_dir.mkdir()
    cases = {
        "relative": "../meshes/crate.stl",
        "file": f"file://{tmp_path}/pkgs/my_pkg/meshes/crate.stl",
        "file://localhost": f"file://localhost{tmp_path}/pkgs/my_pkg/meshes/crate.stl",
        "package (a parent of the scene)": "package://my_pkg/meshes/crate.stl",
    }
    for label, uri in cases.items():
        (scene_dir / "s.yaml").write_text(
            "world:\n  collision_objects:\n    - id: crate\n      meshes:\n"
            f"        - {{resource: '{uri}', dimensions: [2, 1, 1]}}\n"
        )
        (mesh,) = load_moveit_scene(scene_dir / "s.yaml").objects
        assert isinstance(mesh, Mesh), label
        np.testing.assert_allclose(np.ptp(mesh.vertices_m, axis=0), [0.4, 0.4, 0.6], err_msg=label)
        assert len(mesh.triangles) == len(tm.faces), label
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    msg = {"resource": "package://my_pkg/meshes/crate.stl"}
    with pytest.raises(SceneError, match=r"m\.resource: mesh resource .* not found; tried"):
        mesh_from_message("m", msg, base_dir=elsewhere)
    V = mesh_from_message("m", msg, base_dir=elsewhere, package_dirs=[tmp_path / "pkgs"]).vertices_m
    np.testing.assert_allclose(np.ptp(V, axis=0), [0.2, 0.4, 0.6])


@pytest.mark.parametrize(
    "msg, match",
    [
        ({"vertices": TETRA_V}, r"needs at least one triangle"),
        ({"vertices": TETRA_V, "triangles": [[0, 1, 4]]}, r"index 4 outside \[0, 4\)"),
        ({"vertices": TETRA_V, "triangles": [[0, 1, -1]]}, r"\[0\]\[2\]: vertex index -1 is neg"),
        ({"vertices": TETRA_V, "triangles": [[0, 1, 2**64]]}, r"\[0\]\[2\]: vertex index .* large"),
        (
            {"vertices": TETRA_V, "triangles": [{"vertex_indices": [0, 1, 2**63]}]},
            r"triangles\[0\]\.vertex_indices\[2\]: vertex index .* too large",
        ),
        ({"vertices": TETRA_V, "triangles": [[0, 1, 2.5]]}, r"triangles\[0\]\[2\]"),
        ({"vertices": TETRA_V, "triangles": [[0, 1, True]]}, r"triangles\[0\]\[2\]"),
        ({"vertices": TETRA_V, "triangles": [[0, 1]]}, r"triangles\[0\]: a triangle has 3"),
        ({"vertices": [[0, 0, float("nan")]] + TETRA_V[1:], "triangles": TETRA_T}, r"NaN"),
        ({"vertices": [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "triangles": [[0, 1, 2]]}, "zero area"),
        ({"vertices": [[0, 0, "a"]], "triangles": [[0, 0, 0]]}, r"vertices\[0\]\[2\]"),
        ({"vertices": TETRA_V, "triangles": TETRA_T, "colour": 1}, r"unknown keys \['colour'\]"),
        ({"resource": "x.stl", "vertices": TETRA_V}, r"either resource or vertices"),
        ({"vertices": TETRA_V, "triangles": TETRA_T, "dimensions": [1, 1, 1]}, "resource only"),
        ({"resource": "https://example.org/x.stl"}, r"only file://, package:// and paths"),
        ({"resource": "missing.stl"}, r"not found; tried"),
    ],
)
def test_bad_meshes_are_refused_naming_the_key(msg, match):
    with pytest.raises(SceneError, match=match) as info:
        scene_from_moveit_dict(_world({"id": "m", "meshes": [msg]}))
    assert "world.collision_objects[0].meshes[0]" in str(info.value)


def test_a_scale_must_be_positive_and_an_unreadable_file_is_named(tmp_path):
    _write_stl(tmp_path / "crate.stl")
    (tmp_path / "junk.stl").write_bytes(b"\x00\x01 not a mesh")
    with pytest.raises(SceneError, match=r"dimensions: scales must be > 0"):
        mesh_from_message(
            "m", {"resource": "crate.stl", "dimensions": [1, 0, 1]}, base_dir=tmp_path
        )
    with pytest.raises(SceneError, match=r"junk\.stl"):
        mesh_from_message("m", {"resource": "junk.stl"}, base_dir=tmp_path)


def test_mesh_poses_must_match_the_meshes():
    mesh = {"vertices": TETRA_V, "triangles": TETRA_T}
    obj = {"id": "m", "meshes": [mesh], "mesh_poses": [{}, {}]}
    with pytest.raises(SceneError, match=r"1 meshes but 2 mesh_poses"):
        scene_from_moveit_dict(_world(obj))


@pytest.mark.parametrize("dialect", ["ros", "robowflex"])
def test_meshes_round_trip_through_both_writers(tmp_path, dialect):
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (0.3, -0.2, 0.9)
    scene = Scene([Mesh("tetra", TETRA_V, TETRA_T, T), Box("b", (0.1, 0.1, 0.1))])
    save_moveit_scene(scene, tmp_path / "s.yaml", dialect=dialect)
    back = load_moveit_scene(tmp_path / "s.yaml")
    assert back.names == scene.names
    mesh = back.objects[0]
    assert isinstance(mesh, Mesh)
    np.testing.assert_array_equal(mesh.vertices_m, TETRA_V)
    np.testing.assert_array_equal(mesh.triangles, TETRA_T)
    np.testing.assert_allclose(mesh.pose, T, atol=1e-12)


def test_package_resources_resolve_from_a_relative_scene_path(tmp_path, monkeypatch):
    _write_stl(tmp_path / "my_pkg" / "meshes" / "crate.stl")
    (tmp_path / "my_pkg" / "scenes").mkdir()
    (tmp_path / "my_pkg" / "scenes" / "s.yaml").write_text(
        "collision_objects:\n  - id: c\n    meshes: [{resource: package://my_pkg/meshes/crate.stl}]\n"
    )
    monkeypatch.chdir(tmp_path / "my_pkg")
    (mesh,) = load_moveit_scene(Path("scenes/s.yaml")).objects
    assert isinstance(mesh, Mesh) and len(mesh.triangles) == 12


def test_a_folder_given_as_a_resource_is_named_as_one(tmp_path):
    (tmp_path / "meshes").mkdir()
    with pytest.raises(SceneError, match=r"m\.resource: mesh resource 'meshes' is a folder"):
        mesh_from_message("m", {"resource": "meshes"}, base_dir=tmp_path)


def test_a_scene_too_large_to_read_back_inline_is_refused_by_the_writer(tmp_path, monkeypatch):
    import harvest_plan.scene.moveit_io as moveit_io

    monkeypatch.setattr(moveit_io, "MAX_EXPANDED_NODES", 300)
    scene = Scene([Mesh("tetra", TETRA_V, TETRA_T), Box("b", (0.1, 0.1, 0.1))])
    save_moveit_scene(scene, tmp_path / "ok.yaml")  # 32 nodes of mesh data: fine
    big = Scene([Mesh(f"t{k}", TETRA_V, TETRA_T) for k in range(4)])
    with pytest.raises(SceneError, match=r"about 128 YAML nodes, more than the 300 .*resource"):
        save_moveit_scene(big, tmp_path / "big.yaml")
    assert not (tmp_path / "big.yaml").exists()


def test_load_mesh_reads_a_file_scaled_and_placed(tmp_path):
    from harvest_plan import load_mesh

    tm = _write_stl(tmp_path / "crate.stl")
    T = np.eye(4)
    T[:3, 3] = (1.0, 2.0, 3.0)
    mesh = load_mesh("crate", tmp_path / "crate.stl", T, scale=[1000.0, 1000.0, 1000.0])
    np.testing.assert_allclose(np.ptp(mesh.vertices_m, axis=0), [200.0, 400.0, 600.0])
    assert len(mesh.triangles) == len(tm.faces) and np.array_equal(mesh.pose, T)
    with pytest.raises(SceneError, match=r"object 'c': .* is a folder"):
        load_mesh("c", tmp_path)
    with pytest.raises(SceneError, match=r"scale must be > 0 per axis"):
        load_mesh("c", tmp_path / "crate.stl", scale=(1, 0, 1))
    with pytest.raises(SceneError, match=r"a path must be a str"):
        load_mesh("c", 5)  # type: ignore[arg-type]
