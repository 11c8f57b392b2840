"""Time parameterisation of joint paths under velocity and acceleration limits (toppra).

A planner returns a geometric path: an ``(n, dof)`` array of joint waypoints. Executing it
needs a timing law. :func:`time_parameterize` asks `toppra <https://github.com/hungpham2511/
toppra>`_ (time-optimal path parameterisation by reachability analysis) for the fastest
timing that keeps every joint inside its velocity and acceleration limits, so a "harvest
time" is a computed execution time, not a guess.

Two geometric interpolations of the waypoints are offered:

* ``"linear"`` (the default) follows the piecewise-linear path exactly — the path the planner
  validated — and stops at every interior waypoint (each segment is timed rest to rest).
* ``"spline"`` passes a natural cubic spline through the waypoints and times it as one
  curve: usually faster, but the executed curve leaves the validated polyline between waypoints,
  so the caller must validate the samples of the timed trajectory
  (:meth:`Trajectory.dense_samples`) before trusting it.

:func:`time_for_execution` is the rule the harvest executive runs by, and the benchmark's
"Harvest" time with it: the spline when it is the faster and its dense samples stay within
the joint bounds and pass the caller's collision check, else the polyline.

Joint velocity limits come from the robot model (the URDF ``<limit velocity=...>`` of each
joint, :attr:`harvest_plan.robot.robot.JointGroup.velocity`). URDFs carry no acceleration limits,
so a group's ``acceleration`` (the robot model's documented default,
:data:`harvest_plan.robot.robot.DEFAULT_ACCELERATION_RAD_S2`) is used unless the caller passes its
own.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import toppra
import toppra.algorithm
import toppra.constraint

from harvest_plan.exceptions import InvalidInputError

logger = logging.getLogger(__name__)

_MIN_SEGMENT_RAD = 1e-9
"""Waypoints closer than this (joint-space norm, rad) are merged before timing."""

Interpolation = Literal["linear", "spline"]


@dataclass(frozen=True)
class JointLimits:
    """Kinematic limits of a group of joints.

    Attributes:
        velocity_rad_s: ``(dof,)`` symmetric joint velocity limits, rad/s, all > 0.
        acceleration_rad_s2: ``(dof,)`` symmetric joint acceleration limits, rad/s², all > 0.
    """

    velocity_rad_s: np.ndarray
    acceleration_rad_s2: np.ndarray

    def __post_init__(self) -> None:
        vel = np.asarray(self.velocity_rad_s, dtype=float).reshape(-1)
        acc = np.asarray(self.acceleration_rad_s2, dtype=float).reshape(-1)
        if acc.size == 1 and vel.size > 1:
            acc = np.full_like(vel, float(acc[0]))
        if vel.shape != acc.shape:
            raise InvalidInputError(
                f"velocity limits have shape {vel.shape} but acceleration limits {acc.shape}; "
                "give one value per joint (or one scalar acceleration)"
            )
        for name, arr in (("velocity_rad_s", vel), ("acceleration_rad_s2", acc)):
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
                raise InvalidInputError(
                    f"{name} must be finite and > 0 for every joint, got {arr.tolist()}"
                )
        vel.setflags(write=False)
        acc.setflags(write=False)
        object.__setattr__(self, "velocity_rad_s", vel)
        object.__setattr__(self, "acceleration_rad_s2", acc)

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.velocity_rad_s.size)

    @classmethod
    def from_group(
        cls,
        group: Any,
        acceleration_rad_s2: float | npt.ArrayLike | None = None,
        velocity_scale: float = 1.0,
    ) -> JointLimits:
        """Limits of a :class:`harvest_plan.robot.robot.JointGroup`.

        Args:
            group: A joint group with ``velocity`` (rad/s, from the URDF) and ``acceleration``
                (rad/s², the model's default) arrays.
            acceleration_rad_s2: Scalar or ``(dof,)`` acceleration limits, rad/s²; ``None``
                uses ``group.acceleration``.
            velocity_scale: Fraction of the URDF velocity limit to use, in (0, 1].

        Returns:
            The joint limits.

        Raises:
            InvalidInputError: If ``velocity_scale`` is outside (0, 1] or a limit is invalid.
        """
        if not 0.0 < velocity_scale <= 1.0:
            raise InvalidInputError(f"velocity_scale must be in (0, 1], got {velocity_scale}")
        vel = np.asarray(group.velocity, dtype=float) * velocity_scale
        if acceleration_rad_s2 is None:
            acceleration_rad_s2 = group.acceleration
        acc = np.broadcast_to(np.asarray(acceleration_rad_s2, dtype=float), vel.shape)
        return cls(velocity_rad_s=vel, acceleration_rad_s2=np.array(acc))


@dataclass(frozen=True)
class Trajectory:
    """A timed joint trajectory starting at rest at ``t = 0`` and ending at rest.

    Attributes:
        waypoints: ``(n, dof)`` geometric waypoints the trajectory passes through, rad.
        duration_s: Execution time, s.
        interpolation: ``"linear"``, ``"spline"`` or ``"hold"`` (a constant configuration).
        segment_times_s: ``(k + 1,)`` start time of each timed piece plus the end time, s.
    """

    waypoints: np.ndarray
    duration_s: float
    interpolation: str
    segment_times_s: np.ndarray
    _pieces: tuple[Any, ...] = field(repr=False, compare=False, default=())

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.waypoints.shape[1])

    @property
    def start(self) -> np.ndarray:
        """Configuration at ``t = 0``, rad."""
        return self.waypoints[0].copy()

    @property
    def end(self) -> np.ndarray:
        """Configuration at ``t = duration_s``, rad."""
        return self.waypoints[-1].copy()

    def _evaluate(self, t_s: npt.ArrayLike, order: int) -> np.ndarray:
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=float)), 0.0, self.duration_s)
        out = np.empty((t.size, self.dof))
        if not self._pieces:
            out[:] = 0.0 if order else self.waypoints[0]
            return out
        idx = np.clip(
            np.searchsorted(self.segment_times_s, t, side="right") - 1, 0, len(self._pieces) - 1
        )
        for k, piece in enumerate(self._pieces):
            mask = idx == k
            if not np.any(mask):
                continue
            local = np.clip(t[mask] - self.segment_times_s[k], 0.0, piece.duration)
            out[mask] = np.atleast_2d(piece(local, order))
        return out

    def positions(self, t_s: npt.ArrayLike) -> np.ndarray:
        """Joint positions at times ``t_s`` (clamped to ``[0, duration_s]``).

        Args:
            t_s: Scalar or ``(m,)`` times, s.

        Returns:
            ``(m, dof)`` joint positions, rad.
        """
        return self._evaluate(t_s, 0)

    def velocities(self, t_s: npt.ArrayLike) -> np.ndarray:
        """Joint velocities at times ``t_s``, ``(m, dof)`` rad/s."""
        return self._evaluate(t_s, 1)

    def accelerations(self, t_s: npt.ArrayLike) -> np.ndarray:
        """Joint accelerations at times ``t_s``, ``(m, dof)`` rad/s²."""
        return self._evaluate(t_s, 2)

    def dense_samples(
        self,
        max_step_rad: float = 0.01,
        sweep_radii: np.ndarray | None = None,
        max_sweep_m: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Samples so that no joint moves more than ``max_step_rad`` between neighbours.

        Args:
            max_step_rad: Largest joint change between consecutive samples, rad.
            sweep_radii: ``(dof,)`` bounds of :func:`harvest_plan.robot.sweep.joint_sweep_radii`,
                m/rad; with ``max_sweep_m``, the sweep ``Σ r_i |Δq_i|`` between neighbours is
                kept at most ``max_sweep_m`` too (m, > 0).
            max_sweep_m: See ``sweep_radii``.

        Returns:
            ``(t, q)``: ``(m,)`` times in s (first 0, last ``duration_s``) and ``(m, dof)``
            joint positions in rad.
        """
        if max_step_rad <= 0.0:
            raise InvalidInputError(f"max_step_rad must be > 0, got {max_step_rad}")
        if sweep_radii is None or max_sweep_m is None:
            limit = max_step_rad

            def metric(dq: np.ndarray) -> np.ndarray:
                return np.max(np.abs(dq), axis=1)
        else:
            if max_sweep_m <= 0.0:
                raise InvalidInputError(f"max_sweep_m must be > 0, got {max_sweep_m}")
            limit, w = 1.0, np.asarray(sweep_radii, dtype=float) / max_sweep_m

            def metric(dq: np.ndarray) -> np.ndarray:  # the larger of both, in allowed steps
                return np.maximum(np.max(np.abs(dq), axis=1) / max_step_rad, np.abs(dq) @ w)

        if self.duration_s <= 0.0:
            return np.zeros(1), self.waypoints[:1].copy()
        # Start from a grid fine enough for the fastest joint, then refine where needed.
        vmax = float(np.max(metric(self.velocities(np.linspace(0, self.duration_s, 64)))))
        n = max(2, int(np.ceil(self.duration_s * max(vmax, 1e-6) / limit)) + 1)
        t = np.linspace(0.0, self.duration_s, n)
        q = self.positions(t)
        for _ in range(8):
            step = metric(np.diff(q, axis=0))
            bad = np.nonzero(step > limit)[0]
            if bad.size == 0:
                break
            extra = []
            for i in bad:
                k = int(np.ceil(step[i] / limit))
                extra.append(np.linspace(t[i], t[i + 1], k + 1)[1:-1])
            t = np.unique(np.concatenate([t, *extra]))
            q = self.positions(t)
        return t, q


def hold(q: npt.ArrayLike, duration_s: float) -> Trajectory:
    """A trajectory that keeps ``q`` for ``duration_s`` seconds.

    Args:
        q: ``(dof,)`` configuration, rad.
        duration_s: Hold time, s (≥ 0).

    Returns:
        A constant trajectory.
    """
    qv = np.asarray(q, dtype=float).reshape(1, -1)
    if duration_s < 0 or not np.isfinite(duration_s):
        raise InvalidInputError(f"hold duration must be finite and >= 0, got {duration_s}")
    return Trajectory(
        waypoints=np.vstack([qv, qv]),
        duration_s=float(duration_s),
        interpolation="hold",
        segment_times_s=np.array([0.0, float(duration_s)]),
    )


_LIMIT_MARGIN = 0.99
"""toppra keeps the path acceleration constant between grid points, so the joint profile
can exceed a limit by about half a percent between them (measured with 100 grid points per
waypoint); the limits given to toppra are scaled by this factor so the result stays inside."""


@functools.lru_cache(maxsize=64)
def _constraints(velocity: bytes, acceleration: bytes) -> tuple[Any, Any]:
    """The toppra joint velocity and acceleration constraints of limits given as float64 bytes.

    Kept per limits (their constructors format their limits as text, ~1 ms each): toppra
    only reads them when it computes a problem's parameters.
    """
    vel = np.frombuffer(velocity, dtype=np.float64) * _LIMIT_MARGIN
    acc = np.frombuffer(acceleration, dtype=np.float64) * _LIMIT_MARGIN
    return (
        toppra.constraint.JointVelocityConstraint(np.stack([-vel, vel], axis=1)),
        toppra.constraint.JointAccelerationConstraint(np.stack([-acc, acc], axis=1)),
    )


def _toppra_piece(waypoints: np.ndarray, limits: JointLimits, bc_type: str) -> Any:
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    path = toppra.SplineInterpolator(ss, waypoints, bc_type=bc_type)
    constraints = list(
        _constraints(limits.velocity_rad_s.tobytes(), limits.acceleration_rad_s2.tobytes())
    )
    # A straight piece has constant joint directions, so the joint limits map to constant
    # path limits and a coarse grid is exact up to where the switch falls: 50 points time a
    # segment within 1e-4 (relative) of 200 points, at 40 % of the cost. Splines get 100
    # points per waypoint (their curvature is what the limit margin above is for).
    n_grid = 50 if len(waypoints) == 2 else int(np.clip(100 * len(waypoints), 100, 1500))
    gridpoints = np.linspace(0.0, ss[-1], n_grid)
    instance = toppra.algorithm.TOPPRA(
        constraints, path, gridpoints=gridpoints, parametrizer="ParametrizeConstAccel"
    )
    traj = instance.compute_trajectory(sd_start=0.0, sd_end=0.0)
    if traj is None:
        raise InvalidInputError(
            "toppra found no feasible timing for the path; check that the limits are > 0 "
            "and the waypoints are finite"
        )
    return traj


def time_parameterize(
    waypoints: npt.ArrayLike,
    limits: JointLimits,
    interpolation: Interpolation = "linear",
) -> Trajectory:
    """Time-optimal timing of a joint path under velocity and acceleration limits.

    Args:
        waypoints: ``(n, dof)`` joint waypoints, rad; ``n >= 1``. Consecutive duplicates are
            merged.
        limits: Joint limits with ``limits.dof == dof``.
        interpolation: ``"linear"`` follows the polyline exactly, stopping at each interior
            waypoint; ``"spline"`` times one natural cubic spline through all waypoints
            (validate its samples: it deviates from the polyline).

    Returns:
        The timed trajectory (rest to rest).

    Raises:
        InvalidInputError: On a wrong shape, NaN/inf, a dof mismatch or an unknown
            interpolation.
    """
    path = np.asarray(waypoints, dtype=float)
    if path.ndim == 1:
        path = path.reshape(1, -1)
    if path.ndim != 2 or path.shape[0] < 1:
        raise InvalidInputError(f"waypoints must have shape (n, dof), got {path.shape}")
    if not np.all(np.isfinite(path)):
        raise InvalidInputError("waypoints hold NaN or inf; pass finite joint values in rad")
    if path.shape[1] != limits.dof:
        raise InvalidInputError(
            f"waypoints have {path.shape[1]} joints but the limits have {limits.dof}"
        )
    if interpolation not in ("linear", "spline"):
        raise InvalidInputError(
            f"unknown interpolation {interpolation!r}; choose 'linear' or 'spline'"
        )
    keep = np.concatenate(
        [[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > _MIN_SEGMENT_RAD]
    )
    path = path[keep]
    if path.shape[0] == 1:
        return hold(path[0], 0.0)
    if interpolation == "spline" and path.shape[0] > 2:
        pieces: list[Any] = [_toppra_piece(path, limits, "natural")]
    else:
        pieces = [_toppra_piece(path[i : i + 2], limits, "natural") for i in range(len(path) - 1)]
    durations = np.array([float(p.duration) for p in pieces])
    times = np.concatenate([[0.0], np.cumsum(durations)])
    logger.debug("timed %d waypoints (%s): %.3f s", len(path), interpolation, times[-1])
    return Trajectory(
        waypoints=path,
        duration_s=float(times[-1]),
        interpolation=interpolation,
        segment_times_s=times,
        _pieces=tuple(pieces),
    )


def time_for_execution(
    waypoints: npt.ArrayLike,
    limits: JointLimits,
    samples_free: Callable[[np.ndarray], bool],
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    max_step_rad: float = 0.01,
) -> Trajectory:
    """The timing a validated path is executed with: a spline where it is safe, else linear.

    The polyline is timed rest to rest at every waypoint, and a path of more than two
    waypoints also as one cubic spline (no stop at the interior waypoints). The spline is
    kept if it is faster (around a sharp corner its curvature can make it slower) and safe:
    it leaves the polyline between waypoints, so its samples, no joint moving more than
    ``max_step_rad`` between neighbours, must lie within ``[lower, upper]`` and
    ``samples_free`` must accept them all. The polyline itself is not checked here: it is
    the planner's validated path.

    Args:
        waypoints: ``(n, dof)`` joint waypoints, rad.
        limits: Joint limits with ``limits.dof == dof``.
        samples_free: Whether every row of an ``(m, dof)`` array of configurations (rad) is
            collision-free; the caller checks them with the exact model.
        lower: ``(dof,)`` lower joint position limits, rad.
        upper: ``(dof,)`` upper joint position limits, rad.
        max_step_rad: Largest joint change between checked spline samples, rad.

    Returns:
        The timed trajectory; its ``interpolation`` says which timing was kept.

    Raises:
        InvalidInputError: As :func:`time_parameterize`.
    """
    linear = time_parameterize(waypoints, limits, "linear")
    if len(linear.waypoints) <= 2:
        return linear
    spline = time_parameterize(linear.waypoints, limits, "spline")
    if spline.duration_s >= linear.duration_s:
        return linear
    _, qs = spline.dense_samples(max_step_rad)
    lo = np.asarray(lower, dtype=float) - 1e-9
    hi = np.asarray(upper, dtype=float) + 1e-9
    if np.all(qs >= lo) and np.all(qs <= hi) and samples_free(qs):
        return spline
    return linear


def concatenate(trajectories: list[Trajectory]) -> Trajectory:
    """Join trajectories that meet end to start into one.

    Args:
        trajectories: Trajectories where each one starts where the previous ended.

    Returns:
        One trajectory whose duration is the sum of the durations.

    Raises:
        InvalidInputError: If the list is empty or consecutive trajectories do not meet
            (within 1e-6 rad).
    """
    if not trajectories:
        raise InvalidInputError("concatenate needs at least one trajectory")
    for a, b in zip(trajectories[:-1], trajectories[1:], strict=True):
        if a.dof != b.dof or np.max(np.abs(a.end - b.start)) > 1e-6:
            raise InvalidInputError("trajectories do not meet end to start; cannot concatenate")
    pieces: list[Any] = []
    starts: list[float] = []
    t0 = 0.0
    for tr in trajectories:
        if tr._pieces:
            for k, piece in enumerate(tr._pieces):
                pieces.append(piece)
                starts.append(t0 + float(tr.segment_times_s[k]))
        elif tr.duration_s > 0:
            pieces.append(_ConstantPiece(tr.waypoints[0], tr.duration_s))
            starts.append(t0)
        t0 += tr.duration_s
    waypoints = np.vstack(
        [trajectories[0].waypoints[:1]] + [tr.waypoints[1:] for tr in trajectories]
    )
    return Trajectory(
        waypoints=waypoints,
        duration_s=t0,
        interpolation="mixed",
        segment_times_s=np.array([*starts, t0]) if pieces else np.array([0.0, t0]),
        _pieces=tuple(pieces),
    )


class _ConstantPiece:
    """Constant configuration over ``[0, duration]``, callable like a toppra trajectory."""

    def __init__(self, q: np.ndarray, duration: float) -> None:
        self.q = np.asarray(q, dtype=float)
        self.duration = float(duration)

    def __call__(self, t: np.ndarray, order: int = 0) -> np.ndarray:
        t = np.atleast_1d(t)
        if order:
            return np.zeros((t.size, self.q.size))
        return np.tile(self.q, (t.size, 1))
