"""How far the robot's collision geometry can move when its joints move.

For a straight joint-space motion of ``Δq``, no point of the collision geometry moves more
than ``Σ_i r_i |Δq_i|`` (m), where ``r_i`` (m/rad; 1 for a prismatic joint) bounds the
distance from joint ``i``'s axis to any point that the joint carries, in every configuration.
The bound follows from ``|ṗ| <= Σ_i |q̇_i| |p - o_i|`` for revolute joints (``o_i`` on the axis)
and is the one of continuous collision checking by conservative sampling (Schwarzer, Saha and
Latombe, "Adaptive dynamic collision checking for single and multiple articulated robots in
complex environments", IEEE T-RO 2005): samples whose robot keeps ``ρ`` from every obstacle
and that are at most ``2ρ`` of sweep apart prove the motion between them collision-free.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from harvest_plan._validation import as_array, as_float
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.robot.robot import JointGroup, Robot

__all__ = ["certify_polyline", "joint_sweep_radii", "sweep_pieces", "sweep_samples"]


def _geometry_extent_m(geometry_object: object) -> float:
    """Largest distance from the parent joint's origin to the object's local box, m."""
    geo = geometry_object.geometry  # type: ignore[attr-defined]
    geo.computeLocalAABB()
    lo, hi = np.asarray(geo.aabb_local.min_), np.asarray(geo.aabb_local.max_)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    P = geometry_object.placement  # type: ignore[attr-defined]
    return float(np.linalg.norm(corners @ P.rotation.T + P.translation, axis=1).max())


def joint_sweep_radii(robot: Robot, group: JointGroup) -> np.ndarray:
    """``(dof,)`` bounds ``r_i`` of the module docs for the joints of ``group``, m/rad.

    ``r_i`` is the largest, over the collision objects that joint ``i`` carries, of the
    chain length from joint ``i`` to the object's joint (the joint offsets, fixed for revolute
    joints; a prismatic joint on the way adds its largest travel) plus the object's extent
    from its joint's origin (its local bounding box). Configuration-independent.

    Raises:
        InvalidInputError: If a joint of ``group`` is neither revolute nor prismatic.
    """
    model, geoms = robot.model, robot.collision_model
    out = np.zeros(group.dof)
    for n, name in enumerate(group.joint_names):
        jid = model.getJointId(name)
        kind = model.joints[jid].shortname()
        if kind.startswith("JointModelP"):
            out[n] = 1.0
            continue
        if not kind.startswith("JointModelR"):
            raise InvalidInputError(f"joint {name!r} ({kind}) is neither revolute nor prismatic")
        carried = set(model.subtrees[jid])
        best = 0.0
        for go in geoms.geometryObjects:
            k = int(go.parentJoint)
            if k not in carried:
                continue
            chain, j = 0.0, k
            while j != jid:
                chain += float(np.linalg.norm(model.jointPlacements[j].translation))
                if model.joints[j].shortname().startswith("JointModelP"):
                    iq = model.joints[j].idx_q
                    chain += float(
                        max(abs(model.lowerPositionLimit[iq]), abs(model.upperPositionLimit[iq]))
                    )
                j = int(model.parents[j])
            best = max(best, chain + _geometry_extent_m(go))
        out[n] = best
    return out


def sweep_pieces(path: npt.ArrayLike, radii: npt.ArrayLike, max_sweep_m: float) -> np.ndarray:
    """How many equal pieces each segment of the polyline ``path`` is cut into, ``(n - 1,)``.

    No point moves over ``max_sweep_m`` per piece (arguments as :func:`sweep_samples`).
    """
    q = as_array("path", path, (None, None))
    r = as_array("radii", radii, (q.shape[1],))
    step = as_float("max_sweep_m", max_sweep_m, low=0.0, low_open=True)
    sweep = np.abs(np.diff(q, axis=0)) @ r
    return np.maximum(1, np.ceil(sweep / step).astype(int))


def sweep_samples(path: npt.ArrayLike, radii: npt.ArrayLike, max_sweep_m: float) -> np.ndarray:
    """The polyline ``path`` resampled so that no point moves over ``max_sweep_m`` per step.

    Args:
        path: ``(n, dof)`` joint waypoints (rad; m for prismatic joints), ``n >= 1``.
        radii: ``(dof,)`` :func:`joint_sweep_radii`, m/rad.
        max_sweep_m: Largest sweep ``Σ_i r_i |Δq_i|`` between consecutive samples, m (> 0).

    Returns:
        ``(m, dof)`` samples on the polyline, its waypoints included, in order: segment ``j``
        contributes ``sweep_pieces(...)[j]`` samples after its start.
    """
    q = as_array("path", path, (None, None))
    pieces = sweep_pieces(q, radii, max_sweep_m)
    if len(q) < 2:
        return q.copy()
    out = [q[:1]]
    for a, b, k in zip(q[:-1], q[1:], pieces, strict=True):
        s = np.arange(1, k + 1)[:, None] / k
        out.append(a + s * (b - a))
    return np.vstack(out)


def certify_polyline(
    samples: npt.ArrayLike,
    radii: npt.ArrayLike,
    clearance_of: Callable[[np.ndarray], np.ndarray],
    min_sweep_m: float = 1e-4,
) -> tuple[bool, int]:
    """Prove the straight segments between ``samples`` free of what ``clearance_of`` measures.

    A segment whose sweep ``s`` (``Σ_i r_i |Δq_i|``) is at most the sum of the clearances at
    its ends is free (see the module docs); any other is bisected, until every piece is
    proven, a sample touches (clearance 0), or an unproven piece sweeps less than
    ``min_sweep_m`` (the motion passes within about that distance of an obstacle).

    Args:
        samples: ``(n, dof)`` configurations (rad; m for prismatic joints), in order.
        radii: ``(dof,)`` :func:`joint_sweep_radii`, m/rad.
        clearance_of: ``(m, dof) → (m,)`` lower bounds of the distance to the obstacles, m
            (capped values are fine: a cap at least the largest sweep proves those ends).
        min_sweep_m: Smallest piece bisected further, m (> 0).

    Returns:
        ``(proven, configurations measured)``.
    """
    q = as_array("samples", samples, (None, None))
    r = as_array("radii", radii, (q.shape[1],))
    floor = as_float("min_sweep_m", min_sweep_m, low=0.0, low_open=True)
    d = np.asarray(clearance_of(q), dtype=float).reshape(-1)
    n_measured = len(q)
    if np.any(d <= 0.0):
        return False, n_measured
    a, b, da, db = q[:-1], q[1:], d[:-1], d[1:]
    while len(a):
        sweep = np.abs(b - a) @ r
        todo = sweep > da + db
        if not np.any(todo):
            return True, n_measured
        if np.any(sweep[todo] < floor):
            return False, n_measured
        a, b, da, db = a[todo], b[todo], da[todo], db[todo]
        mid = 0.5 * (a + b)
        dm = np.asarray(clearance_of(mid), dtype=float).reshape(-1)
        n_measured += len(mid)
        if np.any(dm <= 0.0):
            return False, n_measured
        a, b = np.vstack([a, mid]), np.vstack([mid, b])
        da, db = np.concatenate([da, dm]), np.concatenate([dm, db])
    return True, n_measured
