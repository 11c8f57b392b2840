"""Exceptions raised by :mod:`perception`.

Perception never imports :mod:`harvest_plan`, so it keeps its own small hierarchy rooted in
:class:`PerceptionError`. Every message says what to change.
"""

from __future__ import annotations


class PerceptionError(Exception):
    """Root of every exception raised by :mod:`perception`."""


class PerceptionInputError(PerceptionError, ValueError):
    """An image, depth map, camera or geometry passed in is unusable.

    Raised for empty images, wrong dtype or shape, a depth map with no valid pixel
    (all zeros or NaN), RGB/depth size mismatches, or malformed calibration files.
    """


class NoValidDepthError(PerceptionInputError):
    """A depth map holds no valid pixel (all zeros or NaN).

    A camera that sees only sky, or one that delivers no depth. :func:`perception.perceive`
    skips such a frame, with a warning; :func:`perception.localise` and
    :func:`perception.observe` raise it.
    """


class WeightsNotFoundError(PerceptionError, FileNotFoundError):
    """The detector weights file does not exist or cannot be read."""
