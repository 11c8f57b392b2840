"""Choosing one closed-form UR IK solution: least weighted joint motion, within limits, valid."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from harvest_plan.exceptions import UnreachablePoseError
from harvest_plan.robot.ik import nearest_equivalent, ur_ik_with_reasons

__all__ = ["main_failure", "select_ik_solution"]


def main_failure(reasons: np.ndarray) -> str:
    """The most frequent IK failure stage among candidate poses ("joint limits" if none)."""
    failed = [str(r) for r in reasons if r != "ok"]
    return max(set(failed), key=failed.count) if failed else "joint limits"


def select_ik_solution(
    ur_model: str,
    T_base_tool: npt.ArrayLike,
    q_current: npt.ArrayLike,
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    is_valid: Callable[[np.ndarray], bool] | None = None,
    weights: npt.ArrayLike | None = None,
) -> tuple[np.ndarray, int, np.ndarray]:
    """Pick the IK solution with the least weighted joint motion from ``q_current``.

    Args:
        ur_model: ``"ur3"``/``"ur5"``.
        T_base_tool: (k, 4, 4) candidate tool0 poses in the arm's DH base frame.
        q_current: (6,) current arm configuration, rad.
        lower: (6,) lower joint limits, rad.
        upper: (6,) upper joint limits, rad.
        is_valid: Optional filter on a (6,) solution (e.g. collision-free); tried in order
            of increasing cost, so it runs only until the first accepted solution.
        weights: (6,) per-joint weights of the L1 motion cost (default all ones).

    Returns:
        ``(q, pose_index, costs)``: the chosen (6,) solution (2π-shifted next to
        ``q_current`` within limits), which candidate pose it solves, and (k*8,) costs of
        every branch (inf where invalid).

    Raises:
        UnreachablePoseError: no branch of any candidate is reachable within limits (and
            valid); the message says which stage failed most often.
    """
    q0 = np.asarray(q_current, dtype=np.float64)
    w = np.ones(6) if weights is None else np.asarray(weights, dtype=np.float64)
    res = ur_ik_with_reasons(ur_model, T_base_tool)
    q = nearest_equivalent(res.q, q0, lower, upper)  # (k, 8, 6)
    cost = np.where(np.isnan(q).any(axis=-1), np.inf, (np.abs(q - q0) * w).sum(axis=-1))
    flat = cost.reshape(-1)
    order = np.argsort(flat, kind="stable")
    n_reach = int(np.isfinite(flat).sum())
    for idx in order[:n_reach]:
        cand = q.reshape(-1, 6)[idx]
        if is_valid is None or is_valid(cand):
            return cand.copy(), int(idx // 8), flat
    if n_reach == 0:
        why = main_failure(res.reason)
        raise UnreachablePoseError(
            f"{ur_model}: no IK solution for any of {len(res.reason)} candidate poses ({why})",
            reason=why,
        )
    raise UnreachablePoseError(
        f"{ur_model}: {n_reach} IK solutions reach the pose but none passes the validity check "
        "(e.g. all in collision)",
        reason="invalid",
    )
