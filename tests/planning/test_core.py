"""The compiled core: collision world (exact meshes, fast capsules, scene) and path validation."""

from __future__ import annotations

import numpy as np
import pytest
from planning_support import motion_like_states

from harvest_plan import _core
from harvest_plan.exceptions import SceneError
from harvest_plan.planning.options import REQUIRED_PLANNERS, available_planners, planner_parameters
from harvest_plan.planning.planner import Planner
from harvest_plan.scene.scene import Box, Scene, Sphere


def _ball_scene(n: int = 20, seed: int = 0) -> Scene:
    rng = np.random.default_rng(seed)
    objs = []
    for i in range(n):
        d = rng.uniform(0.3, 0.8)
        a = rng.uniform(-np.pi, np.pi)
        c = (d * np.cos(a), d * np.sin(a), rng.uniform(0.0, 0.7))
        objs.append(Sphere.at(f"fruit_{i}", c, rng.uniform(0.035, 0.05)))
    objs.append(Box("post", (0.08, 0.08, 1.0), _translate(0.5, -0.5, 0.5)))
    return Scene(tuple(objs))


def _translate(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _random_q(planner: Planner, n: int, seed: int) -> np.ndarray:
    lo, hi = planner.robot.model.lowerPositionLimit, planner.robot.model.upperPositionLimit
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, planner.robot.model.nq))


def test_required_planners_are_exposed():
    assert set(REQUIRED_PLANNERS) <= set(available_planners())
    names = {p.name for p in planner_parameters("TRRT")}
    assert {"range", "goal_bias", "init_temperature", "frontier_threshold"} <= names


def test_world_reads_joints_and_limits_from_the_urdf(ur5, ur5_planner):
    w = ur5_planner.world
    assert w.nq == ur5.model.nq
    for name, iq, lo, hi, _vel in w.joints:
        j = ur5.model.getJointId(name)
        assert ur5.model.idx_qs[j] == iq
        assert lo == ur5.model.lowerPositionLimit[iq] and hi == ur5.model.upperPositionLimit[iq]


def test_brute_force_and_broad_phase_agree(ur5_planner):
    Q = _random_q(ur5_planner, 300, seed=1)
    handle = ur5_planner._make_handle(_ball_scene())
    brute = ur5_planner.world.check(Q, "exact", "brute", handle)
    broad = ur5_planner.world.check(Q, "exact", "broad", handle)
    assert brute == broad
    assert 0 < sum(brute) < len(Q)  # the sample holds both verdicts


def test_exact_core_matches_pinocchio_self_collision(ur5, ur5_planner):
    Q = _random_q(ur5_planner, 200, seed=2)
    core = ur5_planner.is_free(Q, "exact", scene=Scene(()))
    py = np.array([not ur5.in_collision(q) for q in Q])
    np.testing.assert_array_equal(core, py)


def test_fast_model_is_conservative(ur5_planner):
    Q = _random_q(ur5_planner, 1500, seed=3)
    scene = _ball_scene()
    fast = ur5_planner.is_free(Q, "fast", scene=scene)
    exact = ur5_planner.is_free(Q, "exact", scene=scene)
    assert fast.sum() > 0
    assert not np.any(fast & ~exact), "fast said free where exact collides"


def test_allowed_pairs_let_a_link_touch_an_object(ur5, ur5_planner):
    q = np.array([0.0, -1.0, 1.0, 0.0, 0.5, 0.0])
    tip = ur5.frame_pose("ee_link", q)[:3, 3]
    ball = Sphere.at("target", tip, 0.04)
    touching = Scene((ball,))
    assert not ur5_planner.is_free(q, "exact", scene=touching)
    assert "target" in ur5_planner.explain(q, "exact", scene=touching)
    links = {ur5.link_of_geometry(i) for i in range(len(ur5.collision_model.geometryObjects))}
    near = [ln for ln in links if ln in ("ee_link", "wrist_3_link", "wrist_2_link")]
    allowed = Scene((ball,), frozenset(("target", ln) for ln in near))
    assert ur5_planner.is_free(q, "exact", scene=allowed)


