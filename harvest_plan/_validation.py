"""One validation layer for every public entry point: numbers, arrays, names, output folders.

Each helper returns the value converted to the type the code works with, or raises
:class:`~harvest_plan.exceptions.InvalidInputError` (or the error class passed as ``error``)
with a message that names the offending field and what it must be. Booleans are never
accepted as numbers, strings never as arrays, floats never as integers.
"""

from __future__ import annotations

import argparse
import math
import numbers
import os
import re
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan.exceptions import InvalidInputError

__all__ = [
    "DECIMAL_NUMBER",
    "MAX_MESSAGE_CHARS",
    "MAX_TIME_LIMIT_S",
    "as_array",
    "as_bool",
    "as_choice",
    "as_float",
    "as_int",
    "as_rigid_transform",
    "as_time_limit",
    "ensure_output_dir",
    "path_argument",
    "plural",
    "short",
]

DECIMAL_NUMBER = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
"""A plain decimal number as C++ streams, urdfdom and YAML 1.2 read one (``1``, ``-.5``,
``1.``, ``2e-3``): ASCII digits only, no ``_``, no ``nan``/``inf`` (match with ``fullmatch``)."""

MAX_MESSAGE_CHARS = 200
"""Longest excerpt of a user's value quoted in an error message, characters."""

MAX_TIME_LIMIT_S = 1.0e6
"""Largest accepted time limit, s (about 11.6 days): beyond it the planners' clocks overflow."""


