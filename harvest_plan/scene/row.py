"""A seeded joint V-trellis row of several bays, and the platform that drives along it.

Frames: the **row frame** has x along the row (the first bay starts at x = 0), y towards the
trellis and z up, exactly like ``world`` of :mod:`harvest_plan.scene.orchard`; the robot's
``world`` (its body on the ground, the URDF's root) sits at ``T_row_world`` = a translation
``(x_platform, 0, 0)``. The platform drives along x only (the alley is straight and the
trellis is at a fixed depth).

A row is built bay by bay with :func:`harvest_plan.scene.orchard.generate_orchard` (each bay
is one call over its own x range, with its own seed, its post at the bay's start and the
trees, laterals, spurs, wires, fruit and leaves that orchard geometry places), then the bays
are joined: the wires are cut at the bay ends (they run on across the posts), the last post
closes the row, and a fruit placed near a bay end that would intersect a neighbouring bay's
branch or fruit is dropped (orchard's own clearance rule, applied across the joint).

Travel of the platform between two stops is a rest-to-rest trapezoidal velocity profile
(:meth:`PlatformParams.travel_time_s`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from harvest_plan._validation import as_array, as_choice, as_float, as_int, short
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.scene.orchard import (
    Orchard,
    OrchardParams,
    _point_segment_distance,
    generate_orchard,
)
from harvest_plan.scene.scene import Primitive, Scene, Sphere

__all__ = ["PlatformParams", "Row", "RowParams", "generate_row"]

_SEGMENTS = ("post", "wire", "branch")
_ARRAYS_PER_FRUIT = ("fruit_centre", "fruit_radius", "fruit_kind", "fruit_branch", "fruit_stem_top")


@dataclass(frozen=True)
class PlatformParams:
    """The mobile platform's motion along the row.

    Attributes:
        speed_m_s: Cruise speed along the row, m/s. Default 0.5 m/s: orchard platforms
            of this kind move between picking stops at walking pace or below (0.3–1 m/s).
        acceleration_m_s2: Acceleration and deceleration, m/s². Default 0.5 m/s² (a
            loaded platform on orchard ground; reaches 0.5 m/s in 1 s).
        settle_s: Time after arrival before the cameras capture (vibration settles), s.
        capture_s: Time of one four-camera capture, s (the arms are parked meanwhile).
    """

    speed_m_s: float = 0.5
    acceleration_m_s2: float = 0.5
    settle_s: float = 0.5
    capture_s: float = 0.5

    def __post_init__(self) -> None:
        as_float("speed_m_s", self.speed_m_s, low=0.0, low_open=True)
        as_float("acceleration_m_s2", self.acceleration_m_s2, low=0.0, low_open=True)
        as_float("settle_s", self.settle_s, low=0.0)
        as_float("capture_s", self.capture_s, low=0.0)

    def travel_time_s(self, distance_m: float) -> float:
        """Rest-to-rest time over ``distance_m`` (trapezoid, or triangle when short), s.

        With speed ``v`` and acceleration ``a``: ``d / v + v / a`` when ``d >= v² / a``,
        else ``2 sqrt(d / a)``; 0 for no move.
        """
        d = abs(as_float("distance_m", distance_m))
        v, a = self.speed_m_s, self.acceleration_m_s2
        if d == 0.0:
            return 0.0
        if d >= v * v / a:
            return d / v + v / a
        return 2.0 * math.sqrt(d / a)

    def position_at(self, x0_m: float, x1_m: float, t_s: np.ndarray) -> np.ndarray:
        """Platform x at times ``t_s`` (from the start of the move) of a move x0 → x1, m.

        Raises:
            InvalidInputError: ``x0_m``/``x1_m`` not finite numbers or ``t_s`` not finite
                numbers (a scalar or an array).
        """
        as_float("x0_m", x0_m)
        as_float("x1_m", x1_m)
        t = np.clip(as_array("t_s", t_s), 0.0, None)
        d = abs(x1_m - x0_m)
        T = self.travel_time_s(d)
        if T == 0.0:
            return np.full(t.shape, float(x0_m))
        v, a = self.speed_m_s, self.acceleration_m_s2
        t = np.minimum(t, T)
        if d >= v * v / a:
            ta = v / a
            s = np.where(
                t < ta,
                0.5 * a * t * t,
                np.where(t < T - ta, 0.5 * a * ta * ta + v * (t - ta), d - 0.5 * a * (T - t) ** 2),
            )
        else:
            th = T / 2.0
            s = np.where(t < th, 0.5 * a * t * t, d - 0.5 * a * (T - t) ** 2)
        return float(x0_m) + math.copysign(1.0, x1_m - x0_m) * s


@dataclass(frozen=True)
class RowParams:
    """Parameters of a row (metres; row frame).

    Attributes:
        seed: Seed of the row (bay ``k`` uses orchard seed ``1000 * seed + k``).
        length_m: Row length, m (a whole number of bays of about ``bay_length_m``).
        bay_length_m: Post-to-post distance, m (the bay count is ``round(length / bay)``,
            at least 1, and the bays share the length equally).
        fruit_per_m: Fruit per metre of row (each bay gets ``round(fruit_per_m × bay
            length)``, which must be within orchard's 30–120 per bay).
        kind: ``"pear"``, ``"apple"`` or ``"mixed"``.
        orchard: Further :class:`~harvest_plan.scene.orchard.OrchardParams` fields for every
            bay (band heights, canopy depth, laterals, tree spacing, leaves …); ``seed``,
            ``n_fruits``, ``kind``, ``x_range_m`` and ``post_x_m`` are set per bay. The
            default is a thinned canopy, as growers leave it for the harvest (pears are
            thinned to one or two fruit per spur): ``clearance_m`` 0.03 m between fruit
            (and to branches) instead of the single stop's 3 mm, and ``cluster_fraction``
            0.05 of touching pairs instead of 0.3. With the single stop's values the end
            effector's 6 cm-radius cup, which rises from below to the fruit's centre, meets
            a neighbour fruit for most fruit (IK alone reaches every fruit of the default
            row from some stop; with the end effector checked against the trellis alone 47
            of 54 in seed 0's first bay; with the other fruit too, and fruit reachable
            first picked first, 21 of 54 at 3 mm / 30 %, 44 of 54 at 3 cm / 5 %).
    """

    seed: int = 0
    length_m: float = 3.6
    bay_length_m: float = 1.8
    fruit_per_m: float = 25.0
    kind: Literal["pear", "apple", "mixed"] = "pear"
    orchard: dict[str, Any] = field(
        default_factory=lambda: {"clearance_m": 0.03, "cluster_fraction": 0.05}
    )

    def __post_init__(self) -> None:
        as_int("seed", self.seed, low=0)
        as_float("length_m", self.length_m, low=0.5, high=200.0)
        as_float("bay_length_m", self.bay_length_m, low=0.5, high=10.0)
        as_float("fruit_per_m", self.fruit_per_m, low=0.0, low_open=True)
        as_choice("kind", self.kind, ("pear", "apple", "mixed"))
        if not isinstance(self.orchard, dict) or not all(isinstance(k, str) for k in self.orchard):
            raise InvalidInputError(
                "orchard must be a dict of OrchardParams fields (str keys), got "
                f"{type(self.orchard).__name__} {short(self.orchard)}"
            )
        fixed = {"seed", "n_fruits", "kind", "x_range_m", "post_x_m"} & set(self.orchard)
        unknown = set(self.orchard) - set(OrchardParams.__dataclass_fields__)
        if fixed or unknown:
            raise InvalidInputError(
                f"orchard: {sorted(fixed)} are set per bay and {sorted(unknown)} are not "
                "OrchardParams fields"
            )
        try:  # every bay's remaining fields, checked once here rather than per bay later
            OrchardParams(**self.orchard)
        except InvalidInputError as e:
            raise InvalidInputError(f"orchard: {e}") from e

    @property
    def n_bays(self) -> int:
        """Number of bays."""
        return max(1, int(round(self.length_m / self.bay_length_m)))


@dataclass(frozen=True, eq=False)
class Row:
    """A row: its joined geometry (an :class:`Orchard` in the row frame) and its bays.

    Attributes:
        params: The parameters that generated it.
        geometry: Every post, wire, branch, fruit and leaf of the row, row frame. Its
            ``params`` are bay 0's (with ``x_range_m`` set to the whole row); its arrays are
            the row's.
        bay_x_m: (n_bays + 1,) bay ends along x, m.
    """

    params: RowParams
    geometry: Orchard
    bay_x_m: np.ndarray
    _stop_parts: dict[tuple[Any, ...], tuple[Scene, tuple[tuple[int, Sphere], ...]]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    """:meth:`stop_scene`'s trellis scene and fruit spheres per (x, parts, crop, shape): the
    geometry's arrays are read-only and the row is frozen, so they never go stale."""

    @property
    def n_fruits(self) -> int:
        """Fruits in the row."""
        return self.geometry.n_fruits

    @property
    def length_m(self) -> float:
        """Row length, m."""
        return float(self.bay_x_m[-1] - self.bay_x_m[0])

    def fruit_name(self, i: int) -> str:
        """Scene name of the row's fruit ``i`` (``fruit_<i>``, the same at every stop).

        Raises:
            InvalidInputError: ``i`` is not an integer in ``0 .. n_fruits - 1``.
        """
        as_int("i", i, low=0, high=self.n_fruits - 1)
        return f"fruit_{int(i)}"

    def view(self, x_platform_m: float, half_width_m: float = 1.6) -> tuple[Orchard, np.ndarray]:
        """The row as seen from the platform at ``x_platform_m``: robot ``world`` frame, cropped.

        Args:
            x_platform_m: Platform position along the row, m.
            half_width_m: Keep what lies within this distance of the platform along x, m
                (segments: either end or their middle; the cameras and arms see and reach
                far less).

        Returns:
            ``(orchard in world, row indices of its fruit)``: the cropped geometry shifted by
            ``-x_platform_m`` along x (its fruit ``j`` is the row's fruit ``indices[j]``).

        Raises:
            InvalidInputError: ``x_platform_m`` not a finite number or ``half_width_m`` not a
                number >= 0 (inf keeps everything).
        """
        as_float("x_platform_m", x_platform_m)
        as_float("half_width_m", half_width_m, low=0.0, allow_inf=True)
        g = self.geometry
        shift = np.array([float(x_platform_m), 0.0, 0.0])
        arrays: dict[str, Any] = {}

        def near_seg(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
            xs = np.stack([p0[:, 0], p1[:, 0], 0.5 * (p0[:, 0] + p1[:, 0])], axis=1) - shift[0]
            lo, hi = p0[:, 0].clip(max=p1[:, 0]) - shift[0], p0[:, 0].clip(min=p1[:, 0]) - shift[0]
            return (np.abs(xs).min(axis=1) <= half_width_m) | ((lo <= 0.0) & (hi >= 0.0))

        for part in _SEGMENTS:
            p0, p1 = getattr(g, f"{part}_p0"), getattr(g, f"{part}_p1")
            keep = near_seg(p0, p1)
            arrays[f"{part}_p0"] = p0[keep] - shift
            arrays[f"{part}_p1"] = p1[keep] - shift
            arrays[f"{part}_radius"] = getattr(g, f"{part}_radius")[keep]
            if part == "branch":
                arrays["branch_kind"] = g.branch_kind[keep]
                branch_map = np.full(len(keep), -1)
                branch_map[np.flatnonzero(keep)] = np.arange(int(keep.sum()))
        idx = np.flatnonzero(np.abs(g.fruit_centre[:, 0] - shift[0]) <= half_width_m)
        arrays["fruit_centre"] = g.fruit_centre[idx] - shift
        arrays["fruit_radius"] = g.fruit_radius[idx]
        arrays["fruit_kind"] = g.fruit_kind[idx]
        arrays["fruit_branch"] = branch_map[g.fruit_branch[idx]]
        arrays["fruit_stem_top"] = g.fruit_stem_top[idx] - shift
        leaf = np.abs(g.leaf_centre[:, 0] - shift[0]) <= half_width_m
        arrays["leaf_centre"] = g.leaf_centre[leaf] - shift
        arrays["leaf_normal"] = g.leaf_normal[leaf]
        arrays["leaf_radius"] = g.leaf_radius[leaf]
        return Orchard(params=g.params, **arrays), idx

    def stop_scene(
        self,
        x_platform_m: float,
        *,
        include: tuple[str, ...] = ("posts", "wires", "branches", "fruits"),
        exclude_fruit: frozenset[int] = frozenset(),
        half_width_m: float = 1.6,
        segment_shape: Literal["capsule", "cylinder"] = "capsule",
    ) -> Scene:
        """Planning scene in the robot's ``world`` at a stop (fruit named by row index).

        Args:
            x_platform_m: Platform position, m.
            include: Parts, as :meth:`Orchard.to_scene`.
            exclude_fruit: Row indices of fruit no longer there (picked).
            half_width_m: Crop, as :meth:`view`.
            segment_shape: As :meth:`Orchard.to_scene`.

        Returns:
            Posts/wires/branches named by their index in the view, fruit ``fruit_<row index>``.
        """
        as_float("x_platform_m", x_platform_m)
        as_float("half_width_m", half_width_m, low=0.0, allow_inf=True)
        parts = tuple(p for p in include if p != "fruits")
        key = (float(x_platform_m), parts, float(half_width_m), segment_shape)
        if key not in self._stop_parts:
            view, idx = self.view(x_platform_m, half_width_m)
            spheres = tuple(
                (int(i), Sphere.at(self.fruit_name(i), c, r))
                for i, c, r in zip(idx, view.fruit_centre, view.fruit_radius, strict=True)
            )
            self._stop_parts[key] = (view.to_scene(segment_shape, parts), spheres)
        scene, spheres = self._stop_parts[key]
        fruit: list[Primitive] = (
            [s for i, s in spheres if i not in exclude_fruit] if "fruits" in include else []
        )
        return scene.with_objects(fruit)


def _join(bays: list[Orchard], bay_x: np.ndarray) -> dict[str, Any]:
    """Concatenate bay geometry; cut wires at bay ends; drop fruit clashing across joints."""
    out: dict[str, Any] = {}
    for key in ("post", "wire", "branch"):
        out[f"{key}_p0"] = np.vstack([getattr(b, f"{key}_p0") for b in bays])
        out[f"{key}_p1"] = np.vstack([getattr(b, f"{key}_p1") for b in bays])
        out[f"{key}_radius"] = np.concatenate([getattr(b, f"{key}_radius") for b in bays])
    out["branch_kind"] = np.concatenate([b.branch_kind for b in bays])
    w0, w1 = out["wire_p0"].copy(), out["wire_p1"].copy()
    k = 0
    for i, b in enumerate(bays):
        n = b.wire_p0.shape[0]
        w0[k : k + n, 0] = bay_x[i] if i > 0 else b.wire_p0[0, 0]
        w1[k : k + n, 0] = bay_x[i + 1] if i < len(bays) - 1 else b.wire_p1[0, 0]
        k += n
    out["wire_p0"], out["wire_p1"] = w0, w1
    offsets = np.cumsum([0] + [b.branch_p0.shape[0] for b in bays[:-1]])
    bay_of_branch = np.concatenate([np.full(b.branch_p0.shape[0], i) for i, b in enumerate(bays)])
    fruit: dict[str, list[Any]] = {k: [] for k in _ARRAYS_PER_FRUIT}
    clearance = bays[0].params.clearance_m
    seg_a = np.vstack([out["branch_p0"], out["wire_p0"], out["post_p0"]])
    seg_b = np.vstack([out["branch_p1"], out["wire_p1"], out["post_p1"]])
    seg_r = np.concatenate([out["branch_radius"], out["wire_radius"], out["post_radius"]])
    n_branch = out["branch_p0"].shape[0]
    seg_bay = np.concatenate([bay_of_branch, np.full(seg_a.shape[0] - n_branch, -1)])
    for i, b in enumerate(bays):
        for j in range(b.n_fruits):
            c, r = b.fruit_centre[j], float(b.fruit_radius[j])
            d = _point_segment_distance(c, seg_a, seg_b) - seg_r - r
            foreign = seg_bay != i  # this bay's own clearances were kept by orchard
            if np.any(d[foreign] < clearance):
                continue
            if fruit["fruit_centre"]:
                others = np.array(fruit["fruit_centre"])
                dc = np.linalg.norm(others - c, axis=1) - np.array(fruit["fruit_radius"]) - r
                if np.any(dc < -1e-9):
                    continue
            fruit["fruit_centre"].append(c)
            fruit["fruit_radius"].append(r)
            fruit["fruit_kind"].append(b.fruit_kind[j])
            fruit["fruit_branch"].append(int(b.fruit_branch[j] + offsets[i]))
            fruit["fruit_stem_top"].append(b.fruit_stem_top[j])
    out["fruit_centre"] = np.array(fruit["fruit_centre"], dtype=float).reshape(-1, 3)
    out["fruit_radius"] = np.array(fruit["fruit_radius"], dtype=float)
    out["fruit_kind"] = np.array(fruit["fruit_kind"])
    out["fruit_branch"] = np.array(fruit["fruit_branch"], dtype=np.int64)
    out["fruit_stem_top"] = np.array(fruit["fruit_stem_top"], dtype=float).reshape(-1, 3)
    for key in ("leaf_centre", "leaf_normal", "leaf_radius"):
        out[key] = np.concatenate([getattr(b, key) for b in bays])
    return out


def generate_row(params: RowParams | None = None, **overrides: Any) -> Row:
    """Generate a row of bays (see the module docs).

    Args:
        params: Parameters (default :class:`RowParams`); ``overrides`` replace fields, e.g.
            ``generate_row(seed=2, length_m=5.4)``.
        **overrides: :class:`RowParams` fields to replace.

    Returns:
        The row; the same parameters always give the same geometry.

    Raises:
        InvalidInputError: For invalid parameters (a bay's fruit count outside 30–120 names
            the fields to change).
    """
    if params is not None and not isinstance(params, RowParams):
        raise InvalidInputError(
            f"params must be a RowParams or None, got {type(params).__name__} {short(params)}"
        )
    base = params or RowParams()
    if overrides:
        unknown = set(overrides) - set(RowParams.__dataclass_fields__)
        if unknown:
            raise InvalidInputError(
                f"unknown row parameters {sorted(unknown)}; valid: "
                f"{sorted(RowParams.__dataclass_fields__)}"
            )
        base = replace(base, **overrides)
    n = base.n_bays
    bay_x = np.linspace(0.0, float(base.length_m), n + 1)
    bay_len = float(bay_x[1] - bay_x[0])
    n_fruits = int(round(base.fruit_per_m * bay_len))
    if not 30 <= n_fruits <= 120:
        raise InvalidInputError(
            f"fruit_per_m × bay length = {n_fruits} fruit per bay; it must be 30..120 (change "
            "fruit_per_m or bay_length_m)"
        )
    bays = []
    for k in range(n):
        posts = (float(bay_x[k]), float(bay_x[k + 1])) if k == n - 1 else (float(bay_x[k]),)
        bays.append(
            generate_orchard(
                **{
                    **base.orchard,
                    "seed": 1000 * base.seed + k,
                    "n_fruits": n_fruits,
                    "kind": base.kind,
                    "x_range_m": (float(bay_x[k]), float(bay_x[k + 1])),
                    "post_x_m": posts,
                }
            )
        )
    joined = _join(bays, bay_x)
    geometry = Orchard(
        params=replace(bays[0].params, x_range_m=(float(bay_x[0]), float(bay_x[-1]))), **joined
    )
    bay_x.flags.writeable = False
    return Row(params=base, geometry=geometry, bay_x_m=bay_x)
