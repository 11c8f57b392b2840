"""Numerical inverse kinematics of one frame of any URDF robot (Pinocchio, damped least squares).

For robots without a closed form (:mod:`harvest_plan.robot.ik` covers the UR arms). The
solver moves only the joints of a group (the other joints stay at ``q_fixed``), iterates

    dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e,   e = log₆(T(q)⁻¹ T_goal)   (frame-local twist error)

with the frame Jacobian in the frame's own axes, a step cap of 0.5 rad per iteration, and the
joints clamped to their limits after every step (limits respected, not penalised). It starts
from ``q_seed`` and then from ``n_restarts`` seeded uniform samples in the limits, and
returns every distinct converged solution, so a caller can pick among branches (the planner
takes the collision-free one nearest to the start).

Convergence: position error ≤ ``tol_m`` and rotation error ≤ ``tol_rad`` (defaults 1e-9,
well inside the 1e-6 m / 1e-6 rad that FK of a returned solution must reproduce; each
solution is re-checked by FK before it is returned).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan._validation import as_array, as_float, as_int, as_rigid_transform
from harvest_plan.exceptions import RobotModelError, UnreachablePoseError
from harvest_plan.robot.robot import JointGroup, Robot, frame_index

__all__ = ["numerical_ik"]

_MAX_STEP_RAD = 0.5


def _solve_from(
    model: pin.Model,
    data: pin.Data,
    frame: int,
    T_goal: pin.SE3,
    q0: np.ndarray,
    idx: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    max_iter: int,
    damping: float,
    tol_m: float,
    tol_rad: float,
) -> np.ndarray | None:
    q = q0.copy()
    v_idx = idx  # 1-DoF joints: idx_q == idx_v ordering within the robot (checked by Robot)
    for _ in range(max_iter):
        pin.framesForwardKinematics(model, data, q)
        err = pin.log6(data.oMf[frame].actInv(T_goal)).vector
        if np.linalg.norm(err[:3]) <= tol_m and np.linalg.norm(err[3:]) <= tol_rad:
            return q
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)[:, v_idx]
        JJt = J @ J.T + (damping**2) * np.eye(6)
        dq = J.T @ np.linalg.solve(JJt, err)
        peak = float(np.max(np.abs(dq))) if dq.size else 0.0
        if peak > _MAX_STEP_RAD:
            dq *= _MAX_STEP_RAD / peak
        q[idx] = np.clip(q[idx] + dq, lo, hi)
    return None


def numerical_ik(
    robot: Robot,
    joints: str | Sequence[str] | JointGroup,
    frame: str,
    T_world_frame: npt.ArrayLike,
    *,
    q_seed: npt.ArrayLike | None = None,
    q_fixed: npt.ArrayLike | None = None,
    n_restarts: int = 20,
    seed: int = 0,
    max_iter: int = 300,
    damping: float = 1e-4,
    tol_m: float = 1e-9,
    tol_rad: float = 1e-9,
) -> np.ndarray:
    """Joint values of ``joints`` that put ``frame`` at ``T_world_frame``.

    Args:
        robot: Any URDF robot.
        joints: Group name, joint names or a :class:`JointGroup` (the joints that move).
        frame: Frame (link or fixed frame such as ``tool0``) to place.
        T_world_frame: (4, 4) goal pose of ``frame`` in the URDF root frame ``world``, m.
        q_seed: (dof,) first start, rad (default: the middle of the limits).
        q_fixed: (nq,) values of the other joints, rad (default: neutral).
        n_restarts: Further starts, uniform in the joint limits (seeded).
        seed: Seed of those starts.
        max_iter: Iterations per start.
        damping: λ of the damped least squares (rad-scale; > 0).
        tol_m: Position tolerance of convergence, m.
        tol_rad: Rotation tolerance of convergence, rad.

    Returns:
        (k, dof) distinct solutions (k ≥ 1), rad, in the order found (the seed's first).

    Raises:
        RobotModelError: unknown frame or joints.
        InvalidInputError: bad pose or settings.
        UnreachablePoseError: no start converged (out of reach, or limits in the way).
    """
    grp = joints if isinstance(joints, JointGroup) else robot.group(joints)
    if not robot.model.existFrame(frame):
        raise RobotModelError(f"no frame {frame!r} in the robot model")
    T = as_rigid_transform("T_world_frame", T_world_frame)
    n_restarts = as_int("n_restarts", n_restarts, low=0, high=10_000)
    max_iter = as_int("max_iter", max_iter, low=1, high=100_000)
    damping = as_float("damping", damping, low=0.0, low_open=True, high=1.0)
    tol_m = as_float("tol_m", tol_m, low=0.0, low_open=True, high=1e-3)
    tol_rad = as_float("tol_rad", tol_rad, low=0.0, low_open=True, high=1e-3)
    seed = as_int("seed", seed, low=0, high=2**32 - 1)
    model = robot.model
    data = model.createData()
    fid = frame_index(model, frame)
    idx = np.asarray(grp.q_indices, dtype=np.int64)
    lo = np.asarray(grp.lower, dtype=np.float64)
    hi = np.asarray(grp.upper, dtype=np.float64)
    base = (
        robot.rest_configuration()
        if q_fixed is None
        else as_array("q_fixed", q_fixed, (model.nq,)).copy()  # group joints are overwritten
    )
    first = 0.5 * (lo + hi) if q_seed is None else grp.check(q_seed, "q_seed")
    rng = np.random.default_rng(seed)
    starts = [first] + [rng.uniform(lo, hi) for _ in range(n_restarts)]
    T_goal = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
    found: list[np.ndarray] = []
    for s in starts:
        q0 = base.copy()
        q0[idx] = s
        q = _solve_from(
            model, data, fid, T_goal, q0, idx, lo, hi, max_iter, damping, tol_m, tol_rad
        )
        if q is None:
            continue
        pin.framesForwardKinematics(model, data, q)
        err = pin.log6(data.oMf[fid].actInv(T_goal)).vector
        if np.linalg.norm(err[:3]) > 1e-6 or np.linalg.norm(err[3:]) > 1e-6:
            continue  # pragma: no cover - convergence above is far tighter
        sol = q[idx].copy()
        if not any(np.max(np.abs(sol - f)) < 1e-6 for f in found):
            found.append(sol)
    if not found:
        raise UnreachablePoseError(
            f"numerical IK: no solution for frame {frame!r} of group {grp.name!r} from "
            f"{len(starts)} starts (pose out of reach, or the joint limits prevent it)",
            reason="no convergence",
        )
    return np.array(found)
