from __future__ import annotations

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
from harvest_plan.scene.scene import Scene, Sphere

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FRUIT_RGB = np.array([0xD2, 0x3C, 0x28])  # the preview's apple red


def _scene() -> Scene:
    # Big red fruit in front of the default camera, plus one that is hidden during the run.
    return Scene(
        (
            Sphere.at("apple_0", (0.0, 0.75, 1.45), 0.08),
            Sphere.at("apple_1", (0.3, 0.75, 1.2), 0.08),
            Sphere.at("apple_2", (-0.3, 0.75, 1.0), 0.08),
        )
    )


def _run(robot) -> PreviewRun:
    t = np.linspace(0.0, 2.0, 21)
    q = np.tile(robot.neutral(), (t.size, 1))
    q[:, robot.groups["upper"].q_indices[0]] = np.linspace(0.0, 1.0, t.size)
    return PreviewRun(t, q, {"apple_2": 1.0}, ("upper_ee_tip",))


def _screenshot(html_path: Path, tmp_path: Path, name: str) -> np.ndarray:
    from PIL import Image  # a meshcat dependency

    png = tmp_path / f"{name}.png"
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
        f"--screenshot={png}",
        html_path.as_uri(),
    ]
    subprocess.run(cmd, check=True, timeout=120, capture_output=True)
    assert png.is_file(), f"chromium wrote no screenshot at {png}"
    img = np.asarray(Image.open(png).convert("RGB"))
    return img[30:].astype(int)  # without meshcat's "Open Controls" bar


def _fruit_pixels(img: np.ndarray) -> int:
    return int(np.sum(np.all(np.abs(img - FRUIT_RGB) < 60, axis=-1) & (img[..., 0] > 120)))


def _grey_pixels(img: np.ndarray) -> int:
    # The UR meshes render grey/black-blue; the sky background is saturated blue.
    sat = img.max(axis=-1) - img.min(axis=-1)
    return int(np.sum((sat < 30) & (img.max(axis=-1) > 20)))


def test_html_is_self_contained(dual_arm) -> None:
    html = preview_html(dual_arm, _scene(), _run(dual_arm))
    assert "MeshCat.Viewer" in html
    # No external scripts, stylesheets or images: everything is inlined.
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=\"?https?:", html)
    assert html.count("handle_command_bytearray") > 10  # meshes + animation embedded


def test_bad_run_raises(dual_arm) -> None:
    with pytest.raises(InvalidInputError):
        PreviewRun(np.array([0.0, 1.0]), np.zeros((3, dual_arm.model.nq)))
    with pytest.raises(InvalidInputError):
        PreviewRun(np.array([1.0, 0.0]), np.zeros((2, dual_arm.model.nq)))
    with pytest.raises(InvalidInputError):
        preview_html(dual_arm, _scene(), PreviewRun(np.array([0.0, 1.0]), np.zeros((2, 3))))
    with pytest.raises(InvalidInputError):
        preview_html(
            dual_arm,
            _scene(),
            PreviewRun(
                np.array([0.0, 1.0]), np.zeros((2, dual_arm.model.nq)), {"no_such_fruit": 0.5}
            ),
        )


@pytest.mark.skipif(
    CHROMIUM is None,
    reason="Debian chromium is not installed (apt-get install chromium); CI installs it",
)
def test_preview_renders_robot_and_fruit_in_headless_chromium(dual_arm, tmp_path: Path) -> None:
    page = write_preview(tmp_path / "preview.html", dual_arm, _scene(), _run(dual_arm))
    img = _screenshot(page, tmp_path, "full")
    # Control: the same page with no fruit and a robot without visuals.
    bare = types.SimpleNamespace(model=dual_arm.model, visual_model=pin.GeometryModel())
    blank = write_preview(tmp_path / "blank.html", bare, Scene(()))
    ctrl = _screenshot(blank, tmp_path, "blank")
    assert _fruit_pixels(ctrl) == 0 and _grey_pixels(ctrl) < 50  # the classifiers are specific
    assert _fruit_pixels(img) > 500, "no fruit pixels in the rendered preview"
    assert _grey_pixels(img) > 2000, "no robot pixels in the rendered preview"
