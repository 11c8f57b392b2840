"""The standard harvest approach problems, and the JSON problem-file format they share.

Standard set (:func:`standard_problems`): seeded V-trellis stops (:mod:`harvest_plan.scene.orchard`,
30–60 fruits each, pears and apples alternating, branches/wires/posts as capsules); for each
fruit, in a seeded order, the arm whose band holds it (upper if the centre is at least
``UPPER_BAND_MIN_Z_M`` high, else lower; the other arm as fallback) gets a problem:

* **start**: the arm's *home* or *drop* configuration, alternating (the tool points up with its
  tip at :data:`HOME_TIP_WORLD` / :data:`DROP_TIP_WORLD`; the drop tips are the executive's
  defaults, so "previous drop" is where an arm starts after dropping a fruit);
* **goal**: the pre-grasp from :func:`harvest_plan.harvest.grasp.solve_grasp` — tool pointing
straight
  up, the end-effector tip 0.10 m below the fruit's lowest point, yaw and IK branch of least
  joint motion from the start among those whose pre-grasp *and* grasp configurations are
  collision-free (the target fruit may touch only ``<arm>_ee``);
* **the other arm** stays at its home configuration (``q_fixed``);
* **scene**: the whole stop, the target fruit included as an obstacle.

Filter: a problem is kept only if its start and its goal are collision-free with the exact
meshes against the full scene (no allowed contacts), and the goal differs from the start. At
most :data:`PROBLEMS_PER_STOP` problems come from one stop, so a set of 50 spans at least four.
Everything is a function of ``seed`` (and the robot model).

Problem file (JSON, :func:`load_problems` / :func:`save_problems`)::

    {
      "format": "harvest_plan/problems", "version": 1,
      "scenes": {                           # optional, shared by name
        "stop_0": {"objects": [             # native scene: exact, lossless
            {"name": "fruit_0", "type": "sphere", "radius_m": 0.045, "pose": [[...4x4...]]},
            {"name": "post_0", "type": "cylinder", "radius_m": 0.03, "length_m": 2.0,
             "pose": [[...]]},              # also "box" ("size_m": [x, y, z]), "capsule" and
            # "mesh" ("vertices_m": [[x, y, z], ...], "triangles": [[a, b, c], ...])
            ...], "allowed": [["fruit_0", "upper_ee"]]}
      },
      "problems": [
        {"name": "p0",                      # unique
         "joints": "upper",                 # a robot group name, or a list of joint names
         "start": [6 numbers, rad], "goal": [6 numbers, rad],
         "scene": "stop_0",                 # a key of "scenes", an inline native scene,
                                            # {"moveit": <PlanningScene mapping>}, or a path
                                            # to a MoveIt scene file, YAML or .scene
                                            # (relative to this file)
         "q_fixed": [12 numbers, rad] | null,   # the joints not planned (default: neutral)
         "arm": "upper", "fruit": "fruit_3", "fruit_index": 3, "kind": "pear",
         "start_kind": "home", "seed": 0}   # optional descriptive fields
      ]
    }

Poses are ``T_world_object`` (4×4, m), shapes follow :mod:`harvest_plan.scene.scene`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harvest_plan._io import OutputPathError, write_json_atomic
from harvest_plan._validation import short
from harvest_plan.collision.capsules import CapsuleModel, default_cache_dir, fit_capsules
from harvest_plan.collision.checker import CollisionChecker
from harvest_plan.exceptions import InvalidInputError, SceneError, UnreachablePoseError
from harvest_plan.harvest.grasp import grasp_poses_from_below, select_ik_solution, solve_grasp
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.robot import Robot
from harvest_plan.scene.moveit_io import load_moveit_scene, scene_from_moveit_dict
from harvest_plan.scene.orchard import GENERATOR_VERSION as ORCHARD_VERSION
from harvest_plan.scene.orchard import generate_orchard
from harvest_plan.scene.scene import Box, Capsule, Cylinder, Mesh, Primitive, Scene, Sphere

__all__ = [
    "DROP_TIP_WORLD",
    "FORMAT",
    "HOME_TIP_WORLD",
    "HarvestProblem",
    "arm_configuration_tool_up",
    "load_problems",
    "save_problems",
    "scene_from_json",
    "scene_to_json",
    "standard_problems",
]

logger = logging.getLogger(__name__)

FORMAT = "harvest_plan/problems"
VERSION = 1

HOME_TIP_WORLD: dict[str, tuple[float, float, float]] = {
    "upper": (0.0, 0.35, 1.45),
    "lower": (0.0, 0.30, 0.80),
}
"""End-effector tip position (tool pointing up) of each arm's home configuration, ``world``, m."""

