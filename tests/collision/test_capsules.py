import json

import numpy as np
import pytest

from harvest_plan.collision.capsule_fit import (
    _clip_crossed,
    clip_polygons,
    fit_capsule,
    link_mesh_points,
)
from harvest_plan.collision.capsules import CapsuleModel, fit_capsules
from harvest_plan.collision.checker import CollisionChecker
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.robot import Robot
from harvest_plan.robot.urdf_builder import ur_urdf_path
from harvest_plan.scene.orchard import generate_orchard


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.from_urdf(ur_urdf_path("ur5"))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("capsule_cache")


@pytest.fixture(scope="module")
def dual() -> DualArmRobot:
    return DualArmRobot.default()


def _segment_distance(points, p0, p1):
    d = p1 - p0
    t = np.clip(((points - p0) @ d) / max(d @ d, 1e-18), 0.0, 1.0)
    return np.linalg.norm(p0 + t[:, None] * d - points, axis=1)


def _surface_samples(verts, tris, per_triangle, rng):
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    u = rng.uniform(size=(len(tris), per_triangle, 2))
    flip = u.sum(axis=2) > 1.0
    u[flip] = 1.0 - u[flip]
    pts = a[:, None] + u[..., :1] * (b - a)[:, None] + u[..., 1:] * (c - a)[:, None]
    return np.vstack([pts.reshape(-1, 3), verts])


@pytest.mark.parametrize(("robot_name", "per_link"), [("ur5", 1), ("ur5", 2), ("dual", 3)])
def test_every_triangle_inside_its_links_capsules(request, robot_name, per_link, cache):
    robot = request.getfixturevalue(robot_name)
    if robot_name == "dual":  # the shipped model (committed cache)
        model = fit_capsules(robot, per_link=per_link)
    else:
        model = fit_capsules(robot, per_link=per_link, cache_dir=cache, exact_pair_threshold=1.0)
    rng = np.random.default_rng(0)
    for link, (verts, tris) in link_mesh_points(robot).items():
        caps = [c for c in model.capsules if c.link_name == link]
        assert len(caps) == per_link
        pts = _surface_samples(verts, tris, 12, rng)
        # distance to the nearest capsule surface (negative inside)
        inside = np.min(
            [_segment_distance(pts, *c.segment_in_link()) - c.radius_m for c in caps], axis=0
        )
        assert inside.max() <= -model.margin_m + 1e-9
        # and not absurdly loose: the wrap stays within a few cm of the mesh
        assert min(c.radius_m for c in caps) < 0.1


def test_more_capsules_are_tighter(ur5, cache):
    """Union volume (Monte Carlo over each link's box) shrinks with 2 capsules per link."""
    models = {
        k: fit_capsules(ur5, per_link=k, cache_dir=cache, exact_pair_threshold=1.0) for k in (1, 2)
    }
    rng = np.random.default_rng(3)
    total = {1: 0.0, 2: 0.0}
    for link, (verts, _) in link_mesh_points(ur5).items():
        lo, hi = verts.min(axis=0) - 0.1, verts.max(axis=0) + 0.1
        pts = rng.uniform(lo, hi, size=(20000, 3))
        for k, m in models.items():
            caps = [c for c in m.capsules if c.link_name == link]
            inside = np.zeros(len(pts), dtype=bool)
            for c in caps:
                inside |= _segment_distance(pts, *c.segment_in_link()) <= c.radius_m
            total[k] += inside.mean() * np.prod(hi - lo)
    assert total[2] < 0.95 * total[1]


def test_fit_capsule_holds_points_and_is_near_minimal():
    rng = np.random.default_rng(1)
    # points of a cylinder of radius 0.05, length 0.4 along a random direction
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    e1 = np.cross(d, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    phi, t = rng.uniform(0, 2 * np.pi, 500), rng.uniform(-0.2, 0.2, 500)
    pts = 0.05 * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2) + t[:, None] * d
    _, T, r, length = fit_capsule(pts)
    p0 = T[:3, 3] - 0.5 * length * T[:3, 2]
    p1 = T[:3, 3] + 0.5 * length * T[:3, 2]
    assert _segment_distance(pts, p0, p1).max() <= r + 1e-9
    assert abs(abs(T[:3, 2] @ d) - 1.0) < 1e-3  # found the cylinder's axis
    assert 0.05 - 1e-6 <= r <= 0.06


def test_clip_polygons_partitions_area():
    rng = np.random.default_rng(2)
    tri = rng.normal(size=(50, 3, 3))
    counts = np.full(50, 3)
    n, c = np.array([0.3, -0.2, 0.9]), 0.1
    left = clip_polygons(tri, counts, n, c)
    right = clip_polygons(tri, counts, -n, -c)

    def area(polys, cnt):
        total = 0.0
        for poly, k in zip(polys, cnt, strict=True):
            p = poly[:k]
            for i in range(1, k - 1):
                total += 0.5 * np.linalg.norm(np.cross(p[i] - p[0], p[i + 1] - p[0]))
        return total

    for polys, cnt, sign in ((*left, 1.0), (*right, -1.0)):
        valid = np.arange(polys.shape[1])[None, :] < cnt[:, None]
        assert np.all(sign * (polys[valid] @ n - c) <= 1e-12)
    assert area(*left) + area(*right) == pytest.approx(area(tri, counts), rel=1e-9)


