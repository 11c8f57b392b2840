"""Where the platform stops along a row, which fruit each stop takes, and a makespan bound.

**Stop planning** is a mixed-integer program solved with HiGHS (``scipy.optimize.milp``).
Candidate stops lie on a grid along the row (``grid_m``). For each fruit of the map, the
pairs (stop, arm) that can take it are those where the arm has an IK solution of the grasp
from below with a collision-free end-effector in the known scene
(:meth:`~harvest_plan.executive.reachability.Reachability.ee_reachable_by`). Binary
``z[f, s, a]`` assigns fruit ``f`` to arm ``a`` at stop ``s``, binary ``y[s]`` opens stop ``s``
and continuous ``T[s]`` is its arm time::

    minimise   Σ_s (stop_cost_s · y[s] + T[s])
    subject to Σ_{s,a} z[f, s, a] = 1                    every coverable fruit f
               z[f, s, a] ≤ y[s]
               T[s] ≥ Σ_f cycle_s[a] · z[f, s, a]         each arm a (the arms work in parallel)

so it covers every fruit some stop can take (set cover), balances the two arms at each stop
(``T[s]`` is the busier arm's time) and pays a fixed ``stop_cost_s`` per stop (the platform's
extra acceleration/deceleration, settling and capture; the cruise part of the travel is the
same for any set of stops along the row). Why an ILP rather than greedy interval stabbing:
greedy gives the fewest stops but ignores the balance of the arms, which the makespan is
made of (a stop's time is its busier arm's). Instances are small (tens of fruit, tens of
candidates) and HiGHS solves them to optimality in milliseconds.

**Makespan lower bound** (:func:`makespan_lower_bound_s`): for the stops visited and the fruit
harvested, the LP relaxation of the same assignment (``z`` continuous in [0, 1], stops fixed)
with each fruit's *shortest possible cycle* per arm (:func:`cycle_lower_bound_s`), plus the
time the arms cannot work (platform travel, settling and camera captures, during which both
arms are parked). It is a lower bound on the makespan of any schedule that picks those fruit
from those stops, because (1) every executed cycle lasts at least its lower bound, (2) at
each stop the stop's time is at least each arm's total cycle time there, and (3) the executed
assignment is one feasible point of the LP. ``tests/executive/test_stop_planner.py`` checks
it against brute force on small instances.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp
from scipy.sparse import lil_matrix

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.harvest.grasp import grasp_poses_from_below
from harvest_plan.harvest.motion import HarvestMotionParams, twist_duration_s, with_twist_start
from harvest_plan.planning.timing import JointLimits
from harvest_plan.robot.dual_arm import ArmInfo
from harvest_plan.robot.ik import nearest_equivalent, ur_ik

__all__ = [
    "Option",
    "StopPlan",
    "assignment_lower_bound_s",
    "brute_force_assignment_s",
    "cycle_lower_bound_s",
    "grasp_ik_solutions",
    "plan_stops",
    "trapezoid_time_s",
]


@dataclass(frozen=True)
class Option:
    """One way to pick one fruit: from stop ``stop`` with arm ``arm`` in ``cycle_s`` s."""

    stop: int
    arm: str
    cycle_s: float


@dataclass(frozen=True)
class StopPlan:
    """The solution of :func:`plan_stops`.

    Attributes:
        open_stops: Indices of the candidate stops used, ascending.
        assignment: Fruit key → ``(stop, arm)``.
        objective_s: The objective value, s.
        status: HiGHS's message.
    """

    open_stops: tuple[int, ...]
    assignment: dict[str, tuple[int, str]]
    objective_s: float
    status: str


def trapezoid_time_s(distance: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> np.ndarray:
    """Least rest-to-rest time of a joint (or the platform) over ``distance`` (elementwise), s.

    ``d / v + v / a`` when ``d >= v² / a`` (trapezoid), else ``2 sqrt(d / a)`` (triangle).
    It is increasing and concave in ``d`` with value 0 at 0, hence subadditive: a motion that
    stops on the way (or goes farther) takes at least this long.
    """
    d = np.abs(np.asarray(distance, dtype=float))
    v = np.asarray(v_max, dtype=float)
    a = np.asarray(a_max, dtype=float)
    return np.where(d >= v * v / a, d / v + v / a, 2.0 * np.sqrt(d / a))


def grasp_ik_solutions(
    info: ArmInfo, centre_world: np.ndarray, radius_m: float, params: HarvestMotionParams
) -> np.ndarray:
    """``(k, 6)`` IK solutions (rad, within limits) of the grasp from below of a fruit."""
    T = grasp_poses_from_below(
        np.asarray(centre_world, dtype=float),
        radius_m,
        info.ee_length_m,
        [0.0],
        params.grasp_tip_offset_m,
    )[0]
    sols = ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, T))
    sols = nearest_equivalent(sols, np.zeros(6), info.group.lower, info.group.upper)
    return sols[~np.isnan(sols).any(axis=1)]


def cycle_lower_bound_s(
    info: ArmInfo,
    centre_world: np.ndarray,
    radius_m: float,
    q_drop: np.ndarray,
    limits: JointLimits,
    params: HarvestMotionParams,
) -> float:
    """The shortest possible harvest cycle of one fruit by one arm, s (``inf``: no IK).

    A cycle is drop pose → pre-grasp → grasp (approach, insertion), the twist, then grasp →
    pre-grasp → drop pose (retreat, drop), each piece rest to rest. The twist's duration is
    exact (:func:`harvest_plan.harvest.motion.twist_duration_s`). Approach + insertion is a
    motion from ``q_drop`` to a grasp configuration with a stop in between, so it lasts at
    least the per-joint trapezoid time of the straight move (subadditivity,
    :func:`trapezoid_time_s`), maximised over joints 1–5 (wrist_3 is left out, its angle is
    set by the twist) and minimised over the grasp's IK solutions and each joint's 2π
    equivalents within limits. Retreat + drop is the same move backwards (joints 1–5 are the
    grasp's), so the same bound applies twice.
    """
    sols = grasp_ik_solutions(info, centre_world, radius_m, params)
    if sols.size == 0:
        return math.inf
    lo, hi = info.group.lower, info.group.upper
    best = math.inf
    for q in sols:
        q = with_twist_start(q, info, params.twist_joint_margin_rad)
        q = nearest_equivalent(q, q_drop, lo, hi)  # the nearest 2π equivalent per joint
        if np.isnan(q).any():
            continue
        t = trapezoid_time_s(
            (q - q_drop)[:5], limits.velocity_rad_s[:5], limits.acceleration_rad_s2[:5]
        )
        best = min(best, float(t.max()))
    twist = twist_duration_s(info, limits, params)
    return twist + 2.0 * best


def plan_stops(
    options: Mapping[str, Sequence[Option]],
    n_stops: int,
    stop_cost_s: float | Sequence[float],
    *,
    forced_open: Sequence[int] = (),
    time_limit_s: float = 10.0,
) -> StopPlan:
    """Choose stops and assign fruit to (stop, arm) by the MILP of the module docs.

    Args:
        options: Fruit key → its options (fruit with none are left out).
        n_stops: Number of candidate stops.
        stop_cost_s: Fixed cost of opening each stop (one value or one per stop), s.
        forced_open: Stops that are open anyway (the platform is there).
        time_limit_s: HiGHS's time limit, s.

    Returns:
        The plan (stops open, assignment).

    Raises:
        InvalidInputError: If HiGHS finds no feasible solution (cannot happen for valid
            options: every fruit has one).
    """
    keys = [k for k, opts in options.items() if opts]
    cost = np.broadcast_to(np.asarray(stop_cost_s, dtype=float), (n_stops,))
    arms = sorted({o.arm for k in keys for o in options[k]})
    var: list[tuple[str, Option]] = [(k, o) for k in keys for o in options[k]]
    nz, ny, nt = len(var), n_stops, n_stops
    n = nz + ny + nt
    c = np.concatenate([np.zeros(nz), cost, np.ones(nt)])
    rows: list[tuple[dict[int, float], float, float]] = []
    for k in keys:
        rows.append(({i: 1.0 for i, (kk, _) in enumerate(var) if kk == k}, 1.0, 1.0))
    for i, (_, o) in enumerate(var):
        rows.append(({i: 1.0, nz + o.stop: -1.0}, -np.inf, 0.0))
    for s in range(n_stops):
        for a in arms:
            row = {i: o.cycle_s for i, (_, o) in enumerate(var) if o.stop == s and o.arm == a}
            if row:
                row[nz + ny + s] = -1.0
                rows.append((row, -np.inf, 0.0))
    A = lil_matrix((len(rows), n))
    lb, ub = np.zeros(len(rows)), np.zeros(len(rows))
    for r, (row, lo, hi) in enumerate(rows):
        for j, v in row.items():
            A[r, j] = v
        lb[r], ub[r] = lo, hi
    lower = np.zeros(n)
    for s in forced_open:
        lower[nz + s] = 1.0
    upper = np.concatenate([np.ones(nz + ny), np.full(nt, np.inf)])
    integrality = np.concatenate([np.ones(nz + ny), np.zeros(nt)])
    res = milp(
        c,
        constraints=[LinearConstraint(A.tocsr(), lb, ub)] if rows else [],
        integrality=integrality,
        bounds=Bounds(lower, upper),
        options={"time_limit": time_limit_s},
    )
    if res.x is None:
        raise InvalidInputError(f"stop planning found no solution: {res.message}")
    x = res.x
    assignment = {k: (o.stop, o.arm) for i, (k, o) in enumerate(var) if x[i] > 0.5}
    open_stops = tuple(int(s) for s in range(n_stops) if x[nz + s] > 0.5)
    return StopPlan(open_stops, assignment, float(res.fun), str(res.message))


def assignment_lower_bound_s(options: Mapping[str, Sequence[Option]], n_stops: int) -> float:
    """LP relaxation of the per-stop arm-time assignment: ``min Σ_s T[s]``, s.

    Variables ``z[f, s, a] ∈ [0, 1]`` with ``Σ z[f, ·, ·] = 1`` for every fruit and
    ``T[s] ≥ Σ_f cycle_s · z[f, s, a]`` for each arm ``a`` at each stop ``s`` (stops fixed).
    Every fruit must have an option. 0 when there is no fruit.
    """
    keys = list(options)
    if not keys:
        return 0.0
    if any(not options[k] for k in keys):
        raise InvalidInputError("every fruit of the bound needs at least one option")
    var = [(k, o) for k in keys for o in options[k]]
    nz = len(var)
    arms = sorted({o.arm for _, o in var})
    c = np.concatenate([np.zeros(nz), np.ones(n_stops)])
    a_eq = np.zeros((len(keys), nz + n_stops))
    for i, (k, _) in enumerate(var):
        a_eq[keys.index(k), i] = 1.0
    a_ub_rows = []
    for s in range(n_stops):
        for a in arms:
            row = np.zeros(nz + n_stops)
            for i, (_, o) in enumerate(var):
                if o.stop == s and o.arm == a:
                    row[i] = o.cycle_s
            row[nz + s] = -1.0
            a_ub_rows.append(row)
    res = linprog(
        c,
        A_ub=np.array(a_ub_rows),
        b_ub=np.zeros(len(a_ub_rows)),
        A_eq=a_eq,
        b_eq=np.ones(len(keys)),
        bounds=[(0.0, 1.0)] * nz + [(0.0, None)] * n_stops,
        method="highs",
    )
    if res.status != 0:
        raise InvalidInputError(f"the bound's LP failed: {res.message}")
    # HiGHS's optimum is exact to its tolerances; shave them so the bound stays below.
    return max(0.0, float(res.fun) * (1.0 - 1e-9) - 1e-9)


def brute_force_assignment_s(options: Mapping[str, Sequence[Option]], n_stops: int) -> float:
    """The integral optimum of :func:`assignment_lower_bound_s`'s problem (tiny inputs only)."""
    keys = list(options)
    best = math.inf
    for choice in itertools.product(*(options[k] for k in keys)):
        load: dict[tuple[int, str], float] = {}
        for o in choice:
            load[(o.stop, o.arm)] = load.get((o.stop, o.arm), 0.0) + o.cycle_s
        per_stop = [
            max((v for (s, _), v in load.items() if s == st), default=0.0) for st in range(n_stops)
        ]
        best = min(best, sum(per_stop))
    return 0.0 if not keys else best
