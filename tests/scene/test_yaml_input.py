"""The bounded YAML reader: bombs, depth, encodings, duplicates, merge keys, numbers, booleans."""

from __future__ import annotations

import datetime
import math
import time

import pytest

from harvest_plan.exceptions import SceneError
from harvest_plan.scene import yaml_input
from harvest_plan.scene.moveit_io import load_moveit_scene, scene_from_moveit_dict
from harvest_plan.scene.yaml_input import (
    MAX_DEPTH,
    MAX_EXPANDED_NODES,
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


def _value(text: str):
    [doc] = parse_yaml_documents(f"v: {text}\n")
    return doc["v"]


# --- numbers: the YAML 1.2 core schema -------------------------------------------------------


@pytest.mark.parametrize(
    "text", ["1:30", "-1:30", "1:30.5", "1_5.0", "1_000", "0b101", "0X1F", "-0x1F", "+0o7", "1e"]
)
def test_yaml11_only_number_forms_stay_strings(text):
    value = _value(text)
    assert value == text
    assert type(value) is str


@pytest.mark.parametrize(("text", "expected"), [("010", 10), ("-010", -10), ("+007", 7), ("0", 0)])
def test_leading_zero_is_decimal_not_octal(text, expected):
    value = _value(text)
    assert value == expected
    assert type(value) is int


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("12", 12),
        ("-3", -3),
        ("0o17", 15),
        ("0x1F", 31),
        ("0xff", 255),
        ("123456789012345678901", 123456789012345678901),
    ],
)
def test_yaml12_ints(text, expected):
    value = _value(text)
    assert value == expected
    assert type(value) is int


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1.5", 1.5),
        ("1.", 1.0),
        ("-2.25", -2.25),
        ("1e-05", 1e-05),
        ("1E3", 1000.0),
        ("-1e+2", -100.0),
        ("1.5e+3", 1500.0),
        (".5", 0.5),
        ("-.5", -0.5),
        ("+.5", 0.5),
        ("-.25e1", -2.5),
    ],
)
def test_yaml12_floats(text, expected):
    value = _value(text)
    assert value == expected
    assert type(value) is float


def test_signed_leading_dot_floats_in_a_list():
    assert parse_yaml_documents("[-.5, +.5, .5]") == [[-0.5, 0.5, 0.5]]


def test_inf_and_nan_still_parse_as_floats():
    [values] = parse_yaml_documents("[.inf, -.inf, +.Inf, .INF, .nan, .NaN, -.nan]")
    assert values[:4] == [math.inf, -math.inf, math.inf, math.inf]
    assert all(type(v) is float and math.isnan(v) for v in values[4:6])
    assert values[6] == "-.nan"  # not a YAML 1.2 float


def test_booleans_null_and_dates_are_unchanged():
    text = "[true, False, yes, No, on, OFF, ~, null, '', 2001-12-14, '010', '1.5']"
    assert parse_yaml_documents(text) == [
        [
            True,
            False,
            True,
            False,
            True,
            False,
            None,
            None,
            "",
            datetime.date(2001, 12, 14),
            "010",
            "1.5",
        ]
    ]


def test_number_keys_follow_yaml12():
    assert parse_yaml_documents("{010: a, 0x10: b, 1:30: c}") == [{10: "a", 16: "b", "1:30": "c"}]


def test_explicit_number_tags_follow_yaml12():
    assert parse_yaml_documents("[!!int 010, !!int 0o17, !!float 3, !!float -.5]") == [
        [10, 15, 3.0, -0.5]
    ]
    with pytest.raises(SceneError, match="'1_0' is not a YAML 1.2 integer"):
        parse_yaml_documents("v: !!int 1_0\n")
    with pytest.raises(SceneError, match="'1:30' is not a YAML 1.2 float"):
        parse_yaml_documents("v: !!float 1:30\n")


def test_a_huge_integer_is_a_clear_error_not_value_error():
    with pytest.raises(SceneError, match="integer too long \\(5,000 characters\\)"):
        parse_yaml_documents("v: " + "9" * 5000 + "\n")


