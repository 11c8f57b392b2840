from __future__ import annotations

import json
import re
import shutil
import subprocess
import types
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from harvest_plan.app.preview import PreviewRun, preview_html, write_preview
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.scene.orchard import generate_orchard
from harvest_plan.scene.scene import Scene, Sphere

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FRUIT_RGB = np.array([0xD2, 0x3C, 0x28])  # the preview's apple red
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="Debian chromium is not installed (apt-get install chromium); CI installs it",
)


def _scene() -> Scene:
    # Big red fruit in the canopy in front of the robot, one of them hidden during the run.
    return Scene(
        (
            Sphere.at("apple_0", (0.0, 0.75, 1.45), 0.08),
            Sphere.at("apple_1", (0.3, 0.75, 1.2), 0.08),
            Sphere.at("apple_2", (-0.3, 0.75, 1.0), 0.08),
        )
    )


def _run(robot, hidden: str = "apple_2", **kwargs) -> PreviewRun:
    t = np.linspace(0.0, 2.0, 21)
    q = np.tile(robot.neutral(), (t.size, 1))
    q[:, robot.groups["upper"].q_indices[0]] = np.linspace(0.0, 1.0, t.size)
    return PreviewRun(t, q, {hidden: 1.0}, ("upper_ee_tip",), **kwargs)


def _data(html: str) -> dict:
    m = re.search(r'<script id="hp-data" type="application/json">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1))


def _chromium(args: list[str], tmp_path: Path, name: str) -> subprocess.CompletedProcess:
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--virtual-time-budget=15000",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={tmp_path / ('profile_' + name)}",
        "--window-size=800,600",
        *args,
    ]
    return subprocess.run(cmd, check=True, timeout=120, capture_output=True, text=True)


def _screenshot(html_path: Path, tmp_path: Path, name: str, hash_: str = "clean") -> np.ndarray:
    from PIL import Image  # a meshcat dependency

    png = tmp_path / f"{name}.png"
    _chromium([f"--screenshot={png}", html_path.as_uri() + "#" + hash_], tmp_path, name)
    assert png.is_file(), f"chromium wrote no screenshot at {png}"
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def _dom(html_path: Path, tmp_path: Path, name: str, hash_: str) -> str:
    return _chromium(["--dump-dom", html_path.as_uri() + "#" + hash_], tmp_path, name).stdout


def _fruit_mask(img: np.ndarray) -> np.ndarray:
    return np.all(np.abs(img - FRUIT_RGB) < 60, axis=-1) & (img[..., 0] > 120)


def _grey_mask(img: np.ndarray) -> np.ndarray:
    # The UR meshes render grey/black-blue; the sky and the ground are saturated.
    sat = img.max(axis=-1) - img.min(axis=-1)
    return (sat < 30) & (img.max(axis=-1) > 20)


def test_html_is_self_contained_and_titled(dual_arm) -> None:
    html = preview_html(dual_arm, _scene(), _run(dual_arm), title="Row 3 <test>")
    assert "MeshCat.Viewer" in html
    # No external scripts, stylesheets or images: everything is inlined.
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=\"?https?:", html)
    assert "<title>Row 3 &lt;test&gt;</title>" in html
    data = _data(html)
    assert data["overlay"]["title"] == "Row 3 <test>"
    assert data["ground"] is not None and data["legend"]


def test_each_mesh_is_stored_once_and_primitives_are_instanced(dual_arm) -> None:
    data = _data(preview_html(dual_arm, _scene(), _run(dual_arm)))
    mesh_objs = [g for g in dual_arm.visual_model.geometryObjects if g.meshPath.endswith(".dae")]
    files = {g.meshPath for g in mesh_objs}
    assert len(data["meshes"]) == len(files)
    assert sum("mesh" in g for g in data["robot"]["geoms"]) == len(mesh_objs)
    # One batch for the three same-coloured spheres, one instance each.
    assert [(b["shape"], b["n"]) for b in data["scene"]] == [("sphere", 3)]
    assert data["scene"][0]["h"] == [[2, 1.0]]  # apple_2 vanishes at 1 s

    # The same mesh file used by two geometry objects is still stored once.
    go = mesh_objs[0]
    model = pin.GeometryModel()
    for k in range(2):
        g = go.copy()
        g.name = f"copy_{k}"
        model.addGeometryObject(g)
    twin = types.SimpleNamespace(model=dual_arm.model, visual_model=model)
    d2 = _data(preview_html(twin, Scene(())))
    assert len(d2["meshes"]) == 1 and [g["mesh"] for g in d2["robot"]["geoms"]] == [0, 0]


