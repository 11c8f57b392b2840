"""The bounded YAML reader: bombs, depth, encodings, duplicates, booleans."""

from __future__ import annotations

import time

import pytest

from harvest_plan.exceptions import SceneError
from harvest_plan.scene import yaml_input
from harvest_plan.scene.moveit_io import load_moveit_scene
from harvest_plan.scene.yaml_input import (
    MAX_DEPTH,
    load_yaml,
    parse_yaml_documents,
)


@pytest.fixture(autouse=True, params=["libyaml", "python"])
def loader(request, monkeypatch):
    """Every test with libyaml's parser (when PyYAML has it) and with the pure-Python one."""
    if request.param == "python":
        monkeypatch.setattr(yaml_input, "_LOADERS", yaml_input._LOADERS[:1])
    elif len(yaml_input._LOADERS) < 2:
        pytest.skip("PyYAML built without libyaml")
    return request.param


def test_a_mesh_as_large_as_the_node_limit_allows_is_refused_naming_inline_data(monkeypatch):
    monkeypatch.setattr(yaml_input, "MAX_EXPANDED_NODES", 1000)
    text = "vertices: [" + ", ".join(["[0, 0, 0]"] * 300) + "]\n"
    with pytest.raises(SceneError, match=r"more than 1,000 nodes .*inline data"):
        parse_yaml_documents(text)


def _bomb(levels: int = 9, width: int = 10) -> str:
    lines = ["a0: &a0 [lol]"]
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines)


@pytest.mark.parametrize("key", ["id", "frame_id", "entry_names"])
def test_alias_bomb_is_refused_quickly(tmp_path, key):
    text = _bomb() + "\n"
    if key == "id":
        text += "world: {collision_objects: [{id: *a9}]}\n"
    elif key == "frame_id":
        text += "world: {collision_objects: [{id: x, header: {frame_id: *a9}}]}\n"
    else:
        text += "allowed_collision_matrix: {entry_names: *a9}\n"
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match="expands to more than") as info:
        load_moveit_scene(path)
    assert time.perf_counter() - t0 < 30  # generous: the point is "no hang"
    assert len(str(info.value)) < 1000


def test_small_aliases_are_fine():
    docs = parse_yaml_documents("p: &p [1, 2, 3]\nq: *p\n")
    assert docs == [{"p": [1, 2, 3], "q": [1, 2, 3]}]


def test_recursive_alias_is_refused():
    with pytest.raises(SceneError, match="recursive alias"):
        parse_yaml_documents("a: &a [1, *a]\n")


@pytest.mark.parametrize("flow", [True, False])
def test_deep_nesting_is_refused_not_recursion_error(flow):
    n = 5000
    text = "[" * n + "]" * n if flow else "".join(" " * i + "- \n" for i in range(n))
    with pytest.raises(SceneError, match=f"deeper than {MAX_DEPTH}|not valid YAML"):
        parse_yaml_documents(text)


def test_invalid_utf8_is_a_clear_error(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(SceneError, match="not UTF-8 text: byte 9"):
        load_yaml(path)


def test_duplicate_keys_are_refused():
    with pytest.raises(SceneError, match="duplicate key 'id'"):
        parse_yaml_documents("id: a\nid: b\n")


def test_quoted_booleans_stay_strings():
    assert parse_yaml_documents("v: ['false', false]") == [{"v": ["false", False]}]


def test_python_tags_are_refused():
    with pytest.raises(SceneError, match="not valid YAML"):
        parse_yaml_documents("!!python/object/apply:os.system ['true']")


def test_huge_error_lines_are_clipped():
    text = "a: [" + "x" * 1_000_000
    with pytest.raises(SceneError) as info:
        parse_yaml_documents(text)
    assert len(str(info.value)) <= 1000