DROP_TIP_WORLD: dict[str, tuple[float, float, float]] = {
    "upper": (0.0, 0.40, 1.25),
    "lower": (0.0, 0.35, 0.90),
}
"""Tip position of each arm's drop configuration, ``world``, m (``ExecutiveParams`` defaults)."""

UPPER_BAND_MIN_Z_M = 1.25
"""Fruits at least this high (centre, m) are the upper arm's first choice."""

PROBLEMS_PER_STOP = 13
"""At most this many problems (or ``ceil(n / 4)`` if larger) come from one orchard stop."""

GENERATOR_VERSION = 1
"""Bumped whenever :func:`standard_problems` changes what it generates (cache key)."""

APPROACH_M = 0.10
"""Pre-grasp gap between the end-effector tip and the fruit's lowest point, m."""

_Q_REF = np.array([math.pi / 2, -math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2, 0.0])


@dataclass(frozen=True, eq=False)
class HarvestProblem:
    """One motion-planning problem: move ``joints`` from ``start`` to ``goal`` in ``scene``.

    Attributes:
        name: Unique name.
        joints: Robot joint-group name (``"upper"``, ``"lower"``, ``"both"``) or joint names.
        start: (dof,) start configuration, rad.
        goal: (dof,) goal configuration, rad.
        scene: Obstacles in ``world``.
        q_fixed: (nq,) full configuration giving the joints not planned, rad; None = neutral.
        arm: Arm that moves (``"upper"``/``"lower"``), None for other groups.
        fruit: Name of the target fruit object in ``scene``, if any.
        fruit_index: Index of the target in its orchard, if any.
        kind: Fruit kind (``"pear"``/``"apple"``), if any.
        start_kind: ``"home"``, ``"drop"`` or ``"user"``.
        seed: Seed of the orchard stop the problem comes from, if any.
    """

    name: str
    joints: str | tuple[str, ...]
    start: np.ndarray
    goal: np.ndarray
    scene: Scene
    q_fixed: np.ndarray | None = None
    arm: str | None = None
    fruit: str | None = None
    fruit_index: int | None = None
    kind: str | None = None
    start_kind: str = "user"
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("start", "goal", "q_fixed"):
            value = getattr(self, name)
            if value is None:
                continue
            a = np.array(value, dtype=np.float64)
            if a.ndim != 1 or not np.all(np.isfinite(a)):
                raise InvalidInputError(f"problem {self.name!r}: {name} must be a finite vector")
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        if self.start.shape != self.goal.shape:
            raise InvalidInputError(
                f"problem {self.name!r}: start has {self.start.size} values, goal {self.goal.size}"
            )
        if not isinstance(self.scene, Scene):
            raise InvalidInputError(f"problem {self.name!r}: scene must be a harvest_plan Scene")
        if self.fruit is not None and self.fruit not in self.scene.names:
            raise InvalidInputError(
                f"problem {self.name!r}: target {self.fruit!r} not in its scene"
            )


# ----------------------------------------------------------------------------- scenes as JSON