def test_clearance_falls_as_an_obstacle_approaches(ur5, ur5_planner):
    q = np.array([0.0, -1.0, 1.0, 0.0, 0.5, 0.0])
    tip = ur5.frame_pose("ee_link", q)[:3, 3]
    d = []
    for gap in (0.3, 0.2, 0.1, 0.05):
        scene = Scene((Sphere.at("ball", tip + np.array([0.0, 0.0, 0.04 + gap + 0.1]), 0.04),))
        d.append(float(ur5_planner.clearance(q, "exact", cap_m=1.0, scene=scene)[0]))
    assert all(a > b for a, b in zip(d, d[1:], strict=False))
    touching = Scene((Sphere.at("ball", tip, 0.04),))
    assert ur5_planner.clearance(q, "exact", scene=touching)[0] == 0.0
    far = Scene((Sphere.at("ball", (5.0, 5.0, 5.0), 0.04),))
    assert ur5_planner.clearance(q, "fast", cap_m=0.05, scene=far)[0] == 0.05


def test_validation_catches_a_path_through_an_obstacle(ur5, ur5_planner):
    a = np.array([-1.0, -0.6, 0.6, 0.0, 0.0, 0.0])
    b = np.array([1.0, -0.6, 0.6, 0.0, 0.0, 0.0])
    mid = a.copy()
    mid[0] = 0.0
    tip = ur5.frame_pose("ee_link", mid)[:3, 3]
    scene = Scene((Sphere.at("ball", tip, 0.05),))
    ok_a, _, _ = ur5_planner.validate_path("arm", a[None], scene=scene)
    ok_b, _, _ = ur5_planner.validate_path("arm", b[None], scene=scene)
    assert ok_a and ok_b
    ok, msg, n = ur5_planner.validate_path("arm", np.stack([a, b]), scene=scene)
    assert not ok and "segment 0" in msg and "ball" in msg
    assert n >= 2
    # The dense check visits states between the waypoints: 2 rad at 0.01 rad per step.
    ok, _, n = ur5_planner.validate_path("arm", np.stack([a, b]), scene=Scene(()))
    assert ok and n >= 200


def test_scene_errors_are_scene_errors(ur5_planner):
    with pytest.raises(SceneError, match="unknown robot links"):
        ur5_planner.set_scene(Scene((Sphere.at("s", (1, 1, 1), 0.1),), frozenset({("s", "nope")})))


def test_core_rejects_bad_capsule_links(ur5):
    with pytest.raises(ValueError, match="unknown link"):
        _core.World(
            ur5.urdf_xml,
            list(ur5.package_dirs),
            [],
            [],
            ["no_such_link"],
            np.eye(4)[None],
            np.array([0.1]),
            np.array([0.1]),
        )


_BALL_URDF = """<robot name="ball">
  <link name="base"/>
  <link name="ball">
    <collision><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
  <joint name="spin" type="revolute">
    <parent link="base"/><child link="ball"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>"""


@pytest.mark.parametrize(("face_z", "touches"), [(0.095, False), (0.08, True)])
def test_a_cylinder_is_checked_as_a_cylinder_not_its_bounding_capsule(face_z, touches):
    """The core tests a cylinder against its bounding capsule first (closed form, cheap); the
    capsule's end cap reaches past the flat end, so a ball beside the end face, inside the
    capsule but outside the cylinder, must still read free."""
    from harvest_plan.robot.robot import Robot
    from harvest_plan.scene.scene import Cylinder

    robot = Robot(_BALL_URDF, (), groups={"spin": ["spin"]})
    planner = Planner(robot, fast=False)
    # Ball r = 0.1 at the origin; a vertical cylinder r = 0.05, its axis 0.1 m off the ball's
    # centre, its lower face at face_z. The nearest point of the cylinder is its rim, at
    # sqrt(0.05² + face_z²) from the centre (0.107 free, 0.094 touching); the bounding
    # capsule's cap centre is sqrt(0.1² + face_z²) < 0.15 away, so the capsule overlaps the
    # ball in both cases, and so do the two bounding boxes (no broad-phase shortcut).
    cylinder = Cylinder("stem", 0.05, 0.4, _translate(0.1, 0.0, face_z + 0.2))
    assert np.hypot(0.05, face_z) > 0.1 if not touches else np.hypot(0.05, face_z) < 0.1
    q = np.zeros((1, 1))
    assert planner.is_free(q, "exact", scene=Scene((cylinder,)))[0] == (not touches)


