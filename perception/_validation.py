"""Argument checks of :mod:`perception`, mirroring ``harvest_plan._validation``.

Perception must not import harvest_plan. Each helper returns the converted value or raises
:class:`~perception.errors.PerceptionInputError` naming the field. Booleans are never numbers,
floats never integers, and a quoted value is cut to :data:`MAX_MESSAGE_CHARS`.
"""

from __future__ import annotations

import math
import numbers
import reprlib
from typing import Any

import numpy as np

from perception.errors import PerceptionInputError

__all__ = ["MAX_MESSAGE_CHARS", "as_float", "as_int", "short"]

MAX_MESSAGE_CHARS = 200
"""Longest excerpt of a user's value quoted in an error message, characters."""


def short(value: Any, limit: int = MAX_MESSAGE_CHARS) -> str:
    """A bounded ``repr`` of ``value`` (containers and long strings abbreviated)."""
    r = reprlib.Repr()
    r.maxstring = r.maxother = limit
    r.maxlevel = 3
    text = r.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_bool(value: Any) -> bool:
    return isinstance(value, bool | np.bool_)


def as_float(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
) -> float:
    """``value`` as a finite float in ``[low, high]`` (``(low, high]`` when ``low_open``).

    Raises:
        PerceptionInputError: not a real number, NaN/inf or out of range.
    """
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise PerceptionInputError(
            f"{name} must be a number, got {type(value).__name__} {short(value)}"
        )
    x = float(value)
    if not math.isfinite(x):
        raise PerceptionInputError(f"{name} must be finite, got {x}")
    if low is not None and (x < low or (low_open and x == low)):
        raise PerceptionInputError(f"{name} must be {'>' if low_open else '>='} {low}, got {x}")
    if high is not None and x > high:
        raise PerceptionInputError(f"{name} must be <= {high}, got {x}")
    return x


def as_int(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int in ``[low, high]``; Python and numpy integers only.

    Raises:
        PerceptionInputError: not an integer (a float such as 640.7 included) or out of range.
    """
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise PerceptionInputError(
            f"{name} must be an integer, got {type(value).__name__} {short(value)}"
        )
    n = int(value)
    if low is not None and n < low:
        raise PerceptionInputError(f"{name} must be >= {low}, got {n}")
    if high is not None and n > high:
        raise PerceptionInputError(f"{name} must be <= {high}, got {n}")
    return n
