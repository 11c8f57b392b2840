"""Seeded generator of one robot stop in a joint V-shaped trellis row, as plain numpy geometry.

Frame: ``world`` (z up, x along the alley, y towards the trellis, robot body at the origin).
The trellis arm on the robot's side of the row is a canopy plane leaning towards the alley:
its depth is ``y = canopy_y_m[0]`` at ``band_z_m[0]`` and ``canopy_y_m[1]`` at ``band_z_m[1]``
(higher is closer to the robot, as in a V). On that plane stand

* **posts** (inclined steel posts, behind the canopy), **wires** (horizontal, along x, just
  behind each lateral);
* **branches**: one trunk and one scaffold per tree (trees every ``tree_spacing_m``, rising in
  the canopy plane), horizontal **laterals** trained along the wires (a polyline of segments),
  and short fruiting **spurs** growing from the laterals towards the alley;
* **fruits** hanging straight down from a branch: the fruit top is a stem
  (``stem_m`` long) below the branch surface. Some fruits form clusters that touch exactly
  (centre distance = sum of radii), some hang within a few millimetres of a scaffold;
  otherwise every fruit keeps ``clearance_m`` from every fruit and segment it does not hang
  from. Centres lie in the height band ``band_z_m``;
* **leaves**: discs near the branches, for rendering only (never obstacles).

Everything is a function of :class:`OrchardParams` (including ``seed``), so a seed fixes
the stop. Segments are ``(p0, p1, radius)``; :meth:`Orchard.to_scene` turns them into
capsules (default; a capsule holds the cylinder) or cylinders.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from harvest_plan._validation import as_array, as_choice, as_float, as_int, short
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.scene.scene import Capsule, Cylinder, Primitive, Scene, Sphere

__all__ = ["FRUIT_RADIUS_M", "GENERATOR_VERSION", "Orchard", "OrchardParams", "generate_orchard"]

logger = logging.getLogger(__name__)

FRUIT_RADIUS_M: dict[str, tuple[float, float]] = {"pear": (0.04, 0.05), "apple": (0.035, 0.045)}
"""Uniform radius range per fruit kind, m."""

BRANCH_KINDS = ("trunk", "scaffold", "lateral", "spur")

GENERATOR_VERSION = 2
"""Bumped whenever the same parameters start to give different geometry (cache keys use it)."""

MIN_FRUITS, MAX_FRUITS = 30, 120
"""Accepted range of ``n_fruits``."""

MAX_X_RANGE_M = 200.0
"""Longest ``x_range_m`` span, m (a whole row of :mod:`harvest_plan.scene.row` at most)."""

MAX_ABS_X_M = 1.0e4
"""Largest ``|x|`` of ``x_range_m`` and ``post_x_m``, m."""

MIN_BAND_Z_M, MAX_BAND_Z_M = 0.2, 5.0
"""``band_z_m`` must start above the first and end at most at the second, m."""

MAX_CANOPY_Y_M = 5.0
"""Deepest canopy plane (``canopy_y_m``), m; both values must also be > 0."""

MAX_LATERALS = 20
"""Most laterals (``n_laterals``)."""

MAX_TREE_SPACING_M = 10.0
"""Largest ``tree_spacing_m``, m (it must also be > 0.2 m)."""

MAX_POSTS = 1000
"""Most posts (``post_x_m``)."""

MAX_SPURS_PER_M = 30.0
"""Most spurs per metre of lateral (``spurs_per_m``)."""

MAX_SPURS = 5_000
"""Most spurs in one stop (``spurs_per_m`` × x span × ``n_laterals``): bounds the work."""

MAX_STEM_M = 0.2
"""Longest stem (``stem_m``), m."""

MAX_CLEARANCE_M = 0.2
"""Largest ``clearance_m``, m."""

MAX_LEAVES = 20_000
"""Most leaf discs (``n_leaves``)."""


@dataclass(frozen=True)
class OrchardParams:
    """Parameters of one trellis stop (metres, radians; ``world`` frame).

    Attributes:
        seed: Seed of every random choice.
        n_fruits: Number of fruits (30–120).
        kind: ``"pear"``, ``"apple"`` or ``"mixed"`` (each fruit drawn 50/50).
        x_range_m: Extent of the stop along the alley (x), m; default ``±max(1, n_fruits / 75)``
            (about 38 fruits per metre of row at most).
        band_z_m: Height band of fruit centres (low, high), m.
        canopy_y_m: Canopy-plane depth at the band's low and high end, m.
        n_laterals: Number of horizontal laterals (and wires) in the band.
        tree_spacing_m: Distance between trees along x, m.
        post_x_m: x positions of the posts, m.
        cluster_fraction: Probability that a fruit is placed touching an earlier one.
        near_branch_fraction: Probability that a fruit hangs a few mm beside a scaffold.
        spur_fraction: Probability that a fruit hangs from a spur rather than a lateral.
        spurs_per_m: Fruiting spurs per metre of lateral.
        stem_m: Stem length range (fruit top to branch surface), m.
        clearance_m: Minimum gap to fruits and segments a fruit does not touch by design, m.
        n_leaves: Number of leaf discs.

    Every field is checked on construction (type, finiteness, range; the module's ``MAX_*``
    constants bound the work); a bad one raises :class:`InvalidInputError` naming it.
    """

    seed: int = 0
    n_fruits: int = 60
    kind: Literal["pear", "apple", "mixed"] = "pear"
    x_range_m: tuple[float, float] | None = None
    band_z_m: tuple[float, float] = (0.6, 1.9)
    canopy_y_m: tuple[float, float] = (0.9, 0.55)
    n_laterals: int = 4
    tree_spacing_m: float = 0.9
    post_x_m: tuple[float, ...] = (-1.2, 1.2)
    cluster_fraction: float = 0.3
    near_branch_fraction: float = 0.1
    spur_fraction: float = 0.5
    spurs_per_m: float = 6.0
    stem_m: tuple[float, float] = (0.005, 0.03)
    clearance_m: float = 0.003
    n_leaves: int = 300

    @property
    def x_extent_m(self) -> tuple[float, float]:
        """``x_range_m``, or its default for ``n_fruits`` when unset, m."""
        if self.x_range_m is not None:
            return (float(self.x_range_m[0]), float(self.x_range_m[1]))
        half = max(1.0, self.n_fruits / 75.0)
        return (-half, half)

    @property
    def n_spurs(self) -> int:
        """Spurs the generator grows: ``spurs_per_m`` × the x span × ``n_laterals``, rounded."""
        x0, x1 = self.x_extent_m
        return int(round(self.spurs_per_m * (x1 - x0) * self.n_laterals))

    def __post_init__(self) -> None:
        as_int("seed", self.seed, low=0)
        as_int("n_fruits", self.n_fruits, low=MIN_FRUITS, high=MAX_FRUITS)
        as_choice("kind", self.kind, ("pear", "apple", "mixed"))
        if self.x_range_m is not None:
            _as_pair("x_range_m", self.x_range_m, -MAX_ABS_X_M, MAX_ABS_X_M, ordered=True)
            lo, hi = self.x_extent_m
            if hi - lo > MAX_X_RANGE_M:
                raise InvalidInputError(
                    f"x_range_m must span at most {MAX_X_RANGE_M} m, got {hi - lo} m"
                )
        z0, _ = _as_pair("band_z_m", self.band_z_m, 0.0, MAX_BAND_Z_M, ordered=True)
        if z0 <= MIN_BAND_Z_M:
            raise InvalidInputError(f"band_z_m must start above {MIN_BAND_Z_M} m, got {z0}")
        if min(_as_pair("canopy_y_m", self.canopy_y_m, 0.0, MAX_CANOPY_Y_M)) == 0.0:
            raise InvalidInputError("canopy_y_m must be > 0 (the canopy in front of the robot)")
        as_int("n_laterals", self.n_laterals, low=2, high=MAX_LATERALS)
        as_float(
            "tree_spacing_m", self.tree_spacing_m, low=0.2, low_open=True, high=MAX_TREE_SPACING_M
        )
        posts = as_array("post_x_m", self.post_x_m, (None,))
        if not 1 <= posts.size <= MAX_POSTS or np.any(np.abs(posts) > MAX_ABS_X_M):
            raise InvalidInputError(
                f"post_x_m must hold 1..{MAX_POSTS} x positions within ±{MAX_ABS_X_M} m, "
                f"got {short(self.post_x_m)}"
            )
        for name in ("cluster_fraction", "near_branch_fraction", "spur_fraction"):
            as_float(name, getattr(self, name), low=0.0, high=1.0)
        as_float("spurs_per_m", self.spurs_per_m, low=0.0, high=MAX_SPURS_PER_M)
        _as_pair("stem_m", self.stem_m, 0.0, MAX_STEM_M, ordered=True)
        as_float("clearance_m", self.clearance_m, low=0.0, high=MAX_CLEARANCE_M)
        as_int("n_leaves", self.n_leaves, low=0, high=MAX_LEAVES)


def _as_pair(
    name: str, value: Any, low: float, high: float, *, ordered: bool = False
) -> tuple[float, float]:
    """``value`` as two finite numbers in ``[low, high]`` (``ordered``: first < second)."""
    lo, hi = (float(v) for v in as_array(name, value, (2,)))
    for v in (lo, hi):
        if not low <= v <= high:
            raise InvalidInputError(f"{name} values must be in [{low}, {high}], got {short(value)}")
    if ordered and not lo < hi:
        raise InvalidInputError(f"{name} must be (low, high) with low < high, got {short(value)}")
    return lo, hi


@dataclass(frozen=True, eq=False)
class Orchard:
    """Geometry of one stop, all in ``world`` (m). Arrays are read-only.

    Attributes:
        params: The parameters that generated it.
        post_p0, post_p1: (P, 3) post axis end points; ``post_radius`` (P,).
        wire_p0, wire_p1: (W, 3) wire end points; ``wire_radius`` (W,).
        branch_p0, branch_p1: (B, 3) branch segment end points; ``branch_radius`` (B,);
            ``branch_kind`` (B,) one of trunk, scaffold, lateral, spur.
        fruit_centre: (F, 3) centres; ``fruit_radius`` (F,); ``fruit_kind`` (F,) pear/apple;
            ``fruit_branch`` (F,) index of the branch segment it hangs from;
            ``fruit_stem_top`` (F, 3) where the stem meets the branch surface.
        leaf_centre: (L, 3) disc centres; ``leaf_normal`` (L, 3) unit; ``leaf_radius`` (L,).
    """

    params: OrchardParams
    post_p0: np.ndarray
    post_p1: np.ndarray
    post_radius: np.ndarray
    wire_p0: np.ndarray
    wire_p1: np.ndarray
    wire_radius: np.ndarray
    branch_p0: np.ndarray
    branch_p1: np.ndarray
    branch_radius: np.ndarray
    branch_kind: np.ndarray
    fruit_centre: np.ndarray
    fruit_radius: np.ndarray
    fruit_kind: np.ndarray
    fruit_branch: np.ndarray
    fruit_stem_top: np.ndarray
    leaf_centre: np.ndarray
    leaf_normal: np.ndarray
    leaf_radius: np.ndarray

    def __post_init__(self) -> None:
        for value in self.__dict__.values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    @property
    def n_fruits(self) -> int:
        """Number of fruits."""
        return int(self.fruit_radius.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """Plain ``{name: numpy array}`` copy (for the perception renderer; no harvest_plan types).

        Keys are the attribute names above plus ``seed`` (int) and ``kind`` (str).
        """
        out: dict[str, Any] = {
            name: np.array(value)
            for name, value in vars(self).items()
            if isinstance(value, np.ndarray)
        }
        out["seed"] = self.params.seed
        out["kind"] = self.params.kind
        return out

    def to_scene(
        self,
        segment_shape: Literal["capsule", "cylinder"] = "capsule",
        include: tuple[str, ...] = ("posts", "wires", "branches", "fruits"),
    ) -> Scene:
        """Planning scene: fruits as spheres ``fruit_<i>``; posts, wires, branches as segments.

        Args:
            segment_shape: ``"capsule"`` (default: conservative, round ends join smoothly, and
                capsule checks are exact and cheap) or ``"cylinder"`` (MoveIt-compatible).
            include: Which parts to add, any of posts, wires, branches, fruits.

        Returns:
            Objects named ``post_<i>``, ``wire_<i>``, ``branch_<i>``, ``fruit_<i>`` (i = the
            index into this orchard's arrays), nothing allowed.
        """
        unknown = set(include) - {"posts", "wires", "branches", "fruits"}
        if unknown or segment_shape not in ("capsule", "cylinder"):
            raise InvalidInputError(
                f"include must be from posts/wires/branches/fruits (got {sorted(unknown)}) and "
                f"segment_shape 'capsule' or 'cylinder' (got {segment_shape!r})"
            )
        make = Capsule.between if segment_shape == "capsule" else Cylinder.between
        objects: list[Primitive] = []
        for part, key, p0s, p1s, radii in (
            ("post", "posts", self.post_p0, self.post_p1, self.post_radius),
            ("wire", "wires", self.wire_p0, self.wire_p1, self.wire_radius),
            ("branch", "branches", self.branch_p0, self.branch_p1, self.branch_radius),
        ):
            if key in include:
                objects += [
                    make(f"{part}_{i}", a, b, r)
                    for i, (a, b, r) in enumerate(zip(p0s, p1s, radii, strict=True))
                ]
        if "fruits" in include:
            objects += [
                Sphere.at(f"fruit_{i}", c, r)
                for i, (c, r) in enumerate(zip(self.fruit_centre, self.fruit_radius, strict=True))
            ]
        return Scene(tuple(objects))


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from point ``p`` (3,) to each segment ``a[i]``–``b[i]`` ((n, 3)), m."""
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(dd, 1e-18), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * d - p, axis=1)


