"""Peer planner: the PyPI ``ompl`` wheel's planners with a Python Pinocchio/Coal collision check.

This is what a Python user would write today without harvest_plan: OMPL's Python bindings
(``pip install ompl``: RRT, RRTConnect, PRM, RRTstar, … but no T-RRT), a
``RealVectorStateSpace`` over the arm's joints, and a state validity callback in Python that sets
the full configuration and calls ``pinocchio.computeCollisions`` on the robot's exact collision
meshes plus the scene's primitives (Coal shapes), stopping at the first contact — through
Pinocchio's broad phase by default (``collision_method="pairs"``: every pair in turn, about 20×
slower on an orchard stop). Motion checking uses OMPL's discrete motion validator with a
Euclidean step equal to harvest_plan's per-joint step (so no joint moves more between checks).

**For the planning-core benchmark (issue 3) and anyone who wants the peer's numbers:**

    from harvest_plan.bench.peer_python_ompl import PeerProblem, run_peer
    probs = [PeerProblem.from_harvest(robot, "upper", scene, start, goal, name="p0"), ...]
    runs = run_peer(probs, planners=("RRTConnect",), seeds=range(20), time_limit_s=1.0)
    # each PeerRun has status, planning_time_s, simplify_time_s, path (n, dof), n_checks, validated

or from a shell, on a JSON list of ``PeerProblem.to_dict()`` objects::

    python -m harvest_plan.bench.peer_python_ompl problems.json --planners RRTConnect \
        --out peer.jsonl

The wheel bundles its own libompl, which must never be loaded in a process that has loaded
``harvest_plan._core`` (Debian's libompl). So this module imports neither ``ompl`` nor
``harvest_plan`` at import time; :func:`run_peer` plans each problem in a fresh interpreter
(``python -m harvest_plan.bench.peer_python_ompl --child``) and only that interpreter imports
``ompl``.

Seeding: OMPL seeds its generators once per process (``ompl.util.RNG.setSeed``; it cannot be
re-seeded later). Each child seeds from the problem name and the first seed, then runs its
planners × seeds in a fixed order, so the same call gives the same sample sequences; one run on
its own (a different ``seeds`` list) does not reproduce its place in that sequence.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import subprocess
import sys
import tempfile
import time
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "PEER_PLANNERS",
    "PeerProblem",
    "PeerRun",
    "main",
    "run_peer",
]

logger = logging.getLogger(__name__)

PEER_PLANNERS = ("RRT", "RRTConnect", "PRM", "RRTstar")
"""Planners the peer column runs by default (all bound by the PyPI wheel)."""

DEFAULT_MOTION_STEP_RAD = 0.01
"""Default joint-space step of motion checks, rad (harvest_plan's exact validation step)."""

_VALIDATE_STEP_RAD = 0.01
"""Largest per-joint step of the dense re-check of a returned path, rad."""

_KIND_SPHERE, _KIND_BOX, _KIND_CYLINDER, _KIND_CAPSULE, _KIND_MESH = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class PeerProblem:
    """One planning problem as plain data, enough to rebuild it without harvest_plan.

    Attributes:
        name: Problem name.
        urdf_xml: The robot's URDF text.
        package_dirs: Folders that resolve its ``package://`` mesh URIs.
        joint_names: Planned joints, in state order (revolute, one coordinate each).
        q_full: Full Pinocchio configuration (nq,) the unplanned joints stay at, rad.
        lower: (dof,) lower joint bounds of the state space, rad.
        upper: (dof,) upper joint bounds, rad.
        start: (dof,) start configuration, rad.
        goal: (dof,) goal configuration, rad.
        robot_pairs: Robot–robot collision pairs to check, by geometry-object name (the robot's
            active pairs: SRDF-disabled and adjacent links already removed).
        obstacles: Scene objects: dicts with ``name``, ``kind`` (0 sphere, 1 box, 2 cylinder,
            3 capsule, 4 mesh), ``size`` (3 numbers as in ``Scene.to_arrays()``, m), ``pose``
            (4×4 ``T_world_object``) and, for a mesh, ``vertices`` ((n, 3) m, its frame) and
            ``triangles`` ((t, 3) vertex indices).
        allowed: ``(object name, link name)`` pairs that may touch (``"*"`` = every link).
        motion_step_rad: Joint-space (Euclidean) step of OMPL's motion checks, rad.
    """

    name: str
    urdf_xml: str
    package_dirs: tuple[str, ...]
    joint_names: tuple[str, ...]
    q_full: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    start: tuple[float, ...]
    goal: tuple[float, ...]
    robot_pairs: tuple[tuple[str, str], ...]
    obstacles: tuple[dict[str, Any], ...] = ()
    allowed: tuple[tuple[str, str], ...] = ()
    motion_step_rad: float = DEFAULT_MOTION_STEP_RAD

    def __post_init__(self) -> None:
        dof = len(self.joint_names)
        for what in ("lower", "upper", "start", "goal"):
            if len(getattr(self, what)) != dof:
                raise ValueError(
                    f"problem {self.name!r}: {what} has {len(getattr(self, what))} values for "
                    f"{dof} joints {self.joint_names}"
                )
        if not self.motion_step_rad > 0:
            raise ValueError(f"motion_step_rad must be > 0, got {self.motion_step_rad}")

    @classmethod
    def from_harvest(
        cls,
        robot: Any,
        joints: str | Sequence[str],
        scene: Any,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        *,
        q_fixed: npt.ArrayLike | None = None,
        name: str = "problem",
        motion_step_rad: float = DEFAULT_MOTION_STEP_RAD,
    ) -> PeerProblem:
        """Plain data from harvest_plan objects (duck-typed: imports nothing from harvest_plan).

        Args:
            robot: A ``harvest_plan.Robot`` (``urdf_xml``, ``package_dirs``, ``groups``,
                ``model``, ``collision_model``, ``collision_pairs()``, ``neutral()``).
            joints: A group name of ``robot.groups`` or a sequence of joint names.
            scene: A ``harvest_plan.Scene`` (``to_arrays()``, ``allowed``).
            start: (dof,) start, rad.
            goal: (dof,) goal, rad.
            q_fixed: Full (nq,) configuration for the joints not planned (default: neutral).
            name: Problem name.
            motion_step_rad: Joint-space step of motion checks, rad.

        Returns:
            The plain problem.
        """
        model = robot.model
        if isinstance(joints, str):
            group = robot.group(joints)
            names = tuple(group.joint_names)
            lower, upper = np.asarray(group.lower), np.asarray(group.upper)
        else:
            names = tuple(joints)
            ids = [model.getJointId(n) for n in names]
            idx = [model.joints[i].idx_q for i in ids]
            lower = np.asarray(model.lowerPositionLimit)[idx]
            upper = np.asarray(model.upperPositionLimit)[idx]
        q_full = np.asarray(robot.rest_configuration() if q_fixed is None else q_fixed, dtype=float)
        geoms = robot.collision_model.geometryObjects
        pairs = tuple((geoms[i].name, geoms[j].name) for i, j in robot.collision_pairs())
        arrays = scene.to_arrays()
        mesh_of = {int(k): (V, T) for k, V, T in arrays["meshes"]}
        obstacles = tuple(
            {
                "name": str(arrays["names"][k]),
                "kind": int(arrays["kind"][k]),
                "size": [float(x) for x in np.asarray(arrays["size"][k])],
                "pose": np.asarray(arrays["pose"][k], dtype=float).tolist(),
                **(
                    {"vertices": mesh_of[k][0].tolist(), "triangles": mesh_of[k][1].tolist()}
                    if k in mesh_of
                    else {}
                ),
            }
            for k in range(len(arrays["names"]))
        )
        return cls(
            name=name,
            urdf_xml=robot.urdf_xml,
            package_dirs=tuple(str(p) for p in robot.package_dirs),
            joint_names=names,
            q_full=tuple(float(x) for x in q_full),
            lower=tuple(float(x) for x in lower),
            upper=tuple(float(x) for x in upper),
            start=tuple(float(x) for x in np.asarray(start, dtype=float)),
            goal=tuple(float(x) for x in np.asarray(goal, dtype=float)),
            robot_pairs=pairs,
            obstacles=obstacles,
            allowed=tuple(sorted((str(a), str(b)) for a, b in scene.allowed)),
            motion_step_rad=float(motion_step_rad),
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (the format of the standalone command's problem file)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PeerProblem:
        """Inverse of :meth:`to_dict`."""
        return cls(
            name=str(d["name"]),
            urdf_xml=str(d["urdf_xml"]),
            package_dirs=tuple(d["package_dirs"]),
            joint_names=tuple(d["joint_names"]),
            q_full=tuple(float(x) for x in d["q_full"]),
            lower=tuple(float(x) for x in d["lower"]),
            upper=tuple(float(x) for x in d["upper"]),
            start=tuple(float(x) for x in d["start"]),
            goal=tuple(float(x) for x in d["goal"]),
            robot_pairs=tuple((str(a), str(b)) for a, b in d["robot_pairs"]),
            obstacles=tuple(dict(o) for o in d.get("obstacles", ())),
            allowed=tuple((str(a), str(b)) for a, b in d.get("allowed", ())),
            motion_step_rad=float(d.get("motion_step_rad", DEFAULT_MOTION_STEP_RAD)),
        )


@dataclass(frozen=True)
class PeerRun:
    """One peer run.

    Attributes:
        problem: Problem name.
        planner: OMPL planner class name (``"RRTConnect"``).
        seed: Nominal seed of the run (see the module notes on seeding).
        status: ``"solved"``, ``"approximate"``, ``"failed"`` or ``"error"``.
        planner_status: OMPL's status string (``"Exact solution"``, ``"Timeout"``, …).
        planning_time_s: Wall-clock time of ``SimpleSetup.solve``, s.
        simplify_time_s: Wall-clock time of ``SimpleSetup.simplifySolution``, s.
        path: (n, dof) simplified path, rad (empty (0, dof) without a solution).
        n_checks: Calls of the Python validity callback during solve and simplification.
        validated: Dense re-check of the path on the same exact model (per-joint step
            ≤ 0.01 rad); ``None`` without a path.
        error: Exception text for status ``"error"``.
        wall_time_s: Wall-clock time of the whole run in the child (set-up, solve,
            simplification, re-check), s.
    """

    problem: str
    planner: str
    seed: int
    status: str
    planner_status: str
    planning_time_s: float
    simplify_time_s: float
    path: np.ndarray = field(repr=False)
    n_checks: int
    validated: bool | None
    error: str = ""
    wall_time_s: float = math.nan

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PeerRun:
        """From one line of the child's JSONL output."""
        path = np.asarray(d["path"], dtype=float)
        return cls(
            problem=str(d["problem"]),
            planner=str(d["planner"]),
            seed=int(d["seed"]),
            status=str(d["status"]),
            planner_status=str(d["planner_status"]),
            planning_time_s=float(d["planning_time_s"]),
            simplify_time_s=float(d["simplify_time_s"]),
            path=path.reshape(len(path), -1) if path.size else np.zeros((0, 0)),
            n_checks=int(d["n_checks"]),
            validated=d["validated"],
            error=str(d.get("error", "")),
            wall_time_s=float(d.get("wall_time_s", math.nan)),
        )


def process_seed(problem: str, first_seed: int) -> int:
    """OMPL process seed of a child for ``problem`` whose first run has seed ``first_seed``."""
    return 1 + (zlib.crc32(f"{problem}:{int(first_seed)}".encode()) % (2**31 - 2))


def run_peer(
    problems: Iterable[PeerProblem],
    planners: Sequence[str] = PEER_PLANNERS,
    seeds: Iterable[int] = range(20),
    time_limit_s: float | Mapping[str, float] = 1.0,
    *,
    simplify: bool = True,
    simplify_time_limit_s: float = 0.05,
    collision_method: str = "broadphase",
    validate: bool = True,
    planner_params: Mapping[str, Mapping[str, Any]] | None = None,
    timeout_s: float | None = None,
) -> list[PeerRun]:
    """Plan every problem with every peer planner and seed, one fresh interpreter per problem.

    Args:
        problems: Plain problems.
        planners: OMPL geometric planner class names bound by the wheel.
        seeds: Run seeds (a run per planner per seed).
        time_limit_s: Solve time limit, s: one value or one per planner.
        simplify: Run ``SimpleSetup.simplifySolution`` on exact solutions (timed apart).
        simplify_time_limit_s: Its time budget, s (0: unlimited, OMPL's default); the default
            is harvest_plan's ``PlanOptions.simplify_time_limit_s``, so both get the same.
        collision_method: ``"broadphase"`` (Pinocchio's ``BroadPhaseManager`` with a dynamic
            AABB tree, the fastest a Python user gets from Pinocchio: about 20× brute force on
            an orchard stop, same verdicts) or ``"pairs"`` (``computeCollisions`` over every
            active pair, what most examples show).
        validate: Re-check each returned path densely (not timed).
        planner_params: Per planner, OMPL parameters set by name (``{"RRT": {"range": 0.5}}``).
        timeout_s: Kill a child after this long, s (default: generous, from the limits).

    Returns:
        Runs in order problem, planner, seed.

    Raises:
        RuntimeError: A child failed to start or crashed; the message holds its stderr.
    """
    seed_list = [int(s) for s in seeds]
    if not seed_list:
        raise ValueError("seeds is empty")
    limits = (
        {p: float(time_limit_s[p]) for p in planners}
        if isinstance(time_limit_s, Mapping)
        else {p: float(time_limit_s) for p in planners}
    )
    out: list[PeerRun] = []
    for prob in problems:
        payload = {
            "problem": prob.to_dict(),
            "planners": list(planners),
            "seeds": seed_list,
            "time_limit_s": limits,
            "process_seed": process_seed(prob.name, seed_list[0]),
            "simplify": simplify,
            "simplify_time_limit_s": float(simplify_time_limit_s),
            "validate": validate,
            "collision_method": collision_method,
            "params": {k: dict(v) for k, v in (planner_params or {}).items()},
        }
        budget = timeout_s
        if budget is None:
            budget = 120.0 + 4.0 * len(seed_list) * sum(limits.values())
        out.extend(_run_child(payload, budget))
    return out


def _run_child(payload: Mapping[str, Any], timeout_s: float) -> list[PeerRun]:
    with tempfile.TemporaryDirectory(prefix="peer_ompl_") as tmp:
        out_path = Path(tmp) / "runs.jsonl"
        env = dict(os.environ, OMP_NUM_THREADS="1")
        src = str(Path(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(
            [src, *([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])]
        )
        cmd = [
            sys.executable,
            "-m",
            "harvest_plan.bench.peer_python_ompl",
            "--child",
            str(out_path),
        ]
        try:
            proc = subprocess.run(
                cmd,
                input=json.dumps(payload),
                capture_output=True,
                text=True,
                timeout=timeout_s,
                env=env,
                check=False,
            )
        except subprocess.TimeoutExpired as e:
            raise RuntimeError(
                f"peer child for problem {payload['problem']['name']!r} ran past {timeout_s:.0f} s"
            ) from e
        if proc.returncode != 0 or not out_path.exists():
            raise RuntimeError(
                f"peer child for problem {payload['problem']['name']!r} failed "
                f"(exit {proc.returncode}): {proc.stderr.strip()[-3000:]}"
            )
        return [PeerRun.from_dict(json.loads(x)) for x in out_path.read_text().splitlines() if x]


# ---------------------------------------------------------------------------------------------
# Child side: the only code that imports ompl (and pinocchio/coal for the callback).


def _build_collision(prob: PeerProblem) -> tuple[Any, Any, Any, Any, np.ndarray, Any]:
    import coal
    import pinocchio as pin

    model = pin.buildModelFromXML(prob.urdf_xml)
    gmodel = pin.buildGeomFromUrdfString(
        model, prob.urdf_xml, pin.GeometryType.COLLISION, package_dirs=list(prob.package_dirs)
    )
    idx_q = []
    for jn in prob.joint_names:
        if not model.existJointName(jn):
            raise ValueError(f"joint {jn!r} is not in the URDF")
        j = model.joints[model.getJointId(jn)]
        if j.nq != 1:
            raise ValueError(f"joint {jn!r} has {j.nq} coordinates; only 1-DoF joints are planned")
        idx_q.append(j.idx_q)
    by_name = {g.name: i for i, g in enumerate(gmodel.geometryObjects)}
    robot_geoms = list(range(len(gmodel.geometryObjects)))
    link_of = {i: model.frames[gmodel.geometryObjects[i].parentFrame].name for i in robot_geoms}
    for a, b in prob.robot_pairs:
        gmodel.addCollisionPair(pin.CollisionPair(by_name[a], by_name[b]))
    allowed = set(prob.allowed)
    for ob in prob.obstacles:
        kind, size = int(ob["kind"]), [float(x) for x in ob["size"]]
        if kind == _KIND_SPHERE:
            shape = coal.Sphere(size[0])
        elif kind == _KIND_BOX:
            shape = coal.Box(size[0], size[1], size[2])
        elif kind == _KIND_CYLINDER:
            shape = coal.Cylinder(size[0], size[1])
        elif kind == _KIND_CAPSULE:
            shape = coal.Capsule(size[0], size[1])
        elif kind == _KIND_MESH:
            V = np.asarray(ob["vertices"], dtype=np.float64)
            F = np.asarray(ob["triangles"], dtype=np.int32)
            shape = coal.BVHModelOBBRSS()
            shape.beginModel(len(F), len(V))
            shape.addVertices(V)
            shape.addTriangles(F)
            shape.endModel()
        else:
            raise ValueError(f"obstacle {ob['name']!r}: unknown kind {kind}")
        T = np.asarray(ob["pose"], dtype=float)
        placement = pin.SE3(T[:3, :3], T[:3, 3])
        gid = gmodel.addGeometryObject(pin.GeometryObject(ob["name"], 0, 0, placement, shape))
        for i in robot_geoms:
            if (ob["name"], "*") in allowed or (ob["name"], link_of[i]) in allowed:
                continue
            gmodel.addCollisionPair(pin.CollisionPair(i, gid))
    data = model.createData()
    gdata = pin.GeometryData(gmodel)
    q = np.asarray(prob.q_full, dtype=float).copy()
    return pin, model, data, (gmodel, gdata), q, np.asarray(idx_q, dtype=int)


def _child(out_path: str) -> int:
    payload = json.loads(sys.stdin.read())
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.RNG.setSeed(int(payload["process_seed"]))
    ou.setLogLevel(ou.LOG_ERROR)
    prob = PeerProblem.from_dict(payload["problem"])
    pin, model, data, (gmodel, gdata), q, idx_q = _build_collision(prob)
    counter = [0]

    # --- the callback a Python user writes ---
    method = payload.get("collision_method", "broadphase")
    if method == "broadphase":  # Pinocchio's dynamic AABB tree over the same pairs
        manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(model, gmodel, gdata)

        def collides(values: np.ndarray) -> bool:
            q[idx_q] = values
            return bool(pin.computeCollisions(model, data, manager, q, True))

    elif method == "pairs":  # every active pair in turn

        def collides(values: np.ndarray) -> bool:
            q[idx_q] = values
            return bool(pin.computeCollisions(model, data, gmodel, gdata, q, True))

    else:
        raise ValueError(f"collision_method must be 'broadphase' or 'pairs', got {method!r}")

    def is_valid(state: Any) -> bool:
        counter[0] += 1
        return not collides(np.fromiter((state[i] for i in range(dof)), float, dof))

    dof = len(prob.joint_names)
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for i in range(dof):
        bounds.setLow(i, prob.lower[i])
        bounds.setHigh(i, prob.upper[i])
    space.setBounds(bounds)
    lines = []
    for planner in payload["planners"]:
        for seed in payload["seeds"]:
            lines.append(
                json.dumps(
                    _one_run(
                        payload, prob, planner, seed, space, is_valid, collides, counter, og, ob
                    )
                )
            )
    Path(out_path).write_text("\n".join(lines) + "\n")
    sys.stdout.flush()
    sys.stderr.flush()
    # The wheel's nanobind module reports "leaked" objects at interpreter exit; skip that noise.
    os._exit(0)


def _one_run(
    payload: Mapping[str, Any],
    prob: PeerProblem,
    planner: str,
    seed: int,
    space: Any,
    is_valid: Any,
    collides: Any,
    counter: list[int],
    og: Any,
    ob: Any,
) -> dict[str, Any]:
    dof = len(prob.joint_names)
    rec: dict[str, Any] = {
        "problem": prob.name,
        "planner": planner,
        "seed": int(seed),
        "status": "error",
        "planner_status": "Unknown status",
        "planning_time_s": math.nan,
        "simplify_time_s": 0.0,
        "path": [],
        "n_checks": 0,
        "validated": None,
        "error": "",
        "wall_time_s": math.nan,
    }
    t_run = time.perf_counter()
    try:
        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(is_valid)
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(prob.motion_step_rad / space.getMaximumExtent())
        start, goal = space.allocState(), space.allocState()
        for i in range(dof):
            start[i] = prob.start[i]
            goal[i] = prob.goal[i]
        ss.setStartAndGoalStates(start, goal)
        if not hasattr(og, planner):
            raise ValueError(f"the ompl wheel has no geometric planner {planner!r}")
        pl = getattr(og, planner)(si)
        for k, v in payload["params"].get(planner, {}).items():
            if not pl.params().setParam(str(k), str(v)):
                raise ValueError(f"{planner} has no parameter {k!r} (or {v!r} is out of range)")
        ss.setPlanner(pl)
        ss.setup()
        counter[0] = 0
        t0 = time.perf_counter()
        status = ss.solve(float(payload["time_limit_s"][planner]))
        rec["planning_time_s"] = time.perf_counter() - t0
        rec["planner_status"] = str(status)
        exact = ss.haveExactSolutionPath()
        if exact and payload["simplify"]:
            t1 = time.perf_counter()
            ss.simplifySolution(float(payload.get("simplify_time_limit_s", 0.0)))
            rec["simplify_time_s"] = time.perf_counter() - t1
        rec["n_checks"] = counter[0]
        if ss.haveSolutionPath():
            p = ss.getSolutionPath()
            path = np.array(
                [[p.getState(k)[i] for i in range(dof)] for k in range(p.getStateCount())]
            )
            rec["path"] = path.tolist()
            rec["status"] = "solved" if exact else "approximate"
            if payload["validate"]:
                rec["validated"] = _dense_valid(path, collides)
        else:
            rec["status"] = "failed"
    except Exception as e:  # a run's failure must not lose the other runs of the child
        rec["status"] = "error"
        rec["error"] = f"{type(e).__name__}: {e}"
    rec["wall_time_s"] = time.perf_counter() - t_run
    return rec


def _dense_valid(path: np.ndarray, collides: Any) -> bool:
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(math.ceil(float(np.max(np.abs(b - a))) / _VALIDATE_STEP_RAD)))
        for t in np.linspace(0.0, 1.0, n + 1):
            if collides(a + t * (b - a)):
                return False
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: plan a JSON problem list with the peer; write one JSON line per run."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["--child"]:
        return _child(args[1])
    ap = argparse.ArgumentParser(
        prog="python -m harvest_plan.bench.peer_python_ompl",
        description="Plan problems with the PyPI ompl wheel and a Python Pinocchio/Coal "
        "collision callback (the peer of harvest_plan's compiled core).",
    )
    ap.add_argument("problems", type=Path, help="JSON list of PeerProblem.to_dict() objects")
    ap.add_argument("--planners", default=",".join(PEER_PLANNERS), help="comma-separated")
    ap.add_argument("--runs", type=int, default=20, help="seeded runs per planner per problem")
    ap.add_argument("--seed", type=int, default=0, help="first seed")
    ap.add_argument("--time-limit", type=float, default=1.0, help="solve time limit, s")
    ap.add_argument("--no-simplify", action="store_true")
    ap.add_argument(
        "--simplify-time", type=float, default=0.05, help="simplification budget, s (0: none)"
    )
    ap.add_argument("--out", type=Path, default=None, help="JSONL output (default stdout)")
    ns = ap.parse_args(args)
    probs = [PeerProblem.from_dict(d) for d in json.loads(ns.problems.read_text())]
    runs = run_peer(
        probs,
        planners=[p for p in ns.planners.split(",") if p],
        seeds=range(ns.seed, ns.seed + ns.runs),
        time_limit_s=ns.time_limit,
        simplify=not ns.no_simplify,
        simplify_time_limit_s=ns.simplify_time,
    )
    text = "".join(
        json.dumps({**{k: v for k, v in asdict(r).items() if k != "path"}, "path": r.path.tolist()})
        + "\n"
        for r in runs
    )
    if ns.out is None:
        sys.stdout.write(text)
    else:
        ns.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