def scene_to_json(scene: Scene) -> dict[str, Any]:
    """Lossless native JSON mapping of a scene (see the module docstring)."""
    objects: list[dict[str, Any]] = []
    for obj in scene.objects:
        entry: dict[str, Any] = {"name": obj.name}
        if isinstance(obj, Mesh):
            entry.update(
                type="mesh", vertices_m=obj.vertices_m.tolist(), triangles=obj.triangles.tolist()
            )
        elif isinstance(obj, Sphere):
            entry.update(type="sphere", radius_m=obj.radius_m)
        elif isinstance(obj, Box):
            entry.update(type="box", size_m=list(obj.size_m))
        else:
            entry.update(
                type="cylinder" if isinstance(obj, Cylinder) else "capsule",
                radius_m=obj.radius_m,
                length_m=obj.length_m,
            )
        entry["pose"] = obj.pose.tolist()
        objects.append(entry)
    return {"objects": objects, "allowed": sorted([list(p) for p in scene.allowed])}


def scene_from_json(data: Mapping[str, Any], base_dir: str | Path = ".") -> Scene:
    """Inverse of :func:`scene_to_json`; also accepts ``{"moveit": <PlanningScene>}``.

    ``base_dir``: the folder relative mesh files of a MoveIt scene start from (the problem
    file's).

    Raises:
        SceneError: For malformed entries.
    """
    if not isinstance(data, Mapping):
        raise SceneError(f"a scene must be a mapping, got {type(data).__name__}")
    if "moveit" in data:
        return scene_from_moveit_dict(data["moveit"], base_dir=base_dir)
    prims: list[Primitive] = []
    for i, entry in enumerate(data.get("objects", [])):
        try:
            kind, name, pose = entry["type"], entry["name"], entry.get("pose", np.eye(4))
            if kind == "sphere":
                prims.append(Sphere(name, entry["radius_m"], pose))
            elif kind == "box":
                prims.append(Box(name, tuple(entry["size_m"]), pose))
            elif kind in ("cylinder", "capsule"):
                cls = Cylinder if kind == "cylinder" else Capsule
                prims.append(cls(name, entry["radius_m"], entry["length_m"], pose))
            elif kind == "mesh":
                prims.append(Mesh(name, entry["vertices_m"], entry["triangles"], pose))
            else:
                raise SceneError(
                    f"scene object {i}: unknown type {kind!r}; use sphere, box, cylinder, "
                    "capsule, mesh"
                )
        except (KeyError, TypeError) as e:
            raise SceneError(f"scene object {i} is missing or has a malformed field: {e}") from e
    allowed = frozenset((str(a), str(b)) for a, b in data.get("allowed", []))
    return Scene(tuple(prims), allowed)


# ----------------------------------------------------------------------------- problem files


def save_problems(path: str | Path, problems: Sequence[HarvestProblem]) -> None:
    """Write problems to a JSON problem file; identical scenes are stored once."""
    scenes: dict[str, dict[str, Any]] = {}
    keys: dict[int, str] = {}
    entries = []
    names = set()
    for p in problems:
        if p.name in names:
            raise InvalidInputError(f"duplicate problem name {p.name!r}")
        names.add(p.name)
        if id(p.scene) not in keys:
            key = f"scene_{len(scenes)}" if p.seed is None else f"stop_{p.seed}"
            while key in scenes:
                key += "_"
            keys[id(p.scene)] = key
            scenes[key] = scene_to_json(p.scene)
        entries.append(
            {
                "name": p.name,
                "joints": p.joints if isinstance(p.joints, str) else list(p.joints),
                "start": p.start.tolist(),
                "goal": p.goal.tolist(),
                "scene": keys[id(p.scene)],
                "q_fixed": None if p.q_fixed is None else p.q_fixed.tolist(),
                "arm": p.arm,
                "fruit": p.fruit,
                "fruit_index": p.fruit_index,
                "kind": p.kind,
                "start_kind": p.start_kind,
                "seed": p.seed,
            }
        )
    doc = {"format": FORMAT, "version": VERSION, "scenes": scenes, "problems": entries}
    write_json_atomic(path, doc)  # a cut-off write leaves the old file, never half a file