class _Builder:
    """Stateful helper of :func:`generate_orchard` (one instance per call)."""

    def __init__(self, params: OrchardParams) -> None:
        self.p = params
        self.rng = np.random.default_rng(params.seed)
        (z0, z1), (y0, y1) = params.band_z_m, params.canopy_y_m
        self.slope = (y1 - y0) / (z1 - z0)  # dy/dz of the canopy plane
        self.y_at = lambda z: y0 + (z - z0) * self.slope
        self.seg: dict[str, list[Any]] = {k: [] for k in ("p0", "p1", "r", "kind")}

    def add_branch(self, a: np.ndarray, b: np.ndarray, r: float, kind: str) -> None:
        self.seg["p0"].append(a)
        self.seg["p1"].append(b)
        self.seg["r"].append(r)
        self.seg["kind"].append(kind)

    def structure(self) -> dict[str, np.ndarray]:
        p, rng = self.p, self.rng
        (x0, x1), (z0, z1) = p.x_extent_m, p.band_z_m
        hang = 0.09  # typical branch-to-centre drop, m
        self.lateral_z = np.linspace(z0 + hang, z1 + hang - 0.02, p.n_laterals)
        xs = np.arange(
            x0 - rng.uniform(0, p.tree_spacing_m), x1 + p.tree_spacing_m, p.tree_spacing_m
        )
        self.tree_x = xs[(xs >= x0 - 0.1) & (xs <= x1 + 0.1)]
        z_low, z_top = self.lateral_z[0], self.lateral_z[-1]
        for x in self.tree_x:
            ground = np.array([x, self.y_at(0.0), 0.0])
            low = np.array([x, self.y_at(z_low), z_low])
            top = np.array([x, self.y_at(z_top), z_top])
            self.add_branch(ground, low, float(rng.uniform(0.04, 0.055)), "trunk")
            self.add_branch(low, top, float(rng.uniform(0.025, 0.035)), "scaffold")
        wire_r = 0.0025
        wires0, wires1 = [], []
        for z in self.lateral_z:
            r = float(rng.uniform(0.012, 0.02))
            knots = np.linspace(x0, x1, 5)
            zk = z + rng.uniform(-0.015, 0.015, knots.size)
            y = self.y_at(z)
            pts = np.column_stack([knots, np.full(knots.size, y), zk])
            for a, b in zip(pts[:-1], pts[1:], strict=True):
                self.add_branch(a, b, r, "lateral")
            # The wire runs just behind the lateral (deeper in y), 2 mm clear of it.
            wy = y + r + wire_r + 0.002
            wires0.append([x0 - 0.3, wy, z])
            wires1.append([x1 + 0.3, wy, z])
        n_lat_seg = len(self.seg["r"])
        for _ in range(p.n_spurs):
            i = int(rng.choice([k for k in range(n_lat_seg) if self.seg["kind"][k] == "lateral"]))
            a, b = np.asarray(self.seg["p0"][i]), np.asarray(self.seg["p1"][i])
            start = a + rng.uniform(0.05, 0.95) * (b - a)
            d = np.array([rng.uniform(-0.3, 0.3), -1.0, rng.uniform(-0.3, 0.3)])
            end = start + rng.uniform(0.06, 0.15) * d / np.linalg.norm(d)
            self.add_branch(start, end, float(rng.uniform(0.006, 0.01)), "spur")
        post_r = 0.03
        post0, post1 = [], []
        for x in p.post_x_m:
            back = 0.05 + post_r  # behind the canopy plane
            post0.append([x, self.y_at(0.0) + back, 0.0])
            post1.append([x, self.y_at(z_top + 0.15) + back, z_top + 0.15])
        return {
            "post_p0": np.array(post0, dtype=float).reshape(-1, 3),
            "post_p1": np.array(post1, dtype=float).reshape(-1, 3),
            "post_radius": np.full(len(post0), post_r),
            "wire_p0": np.array(wires0, dtype=float),
            "wire_p1": np.array(wires1, dtype=float),
            "wire_radius": np.full(len(wires0), wire_r),
        }

    def fruits(self, obstacles: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        p, rng = self.p, self.rng
        a = np.array(self.seg["p0"])
        b = np.array(self.seg["p1"])
        r_seg = np.array(self.seg["r"])
        kinds = np.array(self.seg["kind"])
        seg_a = np.vstack([a, obstacles["wire_p0"], obstacles["post_p0"]])
        seg_b = np.vstack([b, obstacles["wire_p1"], obstacles["post_p1"]])
        seg_r = np.concatenate([r_seg, obstacles["wire_radius"], obstacles["post_radius"]])
        lateral = np.flatnonzero(kinds == "lateral")
        spur = np.flatnonzero(kinds == "spur")
        scaffold = np.flatnonzero(kinds == "scaffold")
        centres: list[np.ndarray] = []
        radii: list[float] = []
        fkind: list[str] = []
        fbranch: list[int] = []
        tops: list[np.ndarray] = []

        def hang(j: int, t: float, r: float, stem: float) -> tuple[np.ndarray, np.ndarray]:
            point = a[j] + t * (b[j] - a[j])
            # Straight below the axis, on the branch surface (deeper below an inclined axis).
            uz = (b[j] - a[j])[2] / np.linalg.norm(b[j] - a[j])
            top = point - np.array([0.0, 0.0, r_seg[j] / np.sqrt(1.0 - uz * uz)])
            return top - np.array([0.0, 0.0, stem + r]), top

        def ok(c: np.ndarray, r: float, j: int, touching: int = -1) -> bool:
            if not (
                p.band_z_m[0] <= c[2] <= p.band_z_m[1]
                and p.x_extent_m[0] <= c[0] <= p.x_extent_m[1]
            ):
                return False
            d = _point_segment_distance(c, seg_a, seg_b) - seg_r - r
            d[j] = np.inf  # hangs from it: the stem keeps it clear by construction
            if np.any(d < p.clearance_m):
                return False
            if centres:
                dc = np.linalg.norm(np.array(centres) - c, axis=1) - np.array(radii) - r
                if touching >= 0:
                    if dc[touching] < -1e-9:
                        return False
                    dc[touching] = np.inf
                if np.any(dc < p.clearance_m):
                    return False
            return True

        attempts = 0
        while len(centres) < p.n_fruits:
            attempts += 1
            if attempts > 200 * p.n_fruits:
                raise InvalidInputError(
                    f"could only place {len(centres)} of {p.n_fruits} fruits in this canopy; "
                    "lower n_fruits or widen x_range_m/band_z_m"
                )
            kind = p.kind if p.kind != "mixed" else str(rng.choice(["pear", "apple"]))
            r = float(rng.uniform(*FRUIT_RADIUS_M[kind]))
            stem = float(rng.uniform(*p.stem_m))
            u = rng.uniform()
            touching = -1
            if centres and u < p.cluster_fraction:
                touching = int(rng.integers(len(centres)))
                j = fbranch[touching]
                # Solve |c(t) - c_f| = r + r_f along the same straight segment (a quadratic in t).
                c_f = centres[touching]
                c0, _ = hang(j, 0.0, r, stem)
                dvec = b[j] - a[j]
                w = c0 - c_f
                qa, qb = dvec @ dvec, 2.0 * dvec @ w
                qc = w @ w - (r + radii[touching]) ** 2
                disc = qb * qb - 4.0 * qa * qc
                if disc < 0.0:
                    continue
                t = (-qb + rng.choice([-1.0, 1.0]) * np.sqrt(disc)) / (2.0 * qa)
                if not 0.05 <= t <= 0.95:
                    continue
            elif scaffold.size and u < p.cluster_fraction + p.near_branch_fraction:
                s = int(rng.choice(scaffold))
                j = int(rng.choice(lateral))
                if not min(a[j][0], b[j][0]) < a[s][0] < max(a[j][0], b[j][0]):
                    continue
                gap = r + r_seg[s] + p.clearance_m + rng.uniform(0.0, 0.015)
                x = a[s][0] + rng.choice([-1.0, 1.0]) * gap
                t = (x - a[j][0]) / (b[j][0] - a[j][0])
                if not 0.0 <= t <= 1.0:
                    continue
            else:
                j = int(
                    rng.choice(spur if spur.size and rng.uniform() < p.spur_fraction else lateral)
                )
                t = float(rng.uniform(0.3, 0.95) if kinds[j] == "spur" else rng.uniform(0.02, 0.98))
            c, top = hang(j, float(t), r, stem)
            if ok(c, r, j, touching):
                centres.append(c)
                radii.append(r)
                fkind.append(kind)
                fbranch.append(j)
                tops.append(top)
        logger.debug("placed %d fruits in %d attempts", len(centres), attempts)
        return {
            "fruit_centre": np.array(centres),
            "fruit_radius": np.array(radii),
            "fruit_kind": np.array(fkind),
            "fruit_branch": np.array(fbranch, dtype=np.int64),
            "fruit_stem_top": np.array(tops),
        }

    def leaves(self, fruit: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        rng = self.rng
        a, b = np.array(self.seg["p0"]), np.array(self.seg["p1"])
        kinds = np.array(self.seg["kind"])
        carriers = np.flatnonzero((kinds == "lateral") | (kinds == "spur"))
        centres: list[np.ndarray] = []
        normals: list[np.ndarray] = []
        while len(centres) < self.p.n_leaves:
            j = int(rng.choice(carriers))
            c = a[j] + rng.uniform() * (b[j] - a[j]) + rng.normal(0.0, 0.04, 3)
            inside = (
                np.linalg.norm(fruit["fruit_centre"] - c, axis=1) < fruit["fruit_radius"] + 0.005
            )
            if np.any(inside):
                continue
            n = rng.normal(0.0, 1.0, 3) + np.array([0.0, -0.5, 0.8])
            centres.append(c)
            normals.append(n / np.linalg.norm(n))
        return {
            "leaf_centre": np.array(centres, dtype=float).reshape(-1, 3),
            "leaf_normal": np.array(normals, dtype=float).reshape(-1, 3),
            "leaf_radius": rng.uniform(0.025, 0.045, len(centres)),
        }


def generate_orchard(params: OrchardParams | None = None, **overrides: Any) -> Orchard:
    """Generate one trellis stop.

    Args:
        params: Parameters (default :class:`OrchardParams`); ``overrides`` replace fields,
            e.g. ``generate_orchard(seed=3, n_fruits=40)``.
        **overrides: :class:`OrchardParams` fields to replace.

    Returns:
        The orchard; the same parameters always give the same geometry.

    Raises:
        InvalidInputError: For invalid parameters or a canopy too small for ``n_fruits``.
    """
    if params is not None and not isinstance(params, OrchardParams):
        raise InvalidInputError(
            f"params must be an OrchardParams or None, got {type(params).__name__} {short(params)}"
        )
    base = params or OrchardParams()
    if overrides:
        unknown = set(overrides) - set(OrchardParams.__dataclass_fields__)
        if unknown:
            raise InvalidInputError(
                f"unknown orchard parameters {sorted(unknown)}; valid: "
                f"{sorted(OrchardParams.__dataclass_fields__)}"
            )
        base = OrchardParams(**{**base.__dict__, **overrides})
    n_spurs = base.n_spurs
    if n_spurs > MAX_SPURS:
        raise InvalidInputError(
            f"spurs_per_m × x_range_m span × n_laterals = {n_spurs} spurs; at most {MAX_SPURS} "
            "(lower spurs_per_m or n_laterals, or narrow x_range_m)"
        )
    builder = _Builder(base)
    structure = builder.structure()
    fruit = builder.fruits(structure)
    leaves = builder.leaves(fruit)
    seg = builder.seg
    return Orchard(
        params=base,
        branch_p0=np.array(seg["p0"], dtype=float),
        branch_p1=np.array(seg["p1"], dtype=float),
        branch_radius=np.array(seg["r"], dtype=float),
        branch_kind=np.array(seg["kind"]),
        **structure,
        **fruit,
        **leaves,
    )
