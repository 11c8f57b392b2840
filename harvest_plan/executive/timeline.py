"""Per-arm timelines of timed segments in simulated time (s)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harvest_plan.exceptions import InvalidInputError
from harvest_plan.planning.timing import Trajectory, hold

__all__ = ["ArmTimeline", "Segment"]


@dataclass(frozen=True)
class Segment:
    """One timed piece of an arm's timeline.

    Attributes:
        t0_s: Start time, s.
        trajectory: The arm's timed motion (6 joints).
        kind: approach, insertion, twist, retreat, drop, wait.
        target: Target of the cycle it belongs to (``None`` for waits).
    """

    t0_s: float
    trajectory: Trajectory
    kind: str
    target: str | None = None

    @property
    def t1_s(self) -> float:
        """End time, s."""
        return self.t0_s + self.trajectory.duration_s


class ArmTimeline:
    """Contiguous timed segments of one arm, holding still before/after them."""

    def __init__(self, arm: str, q_start: np.ndarray) -> None:
        """Start an empty timeline at ``q_start`` (6,), rad."""
        self.arm = arm
        self.q_start = np.asarray(q_start, dtype=float).copy()
        self.segments: list[Segment] = []

    @property
    def end_s(self) -> float:
        """End of the last segment, s (0 if none)."""
        return self.segments[-1].t1_s if self.segments else 0.0

    @property
    def q_end(self) -> np.ndarray:
        """Configuration after the last segment, rad."""
        return self.segments[-1].trajectory.end if self.segments else self.q_start.copy()

    def append(self, traj: Trajectory, kind: str, target: str | None, t0_s: float) -> Segment:
        """Append a segment at ``t0_s`` (a wait is inserted before it if needed)."""
        if t0_s < self.end_s - 1e-9:
            raise InvalidInputError(f"segment at {t0_s} s starts before the timeline end")
        if t0_s > self.end_s + 1e-9:
            self.segments.append(Segment(self.end_s, hold(self.q_end, t0_s - self.end_s), "wait"))
        seg = Segment(t0_s, traj, kind, target)
        self.segments.append(seg)
        return seg

    def q_at(self, t_s: npt.ArrayLike) -> np.ndarray:
        """``(m, 6)`` configurations at times ``t_s``."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        out = np.tile(self.q_start, (t.size, 1))
        if not self.segments:
            return out
        starts = np.array([s.t0_s for s in self.segments])
        idx = np.searchsorted(starts, t, side="right") - 1
        for k in np.unique(idx):
            mask = idx == k
            if k < 0:
                continue
            seg = self.segments[int(k)]
            out[mask] = seg.trajectory.positions(t[mask] - seg.t0_s)
        return out

    def sample_times(
        self,
        t0_s: float,
        t1_s: float,
        step_rad: float,
        twist_step_rad: float,
        sweep_radii: np.ndarray | None = None,
        max_sweep_m: float | None = None,
    ) -> np.ndarray:
        """Times in ``[t0_s, t1_s]`` at which this arm moves at most ``step_rad`` between.

        With ``sweep_radii`` ((6,), m/rad) and ``max_sweep_m`` (m), no point of the arm moves
        more than ``max_sweep_m`` between them either (:mod:`harvest_plan.robot.sweep`).
        Twists (the tool spinning about its own axis) use ``twist_step_rad`` only.
        """
        out = [np.array([t0_s, t1_s])]
        for seg in self.segments:
            if seg.t1_s < t0_s or seg.t0_s > t1_s or seg.trajectory.duration_s <= 0:
                continue
            if seg.kind == "wait":
                continue
            if seg.kind == "twist":
                ts, _ = seg.trajectory.dense_samples(twist_step_rad)
            else:
                ts, _ = seg.trajectory.dense_samples(step_rad, sweep_radii, max_sweep_m)
            ts = ts + seg.t0_s
            out.append(ts[(ts >= t0_s) & (ts <= t1_s)])
        return np.unique(np.concatenate(out))


def playback_times(end_s: float, dt_s: float) -> np.ndarray:
    """Times every ``dt_s`` from 0 to ``end_s``, the last one ``end_s`` itself (s).

    A preview then ends where the run does, not up to one step after it.
    """
    t = np.arange(0.0, end_s, dt_s)
    t = t[t < end_s - 1e-9]
    return np.append(t, end_s)
