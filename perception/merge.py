"""Multi-camera merge (paper Algorithm 1) and harvest ordering of the merged fruit list."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from perception._validation import as_float, short
from perception.errors import PerceptionInputError
from perception.observation import FruitObservation

#: Paper value: two observations closer than this are the same fruit (≈ a fruit radius), m.
SAME_FRUIT_DISTANCE_M = 0.05


def merge_observations(
    per_camera: Iterable[Sequence[FruitObservation]],
    distance_m: float = SAME_FRUIT_DISTANCE_M,
) -> list[FruitObservation]:
    """Merge per-camera fruit lists into one list without duplicates (Algorithm 1).

    Cameras are taken in the given order and each camera's observations in list order. An
    observation within ``distance_m`` (centre to centre, ≤) of an element already in the
    merged list is the same fruit: the first such element (in merged-list order) is replaced
    when the new observation's centre score is greater or equal, else kept. Otherwise the
    observation is appended as a new fruit.

    Args:
        per_camera: One sequence of observations (arm frame) per camera, any number.
        distance_m: Same-fruit distance threshold, m (> 0).

    Returns:
        The merged list (arm frame), in order of first sighting.

    Raises:
        PerceptionInputError: ``per_camera`` not an iterable of observation lists (e.g. None
            or a flat list of observations), or a bad ``distance_m``.
    """
    distance_m = as_float("distance_m", distance_m, low=0.0, low_open=True)
    cameras = _check_per_camera(per_camera)
    merged: list[FruitObservation] = []
    centres = np.empty((0, 3))
    thr2 = distance_m * distance_m
    for obs_list in cameras:
        for obs in obs_list:
            c = obs.centre_m
            if centres.shape[0]:
                diff = centres - c
                hits = np.flatnonzero((diff * diff).sum(1) <= thr2)
            else:
                hits = np.empty(0, dtype=np.int64)
            if hits.size:
                j = int(hits[0])
                if obs.score >= merged[j].score:
                    merged[j] = obs
                    centres[j] = c
            else:
                merged.append(obs)
                centres = np.vstack([centres, c])
    return merged


def _check_per_camera(per_camera: object) -> list[list[FruitObservation]]:
    """``per_camera`` as a list of lists of :class:`FruitObservation`."""
    if isinstance(per_camera, FruitObservation | str | bytes | dict) or per_camera is None:
        raise PerceptionInputError(
            "per_camera must be an iterable with one list of FruitObservation per camera, got "
            f"{type(per_camera).__name__} {short(per_camera)}"
        )
    try:
        cameras = [list(obs) for obs in per_camera]  # type: ignore[attr-defined]
    except TypeError:
        raise PerceptionInputError(
            "per_camera must be an iterable with one list of FruitObservation per camera (a flat "
            f"list of observations: wrap it in a list), got {short(per_camera)}"
        ) from None
    for i, obs_list in enumerate(cameras):
        _check_observations(f"per_camera[{i}]", obs_list)
    return cameras


def _check_observations(name: str, obs_list: Sequence[object]) -> None:
    """Raise unless every element of ``obs_list`` is a FruitObservation."""
    for j, obs in enumerate(obs_list):
        if not isinstance(obs, FruitObservation):
            raise PerceptionInputError(
                f"{name}[{j}] must be a FruitObservation, got {type(obs).__name__} {short(obs)}"
            )


def order_for_harvest(
    fruits: Sequence[FruitObservation],
    *,
    x_threshold_m: float = 0.05,
    branch_ids: npt.ArrayLike | None = None,
    approach_from_negative_x: bool = True,
    up_axis: npt.ArrayLike = (0.0, 0.0, 1.0),
) -> list[FruitObservation]:
    """Order merged fruit for harvesting (paper, "harvest order").

    Fruit are sorted by X from the approach side (negative X first by default), so fruit not
    yet harvested never lie on the path to the current one. Runs of consecutive fruit on the
    same branch whose X coordinates are closer than ``x_threshold_m`` are then reordered
    lower first (along ``up_axis``), so picking one does not disturb the fruit below it.

    Args:
        fruits: Merged observations (arm frame).
        x_threshold_m: X gap under which two neighbours count as side by side, m.
        branch_ids: (n,) branch of each fruit (same order as ``fruits``); None treats all
            fruit as on one branch.
        approach_from_negative_x: True: ascending X; False: descending X.
        up_axis: (3,) upward direction in the arm frame ("lower" is smaller projection).

    Returns:
        A new list in harvest order.

    Raises:
        PerceptionInputError: ``fruits`` not an iterable of FruitObservation, or bad
            ``x_threshold_m``, ``branch_ids`` or ``up_axis``.
    """
    x_threshold_m = as_float("x_threshold_m", x_threshold_m, low=0.0)
    if fruits is None or isinstance(fruits, FruitObservation | str | bytes | dict):
        raise PerceptionInputError(
            f"fruits must be a list of FruitObservation, got {type(fruits).__name__}"
        )
    try:
        fruits = list(fruits)
    except TypeError:
        raise PerceptionInputError(
            f"fruits must be a list of FruitObservation, got {type(fruits).__name__}"
        ) from None
    _check_observations("fruits", fruits)
    n = len(fruits)
    if n == 0:
        return []
    b = np.zeros(n, dtype=np.int64) if branch_ids is None else np.asarray(branch_ids).reshape(-1)
    if b.shape[0] != n:
        raise PerceptionInputError(f"branch_ids has {b.shape[0]} entries for {n} fruits")
    try:
        up = np.asarray(up_axis, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        up = np.empty(0)
    if up.shape != (3,) or not np.all(np.isfinite(up)):
        raise PerceptionInputError(f"up_axis must be 3 finite numbers, got {short(up_axis)}")
    if np.linalg.norm(up) < 1e-12:
        raise PerceptionInputError("up_axis must be a non-zero vector")
    up = up / np.linalg.norm(up)
    C = np.stack([f.centre_m for f in fruits])
    x = C[:, 0] if approach_from_negative_x else -C[:, 0]
    height = C @ up
    order = list(np.argsort(x, kind="stable"))
    out: list[int] = []
    i = 0
    while i < n:
        group = [order[i]]
        while (
            i + 1 < n
            and x[order[i + 1]] - x[order[i]] < x_threshold_m
            and b[order[i + 1]] == b[group[0]]
        ):
            i += 1
            group.append(order[i])
        out.extend(sorted(group, key=lambda k: height[k]))
        i += 1
    return [fruits[k] for k in out]
