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
               T[s] ≥ Σ_f cycle_s[f, s, a] · z[f, s, a]   each arm a (the arms work in parallel)

so it covers every fruit some stop can take (set cover), balances the two arms at each stop
(``T[s]`` is the busier arm's time, from each option's estimated cycle: the row executive
prices them with :mod:`~harvest_plan.executive.cycle_cost`), pays a fixed ``stop_cost_s``
per stop (the platform's extra acceleration/deceleration, settling and capture; the cruise
part of the travel is the same for any set of stops along the row; the row executive adds
``RowHarvestParams.stop_overhead_s`` for what a stop loses that the plan cannot see). Why an
ILP rather than greedy interval stabbing: greedy gives the fewest stops but ignores the
balance of the arms, which the makespan is made of (a stop's time is its busier arm's).
Instances are small (tens of fruit, tens of candidates) and HiGHS solves most of them to
optimality in milliseconds.
Both programs stop HiGHS's branch and bound after a node limit (``MIP_NODE_LIMIT``), not a
time limit, so that a seeded run is reproducible on a loaded machine: the best assignment
found within the limit is used (on a hard seed-1 stop: the optimum, found within the limit
but proven only after ~4,400 nodes). A wall-clock limit (``MIP_SAFETY_TIME_S``) stays as a
safety net only.

