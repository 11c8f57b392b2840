"""Typed readers of ROS message fields as MoveIt and robowflex write them in YAML.

Shared by the planning-scene reader (:mod:`harvest_plan.scene.moveit_io`) and the motion-plan
request reader (:mod:`harvest_plan.scene.moveit_request`). Each reader takes ``where``, the key
path of the value in the user's file (``world.collision_objects[2].pose.position``), and raises
:class:`~harvest_plan.exceptions.SceneError` naming it, with the value quoted through
:func:`harvest_plan._validation.short`. Nothing is cast: a boolean is not a number, a string is
not a boolean, a float is not an integer.

Both dialects are read, mixed freely:

* ROS message mappings: ``position: {x: 1, y: 2, z: 3}``, ``orientation: {x: 0, y: 0, z: 0,
  w: 1}``, ``translation``/``rotation`` likewise;
* robowflex / MotionBenchMaker lists: ``position: [x, y, z]``, ``orientation: [x, y, z, w]``.

Quaternion rule (x, y, z, w): all four components exactly 0 is an unset message and means
identity (as MoveIt reads it), with a warning; otherwise the norm, computed without underflow,
must lie within 1e-2 of 1 (rounded hand-written values such as 0.7071 are normalised, with a
warning when off by more than 1e-6). So ``[1e-200, 0, 0, 0]`` is refused, not read as identity.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from harvest_plan._validation import as_bool, as_float, as_int, short
from harvest_plan.exceptions import SceneError

__all__ = [
    "MAX_COORDINATE",
    "WORLD_ALIASES",
    "as_list",
    "as_mapping",
    "frame_id",
    "frame_name",
    "joint_positions",
    "message_bool",
    "message_int",
    "message_number",
    "message_string",
    "message_strings",
    "pose",
    "quaternion",
    "vector3",
]

logger = logging.getLogger(__name__)

WORLD_ALIASES = ("", "world", "/world")
"""``frame_id`` values that mean the planning frame ``world``."""

_QUAT_TOL = 1e-2

MAX_COORDINATE = 1.0e6
"""Largest magnitude of a :func:`vector3` component (a position, translation, mesh vertex or
scale) and of the text scene's numbers (:mod:`harvest_plan.scene.moveit_text`), m: 1000 km."""


def message_number(where: str, value: Any) -> float:
    """A finite real number (not a bool, not a string)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise SceneError(f"{where}: value is NaN or inf ({value})")
    return as_float(where, value, error=SceneError)


def message_int(where: str, value: Any) -> int:
    """An integer (a float such as 1.7 or 1.0 is refused, not truncated)."""
    return as_int(where, value, error=SceneError)


def message_bool(where: str, value: Any) -> bool:
    """A YAML boolean (``true``/``false``); a quoted ``'false'`` or a number is refused."""
    return as_bool(where, value, error=SceneError)


def message_string(where: str, value: Any, *, default: str = "") -> str:
    """A string (names, ids, frames); ``None`` gives ``default``; containers are refused."""
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, str | int):
        raise SceneError(f"{where}: expected a string, got {type(value).__name__} {short(value)}")
    return str(value)


def as_mapping(where: str, value: Any) -> Mapping[str, Any]:
    """A mapping (``None`` gives an empty one)."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise SceneError(f"{where}: expected a mapping, got {type(value).__name__} {short(value)}")
    return value


def as_list(where: str, value: Any) -> list[Any]:
    """A sequence (``None`` gives an empty list)."""
    if value is None:
        return []
    if not isinstance(value, list | tuple):
        raise SceneError(f"{where}: expected a list, got {type(value).__name__} {short(value)}")
    return list(value)


def message_strings(where: str, value: Any) -> list[str]:
    """A list of strings (``None`` gives an empty list); each named ``where[i]`` in errors."""
    return [message_string(f"{where}[{i}]", n) for i, n in enumerate(as_list(where, value))]


def joint_positions(where: str, joint_state: Any) -> dict[str, float]:
    """``{joint: position}`` of a ``sensor_msgs/JointState`` (rad or m; ``where`` its key).

    Raises:
        SceneError: names and positions of different lengths (MoveIt refuses such a state
            too), an empty name, a name given twice, a position that is not a finite number.
    """
    js = as_mapping(where, joint_state)
    names = message_strings(f"{where}.name", js.get("name"))
    pos = as_list(f"{where}.position", js.get("position"))
    if len(pos) != len(names):
        raise SceneError(
            f"{where}: {len(names)} names but {len(pos)} positions (one position per name)"
        )
    out: dict[str, float] = {}
    for i, (n, v) in enumerate(zip(names, pos, strict=True)):
        if not n:
            raise SceneError(f"{where}.name[{i}] is empty")
        if n in out:
            raise SceneError(f"{where}.name[{i}]: joint {short(n)} given twice")
        out[n] = message_number(f"{where}.position[{i}]", v)
    return out


