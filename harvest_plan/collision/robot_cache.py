"""On-disk cache of what depends only on the robot (capsule fits, pair choices, sphere trees).

The compiled core keeps the meshes' sphere trees in :func:`sphere_tree_dir` (binary files).

Entries are small JSON files keyed by a SHA-256 over everything they depend on (the URDF text,
the mesh vertices, the SRDF's disabled pairs through the active pair list, the settings and a
format version), so a changed robot can never read a stale entry. They live in
:func:`cache_dir`: ``$HARVEST_PLAN_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/harvest_plan``,
else ``~/.cache/harvest_plan``. Writes are atomic; an unreadable or foreign entry is ignored
(and recomputed), a folder that cannot be written only costs the recomputation next time.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

from harvest_plan._io import write_json_atomic

__all__ = ["CACHE_ENV", "cache_dir", "load_entry", "sphere_tree_dir", "store_entry"]

logger = logging.getLogger(__name__)

CACHE_ENV = "HARVEST_PLAN_CACHE_DIR"
"""Environment variable that overrides the cache folder."""


def cache_dir() -> Path:
    """The cache folder (see the module docstring); not created here."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "harvest_plan"


def sphere_tree_dir() -> Path:
    """Folder of the core's sphere-tree files (one per mesh; ``src/cpp/tree_cache.hpp``)."""
    return cache_dir() / "sphere_trees"


def _path(kind: str, key: str, folder: Path | None) -> Path:
    return (folder or cache_dir()) / f"{kind}_{key[:16]}.json"


def load_entry(kind: str, key: str, folder: Path | None = None) -> dict[str, Any] | None:
    """The cached ``kind`` entry for ``key``, or None (absent, unreadable or another key)."""
    path = _path(kind, key, folder)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        logger.warning("ignoring unreadable cache entry %s: %s", path, e)
        return None
    if not isinstance(data, dict) or data.get("key") != key:
        return None
    logger.debug("%s loaded from %s", kind, path)
    return data


def store_entry(kind: str, key: str, data: dict[str, Any], folder: Path | None = None) -> None:
    """Write an entry (``data`` plus its ``key``); failures are logged, never raised."""
    path = _path(kind, key, folder)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(path, {**data, "key": key}, indent=1)
    except (OSError, ValueError) as e:
        logger.warning("could not write the cache entry %s: %s", path, e)