def test_default_demo_scene_fits_the_size_bar(dual_arm) -> None:
    orchard = generate_orchard(seed=0)
    scene = orchard.to_scene()
    t = np.linspace(0.0, 120.0, 2401)  # a 2-minute run sampled like the demo's
    q = np.tile(dual_arm.neutral(), (t.size, 1))
    for arm in ("upper", "lower"):
        idx = dual_arm.groups[arm].q_indices
        q[:, idx] += 0.3 * np.sin(t[:, None] / 7.0 + np.arange(len(idx)))
    hidden = {f"fruit_{i}": 2.0 * i for i in range(40)}
    run = PreviewRun(t, q, hidden, ("upper_ee_tip", "lower_ee_tip"))
    html = preview_html(dual_arm, scene, run, fps=5.0, playback_speed=4.0)
    assert len(html.encode()) <= 5e6


def test_bad_run_raises(dual_arm) -> None:
    nq = dual_arm.model.nq
    with pytest.raises(InvalidInputError):
        PreviewRun(np.array([0.0, 1.0]), np.zeros((3, nq)))
    with pytest.raises(InvalidInputError):
        PreviewRun(np.array([1.0, 0.0]), np.zeros((2, nq)))
    with pytest.raises(InvalidInputError, match="platform_poses"):
        PreviewRun(np.array([0.0, 1.0]), np.zeros((2, nq)), platform_poses=np.zeros((2, 4, 4)))
    with pytest.raises(InvalidInputError, match="platform_poses"):
        PreviewRun(
            np.array([0.0, 1.0]), np.zeros((2, nq)), platform_poses=np.tile(np.eye(4), (3, 1, 1))
        )
    with pytest.raises(InvalidInputError, match="t1_s"):
        PreviewRun(np.array([0.0, 1.0]), np.zeros((2, nq)), actions={"upper": [(1.0, 0.5, "x")]})
    with pytest.raises(InvalidInputError, match="label"):
        PreviewRun(np.array([0.0, 1.0]), np.zeros((2, nq)), actions={"upper": [(0.0, 0.5, 3)]})
    with pytest.raises(InvalidInputError, match="hidden_from_s"):
        PreviewRun(np.array([0.0, 1.0]), np.zeros((2, nq)), picked_by={"apple_0": "upper"})
    with pytest.raises(InvalidInputError):
        preview_html(dual_arm, _scene(), PreviewRun(np.array([0.0, 1.0]), np.zeros((2, 3))))
    with pytest.raises(InvalidInputError, match="no_such_fruit"):
        preview_html(
            dual_arm,
            _scene(),
            PreviewRun(np.array([0.0, 1.0]), np.zeros((2, nq)), {"no_such_fruit": 0.5}),
        )
    with pytest.raises(InvalidInputError, match="trace frame"):
        preview_html(
            dual_arm,
            _scene(),
            PreviewRun(np.array([0.0, 1.0]), np.zeros((2, nq)), traces=("no_frame",)),
        )


def test_platform_poses_move_the_robot_and_its_traces(dual_arm) -> None:
    base = _run(dual_arm)
    poses = np.tile(np.eye(4), (base.times_s.size, 1, 1))
    poses[:, 0, 3] = np.linspace(0.0, 2.0, base.times_s.size)  # 2 m along the row
    moved = PreviewRun(base.times_s, base.q, base.hidden_from_s, base.traces, platform_poses=poses)

    def last_trace_x(run: PreviewRun) -> float:
        import base64

        tr = _data(preview_html(dual_arm, _scene(), run))["traces"][0]
        return float(np.frombuffer(base64.b64decode(tr["p"]), np.float32).reshape(-1, 3)[-1, 0])

    assert last_trace_x(moved) == pytest.approx(last_trace_x(base) + 2.0, abs=1e-4)
    data = _data(preview_html(dual_arm, _scene(), moved))
    assert data["anim"]["platform"] is not None


@needs_chromium
def test_preview_renders_robot_and_fruit_framed_in_the_middle(dual_arm, tmp_path: Path) -> None:
    page = write_preview(tmp_path / "preview.html", dual_arm, _scene(), _run(dual_arm))
    img = _screenshot(page, tmp_path, "full", "t=0&clean")
    # Control: the same page with no fruit and a robot without visuals.
    bare = types.SimpleNamespace(model=dual_arm.model, visual_model=pin.GeometryModel())
    blank = write_preview(tmp_path / "blank.html", bare, Scene(()))
    ctrl = _screenshot(blank, tmp_path, "blank")
    # The classifiers are specific: only the ground's anti-aliased rim looks grey there.
    assert _fruit_mask(ctrl).sum() == 0 and _grey_mask(ctrl).sum() < 1000
    fruit, robot = _fruit_mask(img), _grey_mask(img)
    assert fruit.sum() > 500, "no fruit pixels in the rendered preview"
    assert robot.sum() > 5000, "no robot pixels in the rendered preview"
    # Framing: the robot and fruit span the middle of the image, not one corner.
    cols = np.nonzero(fruit | robot)[1]
    lo, hi = np.percentile(cols, [1, 99])
    width = img.shape[1]
    assert (hi - lo) / width >= 0.35, f"foreground spans only {(hi - lo) / width:.0%}"
    assert width / 3 <= 0.5 * (lo + hi) <= 2 * width / 3, f"foreground centred at {0.5 * (lo + hi)}"