def _components(where: str, value: Any, keys: tuple[str, ...], default: float) -> np.ndarray:
    """``[a, b, …]`` or ``{a: .., b: ..}`` → array in ``keys`` order.

    Missing mapping keys are ``default``, as an unset ROS field.
    """
    if isinstance(value, list | tuple):
        if len(value) != len(keys):
            raise SceneError(
                f"{where}: expected {len(keys)} numbers [{', '.join(keys)}], got "
                f"{len(value)}: {short(value)}"
            )
        return np.array([message_number(f"{where}[{i}]", v) for i, v in enumerate(value)])
    m = as_mapping(where, value)
    unknown = sorted(str(k) for k in m if k not in keys)
    if unknown:
        raise SceneError(
            f"{where}: unknown keys {short(unknown)}; expected {', '.join(keys)} "
            f"(or a list [{', '.join(keys)}])"
        )
    return np.array([message_number(f"{where}.{k}", m.get(k, default)) for k in keys])


def vector3(where: str, value: Any) -> np.ndarray:
    """(3,) ``geometry_msgs/Point`` or ``Vector3``, m; each component within ±1e6."""
    if value is None:
        return np.zeros(3)
    v = _components(where, value, ("x", "y", "z"), 0.0)
    if np.abs(v).max() > MAX_COORDINATE:
        raise SceneError(
            f"{where}: {short(v.tolist())} is beyond ±{MAX_COORDINATE:g} (m); a planning scene "
            "spans metres"
        )
    return v


def quaternion(where: str, value: Any) -> np.ndarray:
    """(4,) unit quaternion x, y, z, w (rule in the module docstring); ``None`` = identity."""
    if value is None:
        return np.array([0.0, 0.0, 0.0, 1.0])
    v = _components(where, value, ("x", "y", "z", "w"), 0.0)
    if not np.any(v):
        logger.warning("%s: all-zero quaternion read as identity (unset ROS message)", where)
        return np.array([0.0, 0.0, 0.0, 1.0])
    scale = float(np.max(np.abs(v)))
    n = scale * float(np.linalg.norm(v / scale))
    if abs(n - 1.0) > _QUAT_TOL:
        raise SceneError(
            f"{where}: quaternion (x, y, z, w) = {short(v.tolist())} has norm {n:.4g}; give a "
            f"unit quaternion (norms within {_QUAT_TOL:g} of 1 are normalised with a warning)"
        )
    if abs(n - 1.0) > 1e-6:
        logger.warning("%s: quaternion norm %.6f normalised to 1", where, n)
    return v / n


def pose(where: str, value: Any, *, transform: bool = False) -> np.ndarray:
    """4×4 from a ``geometry_msgs/Pose`` or, with ``transform``, a ``Transform``.

    A Pose has ``position``/``orientation``, a Transform ``translation``/``rotation``; missing
    parts are identity.
    """
    m = as_mapping(where, value)
    t_key, r_key = ("translation", "rotation") if transform else ("position", "orientation")
    unknown = sorted(str(k) for k in m if k not in (t_key, r_key))
    if unknown:
        kind = "Transform" if transform else "Pose"
        raise SceneError(
            f"{where}: unknown keys {short(unknown)}; a {kind} has {t_key} and {r_key}"
        )
    xyz = vector3(f"{where}.{t_key}", m.get(t_key))
    quat = quaternion(f"{where}.{r_key}", m.get(r_key))
    return np.asarray(pin.XYZQUATToSE3(np.concatenate([xyz, quat])).homogeneous, dtype=np.float64)


def frame_name(name: str) -> str:
    """A frame name as MoveIt looks it up: without leading ``/`` (ROS 1 tf), ``""`` = world."""
    name = name.lstrip("/")
    return "world" if name in WORLD_ALIASES else name


def frame_id(where: str, header: Any) -> str:
    """``header.frame_id`` through :func:`frame_name` (no header is ``world``)."""
    h = as_mapping(where, header)
    return frame_name(message_string(f"{where}.frame_id", h.get("frame_id")))
