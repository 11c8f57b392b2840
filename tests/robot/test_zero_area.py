"""Zero-area triangles leave robot and scene meshes: Coal 3.0.3 calls one colliding with a sphere
at any distance, so the exact model (Coal) and the sphere trees (the geometry) disagreed."""

from __future__ import annotations

import logging
from pathlib import Path

import coal
import numpy as np
import pytest
import trimesh

from harvest_plan.exceptions import RobotModelError
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.scene import Mesh, Scene, Sphere

# A triangle 2 um above a sphere of 1 cm at the origin, and a collinear one 2.7 mm from it.
H = 0.01 + 2e-6
V = np.array(
    [[-0.02, -0.02, H], [0.03, -0.02, H], [-0.02, 0.03, H], [0.009, 0.009, 0.0],
     [0.0092, 0.009, 0.0], [0.0094, 0.009, 0.0]]
)  # fmt: skip
F = np.array([[0, 1, 2], [3, 4, 5]])


def _coal_hits_sphere(g: coal.CollisionGeometry) -> bool:
    req = coal.CollisionRequest()
    req.enable_contact = True
    tf = coal.Transform3s()
    return coal.collide(g, tf, coal.Sphere(0.01), tf, req, coal.CollisionResult()) > 0


def _urdf(tmp_path: Path, faces: np.ndarray) -> str:
    trimesh.Trimesh(V, faces, process=False).export(tmp_path / "m.stl")
    return (
        '<robot name="r"><link name="base"/><link name="arm"><collision><geometry>'
        f'<mesh filename="{tmp_path / "m.stl"}"/></geometry></collision></link>'
        '<joint name="j" type="prismatic"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )


def test_coal_calls_the_collinear_triangle_colliding() -> None:
    # The reason for the rest: if Coal is fixed, this fails and the cleanup can go.
    assert _coal_hits_sphere(coal.TriangleP(*V[F[1]]))
    assert not _coal_hits_sphere(coal.TriangleP(*V[F[0]]))


def test_a_robot_mesh_loses_its_zero_area_triangles_and_both_models_call_it_free(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    from harvest_plan.planning.planner import Planner

    with caplog.at_level(logging.WARNING, logger="harvest_plan.robot"):
        robot = Robot(_urdf(tmp_path, F))
    (go,) = robot.collision_model.geometryObjects
    assert go.geometry.num_tris == 1
    assert not _coal_hits_sphere(go.geometry)
    assert any("dropped 1 zero-area triangle(s) of 2" in r.message for r in caplog.records)
    scene = Scene((Sphere("s", 0.01, np.eye(4)),))
    for planner in (Planner(robot, fast=False), Planner(robot)):  # the core's own meshes
        assert np.asarray(planner.is_free(np.zeros((1, 1)), scene=scene))[0]
        # Coal's mesh test alone (no sphere trees), which sees the collinear triangle if the
        # core kept it
        free, _ = planner.world.time_checks(
            np.zeros((1, 1)), "exact", "broad", planner._make_handle(scene), spheres=False
        )
        assert np.asarray(free, dtype=bool)[0]


def test_a_robot_mesh_of_zero_area_triangles_only_is_refused(tmp_path: Path) -> None:
    with pytest.raises(RobotModelError, match="every triangle .* has zero area"):
        Robot(_urdf(tmp_path, F[1:]))


def test_a_scene_mesh_loses_its_zero_area_triangles(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="harvest_plan.scene"):
        mesh = Mesh("m", V, F)
    assert mesh.triangles.tolist() == [[0, 1, 2]]
    assert any("dropped 1 zero-area triangle(s) of 2" in r.message for r in caplog.records)
