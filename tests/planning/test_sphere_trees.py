"""Sphere trees of the fast model's mesh-checked pairs: containment, crossing, same verdicts."""

from __future__ import annotations

import numpy as np
import pytest
from planning_support import crude_capsules, motion_like_states

from benchmarks.throughput_scenes import cage_scene, ur5_gripper_robot
from harvest_plan._core import _ext
from harvest_plan.planning.options import PlanOptions
from harvest_plan.planning.planner import Planner


def _mesh(go) -> tuple[np.ndarray, np.ndarray]:
    g = go.geometry
    V = np.ascontiguousarray(g.vertices(), dtype=np.float64)
    F = np.array([[t[0], t[1], t[2]] for t in map(g.tri_indices, range(g.num_tris))], np.int32)
    return V, np.ascontiguousarray(F)


def test_every_triangle_lies_in_its_leaf_and_every_ancestor(ur5):
    # The proof the check relies on: each piece of each triangle has its three vertices in
    # its leaf sphere and in every sphere above it, and the pieces add up to the triangle.
    objs = ur5.collision_model.geometryObjects
    meshes = [_mesh(go) for go in objs if hasattr(go.geometry, "num_tris")]
    # A sliver (a 0.3 m edge) and a degenerate triangle: cut into pieces, still contained.
    V = np.array([[0, 0, 0], [0.3, 0, 0], [0.3, 0.002, 0], [0.1, 0, 0]], dtype=np.float64)
    meshes.append((V, np.array([[0, 1, 2], [0, 1, 3]], dtype=np.int32)))
    for V, F in meshes:
        for leaf in (0.004, 0.02):
            nodes, leaves, used, pieces, excess, gap = _ext.sphere_tree_check(V, F, leaf)
            assert nodes >= leaves >= 1 and pieces >= len(F)
            assert used == leaf  # no mesh here needs the piece cap
            assert excess <= 0.0, (excess, leaf)
            assert gap < 1e-9


def test_the_piece_cap_widens_the_leaves():
    # A 1 m triangle cut to 1 mm edges would exceed the cap: the build widens the leaves.
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    F = np.array([[0, 1, 2]], dtype=np.int32)
    _, _, used, pieces, excess, gap = _ext.sphere_tree_check(V, F, 0.001)
    assert used > 0.001 and pieces <= 200000
    assert excess <= 0.0 and gap < 1e-9


def test_a_mesh_of_more_triangles_than_pieces_gets_no_tree_instead_of_hanging():
    """Every triangle is at least one piece, so the radius retries could never succeed."""
    V = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0]])
    F = np.zeros((200_001, 3), dtype=np.int32)
    F[:, 1], F[:, 2] = 1, 2
    nodes, leaves, *_ = _ext.sphere_tree_check(V, F, 0.004)
    assert nodes == 0 and leaves == 0
    nodes, *_ = _ext.sphere_tree_check(V, F[:200_000], 0.004)
    assert nodes > 0  # at the limit: a tree


def test_a_mesh_with_a_nan_vertex_gets_no_tree_instead_of_hanging():
    """A NaN vertex never fits any leaf radius: the retries would grow it forever."""
    V = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, np.nan, 0.0]])
    F = np.array([[0, 1, 2]], dtype=np.int32)
    nodes, leaves, *_ = _ext.sphere_tree_check(V, F, 0.004)
    assert nodes == 0 and leaves == 0
    nodes, *_ = _ext.sphere_tree_check(np.nan_to_num(V), F, 0.004)
    assert nodes > 0


def test_only_triangles_that_truly_cross_are_called_crossing():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    # An edge through the interior, either way round.
    q = np.array([[0.2, 0.2, -0.5], [0.2, 0.2, 0.5], [0.9, 0.9, 0.5]])
    assert _ext.triangles_cross(p, q) and _ext.triangles_cross(q, p)
    # Apart by 1 mm; touching at a vertex; an edge ending on the plane; coplanar overlap (not
    # provable by edges through interiors, so left to Coal).
    for z in (1e-3, 0.0):
        q2 = np.array([[0.2, 0.2, z], [0.2, 0.2, 0.5], [0.9, 0.9, 0.5]])
        assert not _ext.triangles_cross(p, q2) and not _ext.triangles_cross(q2, p)
    q3 = np.array([[1.0, 0, 0], [2, 0, 1], [2, 1, -1]])
    assert not _ext.triangles_cross(p, q3)
    q4 = p * 0.5 + 0.1
    assert not _ext.triangles_cross(p, q4)
    # Through the plane just outside the triangle (by 1 mm past the hypotenuse).
    q5 = np.array([[0.5005, 0.5005, -0.5], [0.5005, 0.5005, 0.5], [2, 2, 0.5]])
    assert not _ext.triangles_cross(p, q5)