def test_restricted_checks_agree_with_full_checks_and_stay_conservative(dual_arm):
    """Planning restricts the checker to the planned joints (still objects placed once, their
    pairs culled as a group, mesh-checked pairs skipped where their capsules or hulls are
    apart): the verdicts must be those of the full check and of the check without shortcuts,
    and never free where the meshes collide."""
    from harvest_plan.scene.orchard import generate_orchard

    planner = Planner(dual_arm)
    scene = generate_orchard(seed=0, n_fruits=30).to_scene(include=("fruits", "branches"))
    handle = planner._make_handle(scene)
    grp = dual_arm.group("upper")
    rng = np.random.default_rng(7)
    Q = np.tile(dual_arm.neutral(), (1500, 1))
    Q[:, grp.q_indices] = rng.uniform(
        np.maximum(grp.lower, -np.pi), np.minimum(grp.upper, np.pi), size=(len(Q), grp.dof)
    )
    moving = [int(i) for i in grp.q_indices]
    full = np.array(planner.world.check(Q, "fast", "", handle))
    restricted = np.array(planner.world.check(Q, "fast", "", handle, moving=moving))
    brute = np.array(planner.world.check(Q, "fast", "brute", handle, moving=moving))
    exact = np.array(planner.world.check(Q, "exact", "", handle))
    plain, _ = planner.world.time_checks(Q, "fast", "", handle, moving=moving, shortcuts=False)
    np.testing.assert_array_equal(restricted, full)
    np.testing.assert_array_equal(brute, full)
    np.testing.assert_array_equal(np.array(plain), full)  # the shortcuts change no verdict
    assert 0.1 * len(Q) < full.sum() < 0.9 * len(Q)  # the sample holds both verdicts
    assert not np.any(full & ~exact), "fast said free where the meshes collide"
    with pytest.raises(ValueError, match="not in moving"):
        planner.world.check(Q[:2] + np.eye(2, Q.shape[1]), "fast", "", handle, moving=moving[:1])


# ---------------------------------------------------------------- the core driven directly
def _wall_handle(planner: Planner):
    T = _translate(0.75, 0.0, 0.15)
    return planner._make_handle(Scene((Box("wall", (0.9, 0.04, 0.9), T),)))


def test_core_checker_verdicts_match_the_exact_model(ur5_planner):
    """World.check: 'hybrid' gives the exact verdict, 'fast' is never free where exact collides,
    and first_collision reports a pair exactly where the check says 'in collision'."""
    w = ur5_planner.world
    handle = ur5_planner._make_handle(_ball_scene(seed=4))
    Q = _random_q(ur5_planner, 600, seed=5)
    exact = np.array(w.check(Q, "exact", "", handle))
    brute = np.array(w.check(Q, "exact", "brute", handle))
    hybrid = np.array(w.check(Q, "hybrid", "", handle))
    fast = np.array(w.check(Q, "fast", "", handle))
    np.testing.assert_array_equal(brute, exact)
    np.testing.assert_array_equal(hybrid, exact)
    assert not np.any(fast & ~exact), "fast said free where exact collides"
    assert 0 < exact.sum() < len(Q)
    kinds = set()
    links = {f.name for f in ur5_planner.robot.model.frames}
    scene_names = {f"fruit_{i}" for i in range(20)} | {"post"}
    for q, free in zip(Q[:200], exact[:200], strict=True):
        hit = w.first_collision(np.ascontiguousarray(q), "exact", handle)
        assert (hit is None) == bool(free)
        if hit is None:
            continue
        kinds.add(hit.kind)
        assert hit.link in links
        if hit.kind == "robot-scene":
            assert hit.other in scene_names and hit.other_object == hit.other
        else:
            assert hit.kind == "robot-robot" and hit.other in links and hit.other != hit.link
        assert str(hit).startswith(f"{hit.object} (link {hit.link}) vs ")
    assert kinds == {"robot-robot", "robot-scene"}  # the sample holds both kinds


