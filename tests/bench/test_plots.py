from __future__ import annotations

from typing import Any

import pytest

pytest.importorskip("matplotlib")

from matplotlib.axes import Axes  # noqa: E402
from records_support import make_record

from harvest_plan.bench.plots import box_plots  # noqa: E402
from harvest_plan.bench.records import RunRecord  # noqa: E402


def _rec(**kw: Any) -> RunRecord:
    return make_record(**kw)


def test_one_box_per_target_and_planner_with_the_peer_hatched(tmp_path, monkeypatch) -> None:
    recs = [
        _rec(target=t, planner=p, seed=s, path_plan_s=0.01 * (s + 1) * (1 + k))
        for k, t in enumerate(("target1", "target2"))
        for p in ("TRRT", "RRTConnect", "py-RRTConnect")
        for s in range(5)
    ]
    boxes: list[tuple[float, list[float], Any]] = []
    original = Axes.boxplot

    def spy(self, data, *args, **kwargs):
        out = original(self, data, *args, **kwargs)
        boxes.append((kwargs["positions"][0], list(data[0]), out["boxes"][0]))
        return out

    monkeypatch.setattr(Axes, "boxplot", spy)
    paths = box_plots(recs, tmp_path, planners=["TRRT", "RRTConnect", "py-RRTConnect"])
    assert [p.name for p in paths] == ["planning_time.png", "execution_time.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    planning = boxes[:6]
    assert len(boxes) == 12  # 2 targets x 3 planners, for each of the two figures
    # Boxes of target1 sit around x = 0, of target2 around x = 1; each holds its own runs only.
    assert all(abs(pos) < 0.5 for pos, _, _ in planning[:3])
    assert all(abs(pos - 1) < 0.5 for pos, _, _ in planning[3:])
    assert planning[0][1] == pytest.approx([0.01, 0.02, 0.03, 0.04, 0.05])
    assert planning[3][1] == pytest.approx([0.02, 0.04, 0.06, 0.08, 0.10])
    assert [bool(b.get_hatch()) for _, _, b in planning] == [False, False, True] * 2


def test_missing_planner_on_a_target_leaves_a_gap(tmp_path, monkeypatch) -> None:
    recs = [_rec(target="a", planner="A"), _rec(target="b", planner="B")]
    calls = []
    original = Axes.boxplot
    monkeypatch.setattr(
        Axes, "boxplot", lambda self, d, *a, **k: calls.append(d) or original(self, d, *a, **k)
    )
    box_plots(recs, tmp_path)
    assert len(calls) == 4  # one box per (target, planner) that ran, per figure