def _vector(where: str, value: Any) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInputError(f"{where}: expected a list of numbers, got {value!r}") from e
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{where}: expected a non-empty list of finite numbers")
    return a


def load_problems(path: str | Path, robot: Robot | None = None) -> list[HarvestProblem]:
    """Read a JSON problem file (format in the module docstring).

    Args:
        path: The file.
        robot: If given, each problem's joints, vector lengths and joint limits are checked.

    Raises:
        InvalidInputError: Malformed file or problem (the message names the problem).
        SceneError: A malformed scene.
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except OSError as e:
        raise InvalidInputError(f"cannot read problem file {p}: {e}") from e
    except json.JSONDecodeError as e:
        raise InvalidInputError(f"{p} is not valid JSON: {e}") from e
    if not isinstance(doc, Mapping) or not isinstance(doc.get("problems"), list):
        raise InvalidInputError(f"{p}: expected a JSON object with a 'problems' list")
    if doc.get("format", FORMAT) != FORMAT or int(doc.get("version", VERSION)) > VERSION:
        raise InvalidInputError(
            f"{p}: format {doc.get('format')!r} version {doc.get('version')} is not "
            f"{FORMAT!r} version <= {VERSION}"
        )
    shared = {k: scene_from_json(v, p.parent) for k, v in (doc.get("scenes") or {}).items()}
    out: list[HarvestProblem] = []
    names: set[str] = set()
    for i, entry in enumerate(doc["problems"]):
        where = f"{p}: problem {i}"
        if not isinstance(entry, Mapping):
            raise InvalidInputError(f"{where} must be an object")
        missing = [k for k in ("name", "joints", "start", "goal", "scene") if k not in entry]
        if missing:
            raise InvalidInputError(f"{where} lacks {missing}")
        name = str(entry["name"])
        if name in names:
            raise InvalidInputError(f"{where}: duplicate name {name!r}")
        names.add(name)
        ref = entry["scene"]
        if isinstance(ref, str) and ref in shared:
            scene = shared[ref]
        elif isinstance(ref, str):
            yaml_path = (p.parent / ref) if not Path(ref).is_absolute() else Path(ref)
            if not yaml_path.is_file():
                raise InvalidInputError(
                    f"{where}: scene {ref!r} is neither a key of 'scenes' ({sorted(shared)}) nor "
                    "a MoveIt scene file (YAML or .scene)"
                )
            scene = load_moveit_scene(yaml_path)
        else:
            scene = scene_from_json(ref, p.parent)
        joints = entry["joints"]
        if not isinstance(joints, str) and not (
            isinstance(joints, list) and joints and all(isinstance(j, str) for j in joints)
        ):
            raise InvalidInputError(
                f"{where}.joints must be a group name or a list of joint names, got {short(joints)}"
            )
        joints = joints if isinstance(joints, str) else tuple(joints)
        q_fixed = entry.get("q_fixed")
        problem = HarvestProblem(
            name=name,
            joints=joints,
            start=_vector(f"{where}.start", entry["start"]),
            goal=_vector(f"{where}.goal", entry["goal"]),
            scene=scene,
            q_fixed=None if q_fixed is None else _vector(f"{where}.q_fixed", q_fixed),
            arm=entry.get("arm"),
            fruit=entry.get("fruit"),
            fruit_index=None if entry.get("fruit_index") is None else int(entry["fruit_index"]),
            kind=entry.get("kind"),
            start_kind=str(entry.get("start_kind", "user")),
            seed=None if entry.get("seed") is None else int(entry["seed"]),
        )
        if robot is not None:
            group = robot.group(problem.joints)
            group.check(problem.start, f"{where}.start")
            group.check(problem.goal, f"{where}.goal")
            if problem.q_fixed is not None and problem.q_fixed.shape != (robot.model.nq,):
                raise InvalidInputError(f"{where}.q_fixed must have {robot.model.nq} values")
        out.append(problem)
    return out


# ----------------------------------------------------------------------------- the standard set


def arm_configuration_tool_up(
    robot: DualArmRobot, arm: str, tip_world: npt.ArrayLike
) -> np.ndarray:
    """(6,) configuration of ``arm`` with the tool pointing up, tip at ``tip_world`` (m).

    Raises:
        UnreachablePoseError: The tip position is out of reach.
    """
    info = robot.arm(arm)
    T = grasp_poses_from_below(
        np.asarray(tip_world, dtype=float), 0.01, info.ee_length_m, [0.0], 0.0
    )
    T_base = np.linalg.solve(info.T_world_base, T[0])[None]
    q, _, _ = select_ik_solution(info.ur_model, T_base, _Q_REF, info.group.lower, info.group.upper)
    return q


def _other(arm: str) -> str:
    return "lower" if arm == "upper" else "upper"


class _ExactVerdict:
    """The exact-mesh verdict, computed faster: a free fast (capsule) verdict is final."""

    def __init__(self, robot: Robot, scene: Scene, fast_model: CapsuleModel) -> None:
        self.fast = CollisionChecker(robot, scene, fast_model)
        self.exact = CollisionChecker(robot, scene)

    def set_allowed(self, pairs: list[tuple[str, str]]) -> None:
        self.fast.set_allowed(pairs)
        self.exact.set_allowed(pairs)

    def in_collision(self, q: np.ndarray) -> bool:
        return self.fast.in_collision(q) and self.exact.in_collision(q)


def _stop_problems(
    robot: DualArmRobot,
    stop_seed: int,
    n_fruits: int,
    kind: str,
    cap: int,
    rng: np.random.Generator,
    starts: Mapping[str, Mapping[str, np.ndarray]],
    counter: list[int],
    fast_model: CapsuleModel,
) -> list[HarvestProblem]:
    orchard = generate_orchard(seed=stop_seed, n_fruits=n_fruits, kind=kind)
    scene = orchard.to_scene()
    checker = _ExactVerdict(robot, scene, fast_model)
    home = starts["home"]
    out: list[HarvestProblem] = []
    for i in rng.permutation(orchard.n_fruits):
        if len(out) >= cap:
            break
        centre, radius = orchard.fruit_centre[i], float(orchard.fruit_radius[i])
        target = f"fruit_{i}"
        first = "upper" if centre[2] >= UPPER_BAND_MIN_Z_M else "lower"
        start_kind = "home" if counter[0] % 2 == 0 else "drop"
        for arm in (first, _other(first)):
            info = robot.arm(arm)
            q_fixed = robot.full_configuration(robot.groups[_other(arm)], home[_other(arm)])
            start = starts[start_kind][arm]
            checker.set_allowed([(target, f"{arm}_ee")])

            def valid(q_arm: np.ndarray, info: Any = info, q_fixed: np.ndarray = q_fixed) -> bool:
                return not checker.in_collision(
                    robot.full_configuration(info.group, q_arm, q_fixed)
                )

            try:
                grasp = solve_grasp(
                    info.ur_model,
                    info.T_world_base,
                    info.ee_length_m,
                    centre,
                    radius,
                    start,
                    info.group.lower,
                    info.group.upper,
                    approach_m=APPROACH_M,
                    is_valid=valid,
                )
            except UnreachablePoseError:
                continue
            goal = grasp.q_pregrasp
            q_start = robot.full_configuration(info.group, start, q_fixed)
            q_goal = robot.full_configuration(info.group, goal, q_fixed)
            checker.set_allowed([])
            if checker.in_collision(q_start) or checker.in_collision(q_goal):
                continue
            if np.allclose(goal, start, atol=1e-3):
                continue
            out.append(
                HarvestProblem(
                    name=f"s{stop_seed}_{arm}_fruit{i}",
                    joints=arm,
                    start=start,
                    goal=goal,
                    scene=scene,
                    q_fixed=q_fixed,
                    arm=arm,
                    fruit=target,
                    fruit_index=int(i),
                    kind=str(orchard.fruit_kind[i]),
                    start_kind=start_kind,
                    seed=stop_seed,
                )
            )
            counter[0] += 1
            break
    return out


def standard_problems(
    n: int = 50,
    seed: int = 0,
    robot: DualArmRobot | None = None,
    max_stops: int = 40,
    cache_dir: str | Path | None = None,
    use_cache: bool = True,
) -> list[HarvestProblem]:
    """The standard harvest approach problems (module docstring), fixed by ``seed``.

    Generating 50 takes about a minute here, so sets are cached as problem files in
    ``cache_dir`` (default ``~/.cache/harvest_plan``), keyed by ``n``, ``seed``, the robot
    (URDF, meshes, collision pairs) and the generator version.

    Args:
        n: Number of problems (>= 1).
        seed: Seed of everything: stop ``j`` is orchard seed ``1000 * seed + j``.
        robot: The dual-arm robot (default :meth:`DualArmRobot.default`).
        max_stops: Give up after this many orchard stops.
        cache_dir: Where generated sets are cached.
        use_cache: False regenerates (and rewrites the cache).

    Returns:
        ``n`` problems, each with a collision-free start and goal.

    Raises:
        InvalidInputError: ``n`` < 1, or ``max_stops`` stops hold fewer than ``n`` problems.
    """
    if n < 1:
        raise InvalidInputError(f"n must be >= 1, got {n}")
    robot = robot or DualArmRobot.default()
    fast_model = fit_capsules(robot, per_link=1)
    key = hashlib.sha256(
        f"{fast_model.key};n={n};seed={seed};stops={max_stops};v={GENERATOR_VERSION};"
        f"orchard={ORCHARD_VERSION}".encode()
    ).hexdigest()[:16]
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cache / f"problems_{key}.json"
    if use_cache and path.is_file():
        try:
            cached = load_problems(path)
        except (InvalidInputError, SceneError) as e:  # damaged: regenerate and rewrite it
            logger.warning(
                "the cached standard problems %s are unreadable (%s); regenerating", path, e
            )
        else:
            if len(cached) == n:
                logger.debug("standard problems loaded from %s", path)
                return cached
            logger.warning(
                "the cached standard problems %s hold %d, not %d; regenerating",
                path,
                len(cached),
                n,
            )
    starts = {
        "home": {
            a: arm_configuration_tool_up(robot, a, HOME_TIP_WORLD[a]) for a in ("upper", "lower")
        },
        "drop": {
            a: arm_configuration_tool_up(robot, a, DROP_TIP_WORLD[a]) for a in ("upper", "lower")
        },
    }
    rng = np.random.default_rng(seed)
    cap = max(PROBLEMS_PER_STOP, math.ceil(n / 4))
    problems: list[HarvestProblem] = []
    counter = [0]
    for j in range(max_stops):
        if len(problems) >= n:
            break
        n_fruits = int(rng.integers(30, 61))
        kind = ("pear", "apple")[j % 2]
        found = _stop_problems(
            robot,
            1000 * seed + j,
            n_fruits,
            kind,
            min(cap, n - len(problems)),
            rng,
            starts,
            counter,
            fast_model,
        )
        logger.info("stop %d (%d %ss): %d problems", 1000 * seed + j, n_fruits, kind, len(found))
        problems += found
    if len(problems) < n:
        raise InvalidInputError(
            f"only {len(problems)} valid problems in {max_stops} stops; raise max_stops"
        )
    try:
        cache.mkdir(parents=True, exist_ok=True)
        save_problems(path, problems)
    except (OSError, OutputPathError) as e:
        logger.warning("could not cache the standard problems in %s: %s", cache, e)
    return problems