def test_core_validate_path_reports_the_pair(ur5, ur5_planner):
    a = np.array([-1.0, -0.6, 0.6, 0.0, 0.0, 0.0])
    b = np.array([1.0, -0.6, 0.6, 0.0, 0.0, 0.0])
    idx = np.ascontiguousarray(ur5.group("arm").q_indices, dtype=np.int64)
    q0 = np.ascontiguousarray(ur5.neutral())
    out = ur5_planner.world.validate_path(
        np.stack([a, b]), idx, q0, 0.01, "exact", _wall_handle(ur5_planner)
    )
    assert not out.ok and out.first_bad_segment == 0
    assert out.collision.kind == "robot-scene" and out.collision.other == "wall"
    assert str(out.collision) in out.message and len(out.bad_q) == ur5.model.nq
    free = ur5_planner.world.validate_path(np.stack([a, a]), idx, q0, 0.01, "exact", None)
    assert free.ok and free.collision is None and free.first_bad_segment == -1


def _core_plan(planner: Planner, seed: int, simplify: bool, handle):
    grp = planner.robot.group("arm")
    s = _core.PlanSettings()
    s.planner, s.seed, s.simplify, s.collision = "RRTConnect", seed, simplify, "hybrid"
    s.time_limit_s = 10.0
    start = np.array([-1.0, -0.6, 0.6, 0.0, 0.0, 0.0])
    goal = np.array([1.0, -0.6, 0.6, 0.0, 0.0, 0.0])
    return planner.world.plan(
        np.ascontiguousarray(grp.q_indices, dtype=np.int64),
        np.ascontiguousarray(planner.robot.neutral()),
        np.ascontiguousarray(grp.lower),
        np.ascontiguousarray(grp.upper),
        start,
        goal,
        s,
        handle,
    )


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def test_core_simplifier_never_lengthens_and_passes_the_check(ur5, ur5_planner):
    """Same seed with and without simplification: the planner's raw path is the same (the
    simplifier draws its seed after planning), so the simplified one must be no longer, keep
    the ends, and pass the dense check with the planning model and with the exact meshes."""
    handle = _wall_handle(ur5_planner)
    idx = np.ascontiguousarray(ur5.group("arm").q_indices, dtype=np.int64)
    q0 = np.ascontiguousarray(ur5.neutral())
    shortened = 0
    for seed in range(1, 6):
        raw = _core_plan(ur5_planner, seed, False, handle)
        simp = _core_plan(ur5_planner, seed, True, handle)
        assert raw.status_name == simp.status_name == "EXACT_SOLUTION"
        assert raw.path.shape[1] == simp.path.shape[1] == 6 and raw.simplify_time_s == 0.0
        np.testing.assert_array_equal(simp.path[[0, -1]], raw.path[[0, -1]])
        assert _length(simp.path) <= _length(raw.path) + 1e-9
        shortened += _length(simp.path) < _length(raw.path) - 1e-6
        for model in ("hybrid", "exact"):
            check = ur5_planner.world.validate_path(simp.path, idx, q0, 0.01, model, handle)
            assert check.ok, (seed, model, check.message)
        assert np.isfinite(simp.cost) and simp.n_checks > raw.n_checks
    assert shortened >= 3  # the simplifier does work on these paths


