"""The one YAML reader of harvest_plan: safe, bounded, with errors that name the file.

Every YAML file the package reads (MoveIt planning scenes and motion-plan requests, ``plan``
problem files) goes through :func:`load_yaml_documents` / :func:`load_yaml`. On top of
PyYAML's ``SafeLoader`` (no Python objects) it enforces:

* **Size**: at most :data:`MAX_YAML_BYTES` of input.
* **Text**: UTF-8 (a byte-order mark is allowed); other bytes give a clear error with the
  offset, never a ``UnicodeDecodeError``.
* **Depth**: at most :data:`MAX_DEPTH` nested mappings/sequences (deeper input is refused
  before Python's recursion limit is reached).
* **Speed**: with PyYAML's libyaml binding (``yaml.__with_libyaml__``, as in its wheels) the
  document is parsed and composed in C (libyaml stops at 1000 levels itself; the depth bound
  is then checked on the composed nodes) and built by the same Python constructors: about 4x
  faster on large files (an 82k-triangle inline mesh: 27 s to 6-7 s). Without the binding the
  pure-Python loader makes the same checks.
* **Aliases**: anchors and aliases are allowed, but the document *as expanded* may hold at most
  :data:`MAX_EXPANDED_NODES` nodes, so an alias bomb ("billion laughs") is refused in
  milliseconds instead of hanging a reader that walks it. A recursive alias is refused.
* **Duplicate keys** in one mapping are refused (PyYAML silently keeps the last). Merge keys
  (``<<: *base``, ``<<: [*a, *b]``) work as in PyYAML: a key written in the mapping overrides a
  merged one; ``<<`` itself may appear once per mapping.
* **Numbers** follow the YAML 1.2 core schema, as ROS tools (yaml-cpp, rosidl) write and read
  them: ints are decimal (``010`` is 10), ``0o17`` or ``0x1F``; floats are ``1.5``, ``-.5``,
  ``1e-05`` (no dot needed), ``.inf``, ``-.inf``, ``.nan``. YAML 1.1's other forms (``1:30``,
  ``1_000``, ``0b101``) stay strings, refused wherever a number is expected. Booleans are
  YAML's own (``true``/``false``, and YAML 1.1's ``yes``/``no``/``on``/``off``); a quoted
  ``'false'`` stays a string and is refused wherever a boolean is expected.

Error messages quote at most :data:`harvest_plan._validation.MAX_MESSAGE_CHARS` characters of
the input. The size and UTF-8 checks (:func:`read_input_file`, :func:`bounded_text`) also serve
the reader of MoveIt's plain-text ``.scene`` files (:mod:`harvest_plan.scene.moveit_text`).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from harvest_plan._validation import DECIMAL_NUMBER
from harvest_plan.exceptions import SceneError

__all__ = [
    "MAX_DEPTH",
    "MAX_EXPANDED_NODES",
    "MAX_YAML_BYTES",
    "bounded_text",
    "dump_yaml",
    "load_yaml",
    "load_yaml_documents",
    "parse_yaml_documents",
    "read_input_file",
]

MAX_YAML_BYTES = 64 * 2**20
"""Largest YAML input read, bytes (64 MiB)."""

MAX_DEPTH = 100
"""Deepest nesting of mappings and sequences accepted."""

MAX_EXPANDED_NODES = 2_000_000
"""Most nodes a document may hold once every alias is expanded."""

_MAX_ERROR_CHARS = 400


def _clip(text: str, limit: int = _MAX_ERROR_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _Refused(yaml.YAMLError):
    """Raised inside the loader for input it refuses (depth, duplicates)."""


_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
_MERGE_TAG = "tag:yaml.org,2002:merge"
_VALUE_TAG = "tag:yaml.org,2002:value"

# The YAML 1.2 core schema's numbers (https://yaml.org/spec/1.2.2/#1032-tag-resolution).
_DEC_INT = re.compile(r"[-+]?[0-9]+")
_OCT_INT = re.compile(r"0o[0-7]+")
_HEX_INT = re.compile(r"0x[0-9a-fA-F]+")
_NUM_FLOAT = DECIMAL_NUMBER  # the core schema's numeric float
_INF_FLOAT = re.compile(r"[-+]?\.(?:inf|Inf|INF)")
_NAN_FLOAT = re.compile(r"\.(?:nan|NaN|NAN)")
_INT_12 = re.compile(r"(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)\Z")
_FLOAT_12 = re.compile(rf"(?:{DECIMAL_NUMBER.pattern}|{_INF_FLOAT.pattern}|{_NAN_FLOAT.pattern})\Z")


class _NoDuplicateKeys(yaml.constructor.SafeConstructor):
    """SafeConstructor that refuses a key repeated in one mapping, with YAML 1.2 numbers."""

    def __init__(self) -> None:
        super().__init__()
        self._keys_checked: dict[int, Node] = {}  # mappings already checked, by id (kept alive)

    def _check_keys(self, node: MappingNode) -> None:
        """Refuse a key written twice in ``node``, before merge keys are expanded into it.

        Runs once per mapping, before PyYAML's ``flatten_mapping`` first rewrites its pairs
        (after that, merged keys and the keys overriding them sit side by side).
        """
        if id(node) in self._keys_checked:
            return
        self._keys_checked[id(node)] = node
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, ScalarNode):
                continue
            if key_node.tag == _MERGE_TAG:
                key: Any = "<<"
            elif key_node.tag == _VALUE_TAG:  # "=", made a string key by flatten_mapping
                key = key_node.value
            else:
                key = self.construct_object(key_node)
            try:
                dup = key in seen
            except TypeError:
                continue  # unhashable: PyYAML reports it later
            if dup:
                hint = "; merge several mappings as <<: [*a, *b]" if key == "<<" else ""
                raise _Refused(
                    f"duplicate key {_clip(repr(key), 80)} in one mapping "
                    f"(line {key_node.start_mark.line + 1}); each key may appear once{hint}"
                )
            seen.add(key)

    def flatten_mapping(self, node: MappingNode) -> None:
        self._check_keys(node)  # also for a mapping only ever merged into others
        super().flatten_mapping(node)

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, MappingNode):
            self._check_keys(node)
        return super().construct_mapping(node, deep=deep)

    def construct_document(self, node: Node) -> Any:
        try:
            return super().construct_document(node)
        finally:
            self._keys_checked.clear()

    def construct_yaml_int(self, node: ScalarNode) -> int:
        value = self.construct_scalar(node)
        try:
            if _DEC_INT.fullmatch(value):
                return int(value, 10)
            if _OCT_INT.fullmatch(value):
                return int(value[2:], 8)
            if _HEX_INT.fullmatch(value):
                return int(value[2:], 16)
        except ValueError as e:  # Python's bound on decimal digits
            raise yaml.constructor.ConstructorError(
                None, None, f"integer too long ({len(value):,} characters)", node.start_mark
            ) from e
        raise yaml.constructor.ConstructorError(
            None,
            None,
            f"{_clip(repr(value), 80)} is not a YAML 1.2 integer (decimal, 0o octal, 0x hex)",
            node.start_mark,
        )

    def construct_yaml_float(self, node: ScalarNode) -> float:
        value = self.construct_scalar(node)
        if _NUM_FLOAT.fullmatch(value):
            return float(value)
        if _INF_FLOAT.fullmatch(value):
            return -float("inf") if value[0] == "-" else float("inf")
        if _NAN_FLOAT.fullmatch(value):
            return float("nan")
        raise yaml.constructor.ConstructorError(
            None, None, f"{_clip(repr(value), 80)} is not a YAML 1.2 float", node.start_mark
        )


_NoDuplicateKeys.add_constructor(_INT_TAG, _NoDuplicateKeys.construct_yaml_int)
_NoDuplicateKeys.add_constructor(_FLOAT_TAG, _NoDuplicateKeys.construct_yaml_float)


def _too_deep(line: int) -> _Refused:
    return _Refused(
        f"nesting deeper than {MAX_DEPTH} levels (line {line + 1}); planning files are never "
        "that deep"
    )


class _BoundedLoader(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser,
                     yaml.composer.Composer, _NoDuplicateKeys, yaml.resolver.Resolver):  # fmt: skip
    """Pure-Python SafeLoader with the nesting bound in the composer."""

    def __init__(self, stream: str) -> None:
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        yaml.composer.Composer.__init__(self)
        _NoDuplicateKeys.__init__(self)
        yaml.resolver.Resolver.__init__(self)
        self._depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _too_deep(self.peek_event().start_mark.line)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_LOADERS: list[Any] = [_BoundedLoader]
if getattr(yaml, "__with_libyaml__", False):

    class _CBoundedLoader(yaml.cyaml.CParser, _NoDuplicateKeys, yaml.resolver.Resolver):
        """libyaml's parser and composer with the Python constructors (depth: see above)."""

        def __init__(self, stream: str) -> None:
            yaml.cyaml.CParser.__init__(self, stream)
            _NoDuplicateKeys.__init__(self)
            yaml.resolver.Resolver.__init__(self)

    _LOADERS.append(_CBoundedLoader)