@pytest.fixture(scope="module")
def gripper_planner(tmp_path_factory):
    robot = ur5_gripper_robot(tmp_path_factory.mktemp("gripper"))
    return Planner(robot, capsules=crude_capsules(robot))


@pytest.mark.parametrize("robot_kind", ["ur5 gripper", "dual_arm"])
def test_sphere_trees_keep_every_fast_verdict(gripper_planner, dual_arm, robot_kind):
    # A pair the trees prove apart is one the meshes call free: the fast and hybrid
    # verdicts with the trees equal those without, state by state, in both pair orders,
    # and stay conservative against the meshes.
    if robot_kind == "ur5 gripper":
        planner = gripper_planner
        assert planner.fast_mesh_link_pairs  # the wrist and tool pairs are mesh-checked
        scene, _, _ = cage_scene(np.random.default_rng(3))
    else:
        from harvest_plan.scene.orchard import generate_orchard

        planner = Planner(dual_arm)
        scene = generate_orchard(n_fruits=30, seed=1).to_scene()
    handle = planner._make_handle(scene)
    w = planner.world
    Q = motion_like_states(planner.robot, 4000, seed=8, uniform=0.5)
    exact, _ = w.time_checks(Q, "exact", "broad", handle, spheres=False)  # Coal's tests alone
    exact = np.asarray(exact, dtype=bool)
    assert 0.02 < exact.mean() < 0.98
    old, _ = w.time_checks(Q, "fast", "culled", handle, spheres=False)
    old = np.asarray(old, dtype=bool)
    assert not np.any(old & ~exact)
    for ordering in (False, True):
        for model, method in (("fast", "culled"), ("hybrid", "")):
            new, _ = w.time_checks(Q, model, method, handle, ordering=ordering, spheres=True)
            ref = old if model == "fast" else exact
            np.testing.assert_array_equal(
                np.asarray(new, dtype=bool), ref, err_msg=f"{model} ordering={ordering}"
            )


@pytest.mark.parametrize("robot_kind", ["ur5 gripper", "dual_arm"])
def test_exact_model_trees_keep_every_exact_verdict(gripper_planner, dual_arm, robot_kind):
    # The exact model decides its mesh pairs on the meshes' sphere trees first (a robot mesh
    # against another, and against a scene sphere, capsule, cylinder or box by the exact
    # solid); its verdicts equal those of Coal's mesh tests alone, state by state, with both
    # pair methods. The cage has cylinder bars and a box floor, the orchard fruit spheres
    # and trellis segments.
    from harvest_plan.scene.orchard import generate_orchard

    if robot_kind == "ur5 gripper":
        planner = gripper_planner
        scene, _, _ = cage_scene(np.random.default_rng(5))
    else:
        planner = Planner(dual_arm)
        scene = generate_orchard(n_fruits=30, seed=2).to_scene()
    handle = planner._make_handle(scene)
    w = planner.world
    Q = motion_like_states(planner.robot, 4000, seed=9, uniform=0.5)
    coal_only, _ = w.time_checks(Q, "exact", "broad", handle, spheres=False)
    coal_only = np.asarray(coal_only, dtype=bool)
    assert 0.02 < coal_only.mean() < 0.98
    for method in ("broad", "culled"):
        for ordering in (False, True):
            trees, _ = w.time_checks(Q, "exact", method, handle, ordering=ordering, spheres=True)
            np.testing.assert_array_equal(
                np.asarray(trees, dtype=bool), coal_only, err_msg=f"{method} {ordering}"
            )


def test_sphere_tree_and_timing_options_reach_the_core(ur5_planner, wall):
    assert PlanOptions().sphere_trees is True and PlanOptions().time_checker is False
    kw = dict(planner="TRRT", params={}, time_limit_s=1.0, seed=0, simplify=True, collision="fast")
    assert PlanOptions(sphere_trees=False).core_settings(**kw).sphere_trees is False
    assert PlanOptions(time_checker=True).core_settings(**kw).time_checker is True
    start = np.array([-1.2, -0.6, 0.6, 0.0, 0.0, 0.0])
    goal = np.array([1.2, -0.6, 0.6, 0.0, 0.0, 0.0])
    r = ur5_planner.plan("arm", start, goal, seed=1, scene=wall)
    timed = ur5_planner.plan(
        "arm", start, goal, seed=1, scene=wall, options=PlanOptions(time_checker=True)
    )
    assert r.success and timed.success
    np.testing.assert_array_equal(r.path, timed.path)  # timing changes nothing planned
    assert r.solve_check_time_s == 0.0
    assert 0 < timed.solve_checks <= timed.n_checks
    assert 0.0 < timed.solve_check_time_s < timed.planning_time_s