@pytest.mark.parametrize("text", ["1:30", "1_5.0", "0b101"])
def test_the_scene_reader_refuses_yaml11_numbers_naming_the_key(text):
    scene = (
        "world:\n  collision_objects:\n    - id: crate\n      header: {frame_id: world}\n"
        f"      pose:\n        position: {{x: {text}, y: 0.0, z: 0.0}}\n"
        "        orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}\n"
        "      primitives:\n        - type: 1\n          dimensions: [0.4, 0.3, 0.2]\n"
    )
    [doc] = parse_yaml_documents(scene)
    with pytest.raises(SceneError, match=rf"pose\.position\.x .*number, got str '{text}'"):
        scene_from_moveit_dict(doc)


# --- merge keys ------------------------------------------------------------------------------


def test_merge_key_with_explicit_override():
    text = "base: &b {x: 1, y: 2}\nm: {<<: *b, x: 9}\nn:\n  x: 8\n  <<: *b\n"
    assert parse_yaml_documents(text) == [
        {"base": {"x": 1, "y": 2}, "m": {"x": 9, "y": 2}, "n": {"x": 8, "y": 2}}
    ]


def test_merge_key_list_earlier_mappings_win():
    text = "a: &a {x: 1, y: 2}\nb: &b {x: 5, z: 3}\nm: {<<: [*a, *b], y: 7}\n"
    assert parse_yaml_documents(text)[0]["m"] == {"x": 1, "y": 7, "z": 3}


def test_a_merged_mapping_that_merges_can_be_used_again():
    # &m is flattened when merged into top; reading it again later is not a duplicate of 'a'
    text = "top: {<<: &m {<<: {a: 1, b: 2}, a: 3}}\nmid: *m\n"
    assert parse_yaml_documents(text) == [{"top": {"a": 3, "b": 2}, "mid": {"a": 3, "b": 2}}]


def test_quoted_merge_key_is_an_ordinary_key():
    assert parse_yaml_documents("{'<<': 1, x: 2}") == [{"<<": 1, "x": 2}]


def test_duplicate_explicit_key_beside_a_merge_is_refused():
    with pytest.raises(SceneError, match=r"duplicate key 'x' in one mapping \(line 5\)"):
        parse_yaml_documents("b: &b {x: 1}\nm:\n  <<: *b\n  x: 2\n  x: 3\n")


def test_duplicate_key_inside_a_merged_mapping_is_refused():
    with pytest.raises(SceneError, match="duplicate key 'a'"):
        parse_yaml_documents("m: {<<: {a: 1, a: 2}, b: 3}\n")


def test_merge_key_written_twice_is_refused():
    with pytest.raises(SceneError, match=r"duplicate key '<<'.*<<: \[\*a, \*b\]"):
        parse_yaml_documents("a: &a {x: 1}\nb: &b {y: 2}\nm: {<<: *a, <<: *b}\n")


def test_merge_of_a_non_mapping_is_not_valid_yaml():
    with pytest.raises(
        SceneError, match="(?s)not valid YAML.*mappings for merging, but found scalar"
    ):
        parse_yaml_documents("m: {<<: 1}\n")


def test_merged_content_counts_towards_the_node_limit(monkeypatch):
    monkeypatch.setattr(yaml_input, "MAX_EXPANDED_NODES", 1000)
    base = "base: &b {" + ", ".join(f"k{i}: 0" for i in range(200)) + "}\n"
    plain = base + "".join(f"m{i}: {{x: 1}}\n" for i in range(3))
    assert len(parse_yaml_documents(plain)[0]) == 4  # about 420 nodes: fine
    merged = base + "".join(f"m{i}: {{<<: *b}}\n" for i in range(3))
    with pytest.raises(SceneError, match="more than 1,000 nodes"):
        parse_yaml_documents(merged)


def test_merge_key_alias_bomb_is_refused_quickly():
    lines = ["m0: &m0 {k: lol}"]
    for i in range(1, 10):
        lines.append(f"m{i}: &m{i} {{<<: [" + ", ".join([f"*m{i - 1}"] * 10) + f"], k{i}: x}}")
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match=f"expands to more than {MAX_EXPANDED_NODES:,} nodes"):
        parse_yaml_documents("\n".join(lines) + "\n")
    assert time.perf_counter() - t0 < 30  # generous: the point is "no hang"
