"""Where the package's data lives: the repository's ``urdf/`` and example-robot-data's share."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from harvest_plan.exceptions import RobotModelError

__all__ = ["default_package_dirs", "example_robot_data_share", "urdf_dir"]


def urdf_dir() -> Path:
    """The folder with the dual-arm URDF, its SRDF and the capsule caches.

    The checkout's ``urdf/`` (next to the package: editable installs and the generator
    scripts), else the copy a wheel installs as ``harvest_plan/_data/urdf``.

    Raises:
        RobotModelError: Neither holds ``dual_arm.urdf``.
    """
    here = Path(__file__).resolve().parent
    for cand in (here.parent / "urdf", here / "_data" / "urdf"):
        if (cand / "dual_arm.urdf").is_file():
            return cand
    raise RobotModelError(
        f"no dual_arm.urdf in {here.parent / 'urdf'} or {here / '_data' / 'urdf'}; "
        "reinstall harvest_plan or run urdf/generate_dual_arm.py in a checkout"
    )


def example_robot_data_share() -> Path:
    """The ``share`` folder that holds ``example-robot-data/`` (the cmeel prefix of the venv).

    Raises:
        RobotModelError: example-robot-data is not installed.
    """
    candidates = []
    spec = importlib.util.find_spec("cmeel")
    if spec is not None and spec.submodule_search_locations:
        for loc in spec.submodule_search_locations:
            candidates.append(Path(loc).parent / "cmeel.prefix" / "share")
    for entry in sys.path:
        candidates.append(Path(entry) / "cmeel.prefix" / "share")
    for cand in candidates:
        if (cand / "example-robot-data").is_dir():
            return cand
    raise RobotModelError(
        "example-robot-data not found (looked for cmeel.prefix/share/example-robot-data on "
        "sys.path); install it with `pip install example-robot-data`"
    )


def default_package_dirs() -> list[str]:
    """Package directories that resolve ``package://example-robot-data/...`` mesh URIs."""
    return [str(example_robot_data_share())]
