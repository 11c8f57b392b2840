"""Writing benchmark records to disk (shared by the ``bench_*`` scripts)."""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from harvest_plan._io import write_text_atomic

__all__ = ["append_jsonl", "emit_jsonl", "write_json"]


def append_jsonl(path: str | Path | None, records: Iterable[Mapping[str, Any]]) -> None:
    """Append one JSON line per record to ``path`` (nothing when ``path`` is falsy)."""
    if not path:
        return
    with open(path, "a") as f:
        for rec in records:
            f.write(json.dumps(rec) + "\n")


def emit_jsonl(path: str | Path | None, records: Sequence[Mapping[str, Any]]) -> None:
    """Print one JSON line per record on stdout, then append them to ``path`` (if given)."""
    for rec in records:
        print(json.dumps(rec), flush=True)
    append_jsonl(path, records)


def write_json(path: str | Path | None, records: Any, indent: int = 1) -> None:
    """Write ``records`` to ``path`` as one JSON document, atomically (nothing if no ``path``).

    A run's NaN fields (no solved path) are written as JSON's ``NaN``.
    """
    if not path:
        return
    write_text_atomic(path, json.dumps(records, indent=indent))
