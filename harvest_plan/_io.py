"""Atomic file writes: a file is either its old content or its whole new content, never half."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from harvest_plan.exceptions import OutputPathError

__all__ = ["OutputPathError", "write_bytes_atomic", "write_json_atomic", "write_text_atomic"]


def _check_target(target: Path) -> None:
    if target.is_dir():
        raise OutputPathError(f"cannot write {str(target)!r}: it is a folder; give a file name")
    parent = target.parent
    if not parent.is_dir():
        what = "is not a folder" if parent.exists() else "does not exist"
        raise OutputPathError(f"cannot write {str(target)!r}: its folder {str(parent)!r} {what}")


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and ``os.replace``.

    Returns:
        The path written. On any error the temporary file is removed and ``path`` is untouched.

    Raises:
        OutputPathError: ``path`` is a folder, or its folder does not exist (the message names
            the path).
        OSError: any other failure to write (permissions, a full disk).
    """
    target = Path(path)
    _check_target(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        # mkstemp makes the file 0600; give it the mode an ordinary open() would (umask).
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """:func:`write_bytes_atomic` of UTF-8 ``text`` (same errors)."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | os.PathLike[str], obj: Any, **dumps_kwargs: Any) -> Path:
    """Serialise ``obj`` first (strict JSON: NaN refused), then write it atomically.

    Raises:
        ValueError: ``obj`` holds NaN or inf, or is not JSON-serialisable; nothing is written.
        OutputPathError: as :func:`write_bytes_atomic`.
    """
    dumps_kwargs.setdefault("allow_nan", False)
    return write_text_atomic(path, json.dumps(obj, **dumps_kwargs))
