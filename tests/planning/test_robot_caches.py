"""Robot-only work is done once: the mesh-checked pair choice on disk, the world by content."""

from __future__ import annotations

import json

import numpy as np

from harvest_plan.collision.robot_cache import CACHE_ENV, cache_dir
from harvest_plan.planning import contexts
from harvest_plan.planning.planner import Planner, plan
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.scene import Scene


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert cache_dir() == tmp_path / "x" / "harvest_plan"


def test_mesh_checked_pairs_are_cached_and_a_bad_entry_is_recomputed(
    monkeypatch, tmp_path, dual_arm
):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    first = Planner(dual_arm, pair_samples=300)
    entries = list(tmp_path.glob("mesh_pairs_*.json"))
    assert len(entries) == 1
    stored = json.loads(entries[0].read_text())
    assert [tuple(p) for p in stored["pairs"]] == list(first.fast_mesh_link_pairs)
    # a cached answer is used as is (write a different one and see it come back)
    stored["pairs"] = [list(first.exact_link_pairs[0])]
    entries[0].write_text(json.dumps(stored))
    assert Planner(dual_arm, pair_samples=300).fast_mesh_link_pairs == (
        tuple(first.exact_link_pairs[0]),
    )
    # an entry of another key, or garbage, is ignored and recomputed
    entries[0].write_text("{not json")
    again = Planner(dual_arm, pair_samples=300)
    assert again.fast_mesh_link_pairs == first.fast_mesh_link_pairs
    # other settings: another entry
    Planner(dual_arm, pair_samples=301)
    assert len(list(tmp_path.glob("mesh_pairs_*.json"))) == 2


def test_plan_shares_the_world_between_objects_of_one_robot(dual_arm):
    other = DualArmRobot.default()
    assert contexts.robot_content_key(other) == contexts.robot_content_key(dual_arm)
    home = dual_arm.home()
    start = home[dual_arm.groups["upper"].q_indices]
    goal = start + 0.1
    plan(dual_arm, "upper", Scene(()), start, goal, seed=1, collision="exact")
    n = len(contexts._SHARED)
    res = plan(other, "upper", Scene(()), start, goal, seed=1, collision="exact")
    assert len(contexts._SHARED) == n and res.success
    from harvest_plan.planning.planner import _CONTEXTS

    assert _CONTEXTS[other] is _CONTEXTS[dual_arm]
    np.testing.assert_allclose(res.path[0], start)
