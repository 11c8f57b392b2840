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


def test_sphere_trees_come_back_from_disk_and_a_corrupt_file_is_rebuilt(monkeypatch, tmp_path):
    # Every mesh's sphere tree is written once to the cache folder and read back by a later
    # process (here: after forgetting the trees in memory) with the same verdicts; a file
    # that fails its checks (one byte flipped, or cut short) is ignored, rebuilt and written
    # again, byte for byte.
    from planning_support import crude_capsules, motion_like_states

    from benchmarks.throughput_scenes import cage_scene, ur5_gripper_robot
    from harvest_plan._core import clear_sphere_tree_memory

    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    robot = ur5_gripper_robot(tmp_path / "gripper")
    caps = crude_capsules(robot)
    scene, _, _ = cage_scene(np.random.default_rng(5))
    Q = motion_like_states(robot, 1500, seed=3, uniform=0.5)

    def verdicts(p: Planner) -> list[np.ndarray]:
        h = p._make_handle(scene)
        return [
            np.asarray(p.world.time_checks(Q, model, method, h)[0], dtype=bool)
            for model, method in (("exact", "broad"), ("fast", "culled"))
        ]

    clear_sphere_tree_memory()
    ref = verdicts(Planner(robot, capsules=caps))
    files = sorted((tmp_path / "cache" / "sphere_trees").glob("sphere_tree_*.bin"))
    n_meshes = len({g.meshPath for g in robot.collision_model.geometryObjects if g.meshPath})
    assert 0 < len(files) <= n_meshes  # one per mesh content (equal meshes share a file)
    original = {f: f.read_bytes() for f in files}
    stamps = {f: f.stat().st_mtime_ns for f in files}

    clear_sphere_tree_memory()
    loaded = verdicts(Planner(robot, capsules=caps))
    assert {f: f.stat().st_mtime_ns for f in files} == stamps  # read, not rebuilt
    for a, b in zip(loaded, ref, strict=True):
        np.testing.assert_array_equal(a, b)

    for k, f in enumerate(files):
        data = bytearray(original[f])
        if k % 2:
            data = data[: len(data) // 2]
        else:
            data[len(data) // 2] ^= 0x55
        f.write_bytes(bytes(data))
    clear_sphere_tree_memory()
    rebuilt = verdicts(Planner(robot, capsules=caps))
    assert {f: f.read_bytes() for f in files} == original
    for a, b in zip(rebuilt, ref, strict=True):
        np.testing.assert_array_equal(a, b)
