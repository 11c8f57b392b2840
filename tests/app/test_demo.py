from __future__ import annotations

import numpy as np
import pytest

from harvest_plan.app.demo import DemoConfig, perceive_stop, targets_from_perception
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.scene.orchard import generate_orchard
from perception import SAME_FRUIT_DISTANCE_M


@pytest.fixture(scope="module")
def stop():
    return generate_orchard(seed=0, n_fruits=60), DualArmRobot.default()


def test_uncertain_fruit_are_apart_from_the_targets(stop) -> None:
    orchard, robot = stop
    targets, uncertain = perceive_stop(orchard, robot, 0, uncertain_score_threshold=0.1)
    assert targets and uncertain  # seed 0 has fruit the detector is unsure of
    centres = np.array([t.centre_world for t in targets])
    for u in uncertain:
        assert u.name.startswith("uncertain_")
        assert np.linalg.norm(centres - u.centre_world, axis=1).min() > SAME_FRUIT_DISTANCE_M
    # The targets do not depend on the uncertain list.
    same = targets_from_perception(orchard, robot, 0)
    assert [t.name for t in same] == [t.name for t in targets]
    assert np.allclose([t.centre_world for t in same], centres)


@pytest.mark.parametrize("threshold", [None, 0.99])
def test_no_uncertain_fruit_without_a_lower_threshold(stop, threshold) -> None:
    orchard, robot = stop
    assert perceive_stop(orchard, robot, 0, uncertain_score_threshold=threshold)[1] == []


@pytest.mark.parametrize("padding", [-0.001, float("nan"), float("inf")])
def test_a_negative_or_non_finite_fruit_padding_is_refused(padding) -> None:
    with pytest.raises(InvalidInputError, match="fruit_padding_m"):
        DemoConfig(fruit_padding_m=padding)


def test_the_preview_gets_the_platform_fields_only_where_it_has_them() -> None:
    import dataclasses

    from harvest_plan.app.demo import preview_run_kwargs
    from harvest_plan.app.preview import PreviewRun

    extra = {"platform_poses": np.eye(4)[None], "actions": {}, "picked_by": {}}
    names = {f.name for f in dataclasses.fields(PreviewRun)}
    got = preview_run_kwargs(names, extra)
    assert set(got) == set(extra) & names
    assert preview_run_kwargs(names | set(extra), extra) == extra
    assert preview_run_kwargs(set(), extra) == {}


def test_the_row_demo_writes_one_record_per_fruit(tmp_path) -> None:
    import json

    from harvest_plan.app.demo import RowDemoConfig, run_row_demo
    from harvest_plan.executive.executive import ExecutiveParams

    cfg = RowDemoConfig(
        seed=1,
        row_length_m=1.8,
        targets="ground-truth",
        executive=ExecutiveParams(planning_time_s=0.5),
        max_stops=1,
    )
    stages: list[str] = []
    res = run_row_demo(cfg, out_dir=tmp_path, progress=lambda s, a, k: stages.append(s))
    rep = json.loads((tmp_path / "report.json").read_text())
    assert len(rep["fruits"]) == rep["n_fruits"] == res.run.row.n_fruits
    assert rep["n_harvested"] == sum(f["outcome"] == "harvested" for f in rep["fruits"])
    assert rep["n_stops"] == 1 and rep["targets_source"] == "ground-truth"
    assert stages[-1] == "preview" and "audit" in stages
    assert (tmp_path / "preview.html").stat().st_size > 0


def test_fruit_coloured_occupancy_marks_fruit_not_foliage(stop) -> None:
    from harvest_plan.app.demo import perceive_observations
    from harvest_plan.executive.occupancy import OccupancyParams, occupancy_obstacles

    orchard, robot = stop
    segs = (
        np.vstack([orchard.post_p0, orchard.wire_p0, orchard.branch_p0]),
        np.vstack([orchard.post_p1, orchard.wire_p1, orchard.branch_p1]),
        np.concatenate([orchard.post_radius, orchard.wire_radius, orchard.branch_radius]),
    )
    on_fruit = {}
    for coloured in (False, True):
        pts: list[np.ndarray] = []
        perceive_observations(orchard, robot, 0, points_out=pts, fruit_coloured_points=coloured)
        # No fruit known: every fruit pixel is unexplained, as if the detector saw none.
        boxes = occupancy_obstacles(
            np.vstack(pts),
            OccupancyParams(blob_spheres=False),
            np.zeros((0, 3)),
            np.zeros(0),
            *segs,
        )
        c = np.array([b.pose[:3, 3] for b in boxes])
        d = np.linalg.norm(c[:, None] - orchard.fruit_centre[None], axis=2)
        on_fruit[coloured] = (
            len(c),
            float(np.mean(np.any(d <= orchard.fruit_radius + 0.03, axis=1))),
        )
    (n_all, frac_all), (n_col, frac_col) = on_fruit[False], on_fruit[True]
    assert frac_col >= 0.95 and frac_all < frac_col - 0.2  # leaves, background: not fruit
    assert 0 < n_col < n_all


def test_perception_targets_without_the_package_are_refused_not_replaced(monkeypatch) -> None:
    from harvest_plan.app import demo

    monkeypatch.setattr(demo, "perception_available", lambda: False)
    for run in (demo.run_demo, demo.run_row_demo):
        with pytest.raises(InvalidInputError, match=r"install 'harvest_plan\[perception\]'"):
            run(out_dir=None)
