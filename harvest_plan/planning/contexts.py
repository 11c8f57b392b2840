"""Planning contexts shared by robot content, so a second object of the same robot is free.

:func:`harvest_plan.planning.planner.plan` keeps one compiled collision world per robot. It
used to be keyed by the robot *object*, so loading the same URDF again (a new process step, a
new scene file, a benchmark loop) rebuilt the world. Here the key is the robot's content: its
class, URDF text, package folders, disabled pairs and joint groups; the last
:data:`MAX_SHARED` robots are kept.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable
from threading import Lock
from typing import Any

__all__ = ["MAX_SHARED", "robot_content_key", "shared_context"]

MAX_SHARED = 4
"""Robots whose compiled worlds are kept by content."""

_SHARED: OrderedDict[tuple[str, bool], Any] = OrderedDict()
_LOCK = Lock()


def robot_content_key(robot: Any) -> str:
    """SHA-256 over what a planning context of ``robot`` depends on."""
    h = hashlib.sha256()
    h.update(f"{type(robot).__module__}.{type(robot).__qualname__}\n".encode())
    h.update(str(robot.urdf_xml).encode())
    h.update("\n".join(map(str, robot.package_dirs)).encode())
    h.update(";".join(f"{a}:{b}" for a, b in sorted(robot.disabled_link_pairs)).encode())
    for name in sorted(robot.groups):
        h.update(f"|{name}=".encode() + ",".join(robot.groups[name].joint_names).encode())
    return h.hexdigest()


def shared_context(robot: Any, fast: bool, factory: Callable[[Any, bool], Any]) -> Any:
    """The context of a robot with ``robot``'s content (built with ``factory`` if none)."""
    key = (robot_content_key(robot), bool(fast))
    with _LOCK:
        ctx = _SHARED.get(key)
        if ctx is not None:
            _SHARED.move_to_end(key)
            return ctx
    ctx = factory(robot, fast)
    with _LOCK:
        _SHARED[key] = ctx
        while len(_SHARED) > MAX_SHARED:
            _SHARED.popitem(last=False)
    return ctx
