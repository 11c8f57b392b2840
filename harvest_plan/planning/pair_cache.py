"""The fast model's mesh-checked link pairs, chosen once per robot and cached on disk.

:class:`harvest_plan.planning.planner.Planner` samples random configurations to find the
link pairs whose capsules are too loose (≈1 s for 2000 samples). The choice depends only on
the robot (through the capsule model's key: URDF text, mesh vertices, active pairs, fit
settings), the joint limits, the sampling settings and the core's pair list, so it is cached
with :mod:`harvest_plan.collision.robot_cache`; a later ``Planner`` of the same robot reads
it in milliseconds. Capsule models without a key (hand-made ones) are sampled every time.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from harvest_plan.collision.robot_cache import load_entry, store_entry

__all__ = ["PAIR_CACHE_VERSION", "cached_loose_pairs"]

logger = logging.getLogger(__name__)

PAIR_CACHE_VERSION = 1
"""Bumped whenever the pair-choice rule changes (part of the key)."""


def _key(planner: Any, n: int, seed: int, excess: float) -> str:
    lo, hi = planner._limits()
    h = hashlib.sha256()
    h.update(str(planner._capsule_key).encode())
    h.update(np.ascontiguousarray(lo, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(hi, dtype=np.float64).tobytes())
    h.update(",".join(f"{a}:{b}" for a, b in planner.exact_link_pairs).encode())
    h.update(f"n={int(n)};seed={int(seed)};x={float(excess)!r};v={PAIR_CACHE_VERSION}".encode())
    return h.hexdigest()


def cached_loose_pairs(
    planner: Any,
    n: int,
    seed: int,
    excess: float,
    sample: Callable[[], list[tuple[str, str]]],
) -> list[tuple[str, str]]:
    """The loose pairs from the cache, or from ``sample()`` (then stored)."""
    if not getattr(planner, "_capsule_key", ""):
        return sample()
    key = _key(planner, n, seed, excess)
    entry = load_entry("mesh_pairs", key)
    if entry is not None and entry.get("version") == PAIR_CACHE_VERSION:
        return [(str(a), str(b)) for a, b in entry.get("pairs", [])]
    logger.info("choosing the fast model's mesh-checked link pairs (%d samples; cached)", n)
    pairs = sample()
    store_entry("mesh_pairs", key, {"version": PAIR_CACHE_VERSION, "pairs": pairs})
    return pairs
