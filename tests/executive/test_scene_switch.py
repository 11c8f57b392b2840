from __future__ import annotations

import numpy as np

from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.scene.scene import Scene, Sphere


class _Recorder:
    def __init__(self) -> None:
        self.scenes: list[Scene] = []

    def set_scene(self, scene: Scene) -> None:
        self.scenes.append(scene)


def _scene() -> Scene:
    return Scene((Sphere.at("fruit_0", np.zeros(3), 0.04), Sphere.at("fruit_1", np.ones(3), 0.04)))


def test_scene_is_set_only_when_the_variant_changes() -> None:
    rec = _Recorder()
    switch = SceneSwitch(rec)  # type: ignore[arg-type]
    base = _scene()
    switch.use(base, frozenset(), ())
    switch.use(base, frozenset(), ())
    assert len(rec.scenes) == 1
    switch.use(base, frozenset({"fruit_0", "not_there"}), (("fruit_0", "upper_ee"),))
    assert len(rec.scenes) == 2
    assert list(rec.scenes[-1].names) == ["fruit_1"] and not rec.scenes[-1].allowed
    switch.use(base, frozenset(), (("fruit_1", "upper_ee"),))
    assert ("fruit_1", "upper_ee") in rec.scenes[-1].allowed


def test_robot_only_and_forget_force_the_next_set() -> None:
    rec = _Recorder()
    switch = SceneSwitch(rec)  # type: ignore[arg-type]
    base = _scene()
    switch.use(base, frozenset(), ())
    switch.use_robot_only()
    assert list(rec.scenes[-1].names) == []
    switch.use_robot_only()
    assert len(rec.scenes) == 3  # the empty scene is never matched again
    switch.use(base, frozenset(), ())
    switch.forget()
    switch.use(base, frozenset(), ())
    assert len(rec.scenes) == 5


def test_a_new_scene_never_passes_for_a_freed_one() -> None:
    # Two temporaries in a row: with an id-only key, CPython often gives the second the
    # first one's freed address and the switch would skip it.
    rec = _Recorder()
    switch = SceneSwitch(rec)  # type: ignore[arg-type]
    for _ in range(5):
        switch.use(_scene(), frozenset(), ())
    assert len(rec.scenes) == 5