@pytest.mark.parametrize("robot_kind", ["ur5", "dual_arm"])
def test_learned_pair_order_keeps_every_verdict(ur5_planner, dual_arm, robot_kind):
    # The online pair ordering (learned pairs first, objects placed lazily) must give the
    # verdicts of the fixed order, model by model, on states along motions (where it engages),
    # and the fast model stays conservative.
    if robot_kind == "ur5":
        planner = ur5_planner
        handle = planner._make_handle(_ball_scene(30, seed=4))
        moving: list[int] = []
    else:
        from harvest_plan.scene.orchard import generate_orchard

        planner = Planner(dual_arm)
        handle = planner._make_handle(generate_orchard(n_fruits=30, seed=0).to_scene())
        moving = [int(i) for i in dual_arm.groups["upper"].q_indices]
    Q = motion_like_states(planner.robot, 2000, seed=5, moving=moving or None)
    w = planner.world
    verdict = {}
    for model, method in (("fast", "culled"), ("hybrid", ""), ("exact", "broad")):
        for ordering in (False, True):
            for mv in ([], moving) if moving else ([],):
                free, _ = w.time_checks(Q, model, method, handle, moving=mv, ordering=ordering)
                verdict[model, ordering, bool(mv)] = np.asarray(free, dtype=bool)
    # the fast model without the narrow-phase shortcuts (its lazy kinematics place every
    # joint then), and its learned order with a restricted checker
    for mv in ([], moving) if moving else ([],):
        free, _ = w.time_checks(Q, "fast", "culled", handle, moving=mv, shortcuts=False)
        verdict["fast", True, bool(mv), "no shortcuts"] = np.asarray(free, dtype=bool)
    exact = verdict["exact", False, False]
    assert 0.05 < exact.mean() < 0.95  # both verdicts present
    for key, v in verdict.items():
        model = key[0]
        if model == "fast":
            assert not np.any(v & ~exact), key  # conservative
            np.testing.assert_array_equal(v, verdict["fast", False, False], err_msg=str(key))
        else:
            np.testing.assert_array_equal(v, exact, err_msg=str(key))


@pytest.mark.parametrize(
    ("q", "size", "centre"),
    [
        (
            [2.719645708810976, 2.9367776375788672, -1.1425601959911071, -0.5398922705396991,
             2.128100008053524, -0.5866735905335991],
            [0.22275004598018866, 0.39005944470641085, 0.14991283007495249],
            [-0.23701413472015997, 0.0076059003890591725, 0.025084232453065625],
        ),
        (
            [0.8165015197293437, 4.618120504740627, -1.3153577279909434, 6.225742837502873,
             1.667127817882129, -2.3944128516840384],
            [0.27161453974594074, 0.38860258337278686, 0.28907268780836887],
            [-0.13473841839042566, 0.3385945971490405, 0.6341770099051918],
        ),
    ],
)  # fmt: skip
def test_the_exact_model_catches_a_mesh_in_a_box_coal_misses_without_contacts(
    ur5_planner, q, size, centre
):
    # Found on 100k random UR5 states among boxes: the upper-arm mesh crosses the box, and
    # Coal 3.0.3 calls the pair free unless contacts are requested. The exact model (the
    # re-validation of every path) called both states free with the sphere trees, and Coal
    # alone did too.
    T = np.eye(4)
    T[:3, 3] = centre
    handle = ur5_planner._make_handle(Scene((Box("box", tuple(size), T),)))
    Q = np.ascontiguousarray([q])
    for spheres in (True, False):
        free, _ = ur5_planner.world.time_checks(Q, "exact", "broad", handle, spheres=spheres)
        assert not free[0], spheres
    free, _ = ur5_planner.world.time_checks(Q, "fast", "culled", handle)
    assert not free[0]


def test_fast_model_catches_a_contact_coal_misses_in_one_argument_order(dual_arm):
    # Found on 100k random orchard states (benchmarks/verify_verdicts.py): the upper tool's
    # cylinder sits 31 mm deep in the forearm mesh; Coal 3.0.3 reports the forearm's convex
    # hull free of the cylinder's bounding capsule in that argument order (and finds the contact
    # in the other). The fast model must not call this state free.
    planner = Planner(dual_arm)
    q = np.array(
        [0.837142607365, 0.847196371078, -1.750780920573, -4.548908280893, -5.034084832313,
         -3.983559980144, -1.080569676074, -1.680863515001, -2.399375694107, 2.490988826023,
         1.800401947095, -5.353025262204]
    )  # fmt: skip
    assert not planner.is_free(q, "exact", scene=Scene(()))
    assert not planner.is_free(q, "fast", scene=Scene(()))
