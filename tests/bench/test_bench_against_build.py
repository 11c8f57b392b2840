"""benchmarks/bench_against_build.py: its pure parts (the build and the timings are run by hand).

The agreement checks that stop a comparison of unlike robots or scenes, the signature parser
that adapts to a build's ``time_checks``, the summary, ratios and table, and the build folder's
refusals.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

_ROOT = Path(__file__).resolve().parents[2]
if importlib.util.find_spec("benchmarks") is None:  # benchmarks/ lives beside the package
    sys.path.insert(0, str(_ROOT))

from benchmarks import bench_against_build as bab  # noqa: E402
from harvest_plan.scene.orchard import generate_orchard  # noqa: E402

TODAY_DOC = (
    "time_checks(self, q: ndarray[dtype=float64, shape=(*, *), order='C', device='cpu', "
    "writable=False], model: str, method: str, scene: harvest_plan._core._ext.SceneHandle | "
    "None = None, moving: collections.abc.Sequence[int] = [], shortcuts: bool = True, ordering: "
    "bool = True, prefilter: bool = True, spheres: bool = True) -> tuple[list[bool], float]\n\n"
    "Verdicts and total wall time (s), with (commas, and: colons) in the text."
)
FILING_DOC = (
    "time_checks(self, q: ndarray[dtype=float64, shape=(*, *), order='C', device='cpu', "
    "writable=False], model: str, method: str, scene: harvest_plan._core._ext.SceneHandle | "
    "None = None) -> tuple[list[bool], float]"
)


def test_keyword_names_reads_the_parameters_not_the_types() -> None:
    assert bab.keyword_names(TODAY_DOC) == {
        "self",
        "q",
        "model",
        "method",
        "scene",
        "moving",
        "shortcuts",
        "ordering",
        "prefilter",
        "spheres",
    }
    assert bab.keyword_names(FILING_DOC) == {"self", "q", "model", "method", "scene"}
    assert bab.keyword_names("") == set()


def _robot() -> dict:
    return {
        "urdf_sha256": "ab" * 32,
        "nq": 3,
        "joints": ["a", "b", "c"],
        "lower": [-1.0, -2.0, -3.0],
        "upper": [1.0, 2.0, 3.0],
    }


def test_compare_robots_names_each_difference() -> None:
    a = _robot()
    assert bab.compare_robots(a, copy.deepcopy(a)) == []
    b = copy.deepcopy(a)
    b["joints"] = ["b", "a", "c"]
    assert bab.compare_robots(a, b) == ["joint order differs (['a', 'b', 'c'] vs ['b', 'a', 'c'])"]
    b = copy.deepcopy(a)
    b["upper"][2] = np.nextafter(3.0, 4.0)
    (msg,) = bab.compare_robots(a, b)
    assert msg.startswith("upper joint limits differ")
    b = copy.deepcopy(a)
    b["nq"], b["joints"] = 2, ["a", "b"]
    assert bab.compare_robots(a, b) == ["nq differs (3 vs 2)"]
    b = copy.deepcopy(a)
    b["urdf_sha256"] = "cd" * 32
    assert bab.compare_robots(a, b) == ["the URDF text differs"]


def _scene_fp(seed: int) -> dict:
    return bab.fingerprint_scene(generate_orchard(n_fruits=30, seed=seed).to_scene())


def test_compare_scenes_accepts_the_same_orchard_and_refuses_another() -> None:
    a = _scene_fp(0)
    assert bab.compare_scenes(a, _scene_fp(0)) == []
    assert bab.compare_scenes(a, _scene_fp(1))  # another seed: other fruit
    b = copy.deepcopy(a)
    b["pose"][5][0][3] += 1e-12  # one object moved by a picometre
    (msg,) = bab.compare_scenes(a, b)
    assert msg.startswith("placements differ")
    b = copy.deepcopy(a)
    for key in ("names", "kind", "size", "pose"):
        b[key] = b[key][:-1]
    assert bab.compare_scenes(a, b) == [
        f"number of objects differs ({len(a['names'])} vs {len(a['names']) - 1})"
    ]
    b = copy.deepcopy(a)
    b["allowed"] = [["fruit_0", "upper_tool0"]]
    assert bab.compare_scenes(a, b) == ["allowed-collision pairs differ"]


def test_scene_digest_follows_the_placements() -> None:
    a = _scene_fp(0)
    assert bab.scene_digest(a) == bab.scene_digest(_scene_fp(0))
    b = copy.deepcopy(a)
    b["pose"][0][2][3] += 1e-9
    assert bab.scene_digest(b) != bab.scene_digest(a)


def _verdicts() -> dict[str, np.ndarray]:
    ref = np.array([1, 1, 0, 0, 1, 0, 1, 0], dtype=bool)
    return {
        bab.REFERENCE: ref,
        bab.TODAY: np.array([1, 0, 0, 0, 1, 0, 0, 0], dtype=bool),
        "today old path": np.array([1, 0, 0, 0, 1, 0, 0, 0], dtype=bool),
        "rev build fast": np.array([1, 0, 1, 0, 1, 0, 0, 1], dtype=bool),  # 2 false-free
    }


def test_summarise_keeps_the_fastest_rep_and_counts_verdicts() -> None:
    secs = {
        bab.REFERENCE: [0.8, 0.4],
        bab.TODAY: [0.2, 0.1, 0.3],
        "today old path": [0.4],
        "rev build fast": [0.9, 0.8],
    }
    s = bab.summarise(secs, _verdicts())
    assert s["checks_per_s"][bab.TODAY] == pytest.approx(80.0)
    assert s["us_per_check"]["rev build fast"] == pytest.approx(1e5)
    assert s["free_rate"][bab.REFERENCE] == pytest.approx(0.5)
    assert s["false_free"] == {
        bab.REFERENCE: 0,
        bab.TODAY: 0,
        "today old path": 0,
        "rev build fast": 2,
    }
    assert s["differ_vs_today"]["rev build fast"] == 2
    assert s["differ_vs_today"][bab.REFERENCE] == 2
    r = bab.ratios(s["checks_per_s"])
    assert r["today fast / rev build fast"] == pytest.approx(8.0)
    assert r["today fast / today old path"] == pytest.approx(4.0)
    assert r["today old path / rev build fast"] == pytest.approx(2.0)
    table = bab.format_table(s, r)
    assert "today fast / rev build fast: 8.00x" in table
    row = next(line for line in table.splitlines() if line.startswith("rev build fast"))
    assert row.split()[-5:] == ["10", "100000.00", "50.00", "2", "2"]


def test_summarise_refuses_verdicts_of_another_length() -> None:
    v = _verdicts()
    v["today old path"] = v["today old path"][:-1]
    with pytest.raises(ValueError, match="today old path"):
        bab.summarise({k: [1.0] for k in v}, v)


def test_the_build_folder_is_refused_when_it_is_not_ours(tmp_path: Path) -> None:
    foreign = tmp_path / "x"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(SystemExit, match="no build folder of this benchmark"):
        bab.ensure_build("0" * 40, foreign, rebuild=True)
    assert (foreign / "notes.txt").is_file()


def test_a_build_of_another_sha_is_not_reused(tmp_path: Path) -> None:
    sha = "1" * 40
    folder = tmp_path / sha
    (folder / "site" / "harvest_plan" / "_core").mkdir(parents=True)
    (folder / "site" / "harvest_plan" / "_core" / "_ext.cpython-311-x86_64-linux-gnu.so").touch()
    (folder / bab.STAMP).write_text(json.dumps(bab._stamp(sha)))
    assert bab.ensure_build(sha, folder, rebuild=False) == folder / "site"
    (folder / bab.STAMP).write_text(json.dumps(bab._stamp("2" * 40)))
    with pytest.raises(SystemExit, match="another sha or Python environment"):
        bab.ensure_build(sha, folder, rebuild=False)


def test_editable_finders_are_found_by_their_build_folder(monkeypatch: pytest.MonkeyPatch) -> None:
    class ScikitBuildRedirectingFinder:
        path = "/some/build/cp311"

        def find_spec(self, *args: object) -> None:
            return None

    monkeypatch.setattr(sys, "meta_path", [ScikitBuildRedirectingFinder(), *sys.meta_path])
    assert "/some/build/cp311" in bab.editable_finder_paths()


def test_a_scene_is_rebuilt_from_its_fingerprint() -> None:
    from harvest_plan.scene.scene import Box, Capsule, Cylinder, Scene, Sphere

    T = np.eye(4)
    T[:3, 3] = (0.1, -0.2, 0.3)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    T2 = T.copy()
    T2[:3, :3] = R
    scene = Scene(
        (
            Sphere("s", 0.05, T),
            Box("b", (0.1, 0.2, 0.3), T2),
            Cylinder("c", 0.01, 0.4, T2),
            Capsule("k", 0.02, 0.5, T),
        ),
        frozenset({("s", "*"), ("b", "tool0")}),
    )
    fp = bab.fingerprint_scene(scene)
    back = bab.scene_from_fingerprint(json.loads(json.dumps(fp)))
    assert back == scene
    assert bab.compare_scenes(bab.fingerprint_scene(back), fp) == []
    assert fp["allowed"] == [["b", "tool0"], ["s", "*"]]
