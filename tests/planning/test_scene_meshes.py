"""Scene meshes in the compiled core: the same verdicts as the solid they bound, planning round
them, and a mesh's surface semantics (MoveIt's and Coal's)."""

from __future__ import annotations

import numpy as np
import trimesh
from planning_support import at_pan

from harvest_plan.scene.scene import Box, Mesh, Scene


def _box_mesh(box: Box, name: str | None = None) -> Mesh:
    tm = trimesh.creation.box(extents=box.size_m)
    return Mesh(name or box.name, tm.vertices, tm.faces, box.pose)


def test_a_box_mesh_gives_the_verdicts_of_its_box_in_both_models(ur5_planner, wall):
    (box,) = wall.objects
    as_mesh = Scene([_box_mesh(box)])
    rng = np.random.default_rng(4)
    group = ur5_planner.robot.groups["arm"]
    Q = rng.uniform(group.lower, group.upper, size=(600, 6))
    free = {}
    for name, scene in (("box", wall), ("mesh", as_mesh)):
        for model in ("fast", "exact"):
            free[name, model] = np.asarray(ur5_planner.is_free(Q, model, scene=scene))
    # the wall is 4 cm thick: no UR5 link fits inside it, so surface and solid agree
    for model in ("fast", "exact"):
        np.testing.assert_array_equal(free["mesh", model], free["box", model])
    assert 0.1 < free["mesh", "exact"].mean() < 0.9  # the wall decides some states either way
    assert not np.any(free["mesh", "fast"] & ~free["mesh", "exact"])  # never false-free


def test_a_mesh_wall_is_planned_around_and_named_in_contacts(ur5_planner, wall):
    (box,) = wall.objects
    scene = Scene([_box_mesh(box, "wall_mesh")])
    start, goal = at_pan(-1.0), at_pan(1.0)
    ok, msg, _ = ur5_planner.validate_path("arm", np.stack([start, goal]), scene=scene)
    assert not ok and "wall_mesh" in msg
    res = ur5_planner.plan("arm", start, goal, planner="RRTConnect", time_limit_s=2.0, seed=2,
                           scene=scene)  # fmt: skip
    assert res.success and res.validated, res.message
    ok, msg, _ = ur5_planner.validate_path("arm", res.path, step_rad=0.005, scene=scene)
    assert ok, msg
    mid = 0.5 * (start + goal)  # the arm is the whole robot
    contact = ur5_planner.first_collision(mid, "exact", scene=scene)
    assert contact is not None and contact.other_object == "wall_mesh"


def test_a_mesh_is_its_surface_as_in_moveit(ur5_planner):
    """A closed mesh around the whole arm does not touch it; the same solid box does."""
    T = np.eye(4)
    T[2, 3] = 0.3
    shell = Box("shell", (3.0, 3.0, 3.0), T)
    q = at_pan(0.0)
    assert ur5_planner.is_free(q, "exact", scene=Scene([_box_mesh(shell)]))
    assert ur5_planner.is_free(q, "fast", scene=Scene([_box_mesh(shell)]))
    assert not ur5_planner.is_free(q, "exact", scene=Scene([shell]))


def test_a_scene_given_again_reuses_its_core_snapshot(ur5_planner, wall):
    (box,) = wall.objects
    scene = Scene([_box_mesh(box)])
    first = ur5_planner._handle_for(scene)
    assert ur5_planner._handle_for(scene) is first  # the same object: no second BVH build
    assert ur5_planner._handle_for(Scene([_box_mesh(box)])) is not first  # an equal copy: built