def test_clip_polygons_passes_whole_polygons_through_as_the_clipping_step_does():
    # Polygons wholly on one side skip the Sutherland-Hodgman step: the result must be that
    # step's, corner for corner (so the capsule fits stay bit for bit), with pieces of both
    # kinds, padded polygons (counts < V), corners on the plane and a plane missing them all.
    rng = np.random.default_rng(5)
    polys = rng.normal(size=(400, 3, 3))
    counts = np.full(400, 3)
    n = np.array([0.6, 0.0, 0.8])
    polys[:20, 0] -= np.outer(polys[:20, 0] @ n - 0.6, n)  # a corner on the plane n.x = 0.6
    once = clip_polygons(polys, counts, -n, -0.25)  # 4-corner pieces and padded triangles
    for c in (0.25, 0.6, -9.0, 9.0):
        got = clip_polygons(*once, n, c)
        s = np.where(np.arange(4)[None, :] < once[1][:, None], once[0] @ n - c, 0.0)
        ref, ref_cnt = _clip_crossed(*once, s)
        ref, ref_cnt = ref[ref_cnt > 0], ref_cnt[ref_cnt > 0]
        assert np.array_equal(got[1], ref_cnt)
        for poly, want, k in zip(got[0], ref, ref_cnt, strict=True):
            assert np.array_equal(poly[:k], want[:k])
    assert 0 < len(clip_polygons(*once, n, 0.6)[1]) < len(once[1])


def test_cache_round_trip(ur5, tmp_path):
    a = fit_capsules(ur5, per_link=1, cache_dir=tmp_path, exact_pair_threshold=1.0)
    files = list(tmp_path.glob("capsules_*.json"))
    assert len(files) == 1
    b = fit_capsules(ur5, per_link=1, cache_dir=tmp_path, exact_pair_threshold=1.0)
    assert a.key == b.key
    for ca, cb in zip(a.capsules, b.capsules, strict=True):
        np.testing.assert_array_equal(ca.T_link_capsule, cb.T_link_capsule)
        assert (ca.radius_m, ca.length_m) == (cb.radius_m, cb.length_m)
    again = CapsuleModel.from_json(json.loads(files[0].read_text()))
    assert again.to_json() == a.to_json()


def test_to_arrays_layout(ur5, cache):
    m = fit_capsules(ur5, per_link=2, cache_dir=cache, exact_pair_threshold=1.0)
    arr = m.to_arrays()
    n = len(m.capsules)
    assert arr["capsule_pose"].shape == (n, 4, 4) and arr["capsule_frame"].dtype == np.int32
    assert arr["capsule_radius"].shape == (n,) and len(arr["capsule_link"]) == n
    assert arr["primitive_size"].shape == (len(m.primitives), 3)
    for link, frame in zip(arr["capsule_link"], arr["capsule_frame"], strict=True):
        assert ur5.model.frames[int(frame)].name == link


@pytest.mark.parametrize("kwargs", [{"per_link": 0}, {"per_link": 2.5}, {"margin_m": -1e-3}])
def test_invalid_arguments(ur5, kwargs, tmp_path):
    with pytest.raises(InvalidInputError):
        fit_capsules(ur5, cache_dir=tmp_path, **kwargs)


@pytest.mark.parametrize("per_link", [1, 3])
def test_fast_never_free_where_exact_collides(dual, per_link):
    """The conservative guarantee on the shipped robot (committed cache), with fruit."""
    model = fit_capsules(dual, per_link=per_link)
    scene = generate_orchard(seed=0, n_fruits=30).to_scene(include=("fruits", "branches"))
    exact = CollisionChecker(dual, scene)
    fast = CollisionChecker(dual, scene, model)
    pessimistic = CollisionChecker(
        dual,
        scene,
        CapsuleModel(model.capsules, model.primitives, model.per_link, model.margin_m, ""),
    )
    rng = np.random.default_rng(per_link)
    lo = np.maximum(dual.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(dual.model.upperPositionLimit, np.pi)
    n_free = {"exact": 0, "fast": 0, "wraps only": 0}
    for _ in range(250):
        q = rng.uniform(lo, hi)
        e, f, p = exact.in_collision(q), fast.in_collision(q), pessimistic.in_collision(q)
        assert not (e and not f), f"false free at q={q.tolist()}"
        assert not (f and not p), "mesh confirmation may only remove wrap-only contacts"
        n_free["exact"] += not e
        n_free["fast"] += not f
        n_free["wraps only"] += not p
    assert n_free["fast"] >= n_free["wraps only"]
    assert n_free["fast"] > 0.5 * n_free["exact"] > 0