for _loader in _LOADERS:
    # YAML 1.2 numbers instead of PyYAML's 1.1 ones (booleans, null, timestamps unchanged).
    _loader.yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in (_INT_TAG, _FLOAT_TAG)]
        for first, resolvers in _loader.yaml_implicit_resolvers.items()
    }
    _loader.add_implicit_resolver(_INT_TAG, _INT_12, list("-+0123456789"))
    _loader.add_implicit_resolver(_FLOAT_TAG, _FLOAT_12, list("-+.0123456789"))


class _Dumper(yaml.SafeDumper):
    """SafeDumper that quotes a string any YAML 1.1 or 1.2 reader would take for a number."""


_Dumper.yaml_implicit_resolvers = {
    k: list(v) for k, v in yaml.SafeDumper.yaml_implicit_resolvers.items()
}
_Dumper.add_implicit_resolver(_INT_TAG, _INT_12, list("-+0123456789"))
_Dumper.add_implicit_resolver(_FLOAT_TAG, _FLOAT_12, list("-+.0123456789"))


def dump_yaml(data: Any, **kwargs: Any) -> str:
    """``data`` as YAML text that reads back the same here and in YAML 1.1 readers.

    PyYAML's ``safe_dump`` leaves ``-.5`` or ``0o17`` unquoted (YAML 1.1 strings), which the
    1.2 reader of this module reads as numbers; this dumper quotes a string when either
    version's rules would resolve it to something else. ``kwargs`` as for ``yaml.dump``.
    """
    return str(yaml.dump(data, Dumper=_Dumper, **kwargs))


