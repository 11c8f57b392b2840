"""One fruit map of a row, fused across stops (row frame, metres).

Every stop's perceived fruit (already merged across that stop's four cameras by perception's
Algorithm 1) are moved into the row frame with the platform pose and fused with the same
rule across stops: an observation within ``same_fruit_m`` (centre to centre, ≤; perception's
``SAME_FRUIT_DISTANCE_M`` = 0.05 m) of a live record is that fruit, and the record takes the
observation's centre and radius when its score is greater or equal (the higher score wins);
otherwise the observation starts a new record. A picked record is no longer live: whatever
is seen there afterwards is another fruit (one hidden behind it, say).

Observations found only at a lower detector threshold are *uncertain*: they fuse the same
way, never replace a certain record's estimate, and a record stays uncertain until a certain
observation joins it. Each record keeps its history: the stops it was seen at, the stop it
was picked at, and each decision taken about it.

Optional platform pose noise (``pose_noise_m``) is added by the caller to the platform x
before the transform; the map itself is exact bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harvest_plan._validation import as_float

__all__ = ["FruitMap", "MapRecord", "Observation"]


@dataclass(frozen=True)
class Observation:
    """One perceived fruit of one stop.

    Attributes:
        centre_m: (3,) centre in the robot's ``world`` at that stop, m.
        radius_m: Radius, m.
        score: The perception's centre score (higher is better).
    """

    centre_m: np.ndarray
    radius_m: float
    score: float


@dataclass
class MapRecord:
    """A fruit of the map.

    Attributes:
        name: ``map_<k>`` (k in order of first sighting).
        centre_row: (3,) best estimate of the centre, row frame, m.
        radius_m: Radius of the best estimate, m.
        score: Score of the best estimate.
        uncertain: Only uncertain observations so far (avoided, not picked).
        seen_at: Stops (indices) whose images found it.
        picked_at: Stop it was picked at (``None``: not picked).
        history: ``(stop, event)`` decisions and findings, in order.
    """

    name: str
    centre_row: np.ndarray
    radius_m: float
    score: float
    uncertain: bool
    seen_at: list[int] = field(default_factory=list)
    picked_at: int | None = None
    history: list[tuple[int, str]] = field(default_factory=list)

    @property
    def live(self) -> bool:
        """Still on the tree as far as the map knows."""
        return self.picked_at is None


class FruitMap:
    """Fruit records of one row, fused across stops."""

    def __init__(self, same_fruit_m: float = 0.05) -> None:
        """Start an empty map; ``same_fruit_m`` is the same-fruit distance, m (> 0)."""
        self.same_fruit_m = as_float("same_fruit_m", same_fruit_m, low=0.0, low_open=True)
        self.records: list[MapRecord] = []

    def __len__(self) -> int:
        return len(self.records)

    def get(self, name: str) -> MapRecord:
        """The record called ``name``."""
        for r in self.records:
            if r.name == name:
                return r
        raise KeyError(name)

    def fuse(
        self,
        stop: int,
        x_platform_m: float,
        observations: list[Observation],
        *,
        uncertain: bool = False,
    ) -> list[MapRecord]:
        """Fuse one stop's observations (robot ``world`` at ``x_platform_m``) into the map.

        Args:
            stop: Index of the stop.
            x_platform_m: Platform x in the row frame when the images were taken, m.
            observations: Observations, world frame of that stop.
            uncertain: These come from the lower (uncertain) detector threshold.

        Returns:
            The records created by this call.
        """
        created: list[MapRecord] = []
        shift = np.array([float(x_platform_m), 0.0, 0.0])
        thr2 = self.same_fruit_m**2
        for obs in observations:
            c = np.asarray(obs.centre_m, dtype=float).reshape(3) + shift
            live = [r for r in self.records if r.live]
            hit = next((r for r in live if float(((r.centre_row - c) ** 2).sum()) <= thr2), None)
            if hit is None:
                rec = MapRecord(
                    f"map_{len(self.records)}", c, float(obs.radius_m), float(obs.score), uncertain
                )
                rec.seen_at.append(stop)
                rec.history.append((stop, "seen (uncertain)" if uncertain else "seen"))
                self.records.append(rec)
                created.append(rec)
                continue
            if stop not in hit.seen_at:
                hit.seen_at.append(stop)
            if uncertain and not hit.uncertain:
                continue  # an uncertain look never replaces a certain estimate
            if hit.uncertain and not uncertain:
                hit.uncertain = False
                hit.history.append((stop, "confirmed"))
                hit.centre_row, hit.radius_m, hit.score = c, float(obs.radius_m), float(obs.score)
            elif obs.score >= hit.score:
                hit.centre_row, hit.radius_m, hit.score = c, float(obs.radius_m), float(obs.score)
        return created

    def mark_picked(self, name: str, stop: int) -> None:
        """Record that fruit ``name`` was picked at ``stop``."""
        rec = self.get(name)
        rec.picked_at = stop
        rec.history.append((stop, "picked"))

    def note(self, name: str, stop: int, event: str) -> None:
        """Add a decision to a record's history."""
        self.get(name).history.append((stop, event))

    def live_records(self, *, certain_only: bool = False) -> list[MapRecord]:
        """Records not picked (certain ones only if asked)."""
        return [r for r in self.records if r.live and not (certain_only and r.uncertain)]
