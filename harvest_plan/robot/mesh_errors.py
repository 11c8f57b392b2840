"""Plain messages for collision or visual meshes that Pinocchio/Coal could not find or read."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

__all__ = ["mesh_error"]

_COAL_LOAD = re.compile(r"Could not load resource (?P<path>\S+)\s*\n(?P<why>[^\n]*)")
_NOT_FOUND = re.compile(r"Mesh (?P<path>\S+) could not be found")


def mesh_error(
    urdf_xml: str, err: Exception, where: str, dirs: Sequence[str], tag: str = "collision"
) -> str | None:
    """A plain message for a ``tag`` mesh that could not be found or read, or None."""
    text = str(err)
    if m := _NOT_FOUND.search(text):
        uri, found = m["path"], None
    elif m := _COAL_LOAD.search(text):
        found, uri = m["path"], None
    else:
        return None
    links = []
    for link in ET.fromstring(urdf_xml).findall("link"):
        for mesh in link.iterfind(f"{tag}/geometry/mesh"):
            fn = (mesh.get("filename") or "").strip()
            tail = fn.removeprefix("package://").removeprefix("file://").lstrip("/")
            if fn == uri or (found is not None and tail and found.endswith(tail)):
                links.append(link.get("name", ""))
    named = f"link {links[0]!r}" if len(links) == 1 else f"links {links[:5]}"
    if uri is not None:
        return (
            f"{where}: {named} <{tag}> mesh {uri!r} was not found "
            f"(package:// and relative paths are searched in package_dirs {list(dirs)})"
        )
    assert found is not None
    try:
        size = Path(found).stat().st_size
    except OSError:
        size = -1
    if size == 0:
        why = "the file is empty (0 bytes)"
    else:
        detail = m["why"].strip()
        why = "it is not a mesh file Assimp can read (corrupt or of an unsupported format)" + (
            f"; Assimp says: {detail}" if detail else ""
        )
    return f"{where}: {named} <{tag}> mesh {found} could not be read: {why}"