def _expanded_size(root: Node, where: str, error: type[Exception]) -> int:
    """Node count of ``root`` with aliases expanded (memoised, iterative, cycle-checked).

    Also refuses nesting deeper than MAX_DEPTH (libyaml's composer, which has no depth hook,
    stops at 1000 levels itself).
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[tuple[Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if done:
            on_stack.discard(nid)
            children: list[Node] = []
            if isinstance(node, SequenceNode):
                children = list(node.value)
            elif isinstance(node, MappingNode):
                children = [n for kv in node.value for n in kv]
            total = 1 + sum(size[id(c)] for c in children)
            depth[nid] = 1 + max((depth[id(c)] for c in children), default=0)
            if depth[nid] > MAX_DEPTH:
                raise error(f"{where}: {_too_deep(node.start_mark.line)}")
            if total > MAX_EXPANDED_NODES:
                raise error(
                    f"{where}: the document expands to more than {MAX_EXPANDED_NODES:,} nodes "
                    f"(line {node.start_mark.line + 1}: aliases of aliases, or large inline "
                    "data such as a mesh's vertices, which belongs in a mesh file); refusing it"
                )
            size[nid] = total
            continue
        if nid in size:
            continue
        if nid in on_stack:
            raise error(
                f"{where}: recursive alias (an anchor used inside itself, line "
                f"{node.start_mark.line + 1})"
            )
        on_stack.add(nid)
        stack.append((node, True))
        if isinstance(node, SequenceNode):
            stack.extend((c, False) for c in node.value if id(c) not in size)
        elif isinstance(node, MappingNode):
            stack.extend((c, False) for kv in node.value for c in kv if id(c) not in size)
    return size[id(root)]


def bounded_text(
    text: str | bytes, *, source: str = "input", error: type[Exception] = SceneError
) -> str:
    """``text`` as a string of at most :data:`MAX_YAML_BYTES` (bytes are decoded as UTF-8).

    Raises:
        SceneError: (or ``error``) too large, or bytes that are not UTF-8.
    """
    if isinstance(text, bytes | bytearray):
        raw = bytes(text)
        if len(raw) > MAX_YAML_BYTES:
            raise error(f"{source}: {len(raw):,} bytes is over the {MAX_YAML_BYTES:,}-byte limit")
        try:
            return raw.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            bad = raw[e.start : e.start + 4]
            raise error(
                f"{source} is not UTF-8 text: byte {e.start} ({bad!r}) cannot be decoded; "
                "save the file as UTF-8"
            ) from e
    if len(text) > MAX_YAML_BYTES:
        raise error(f"{source}: {len(text):,} characters is over the {MAX_YAML_BYTES:,} limit")
    return text


def read_input_file(
    path: str | Path, *, what: str = "file", error: type[Exception] = SceneError
) -> bytes:
    """The bytes of the input file ``path``, at most :data:`MAX_YAML_BYTES`.

    Raises:
        SceneError: (or ``error``) a path that is not a str or Path, a folder, an unreadable
            file or one over the limit; the message names the file.
    """
    if not isinstance(path, str | os.PathLike):
        raise error(f"{what} path must be a str or pathlib.Path, got {type(path).__name__}")
    p = Path(path)
    if p.is_dir():
        raise error(f"{what} {p} is a folder, not a file")
    try:
        size = p.stat().st_size
        if size > MAX_YAML_BYTES:
            raise error(f"{what} {p}: {size:,} bytes is over the {MAX_YAML_BYTES:,}-byte limit")
        return p.read_bytes()
    except OSError as e:
        raise error(f"cannot read {what} {p}: {e}") from e


def parse_yaml_documents(
    text: str | bytes, *, source: str = "YAML input", error: type[Exception] = SceneError
) -> list[Any]:
    """Every document of ``text``, parsed with the bounds of this module.

    Args:
        text: YAML text, or bytes (decoded as UTF-8).
        source: What to call the input in messages (usually the file path).
        error: Error class raised (a :class:`~harvest_plan.exceptions.HarvestPlanError`).

    Returns:
        The documents in order; empty documents are dropped.

    Raises:
        SceneError: (or ``error``) too large, not UTF-8, not YAML, too deep, an alias bomb, a
            recursive alias or a duplicate key.
    """
    text = bounded_text(text, source=source, error=error)
    docs: list[Any] = []
    loader: Any = None
    try:
        loader = _LOADERS[-1](text)
        while loader.check_node():
            node = loader.get_node()
            if node is None:
                continue
            _expanded_size(node, source, error)
            doc = loader.construct_document(node)
            if doc is not None:
                docs.append(doc)
    except _Refused as e:
        raise error(f"{source}: {_clip(str(e))}") from e
    except yaml.YAMLError as e:
        if "exceeded maximum nesting depth" in str(e):  # libyaml's own bound (1000 levels)
            mark = getattr(e, "problem_mark", None)
            raise error(f"{source}: {_too_deep(mark.line if mark is not None else 0)}") from e
        raise error(f"{source} is not valid YAML: {_clip(str(e))}") from e
    except RecursionError as e:  # pragma: no cover - the depth bound comes first
        raise error(f"{source}: nesting too deep") from e
    finally:
        if loader is not None:
            loader.dispose()
    return docs


def load_yaml_documents(
    path: str | Path, *, what: str = "YAML file", error: type[Exception] = SceneError
) -> list[Any]:
    """Every document of the YAML file ``path`` (see :func:`parse_yaml_documents`).

    Raises:
        SceneError: (or ``error``) unreadable file, or anything :func:`parse_yaml_documents`
            refuses; the message names the file.
    """
    data = read_input_file(path, what=what, error=error)
    return parse_yaml_documents(data, source=str(Path(path)), error=error)


def load_yaml(
    path: str | Path, *, what: str = "YAML file", error: type[Exception] = SceneError
) -> Any:
    """The first document of the YAML file ``path`` (a warning is logged if there are more).

    Raises:
        SceneError: (or ``error``) as :func:`load_yaml_documents`, or the file holds no
            document.
    """
    import logging

    docs = load_yaml_documents(path, what=what, error=error)
    if not docs:
        raise error(f"{what} {path} holds no YAML document")
    if len(docs) > 1:
        logging.getLogger(__name__).warning(
            "%s holds %d YAML documents; reading the first", path, len(docs)
        )
    return docs[0]
