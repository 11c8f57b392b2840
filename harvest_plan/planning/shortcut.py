"""Random shortcutting of a valid joint-space path (seeded, so deterministic)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["shortcut_path"]


def shortcut_path(
    path: np.ndarray,
    segment_ok: Callable[[np.ndarray, np.ndarray], bool],
    iterations: int,
    seed: int,
) -> np.ndarray:
    """Shorten a valid joint path by random shortcuts.

    ``iterations`` times, two points are drawn on the path (uniformly in joint path length)
    and joined by a straight segment if ``segment_ok`` accepts it; then waypoints whose
    removal keeps the path valid are dropped.

    Args:
        path: ``(n, dof)`` waypoints, rad.
        segment_ok: Whether the straight joint-space segment between two configurations is
            valid (the caller checks it with the exact model).
        iterations: Shortcut tries; ``<= 0`` returns ``path`` unchanged.
        seed: Seed of the draws.

    Returns:
        ``(n', dof)`` waypoints, rad (``path`` itself when it has at most 2).
    """
    if iterations <= 0 or len(path) <= 2:
        return path
    rng = np.random.default_rng(seed)
    pts = [np.asarray(q, dtype=float) for q in path]
    for _ in range(iterations):
        if len(pts) <= 2:
            break
        seg = np.array([np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:], strict=True)])
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s1, s2 = np.sort(rng.uniform(0.0, cum[-1], 2))
        i1 = int(np.clip(np.searchsorted(cum, s1, side="right") - 1, 0, len(seg) - 1))
        i2 = int(np.clip(np.searchsorted(cum, s2, side="right") - 1, 0, len(seg) - 1))
        if i1 == i2:
            continue
        p1 = pts[i1] + (s1 - cum[i1]) / max(seg[i1], 1e-12) * (pts[i1 + 1] - pts[i1])
        p2 = pts[i2] + (s2 - cum[i2]) / max(seg[i2], 1e-12) * (pts[i2 + 1] - pts[i2])
        if segment_ok(p1, p2):
            pts = pts[: i1 + 1] + [p1, p2] + pts[i2 + 1 :]
    k = 0
    while k + 2 < len(pts):  # drop waypoints that are not needed
        if segment_ok(pts[k], pts[k + 2]):
            del pts[k + 1]
        else:
            k += 1
    return np.array(pts)
