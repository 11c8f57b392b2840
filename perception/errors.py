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


class WeightsNotFoundError(PerceptionError, FileNotFoundError):
    """The detector weights file does not exist or cannot be read."""
