"""Shared fixtures of the planning tests: a UR5 alone, crude capsules, simple scenes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harvest_plan.paths import example_robot_data_share
from harvest_plan.robot.collision_matrix import adjacent_link_pairs
from harvest_plan.robot.dual_arm import ARM_JOINTS
from harvest_plan.robot.robot import Robot

UR5_URDF = (
    example_robot_data_share() / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
)
UR5_JOINTS = ARM_JOINTS


def ur5_robot() -> Robot:
    """example-robot-data's UR5 alone, adjacent link pairs disabled, group ``arm``."""
    raw = Robot.from_urdf(UR5_URDF)
    return Robot(
        raw.urdf_xml,
        raw.package_dirs,
        disabled_link_pairs=adjacent_link_pairs(raw),
        groups={"arm": list(UR5_JOINTS)},
        urdf_path=UR5_URDF,
    )


@dataclass(frozen=True)
class Capsule:
    link_name: str
    T_link_capsule: np.ndarray
    radius_m: float
    length_m: float


@dataclass(frozen=True)
class CrudeCapsules:
    capsules: tuple[Capsule, ...]


def crude_capsules(robot: Robot) -> CrudeCapsules:
    """One capsule per mesh geometry around all its vertices (conservative: capsules are convex).

    A stand-in independent of harvest_plan.collision.capsules, loose but quick.
    """
    out = []
    for go in robot.collision_model.geometryObjects:
        g = go.geometry
        if not hasattr(g, "vertices"):
            continue  # primitives stay exact in the fast model
        V = np.asarray(g.vertices())
        fr = robot.model.frames[go.parentFrame]
        T = (fr.placement.inverse() * go.placement).homogeneous
        P = V @ T[:3, :3].T + T[:3, 3]
        c = P.mean(0)
        ax = np.linalg.svd(P - c)[2][0]
        t = (P - c) @ ax
        t0, t1 = t.min(), t.max()
        d = np.linalg.norm((P - c) - np.outer(np.clip(t, t0, t1), ax), axis=1)
        x = np.cross(ax, [1.0, 0, 0])
        if np.linalg.norm(x) < 1e-6:
            x = np.cross(ax, [0, 1.0, 0])
        x /= np.linalg.norm(x)
        Tc = np.eye(4)
        Tc[:3, 0], Tc[:3, 1], Tc[:3, 2] = x, np.cross(ax, x), ax
        Tc[:3, 3] = c + 0.5 * (t0 + t1) * ax
        out.append(Capsule(str(fr.name), Tc, float(d.max() + 1e-4), float(t1 - t0)))
    return CrudeCapsules(tuple(out))


# UR5 configurations with the arm reaching out at shoulder height (ee ~0.6 m from the base).
REACH = np.array([0.0, -0.6, 0.6, 0.0, 0.0, 0.0])


def at_pan(pan: float) -> np.ndarray:
    """``REACH`` with the shoulder pan at ``pan`` rad."""
    q = REACH.copy()
    q[0] = pan
    return q


def motion_like_states(
    robot: Robot, n: int, seed: int, moving: list[int] | None = None, uniform: float = 0.0
) -> np.ndarray:
    """``(n, nq)`` states: a share ``uniform`` drawn uniformly, the rest along random walks.

    A walk starts at a uniform state of the ``moving`` joints (all by default; the others at
    the neutral configuration) and takes 50 steps of about 0.05 rad, as along a motion,
    where a checker's learned pair order engages.
    """
    rng = np.random.default_rng(seed)
    lo = np.asarray(robot.model.lowerPositionLimit)
    hi = np.asarray(robot.model.upperPositionLimit)
    idx = np.arange(len(lo)) if moving is None else np.asarray(moving)
    q0 = robot.neutral()
    out = []
    for _ in range(int(n * uniform)):
        q = q0.copy()
        q[idx] = rng.uniform(lo[idx], hi[idx])
        out.append(q)
    while len(out) < n:
        q = q0.copy()
        q[idx] = rng.uniform(lo[idx], hi[idx])
        for _ in range(50):
            q[idx] = np.clip(q[idx] + rng.normal(0.0, 0.05, len(idx)), lo[idx], hi[idx])
            out.append(q.copy())
    return np.ascontiguousarray(out[:n])