def short(value: Any, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters (an error message never quotes megabytes)."""
    text = reprlib_repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def plural(n: int, word: str, words: str | None = None) -> str:
    """``"1 stop"``, ``"2 stops"``: ``n`` and ``word``, plural unless ``n`` is 1.

    The plural is ``words``, by default ``word + "s"``.
    """
    return f"{n} {word if n == 1 else (words or word + 's')}"


def reprlib_repr(value: Any) -> str:
    """A bounded ``repr``: containers and long strings are abbreviated, never expanded whole."""
    import reprlib

    r = reprlib.Repr()
    r.maxstring = MAX_MESSAGE_CHARS
    r.maxother = MAX_MESSAGE_CHARS
    r.maxlevel = 3
    return r.repr(value)


def _is_bool(value: Any) -> bool:
    return isinstance(value, bool | np.bool_)


def as_float(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    allow_inf: bool = False,
    error: type[Exception] = InvalidInputError,
) -> float:
    """``value`` as a finite float in ``[low, high]`` (``(low, high]`` when ``low_open``).

    Raises:
        InvalidInputError: (or ``error``) not a real number, NaN, inf (unless ``allow_inf``)
            or out of range; the message names ``name``.
    """
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a number, got {type(value).__name__} {short(value)}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise error(f"{name} must be finite, got {x}")
    if low is not None and (x < low or (low_open and x == low)):
        raise error(f"{name} must be {'>' if low_open else '>='} {low}, got {x}")
    if high is not None and x > high:
        raise error(f"{name} must be <= {high}, got {x}")
    return x


def as_int(
    name: str,
    value: Any,
    *,
    low: int | None = None,
    high: int | None = None,
    error: type[Exception] = InvalidInputError,
) -> int:
    """``value`` as an int in ``[low, high]``; Python and numpy integers only (no floats, bools).

    Raises:
        InvalidInputError: (or ``error``) not an integer or out of range.
    """
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise error(f"{name} must be an integer, got {type(value).__name__} {short(value)}")
    n = int(value)
    if low is not None and n < low:
        raise error(f"{name} must be >= {low}, got {n}")
    if high is not None and n > high:
        raise error(f"{name} must be <= {high}, got {n}")
    return n


def as_bool(name: str, value: Any, *, error: type[Exception] = InvalidInputError) -> bool:
    """``value`` as a bool: ``True``/``False`` (or numpy's) only, never a string or number.

    Raises:
        InvalidInputError: (or ``error``) anything else.
    """
    if not _is_bool(value):
        raise error(f"{name} must be True or False, got {type(value).__name__} {short(value)}")
    return bool(value)


def as_choice(
    name: str, value: Any, choices: Collection[str], *, error: type[Exception] = InvalidInputError
) -> str:
    """``value`` as one of ``choices`` (strings); the message lists the valid ones.

    Raises:
        InvalidInputError: (or ``error``) not a string or not a valid choice.
    """
    if not isinstance(value, str) or value not in choices:
        raise error(f"{name} must be one of {sorted(choices)}, got {short(value)}")
    return value


def _holds_bool(value: list[Any] | tuple[Any, ...]) -> bool:
    """True when a (nested) list or tuple holds a bool, which NumPy would read as 0 or 1."""
    stack: list[Any] = [value]
    while stack:
        for x in stack.pop():
            if isinstance(x, bool | np.bool_):
                return True
            if isinstance(x, list | tuple):
                stack.append(x)
    return False


def as_array(
    name: str,
    value: Any,
    shape: Sequence[int | None] | None = None,
    *,
    finite: bool = True,
    error: type[Exception] = InvalidInputError,
) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (``None`` entries match any length).

    Strings, bytes, mappings, ragged sequences and non-numeric entries are refused.

    Raises:
        InvalidInputError: (or ``error``) the value is not numeric, has the wrong shape or
            holds NaN/inf (when ``finite``).
    """
    if isinstance(value, str | bytes | dict) or value is None:
        raise error(f"{name} must be an array of numbers, got {type(value).__name__}")
    if isinstance(value, list | tuple) and _holds_bool(value):
        raise error(f"{name} must hold numbers, got a boolean among them")
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as e:
        raise error(f"{name} must be a (regular) array of numbers: {e}") from e
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise error(f"{name} must hold numbers, got dtype {arr.dtype}")
    if np.issubdtype(arr.dtype, np.bool_):
        raise error(f"{name} must hold numbers, got booleans")
    if np.issubdtype(arr.dtype, np.complexfloating):
        raise error(f"{name} must hold real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == n for s, n in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise error(f"{name} must have shape {want}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise error(f"{name} holds NaN or inf")
    return arr


_IDENTITY_3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def as_rigid_transform(
    name: str, value: Any, *, tol: float = 1e-6, error: type[Exception] = InvalidInputError
) -> np.ndarray:
    """``value`` as a (4, 4) rigid transform (orthonormal rotation, det +1, last row 0 0 0 1).

    Raises:
        InvalidInputError: (or ``error``) wrong shape, NaN/inf, or not a rigid transform.
    """
    T = as_array(name, value, (4, 4), error=error)
    R = T[:3, :3]
    if np.array_equal(R, _IDENTITY_3) and np.array_equal(T[3], _LAST_ROW):
        return T  # a pure translation (finite, checked above): rigid exactly
    if (
        not np.allclose(T[3], _LAST_ROW, atol=tol)
        or not np.allclose(R.T @ R, np.eye(3), atol=tol)
        or np.linalg.det(R) < 0.0
    ):
        raise error(f"{name} must be a rigid transform (rotation + translation)")
    return T


def as_time_limit(name: str, value: Any, *, error: type[Exception] = InvalidInputError) -> float:
    """A time limit in s: finite, > 0 and at most :data:`MAX_TIME_LIMIT_S`.

    Raises:
        InvalidInputError: (or ``error``) not a positive number up to the maximum.
    """
    return as_float(name, value, low=0.0, low_open=True, high=MAX_TIME_LIMIT_S, error=error)


def path_argument(text: str) -> Path:
    """An argparse ``type`` for file and folder options: the path, refusing an empty string.

    ``Path("")`` is ``.``, so without this an empty ``--out ""`` (an unset shell variable)
    would silently mean the current folder.

    Raises:
        argparse.ArgumentTypeError: ``text`` is empty or only blanks.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(
            f"empty path {text!r}; give a file or folder name ('.' for the current folder)"
        )
    return Path(text)


def ensure_output_dir(
    name: str, path: str | os.PathLike[str], *, error: type[Exception] = InvalidInputError
) -> Path:
    """Create the folder ``path`` (and parents) or refuse it before any work starts.

    Returns:
        The folder, which exists and is writable.

    Raises:
        InvalidInputError: (or ``error``) it (or a parent) is a file, it is empty, cannot be
            created or is not writable.
    """
    if not os.fspath(path).strip():
        raise error(f"{name}: empty path {os.fspath(path)!r}; give a folder name")
    out = Path(path)
    for folder in (out, *out.parents):  # the nearest existing one must be a folder
        try:
            exists = folder.exists()
        except OSError:  # unreadable: mkdir below says why
            break
        if exists:
            if not folder.is_dir():
                what = "" if folder == out else f": {str(folder)!r}"
                raise error(f"{name} {str(out)!r}{what} is a file, not a folder")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as e:
        raise error(f"{name}: cannot create output folder {str(out)!r}: {e}") from e
    if not os.access(out, os.W_OK | os.X_OK):
        raise error(f"{name}: output folder {str(out)!r} is not writable")
    return out