@needs_chromium
def test_overlay_clock_counters_and_hidden_fruit_follow_the_time(dual_arm, tmp_path: Path) -> None:
    actions = {"upper": [(0.0, 0.9, "approach apple_0"), (0.9, 1.2, "twist apple_0")]}
    run = _run(dual_arm, "apple_0", actions=actions, picked_by={"apple_0": "upper"})
    page = write_preview(tmp_path / "preview.html", dual_arm, _scene(), run)
    before = _dom(page, tmp_path, "before", "t=0.5")
    after = _dom(page, tmp_path, "after", "t=1.5")
    assert "simulated t = 0.5 s of 2.0 s" in before and "simulated t = 1.5 s of 2.0 s" in after
    assert 'data-picked="0"' in before and 'data-picked="1"' in after
    assert 'id="hp-action-0">approach apple_0<' in before
    assert 'id="hp-action-0">idle<' in after
    assert re.search(r'id="hp-picked-0">0<.*id="hp-left-0">1<', before, re.S)
    assert re.search(r'id="hp-picked-0">1<.*id="hp-left-0">0<', after, re.S)
    # The trace grows with the clock.
    n_before = int(re.search(r'data-trace-points="(\d+)"', before).group(1))
    n_after = int(re.search(r'data-trace-points="(\d+)"', after).group(1))
    assert 0 < n_before < n_after
    # The picked fruit is gone from the picture after its pick time (control: the same run, the
    # same moment, nothing hidden).
    kept = PreviewRun(run.times_s, run.q, {}, run.traces)
    control = write_preview(tmp_path / "control.html", dual_arm, _scene(), kept)
    shown = _fruit_mask(_screenshot(control, tmp_path, "shown", "t=1.5&clean")).sum()
    gone = _fruit_mask(_screenshot(page, tmp_path, "gone", "t=1.5&clean")).sum()
    assert gone < 0.8 * shown


@needs_chromium
def test_camera_follows_a_moving_platform(dual_arm, tmp_path: Path) -> None:
    base = _run(dual_arm)
    poses = np.tile(np.eye(4), (base.times_s.size, 1, 1))
    poses[:, 0, 3] = np.linspace(0.0, 2.0, base.times_s.size)  # 2 m along the row
    moved = PreviewRun(base.times_s, base.q, base.hidden_from_s, base.traces, platform_poses=poses)
    page = write_preview(tmp_path / "moving.html", dual_arm, _scene(), moved)

    def camera(hash_: str) -> dict:
        dom = _dom(page, tmp_path, hash_.replace("=", "_"), hash_)
        raw = re.search(r'data-camera="([^"]*)"', dom).group(1).replace("&quot;", '"')
        return json.loads(raw)

    start, end = camera("t=0"), camera("t=2")
    assert end["target"][0] - start["target"][0] == pytest.approx(2.0, abs=1e-3)
    assert end["position"][0] - start["position"][0] == pytest.approx(2.0, abs=1e-3)
    assert end["target"][1:] == pytest.approx(start["target"][1:], abs=1e-6)


def test_scene_meshes_join_the_mesh_table_placed_by_their_pose(dual_arm) -> None:
    import trimesh

    from harvest_plan.scene.scene import Mesh

    tm = trimesh.creation.box(extents=(0.3, 0.2, 0.1))
    T = np.eye(4)
    T[:3, 3] = (1.0, -0.5, 0.4)
    scene = Scene([*_scene().objects, Mesh("crate", tm.vertices, tm.faces, T)])
    base = _data(preview_html(dual_arm, _scene(), _run(dual_arm)))
    data = _data(preview_html(dual_arm, scene, _run(dual_arm)))
    assert len(data["meshes"]) == len(base["meshes"]) + 1
    (placed,) = data["scene_meshes"]
    assert placed["name"] == "crate" and placed["mesh"] == len(data["meshes"]) - 1
    np.testing.assert_allclose(np.reshape(placed["matrix"], (4, 4)).T, T)
    assert data["meshes"][-1]["n_tris"] == len(tm.faces)
    assert data["scene"] == base["scene"]  # the primitives are batched as before
    assert "h" not in placed  # never picked: never hidden
    fruit = Mesh("apple_9", tm.vertices, tm.faces, T)
    run = _run(dual_arm, hidden="apple_9")
    (picked,) = _data(preview_html(dual_arm, Scene([fruit]), run))["scene_meshes"]
    assert picked["h"] == 1.0  # vanishes when picked, as a sphere fruit does