**Makespan lower bound** (:func:`assignment_lower_bound_s`, assembled by
:meth:`~harvest_plan.executive.row_executive.RowHarvester.lower_bound_s`): for the stops
visited and the fruit harvested, the same assignment (stops fixed) with each fruit's
*shortest possible cycle* per (stop, arm) (:func:`cycle_lower_bound_s`), solved as an integer
program whose proven dual bound is taken (never below the LP relaxation's optimum), plus the
time the arms cannot work (platform travel, settling and camera captures, during which both
arms are parked). It is a lower bound on the makespan of any schedule of the executive's
task (those fruit at the poses the executive picked them at, from those stops, with the
executive's drop poses, joint limits, pick sequence and trellis), because

1. every cycle lasts at least its bound: each rest-to-rest piece of it (approach, insertion,
   twist, retreat, drop) lasts at least its own bound, minimised over every (IK solution,
   pre-grasp gap) the task allows (:func:`cycle_lower_bound_s`);
2. at each stop the stop's time is at least each arm's total cycle time there (an arm does
   one cycle at a time, and no arm works while the platform moves or the cameras capture);
3. the executed assignment is one feasible point of the integer program, so its value is at
   least the program's optimum, which is at least HiGHS's dual bound and the LP optimum.

``tests/executive/test_stop_planner.py`` checks the assignment bound against brute force on
small instances and the cycle bound against toppra-timed motions;
``tests/executive/test_row_report.py`` checks that every executed cycle of a row run lasts at
least its bound and that the run's assignment is among the bound's options.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp
from scipy.sparse import lil_matrix

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.harvest.grasp import grasp_poses_from_below
from harvest_plan.harvest.motion import (
    HarvestMotionParams,
    twist_duration_s,
    twist_waypoints,
    with_twist_start,
)
from harvest_plan.planning.timing import JointLimits
from harvest_plan.robot.dual_arm import ArmInfo
from harvest_plan.robot.ik import nearest_equivalent, ur_fk, ur_ik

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


def _wrapped(d: np.ndarray) -> np.ndarray:
    """Angle differences wrapped into [-π, π), rad."""
    return (np.asarray(d, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def _ik(info: ArmInfo, T_world_tool0: np.ndarray) -> np.ndarray:
    """``(8, 6)`` closed-form IK solutions of a ``world`` tool0 pose (NaN rows: none), rad."""
    return ur_ik(info.ur_model, np.linalg.solve(info.T_world_base, T_world_tool0))


def cycle_lower_bound_s(
    info: ArmInfo,
    centre_world: np.ndarray,
    radius_m: float,
    q_drop: np.ndarray,
    limits: JointLimits,
    params: HarvestMotionParams,
    free: Callable[[np.ndarray], bool] | None = None,
    twist_s: float | None = None,
) -> float:
    """The shortest possible harvest cycle of one fruit by one arm, s (``inf``: none).

    A cycle is drop pose → pre-grasp (approach), pre-grasp → grasp (insertion), the twist,
    grasp → pre-grasp (retreat), pre-grasp → drop pose (drop), each piece rest to rest
    (:mod:`harvest_plan.harvest.motion`, :mod:`~harvest_plan.executive.cycle_planner`). For
    one IK solution of the grasp (wrist_3 at the twist start) and one pre-grasp gap
    (``params.approach_m`` and its fallbacks), the insertion is the task's straight
    Cartesian line from the pre-grasp up to the grasp, which
    :func:`~harvest_plan.harvest.motion.line_ik` solves on the grasp's own IK branch: so
    the pre-grasp configuration ``q_pre`` is that branch's IK solution of the pre-grasp
    pose (up to 2π per joint; none there: no line, no candidate). Then, per joint ``j``
    with the rest-to-rest least time ``τ_j`` of :func:`trapezoid_time_s` and ``|·|`` the
    angle difference wrapped into [-π, π) (no 2π equivalent is nearer):

    * the approach lasts at least ``max_j τ_j(|q_pre − q_drop|)`` (each joint must cover
      that distance, starting and ending at rest);
    * the insertion at least ``max_j τ_j(|q_grasp − q_pre|)`` (each joint travels at least
      from one end to the other); the retreat is the same line backwards (wrist_3 shifted
      by a constant), the same bound;
    * the twist exactly :func:`~harvest_plan.harvest.motion.twist_duration_s`;
    * the drop at least ``max_j τ_j(|q_retreat − q_drop|)`` (``q_retreat``: the pre-grasp
      with wrist_3 where the twist ends).

    The bound is their sum, minimised over the IK solutions and gaps. With ``free`` (a
    predicate on the arm's 6 joint values, e.g. an exact check against what never moves:
    the trellis and the robot's still parts), a grasp or pre-grasp configuration it
    rejects is no candidate: every cycle through it passes that configuration, so only a
    predicate that never rejects a free configuration keeps the bound a bound.

    Splitting the approach from the insertion is tighter than bounding the merged move
    drop → grasp: ``τ`` is concave and increasing, so ``τ(a) + τ(b) ≥ τ(a + b)``; that
    merged value (with the nearest equivalent of the grasp) is also what orders the IK
    solutions here and prunes those that cannot beat the best found.

    ``twist_s``: the arm's :func:`~harvest_plan.harvest.motion.twist_duration_s` with these
    limits and parameters, when the caller has it (it costs a toppra call).
    """
    sols = grasp_ik_solutions(info, centre_world, radius_m, params)
    if sols.size == 0:
        return math.inf
    v, a = limits.velocity_rad_s, limits.acceleration_rad_s2
    margin = params.twist_joint_margin_rad

    def tau(d: np.ndarray) -> float:
        if np.isnan(d).any():
            return math.inf
        return float(trapezoid_time_s(d, v, a).max())

    start = with_twist_start(np.zeros(6), info, margin)
    twist_path, _ = twist_waypoints(start, info, params.twist_turns, margin)
    shift = float(twist_path[-1, 5] - start[5])
    twist = twist_duration_s(info, limits, params) if twist_s is None else twist_s
    end = np.zeros(6)
    end[5] = shift
    ranked = []
    for q in sols:
        qg = with_twist_start(q, info, margin)
        # Unconstrained nearest 2π equivalents: no equivalent is nearer, within limits or not.
        merged = tau(_wrapped(qg - q_drop)) + tau(_wrapped(qg + end - q_drop))
        ranked.append((merged, qg))
    ranked.sort(key=lambda r: r[0])
    best = math.inf
    for merged, qg in ranked:
        if twist + merged >= best:
            break
        if free is not None and not free(qg):
            continue
        T_grasp = info.T_world_base @ ur_fk(info.ur_model, qg)
        # The line stays on the IK branch it starts on (line_ik): the grasp's own branch.
        branch = int(
            np.argmin(
                np.nan_to_num(np.abs(_wrapped(_ik(info, T_grasp) - qg)).max(axis=1), nan=np.inf)
            )
        )
        for gap in (params.approach_m, *params.approach_fallbacks_m):
            T_pre = T_grasp.copy()
            T_pre[2, 3] -= radius_m + gap + params.grasp_tip_offset_m
            q_pre = _ik(info, T_pre)[branch]
            if np.isnan(q_pre).any():
                continue  # the line's last step has no solution on its branch: no line
            if free is not None and not free(q_pre):
                continue
            ins = tau(_wrapped(q_pre - qg))
            app = tau(_wrapped(q_pre - q_drop))
            drop = tau(_wrapped(q_pre + end - q_drop))
            best = min(best, twist + app + 2.0 * ins + drop)
    return best


MIP_NODE_LIMIT = 1000
"""Branch-and-bound nodes HiGHS explores per program (about 2-9 s on this project's rows)."""
MIP_SAFETY_TIME_S = 120.0
"""Wall-clock safety limit of one program, s (not reached on the rows measured)."""


def _mip_options(node_limit: int | None) -> dict[str, float | int]:
    n = MIP_NODE_LIMIT if node_limit is None else node_limit
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidInputError(f"node_limit must be a positive integer, got {n!r}")
    return {"node_limit": n, "time_limit": MIP_SAFETY_TIME_S}


def plan_stops(
    options: Mapping[str, Sequence[Option]],
    n_stops: int,
    stop_cost_s: float | Sequence[float],
    *,
    forced_open: Sequence[int] = (),
    node_limit: int | None = None,
) -> StopPlan:
    """Choose stops and assign fruit to (stop, arm) by the MILP of the module docs.

    Args:
        options: Fruit key → its options (fruit with none are left out).
        n_stops: Number of candidate stops.
        stop_cost_s: Fixed cost of opening each stop (one value or one per stop), s.
        forced_open: Stops that are open anyway (the platform is there).
        node_limit: HiGHS's branch-and-bound node limit (``None``: ``MIP_NODE_LIMIT``).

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
        options=_mip_options(node_limit),
    )
    if res.x is None:
        raise InvalidInputError(f"stop planning found no solution: {res.message}")
    x = res.x
    assignment = {k: (o.stop, o.arm) for i, (k, o) in enumerate(var) if x[i] > 0.5}
    open_stops = tuple(int(s) for s in range(n_stops) if x[nz + s] > 0.5)
    return StopPlan(open_stops, assignment, float(res.fun), str(res.message))


def assignment_lower_bound_s(
    options: Mapping[str, Sequence[Option]], n_stops: int, *, node_limit: int | None = None
) -> float:
    """A proven lower bound on the per-stop arm-time assignment ``min Σ_s T[s]``, s.

    Binary ``z[f, s, a]`` with ``Σ z[f, ·, ·] = 1`` for every fruit and
    ``T[s] ≥ Σ_f cycle_s · z[f, s, a]`` for each arm ``a`` at each stop ``s`` (stops fixed).
    HiGHS solves the integer program (``scipy.optimize.milp``); the value returned is the
    larger of its proven dual bound (``mip_dual_bound``: no integral assignment is below
    it, whether or not the search finished within ``node_limit``) and the LP relaxation's
    optimum (``z ∈ [0, 1]``, also below every integral assignment), each shaved by HiGHS's
    tolerances. Every fruit must have an option. 0 when there is no fruit.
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
    a_ub = np.array(a_ub_rows)
    res = linprog(
        c,
        A_ub=a_ub,
        b_ub=np.zeros(len(a_ub_rows)),
        A_eq=a_eq,
        b_eq=np.ones(len(keys)),
        bounds=[(0.0, 1.0)] * nz + [(0.0, None)] * n_stops,
        method="highs",
    )
    if res.status != 0:
        raise InvalidInputError(f"the bound's LP failed: {res.message}")
    best = float(res.fun)
    mip = milp(
        c,
        constraints=[
            LinearConstraint(a_eq, 1.0, 1.0),
            LinearConstraint(a_ub, -np.inf, 0.0),
        ],
        integrality=np.concatenate([np.ones(nz), np.zeros(n_stops)]),
        bounds=Bounds(
            np.zeros(nz + n_stops), np.concatenate([np.ones(nz), np.full(n_stops, np.inf)])
        ),
        options=_mip_options(node_limit),
    )
    dual = getattr(mip, "mip_dual_bound", None)
    if dual is not None and np.isfinite(dual):
        best = max(best, float(dual))
    # HiGHS's values are exact to its tolerances; shave them so the bound stays below.
    return max(0.0, best * (1.0 - 1e-6) - 1e-6)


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
