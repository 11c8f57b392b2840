"""The fast model's capsule layer: its closed forms, and the verdicts it must keep."""

from __future__ import annotations

import numpy as np
import pytest
from planning_support import crude_capsules, motion_like_states

from harvest_plan import _core
from harvest_plan.planning.options import PlanOptions
from harvest_plan.planning.planner import Planner
from harvest_plan.scene.scene import Box, Capsule, Cylinder, Scene, Sphere


def _brute_segment_distance(a0, a1, b0, b1, n: int = 2001) -> tuple[float, float]:
    """Upper bound of the segment distance and its slack: the exact point-to-segment distance
    of ``n`` points of the first segment, minimised (the minimum is off by at most half a step
    of the first segment's length)."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    p = a0 + s * (a1 - a0)
    d = b1 - b0
    dd = float(d @ d)
    t = np.zeros(n) if dd == 0 else np.clip((p - b0) @ d / dd, 0.0, 1.0)
    q = b0 + t[:, None] * d
    return float(np.min(np.linalg.norm(p - q, axis=1))), float(
        0.5 * np.linalg.norm(a1 - a0) / (n - 1)
    )


def _segment_cases(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, ...]]:
    cases = []
    for k in range(n):
        a0, a1, b0, b1 = (rng.normal(0.0, 0.5, 3) for _ in range(4))
        kind = k % 5
        if kind == 1:  # a point against a segment
            a1 = a0.copy()
        elif kind == 2:  # a segment against a point
            b1 = b0.copy()
        elif kind == 3:  # parallel (overlapping or not)
            b1 = b0 + rng.uniform(-2.0, 2.0) * (a1 - a0)
        elif kind == 4:  # nearly parallel, close
            b0 = a0 + rng.normal(0.0, 0.02, 3)
            b1 = a1 + rng.normal(0.0, 1e-7, 3)
        cases.append((a0, a1, b0, b1))
    return cases


def test_segment_distance_matches_a_brute_force():
    rng = np.random.default_rng(3)
    for a0, a1, b0, b1 in _segment_cases(rng, 600):
        got = _core.segment_distance(a0, a1, b0, b1)
        upper, slack = _brute_segment_distance(a0, a1, b0, b1)
        # Never above the true distance (the layer must not call touching capsules apart) ...
        assert got <= upper + 1e-12, (a0, a1, b0, b1)
        # ... and not below it by more than the brute force's own resolution.
        assert got >= upper - slack - 1e-12, (a0, a1, b0, b1)
        assert _core.segment_distance(b0, b1, a0, a1) == pytest.approx(got, abs=1e-9)


def _point_box_distance(p: np.ndarray, T: np.ndarray, half: np.ndarray) -> np.ndarray:
    local = (p - T[:3, 3]) @ T[:3, :3]
    return np.linalg.norm(local - np.clip(local, -half, half), axis=-1)


def test_capsule_box_test_is_conservative_and_not_vacuous():
    rng = np.random.default_rng(4)
    apart_seen = doubt_seen = 0
    for _ in range(1500):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        T = np.eye(4)
        T[:3, :3] = q * np.sign(np.linalg.det(q))
        T[:3, 3] = rng.normal(0.0, 0.1, 3)
        half = rng.uniform(0.01, 0.3, 3)
        a0 = rng.normal(0.0, 0.5, 3)
        a1 = a0 + rng.normal(0.0, 0.3, 3)
        r = rng.uniform(0.005, 0.1)
        s = np.linspace(0.0, 1.0, 4001)[:, None]
        dist = float(np.min(_point_box_distance(a0 + s * (a1 - a0), T, half)))
        apart = _core.capsule_box_apart(a0, a1, r, T, half)
        if apart:
            apart_seen += 1
            assert dist > r, (a0, a1, r, T, half)  # proven free must be free
        else:
            doubt_seen += 1
        if dist > r + np.linalg.norm(half) + 0.01:
            assert apart  # clearly apart: the test must see it (the layer must pay)
    assert apart_seen > 100 and doubt_seen > 100


def _mixed_scene(seed: int) -> Scene:
    """Every closed-form kind the layer handles: spheres, capsules, cylinders, boxes."""
    rng = np.random.default_rng(seed)
    objs = []
    for i in range(24):
        d, a = rng.uniform(0.25, 0.8), rng.uniform(-np.pi, np.pi)
        c = np.array([d * np.cos(a), d * np.sin(a), rng.uniform(0.0, 0.8)])
        kind = i % 4
        if kind == 0:
            objs.append(Sphere.at(f"s{i}", c, rng.uniform(0.02, 0.06)))
        else:
            e = c + rng.normal(0.0, 0.25, 3)
            if kind == 1:
                objs.append(Capsule.between(f"c{i}", c, e, rng.uniform(0.005, 0.03)))
            elif kind == 2:
                objs.append(Cylinder.between(f"y{i}", c, e, rng.uniform(0.005, 0.03)))
            else:
                q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
                T = np.eye(4)
                T[:3, :3] = q * np.sign(np.linalg.det(q))
                T[:3, 3] = c
                objs.append(Box(f"b{i}", tuple(rng.uniform(0.02, 0.3, 3)), T))
    return Scene(tuple(objs))


@pytest.mark.parametrize("robot_kind", ["ur5", "ur5 partial", "dual_arm"])
def test_capsule_layer_keeps_every_fast_verdict(ur5, ur5_planner, dual_arm, robot_kind):
    # The layer only proves pairs free that are free: the fast verdicts with it must equal
    # those of the culled loops without it, state by state, in both pair orders, whole-robot
    # and restricted to a joint group, and stay conservative against the meshes. "partial":
    # two links without capsules keep their meshes in the fast model, outside the layer.
    moving: list[int] = []
    if robot_kind == "ur5":
        planner = ur5_planner
        handle = planner._make_handle(_mixed_scene(5))
    elif robot_kind == "ur5 partial":
        caps = crude_capsules(ur5)
        drop = {"wrist_2_link", "forearm_link"}
        kept = type(caps)(tuple(c for c in caps.capsules if c.link_name not in drop))
        assert len(kept.capsules) < len(caps.capsules)
        planner = Planner(ur5, capsules=kept)
        handle = planner._make_handle(_mixed_scene(7))
    else:
        from harvest_plan.scene.orchard import generate_orchard

        planner = Planner(dual_arm)
        handle = planner._make_handle(generate_orchard(n_fruits=30, seed=1).to_scene())
        moving = [int(i) for i in dual_arm.groups["upper"].q_indices]
    w = planner.world
    for mv in ([], moving) if moving else ([],):
        Q = motion_like_states(planner.robot, 3000, seed=6, moving=mv or None, uniform=0.5)
        exact = np.asarray(w.check(Q, "exact", "broad", handle), dtype=bool)
        assert 0.05 < exact.mean() < 0.95  # both verdicts present
        old, _ = w.time_checks(Q, "fast", "culled", handle, moving=mv, prefilter=False)
        old = np.asarray(old, dtype=bool)
        assert not np.any(old & ~exact)
        for ordering in (False, True):
            for model, method in (("fast", "culled"), ("hybrid", "")):
                new, _ = w.time_checks(
                    Q, model, method, handle, moving=mv, ordering=ordering, prefilter=True
                )
                ref = old if model == "fast" else exact
                np.testing.assert_array_equal(
                    np.asarray(new, dtype=bool), ref, err_msg=f"{model} {ordering} {bool(mv)}"
                )


def test_capsule_prefilter_option_reaches_the_core():
    assert PlanOptions().capsule_prefilter is True
    kw = dict(planner="TRRT", params={}, time_limit_s=1.0, seed=0, simplify=True, collision="fast")
    assert PlanOptions(capsule_prefilter=False).core_settings(**kw).capsule_prefilter is False
    assert PlanOptions().core_settings(**kw).capsule_prefilter is True
