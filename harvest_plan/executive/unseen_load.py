"""The load the cameras have not seen yet: expected fruit beyond the map's frontier.

A stop's plan (:func:`~harvest_plan.executive.stop_planner.plan_stops`) only knows the fruit
seen so far, but the later stops it puts fruit off to will also get the fruit their own
cameras find. Priced on the map alone, a later stop near the end of what was seen looks
lighter than it is, fruit is put off to it, and it ends up the busiest stop of the row.

The expected unseen fruit are modelled as copies of what was just seen: the live fruit within
``window_m`` behind the *frontier* (the farthest fruit centre any stop has seen, row x) are
copied ahead by ``window_m``, ``2·window_m``, … up to the row's end. A copy keeps its
source's options (stop, arm, cycle estimate) moved by the same distance, since stops lie on a
grid and a copy sits at the same offset from its moved stop as its source from the original
one. Options that would move past the last candidate stop are dropped. The copies are never
picked: they only make the plan pay for the stops they need and the arm time they take.

The row executive prices them only in the row's *last* plans, those whose last candidate
stop reaches the row's end (:func:`reach_along_row_m`). Before that, a stop past the
horizon can still take what is not seen yet, and copies forced onto the horizon's stops only
overload them (both measured in ``docs/tuning.md``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from harvest_plan.executive.fruit_map import MapRecord
from harvest_plan.executive.stop_planner import Option

__all__ = ["UNSEEN_PREFIX", "frontier_m", "reach_along_row_m", "unseen_options"]

UNSEEN_PREFIX = "unseen:"
"""Name prefix of an expected (not yet seen) fruit in a plan's options."""


def frontier_m(records: Sequence[MapRecord]) -> float | None:
    """The farthest fruit centre seen so far, row x in m (``None``: nothing seen)."""
    if not records:
        return None
    return float(max(r.centre_row[0] for r in records))


def reach_along_row_m(
    live: Sequence[MapRecord],
    options: Mapping[str, Sequence[Option]],
    candidates_x: np.ndarray,
) -> float:
    """The farthest a plan's option reaches along the row: max |fruit x − stop x|, m (0: none)."""
    return max(
        (
            abs(float(r.centre_row[0]) - float(candidates_x[o.stop]))
            for r in live
            for o in options.get(r.name, ())
        ),
        default=0.0,
    )


def unseen_options(
    live: Sequence[MapRecord],
    options: Mapping[str, Sequence[Option]],
    *,
    frontier: float,
    row_end_m: float,
    n_candidates: int,
    window_m: float,
    grid_m: float,
) -> dict[str, list[Option]]:
    """Options of the expected fruit beyond ``frontier`` (see the module docs).

    Args:
        live: The plan's live fruit (row frame).
        options: Their options; candidate ``i`` lies at ``i · grid_m`` ahead of candidate 0.
        frontier: The farthest fruit centre seen so far, row x, m.
        row_end_m: The row's end, row x, m (no fruit beyond it).
        n_candidates: Number of candidate stops in the plan.
        window_m: Length of the copied window, m (rounded to a whole number of grid steps,
            at least one).
        grid_m: Spacing of the candidate stops, m.

    Returns:
        ``{"unseen:<j>:<source name>": options}`` for every copy with at least one option.
    """
    steps = max(1, round(window_m / grid_m))
    shift = steps * grid_m
    sources = [r for r in live if frontier - shift < r.centre_row[0] <= frontier + 1e-9]
    out: dict[str, list[Option]] = {}
    j = 1
    while frontier + (j - 1) * shift < row_end_m - 1e-9:
        moved = 0
        for r in sources:
            if float(r.centre_row[0]) + j * shift > row_end_m + 1e-9:
                continue
            opts = [
                Option(o.stop + j * steps, o.arm, o.cycle_s)
                for o in options.get(r.name, ())
                if o.stop + j * steps < n_candidates
            ]
            if opts:
                out[f"{UNSEEN_PREFIX}{j}:{r.name}"] = opts
                moved += 1
        if not moved:
            break
        j += 1
    return out
