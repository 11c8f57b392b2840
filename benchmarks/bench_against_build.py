"""Whole-robot ``fast`` checks of an earlier build of the core against today's, in one run.

What it measures: checks/s, µs per check and the free rate of the dual-arm robot's ``fast``
model in one orchard stop (``generate_orchard(n_fruits=30, seed)``, 30 fruit spheres and the
trellis) on the same uniform random configurations (in ``Planner(DualArmRobot.default())``'s
joint limits, seeded), for three checkers side by side:

* ``filing build``: the core and Python package of git revision ``--rev`` (default 87ce4e4, the
  commit that filed issue 17's "≥ 6× faster" bar), built once from ``git archive`` into a cache
  folder outside the checkout with this Python environment (``pip install --no-build-isolation
  --no-deps --target``) and imported through ``PYTHONPATH`` (the checkout's editable finder is
  told to step aside with scikit-build-core's ``SKBUILD_EDITABLE_SKIP``; each child checks that
  ``harvest_plan`` and its ``_core`` really come from the build it was meant to run);
* ``today old path``: today's core with the option that turns off the pair ordering, the capsule
  layer and the sphere trees (``ordering=False, prefilter=False, spheres=False``; it shares the
  kinematics and the other later speed-ups);
* ``today fast``: today's core as it ships.

Each timing runs in a child process of its own build (``World.time_checks``, one C++ loop over
the rows, after an untimed warm-up on the first rows); the children of the two builds alternate
``--reps`` times (ABBA order) and the fastest rep of each checker is kept. Before any timing both
builds must agree on the robot (URDF text, nq, joint order, joint limits) and on the scene
(object names, kinds, sizes, placements, allowed pairs), or the run stops. Verdicts: the states
where each checker differs from today's ``fast``, and each one's false-free count against
today's ``exact`` model with the sphere trees off (Coal's mesh tests; the reference of
``bench_throughput``). The filing build had a known conservativeness hole (fixed in 0a56d1a),
so a few false-free states of that build are possible: they are reported, not hidden. Run::

    .venv/bin/python -m benchmarks.bench_against_build --rev 87ce4e4 --n 10000 --reps 3 --seed 0

The build (a few minutes) is kept in ``<cache>/builds/<full sha>`` (``<cache>``:
``$HARVEST_PLAN_CACHE_DIR``, else ``~/.cache/harvest_plan``) or ``--build-dir`` and reused
while its stamp matches the sha and this Python environment; ``--rebuild`` builds it again.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import io
import json
import os
import platform
import shutil
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_REV = "87ce4e4"
STAMP = "build.json"
REPO = Path(__file__).resolve().parents[1]

#: Checkers: key -> (build role, model, pair method, keyword options of today's time_checks).
#: The filing build runs its own ``fast`` with that build's defaults (no options).
CHECKERS: dict[str, tuple[str, str, str, dict[str, bool]]] = {
    "filing build fast": ("old", "fast", "culled", {}),
    "today old path": (
        "current",
        "fast",
        "culled",
        {"ordering": False, "prefilter": False, "spheres": False},
    ),
    "today fast": ("current", "fast", "culled", {}),
    "today exact (Coal)": (
        "current",
        "exact",
        "broad",
        {"ordering": False, "prefilter": True, "spheres": False},
    ),
}
REFERENCE = "today exact (Coal)"
TODAY = "today fast"
WARMUP_ROWS = 500


# ------------------------------------------------------------------- pure parts (tested)
def keyword_names(doc: str) -> set[str]:
    """Parameter names of a nanobind signature line ``f(self, q: T[a, b], model: str = ...)``.

    Commas and colons inside brackets or quotes (the types' own arguments) are skipped.
    """
    line = doc.strip().splitlines()[0] if doc.strip() else ""
    start = line.find("(")
    if start < 0:
        return set()
    names: set[str] = set()
    depth, quote, part = 0, "", ""
    for ch in line[start + 1 :]:
        if quote:
            quote = "" if ch == quote else quote
            part += ch
            continue
        if ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            if depth == 0:
                break
            depth -= 1
        elif ch == "," and depth == 0:
            names.add(part.split(":")[0].split("=")[0].strip())
            part = ""
            continue
        part += ch
    names.add(part.split(":")[0].split("=")[0].strip())
    return {n.lstrip("*") for n in names if n}


def compare_robots(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    """What differs between two robot fingerprints (``fingerprint_robot``); empty: the same."""
    out = []
    if a["urdf_sha256"] != b["urdf_sha256"]:
        out.append("the URDF text differs")
    if a["nq"] != b["nq"]:
        out.append(f"nq differs ({a['nq']} vs {b['nq']})")
    elif list(a["joints"]) != list(b["joints"]):
        out.append(f"joint order differs ({a['joints']} vs {b['joints']})")
    else:
        for key in ("lower", "upper"):
            da = np.asarray(a[key], dtype=float)
            db = np.asarray(b[key], dtype=float)
            if da.shape != db.shape or not np.array_equal(da, db):
                out.append(f"{key} joint limits differ ({list(da)} vs {list(db)})")
    return out


def compare_scenes(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    """What differs between two scene fingerprints (``fingerprint_scene``); empty: the same.

    Placements must agree bit for bit: both builds generate the scene from the same seed.
    """
    if len(a["names"]) != len(b["names"]):
        return [f"number of objects differs ({len(a['names'])} vs {len(b['names'])})"]
    out = []
    if list(a["names"]) != list(b["names"]):
        out.append("object names or order differ")
    for key, what in (("kind", "object kinds"), ("size", "object sizes"), ("pose", "placements")):
        da, db = np.asarray(a[key], dtype=float), np.asarray(b[key], dtype=float)
        if da.shape != db.shape or not np.array_equal(da, db):
            diff = np.max(np.abs(da - db)) if da.shape == db.shape else float("nan")
            out.append(f"{what} differ (max |difference| {diff:.3g})")
    if sorted(map(tuple, a["allowed"])) != sorted(map(tuple, b["allowed"])):
        out.append("allowed-collision pairs differ")
    return out


def scene_digest(fp: Mapping[str, Any]) -> str:
    """SHA-256 (16 hex digits) of a scene fingerprint: names, kinds, sizes, placements, allowed."""
    h = hashlib.sha256()
    h.update(json.dumps(list(fp["names"])).encode())
    for key in ("kind", "size", "pose"):
        h.update(np.ascontiguousarray(fp[key], dtype=np.float64).tobytes())
    h.update(json.dumps(sorted(map(list, fp["allowed"]))).encode())
    return h.hexdigest()[:16]


def summarise(
    secs: Mapping[str, Sequence[float]],
    verdicts: Mapping[str, np.ndarray],
    reference: str = REFERENCE,
    today: str = TODAY,
) -> dict[str, dict[str, float]]:
    """Per checker: fastest rep's checks/s and µs per check, free rate, verdict agreement.

    Args:
        secs: Checker -> seconds of each rep over all rows.
        verdicts: Checker -> (n,) bool, True = free.
        reference: The checker whose verdicts are the truth for ``false_free``.
        today: The checker ``differ_vs_today`` compares against.

    Returns:
        ``checks_per_s``, ``us_per_check``, ``free_rate``, ``false_free`` (free here,
        colliding in ``reference``), ``differ_vs_today`` (states whose verdict differs from
        ``today``'s), each a dict checker -> value.
    """
    ref = np.asarray(verdicts[reference], dtype=bool)
    now = np.asarray(verdicts[today], dtype=bool)
    n = len(ref)
    out: dict[str, dict[str, float]] = {
        k: {} for k in ("checks_per_s", "us_per_check", "free_rate", "false_free")
    }
    out["differ_vs_today"] = {}
    for key, times in secs.items():
        v = np.asarray(verdicts[key], dtype=bool)
        if v.shape != ref.shape:
            raise ValueError(f"{key}: {v.shape} verdicts, {ref.shape} expected")
        best = min(times)
        out["checks_per_s"][key] = n / best
        out["us_per_check"][key] = 1e6 * best / n
        out["free_rate"][key] = float(v.mean())
        out["false_free"][key] = int(np.sum(v & ~ref))
        out["differ_vs_today"][key] = int(np.sum(v != now))
    return out


def ratios(checks_per_s: Mapping[str, float]) -> dict[str, float]:
    """Speed ratios (checks/s over checks/s) between the three ``fast`` checkers."""
    c = checks_per_s
    return {
        "today fast / filing build fast": c["today fast"] / c["filing build fast"],
        "today fast / today old path": c["today fast"] / c["today old path"],
        "today old path / filing build fast": c["today old path"] / c["filing build fast"],
    }


def format_table(summary: Mapping[str, Mapping[str, float]], ratio: Mapping[str, float]) -> str:
    """The printed table: one row per checker, then the ratios."""
    rows = [
        f"{'checker':22s} {'checks/s':>10s} {'us/check':>9s} {'free %':>7s} "
        f"{'false-free':>10s} {'differ vs today fast':>21s}"
    ]
    for key in summary["checks_per_s"]:
        rows.append(
            f"{key:22s} {summary['checks_per_s'][key]:10.0f} "
            f"{summary['us_per_check'][key]:9.2f} {100 * summary['free_rate'][key]:7.2f} "
            f"{summary['false_free'][key]:10d} {summary['differ_vs_today'][key]:21d}"
        )
    rows += [f"{k}: {v:.2f}x" for k, v in ratio.items()]
    return "\n".join(rows)


# ------------------------------------------------------------------------------- child side
def fingerprint_robot(planner: Any) -> dict[str, Any]:
    """URDF hash, nq, joint order and the planner's joint limits (rad or m)."""
    robot = planner.robot
    lo, hi = planner._limits()
    return {
        "urdf_sha256": hashlib.sha256(robot.urdf_xml.encode()).hexdigest(),
        "nq": int(robot.model.nq),
        "joints": [str(n) for n in list(robot.model.names)[1:]],
        "lower": [float(x) for x in lo],
        "upper": [float(x) for x in hi],
    }


def fingerprint_scene(scene: Any, link_names: Sequence[str]) -> dict[str, Any]:
    """Names, kinds, sizes (m), ``T_world_object`` placements and allowed pairs of a scene."""
    arrays = scene.to_arrays()
    return {
        "names": [str(n) for n in arrays["names"]],
        "kind": np.asarray(arrays["kind"]).tolist(),
        "size": np.asarray(arrays["size"], dtype=np.float64).tolist(),
        "pose": np.asarray(arrays["pose"], dtype=np.float64).tolist(),
        "allowed": sorted([str(o), str(k)] for o, k in scene.allowed_pairs(link_names)),
    }


def _check_origin(module_file: str, expect: str, what: str) -> None:
    root = Path(expect).resolve()
    if not Path(module_file).resolve().is_relative_to(root):
        raise SystemExit(
            f"child imported {what} from {module_file}, not from {root}: the build to time "
            "was not the one imported (another harvest_plan install shadows it)"
        )


def child(args: argparse.Namespace) -> int:
    """One child run: fingerprints (``--probe``) or one timed rep of the role's checkers."""
    import harvest_plan._core._ext as ext

    import harvest_plan
    from harvest_plan.planning.planner import Planner
    from harvest_plan.robot.dual_arm import DualArmRobot
    from harvest_plan.scene.orchard import generate_orchard

    _check_origin(harvest_plan.__file__ or "", args.expect_pkg, "harvest_plan")
    _check_origin(ext.__file__ or "", args.expect_core, "harvest_plan._core._ext")
    planner = Planner(DualArmRobot.default())
    scene = generate_orchard(n_fruits=30, seed=args.seed).to_scene()
    out: dict[str, Any] = {
        "harvest_plan_file": harvest_plan.__file__,
        "core_file": ext.__file__,
        "robot": fingerprint_robot(planner),
        "scene": fingerprint_scene(scene, planner._link_names),
        "fast_mesh_link_pairs": [list(p) for p in planner.fast_mesh_link_pairs],
        "secs": {},
    }
    if not args.probe:
        handle = planner._make_handle(scene)
        Q = np.ascontiguousarray(np.load(args.q), dtype=np.float64)
        names = keyword_names(planner.world.time_checks.__doc__ or "")
        mine = [(k, c) for k, c in CHECKERS.items() if c[0] == args.role]
        if args.rep % 2:
            mine.reverse()
        for key, (_, model, method, opts) in mine:
            missing = sorted(set(opts) - names)
            if missing:
                raise SystemExit(f"{key}: this build's time_checks has no options {missing}")
            planner.world.time_checks(Q[:WARMUP_ROWS], model, method, handle, **opts)
            free, secs = planner.world.time_checks(Q, model, method, handle, **opts)
            out["secs"][key] = float(secs)
            np.save(Path(args.verdicts_dir) / f"{_slug(key)}_{args.rep}.npy", np.asarray(free))
    Path(args.result).write_text(json.dumps(out))
    return 0


def _slug(key: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in key)


# ------------------------------------------------------------------------------ parent side
def _git(*cmd: str) -> str:
    return subprocess.run(
        ["git", *cmd], cwd=REPO, check=True, capture_output=True, text=True
    ).stdout.strip()


def resolve_sha(rev: str) -> str:
    """The full commit sha of ``rev`` in this checkout's repository."""
    try:
        return _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    except subprocess.CalledProcessError as e:
        raise SystemExit(f"--rev {rev!r} is no commit of {REPO}: {e.stderr.strip()}") from e


def default_build_dir(sha: str) -> Path:
    """``<cache>/builds/<sha>`` (``<cache>``: harvest_plan's robot cache folder)."""
    from harvest_plan.collision.robot_cache import cache_dir

    return cache_dir() / "builds" / sha


def _stamp(sha: str) -> dict[str, str]:
    return {"sha": sha, "python": sys.executable, "prefix": sys.prefix, "version": sys.version}


def _stamp_ok(folder: Path, sha: str) -> bool:
    try:
        got = json.loads((folder / STAMP).read_text())
    except (OSError, ValueError):
        return False
    want = _stamp(sha)
    same = all(got.get(k) == want[k] for k in ("sha", "prefix", "version"))
    return same and any((folder / "site" / "harvest_plan" / "_core").glob("_ext*.so"))


def ensure_build(sha: str, folder: Path, rebuild: bool) -> Path:
    """The ``site`` folder holding the build of ``sha`` (built now unless a matching one exists).

    Raises:
        SystemExit: The folder holds something else, or the build fails (its log is named).
    """
    if folder.exists() and (rebuild or not _stamp_ok(folder, sha)):
        if not (folder / STAMP).is_file() and any(folder.iterdir()):
            raise SystemExit(f"{folder} exists and is no build folder of this benchmark")
        if not rebuild and (folder / STAMP).is_file():
            raise SystemExit(
                f"{folder} holds a build of another sha or Python environment "
                f"({(folder / STAMP).read_text().strip()}); pass --rebuild or --build-dir"
            )
        shutil.rmtree(folder)  # ours (stamped) with --rebuild, or empty
    if folder.exists():
        print(f"reusing the build of {sha[:12]} in {folder}", flush=True)
        return folder / "site"
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{sha[:12]}-", dir=folder.parent))
    try:
        print(f"building {sha[:12]} in {folder} (a few minutes) ...", flush=True)
        archive = subprocess.run(
            ["git", "archive", "--format=tar", sha], cwd=REPO, check=True, capture_output=True
        ).stdout
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(tmp / "src", filter="data")
        log = tmp / "build.log"
        env = {k: v for k, v in os.environ.items() if k != "SKBUILD_EDITABLE_SKIP"}
        with open(log, "w") as f:
            res = subprocess.run(
                [sys.executable, "-m", "pip", "install", "--no-build-isolation", "--no-deps"]
                + ["--disable-pip-version-check", "--target", str(tmp / "site"), str(tmp / "src")],
                stdout=f,
                stderr=subprocess.STDOUT,
                env=env,
            )
        if res.returncode != 0:
            keep = folder.parent / f"failed-{sha[:12]}.log"
            shutil.copy(log, keep)
            raise SystemExit(f"building {sha[:12]} failed (pip exit {res.returncode}); see {keep}")
        shutil.rmtree(tmp / "src" / "build", ignore_errors=True)  # CMake tree, hundreds of MB
        stamp = {**_stamp(sha), "built_utc": datetime.datetime.now(datetime.UTC).isoformat()}
        (tmp / STAMP).write_text(json.dumps(stamp, indent=1))
        try:
            os.replace(tmp, folder)
        except OSError:
            if not _stamp_ok(folder, sha):  # not a concurrent run's identical build
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return folder / "site"


def editable_finder_paths() -> list[str]:
    """Build folders of the scikit-build-core editable finders on ``sys.meta_path``.

    Those finders sit ahead of ``PYTHONPATH``; ``SKBUILD_EDITABLE_SKIP`` listing their folder
    makes them step aside (scikit-build-core's own switch).
    """
    finders = [f for f in sys.meta_path if type(f).__name__.startswith("ScikitBuild")]
    paths = [getattr(f, "path", None) for f in finders]
    return [p for p in paths if isinstance(p, str) and p]


def run_child(
    role: str,
    roots: tuple[Path, Path],
    site: Path | None,
    work: Path,
    rep: int,
    probe: bool,
    seed: int,
) -> dict[str, Any]:
    """Run one child process (``-P``: no checkout folder on its path) and read its result.

    ``roots``: the folders its ``harvest_plan`` and its ``harvest_plan._core`` must come from;
    ``site``: the ``--target`` folder of an earlier build (None: this environment's install).
    """
    env = dict(os.environ)
    if site is not None:
        env["PYTHONPATH"] = str(site)
        skip = [p for p in env.get("SKBUILD_EDITABLE_SKIP", "").split(os.pathsep) if p]
        env["SKBUILD_EDITABLE_SKIP"] = os.pathsep.join(skip + editable_finder_paths())
    result = work / f"{role}_{rep}_{'probe' if probe else 'rep'}.json"
    cmd = [sys.executable, "-P", str(Path(__file__).resolve()), "--child", "--role", role]
    cmd += ["--expect-pkg", str(roots[0]), "--expect-core", str(roots[1])]
    cmd += ["--result", str(result), "--seed", str(seed)]
    cmd += ["--q", str(work / "Q.npy"), "--verdicts-dir", str(work), "--rep", str(rep)]
    if probe:
        cmd.append("--probe")
    res = subprocess.run(cmd, env=env, cwd=work)
    if res.returncode != 0:
        raise SystemExit(f"the {role} child (rep {rep}) failed with exit {res.returncode}")
    data: dict[str, Any] = json.loads(result.read_text())
    return data


def parent(args: argparse.Namespace) -> int:
    """Build (or reuse) the rev, check the builds agree, time them alternately, report."""
    import harvest_plan._core._ext as ext

    import harvest_plan
    from harvest_plan.bench.output import append_jsonl

    sha = resolve_sha(args.rev)
    folder = Path(args.build_dir) if args.build_dir else default_build_dir(sha)
    site = ensure_build(sha, folder.resolve(), args.rebuild)
    roots = {
        "old": (site / "harvest_plan", site / "harvest_plan" / "_core"),
        "current": (
            Path(harvest_plan.__file__ or "").resolve().parent,
            Path(ext.__file__ or "").resolve().parent,
        ),
    }
    sites = {"old": site, "current": None}
    with tempfile.TemporaryDirectory(prefix="bench_against_build-") as tmp:
        work = Path(tmp)
        probe = {
            role: run_child(role, roots[role], sites[role], work, 0, True, args.seed)
            for role in roots
        }
        for role, p in probe.items():
            print(f"{role:8s} harvest_plan {p['harvest_plan_file']}  core {p['core_file']}")
        bad = compare_robots(probe["old"]["robot"], probe["current"]["robot"])
        bad += compare_scenes(probe["old"]["scene"], probe["current"]["scene"])
        if bad:
            raise SystemExit("refusing to compare the two builds: " + "; ".join(bad))
        rob = probe["current"]["robot"]
        rng = np.random.default_rng(args.seed)
        Q = rng.uniform(rob["lower"], rob["upper"], size=(args.n, rob["nq"]))
        np.save(work / "Q.npy", np.ascontiguousarray(Q))
        secs: dict[str, list[float]] = {k: [] for k in CHECKERS}
        verdicts: dict[str, np.ndarray] = {}
        repeatable = True
        for rep in range(args.reps):
            order = ("old", "current") if rep % 2 == 0 else ("current", "old")
            for role in order:
                got = run_child(role, roots[role], sites[role], work, rep, False, args.seed)
                for key, s in got["secs"].items():
                    secs[key].append(s)
                    v = np.load(work / f"{_slug(key)}_{rep}.npy")
                    repeatable &= key not in verdicts or bool(np.array_equal(verdicts[key], v))
                    verdicts[key] = v
    summary = summarise(secs, verdicts)
    ratio = ratios(summary["checks_per_s"])
    record = {
        "bench": "against_build",
        "robot": "dual_arm",
        "scene": "orchard",
        "set": "uniform",
        "rev": args.rev,
        "rev_sha": sha,
        "current_sha": _git("rev-parse", "HEAD"),
        "current_dirty": bool(_git("status", "--porcelain", "--", "harvest_plan", "src")),
        "n": args.n,
        "reps": args.reps,
        "seed": args.seed,
        "machine": {"node": platform.node(), "cpu_count": os.cpu_count()},
        "scene_digest": scene_digest(probe["current"]["scene"]),
        "n_objects": len(probe["current"]["scene"]["names"]),
        "fast_mesh_link_pairs": {r: p["fast_mesh_link_pairs"] for r, p in probe.items()},
        "verdicts_repeatable": repeatable,
        "secs": secs,
        **summary,
        "ratios": ratio,
    }
    print(
        f"\ndual arm, orchard stop (30 fruit, seed {args.seed}, {record['n_objects']} objects, "
        f"scene {record['scene_digest']}), {args.n} uniform configurations, fastest of "
        f"{args.reps} alternating reps; filing build {sha[:12]}, today {record['current_sha'][:12]}"
        f"{' (dirty)' if record['current_dirty'] else ''}"
    )
    print(format_table(summary, ratio))
    if not repeatable:
        print("WARNING: a checker's verdicts differed between reps")
    same = probe["old"]["fast_mesh_link_pairs"] == probe["current"]["fast_mesh_link_pairs"]
    print(f"mesh-checked link pairs of the fast model: {'same' if same else 'DIFFER'} in both")
    append_jsonl(args.out, [record])
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--rev", default=DEFAULT_REV, help="git revision of the earlier build")
    ap.add_argument("--n", type=int, default=10000, help="configurations")
    ap.add_argument("--reps", type=int, default=3, help="alternating reps per build")
    ap.add_argument("--seed", type=int, default=0, help="configurations and orchard seed")
    ap.add_argument("--build-dir", default="", help="folder of the rev's build")
    ap.add_argument("--rebuild", action="store_true", help="build the rev again")
    ap.add_argument("--out", default="", help="append a JSON line here")
    # the child processes' own arguments
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--probe", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--role", choices=("old", "current"), help=argparse.SUPPRESS)
    ap.add_argument("--expect-pkg", help=argparse.SUPPRESS)
    ap.add_argument("--expect-core", help=argparse.SUPPRESS)
    ap.add_argument("--result", help=argparse.SUPPRESS)
    ap.add_argument("--q", help=argparse.SUPPRESS)
    ap.add_argument("--verdicts-dir", help=argparse.SUPPRESS)
    ap.add_argument("--rep", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(args)
    if args.n < WARMUP_ROWS or args.reps < 1:
        ap.error(f"--n must be >= {WARMUP_ROWS} and --reps >= 1")
    return parent(args)


if __name__ == "__main__":
    raise SystemExit(main())
