"""Plain-array canopy geometry (fruit spheres, branch segments, leaf discs) and a seeded sampler.

The dictionary shape is the one the planner's orchard generator writes with
``Orchard.to_dict()`` (flat keys ``fruit_centre``, ``fruit_radius``, ``fruit_kind``,
``fruit_branch``, ``branch_p0``/``branch_p1``/``branch_radius``, ``leaf_centre``/
``leaf_normal``/``leaf_radius``, ``post_*`` and ``wire_*`` segments); :meth:`Canopy.from_dict`
accepts it (and nested ``fruits`` / ``branches`` / ``leaves`` groups) so perception never
imports the planner.
All coordinates are in one frame (the *arm* frame of the caller, z up by default), metres.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from perception.errors import PerceptionInputError

#: Names accepted for each array, first the nested (group, key) form, then flat aliases.
_ALIASES: dict[str, tuple[tuple[str, str], ...]] = {
    "fruit_centres": (("fruits", "centres"), ("fruits", "centre"), ("fruits", "center")),
    "fruit_radii": (("fruits", "radii"), ("fruits", "radius"), ("fruits", "radius_m")),
    "fruit_branch": (("fruits", "branch"), ("fruits", "branch_index"), ("fruits", "branch_id")),
    "fruit_colours": (("fruits", "colours"), ("fruits", "colour"), ("fruits", "rgb")),
    "branch_p0": (("branches", "p0"), ("branches", "start")),
    "branch_p1": (("branches", "p1"), ("branches", "end")),
    "branch_radii": (("branches", "radii"), ("branches", "radius"), ("branches", "radius_m")),
    "leaf_centres": (("leaves", "centres"), ("leaves", "centre"), ("leaves", "center")),
    "leaf_normals": (("leaves", "normals"), ("leaves", "normal")),
    "leaf_radii": (("leaves", "radii"), ("leaves", "radius"), ("leaves", "radius_m")),
}
_FLAT_EXTRA = {
    "fruit_centres": ("fruit_centre", "fruit_centers"),
    "fruit_radii": ("fruit_radius", "fruit_radius_m"),
    "branch_radii": ("branch_radius", "branch_radius_m"),
    "leaf_centres": ("leaf_centre", "leaf_centers"),
    "leaf_normals": ("leaf_normal",),
    "leaf_radii": ("leaf_radius",),
}


def _lookup(d: Mapping[str, Any], name: str) -> Any:
    if name in d:
        return d[name]
    for alias in _FLAT_EXTRA.get(name, ()):
        if alias in d:
            return d[alias]
    for group, key in _ALIASES[name]:
        g = d.get(group)
        if isinstance(g, Mapping) and key in g:
            return g[key]
    return None


def _arr(x: Any, shape_tail: tuple[int, ...], name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.size == 0:
        return np.zeros((0, *shape_tail))
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        raise PerceptionInputError(
            f"canopy array {name!r} must have shape (n, {', '.join(map(str, shape_tail))})"
            f"[:ndim], got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise PerceptionInputError(f"canopy array {name!r} contains NaN or inf")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Canopy:
    """Canopy geometry as plain arrays, one frame (z up by default), metres.

    Attributes:
        fruit_centres: (n, 3) fruit sphere centres, m.
        fruit_radii: (n,) fruit radii, m.
        branch_p0: (m, 3) branch segment start points, m.
        branch_p1: (m, 3) branch segment end points, m.
        branch_radii: (m,) branch radii, m.
        leaf_centres: (k, 3) leaf disc centres, m.
        leaf_normals: (k, 3) leaf disc unit normals.
        leaf_radii: (k,) leaf disc radii, m.
        fruit_branch: (n,) index of the branch each fruit hangs from (-1 unknown).
        fruit_colours: (n, 3) base RGB colour per fruit in [0, 255], or None (renderer picks
            by ``fruit_kind``).
        fruit_kind: (n,) ``"apple"`` / ``"pear"`` per fruit (``""`` unknown).
        structure_p0: (s, 3) post and wire segment starts, m (rendered as grey steel).
        structure_p1: (s, 3) post and wire segment ends, m.
        structure_radii: (s,) post and wire radii, m.
    """

    fruit_centres: np.ndarray
    fruit_radii: np.ndarray
    branch_p0: np.ndarray
    branch_p1: np.ndarray
    branch_radii: np.ndarray
    leaf_centres: np.ndarray
    leaf_normals: np.ndarray
    leaf_radii: np.ndarray
    fruit_branch: np.ndarray
    fruit_colours: np.ndarray | None = None
    fruit_kind: tuple[str, ...] = ()
    structure_p0: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    structure_p1: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    structure_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_fruits(self) -> int:
        """Number of fruits."""
        return int(self.fruit_radii.shape[0])

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Canopy:
        """Build a canopy from a plain dictionary (e.g. ``Orchard.to_dict()``).

        Accepted keys: nested groups ``fruits`` (``centres``/``centre``, ``radii``/``radius``,
        optional ``branch``, ``colours``), ``branches`` (``p0``, ``p1``, ``radii``/``radius``),
        ``leaves`` (``centres``/``centre``, ``normals``/``normal``, ``radii``/``radius``), or the
        flat names of this class's attributes. Missing groups are empty.

        Raises:
            PerceptionInputError: Inconsistent lengths, wrong shapes or non-finite values.
        """
        if isinstance(d, Canopy):
            return d

        def get(name: str, tail: tuple[int, ...]) -> np.ndarray:
            v = _lookup(d, name)
            return _arr([] if v is None else v, tail, name)

        fc, fr = get("fruit_centres", (3,)), get("fruit_radii", ())
        b0, b1, br = get("branch_p0", (3,)), get("branch_p1", (3,)), get("branch_radii", ())
        lc, ln, lr = get("leaf_centres", (3,)), get("leaf_normals", (3,)), get("leaf_radii", ())
        for names, arrs in (
            ("fruit centres/radii", (fc, fr)),
            ("branch p0/p1/radii", (b0, b1, br)),
            ("leaf centres/normals/radii", (lc, ln, lr)),
        ):
            if len({a.shape[0] for a in arrs}) != 1:
                raise PerceptionInputError(
                    f"canopy {names} have different lengths {[a.shape[0] for a in arrs]}"
                )
        if np.any(fr <= 0) or np.any(br <= 0) or np.any(lr <= 0):
            raise PerceptionInputError("canopy radii must all be > 0 m")
        if ln.shape[0]:
            nn = np.linalg.norm(ln, axis=1)
            if np.any(nn < 1e-9):
                raise PerceptionInputError("canopy leaf normals must be non-zero vectors")
            ln = ln / nn[:, None]
            ln.setflags(write=False)
        fb_raw = _lookup(d, "fruit_branch")
        fb = np.full(fc.shape[0], -1, dtype=np.int64)
        if fb_raw is not None:
            fb = np.asarray(fb_raw, dtype=np.int64).reshape(-1)
            if fb.shape[0] != fc.shape[0]:
                raise PerceptionInputError("canopy fruit branch indices must match the fruit count")
        col_raw = _lookup(d, "fruit_colours")
        col = None if col_raw is None else _arr(col_raw, (3,), "fruit_colours")
        if col is not None and col.shape[0] != fc.shape[0]:
            raise PerceptionInputError("canopy fruit colours must match the fruit count")
        kind_raw = d.get("fruit_kind")
        if kind_raw is None and isinstance(d.get("fruits"), Mapping):
            kind_raw = d["fruits"].get("kind")
        kinds: tuple[str, ...] = ()
        if kind_raw is not None:
            kinds = tuple(str(k) for k in np.asarray(kind_raw).reshape(-1))
            if len(kinds) != fc.shape[0]:
                raise PerceptionInputError("canopy fruit kinds must match the fruit count")
        s0, s1, sr = [], [], []
        for part in ("post", "wire"):
            if f"{part}_p0" in d:
                s0.append(_arr(d[f"{part}_p0"], (3,), f"{part}_p0"))
                s1.append(_arr(d[f"{part}_p1"], (3,), f"{part}_p1"))
                sr.append(_arr(d[f"{part}_radius"], (), f"{part}_radius"))
        st0 = np.concatenate(s0) if s0 else np.zeros((0, 3))
        st1 = np.concatenate(s1) if s1 else np.zeros((0, 3))
        str_ = np.concatenate(sr) if sr else np.zeros(0)
        if not st0.shape[0] == st1.shape[0] == str_.shape[0]:
            raise PerceptionInputError("post/wire p0, p1 and radius arrays differ in length")
        return cls(fc, fr, b0, b1, br, lc, ln, lr, fb, col, kinds, st0, st1, str_)

    def to_dict(self) -> dict[str, np.ndarray]:
        """Return the flat plain-dict form (``Orchard.to_dict()`` key names)."""
        out: dict[str, np.ndarray] = {
            "fruit_centre": self.fruit_centres,
            "fruit_radius": self.fruit_radii,
            "fruit_branch": self.fruit_branch,
            "branch_p0": self.branch_p0,
            "branch_p1": self.branch_p1,
            "branch_radius": self.branch_radii,
            "leaf_centre": self.leaf_centres,
            "leaf_normal": self.leaf_normals,
            "leaf_radius": self.leaf_radii,
        }
        if self.fruit_kind:
            out["fruit_kind"] = np.array(self.fruit_kind)
        if self.fruit_colours is not None:
            out["fruit_colours"] = self.fruit_colours
        if self.structure_radii.shape[0]:
            out["wire_p0"] = self.structure_p0
            out["wire_p1"] = self.structure_p1
            out["wire_radius"] = self.structure_radii
        return out


#: Base colours (RGB) of the two varieties of the reference paper.
APPLE_RGB = ((200, 30, 30), (170, 20, 35), (215, 70, 40), (150, 25, 25))
PEAR_RGB = ((205, 160, 75), (190, 140, 60), (215, 175, 95), (175, 130, 55))


def sample_canopy(
    seed: int,
    *,
    x_range_m: tuple[float, float] = (-0.55, 0.55),
    y_range_m: tuple[float, float] = (0.45, 1.1),
    z_range_m: tuple[float, float] = (1.55, 1.85),
    n_branches: int = 6,
    fruits_per_branch: tuple[int, int] = (2, 6),
    leaves_per_m: float = 120.0,
    variety: str | None = None,
) -> Canopy:
    """Sample a V-trellis canopy patch above the robot (world/arm frame, z up, metres).

    Branches run roughly along x at heights in ``z_range_m``; fruits (radius 35–55 mm) hang
    below them on short stems without overlapping; leaf discs (radius 25–50 mm) cluster around
    the branches with random orientations, occluding some fruits.

    Args:
        seed: Random seed (deterministic output).
        x_range_m: Extent of the branches along the alley, m.
        y_range_m: Extent towards the trellis, m.
        z_range_m: Branch heights, m.
        n_branches: Number of lateral branches.
        fruits_per_branch: Inclusive range of fruits per branch.
        leaves_per_m: Leaf density along a branch, leaves per metre.
        variety: ``"apple"``, ``"pear"`` or None (chosen at random).

    Returns:
        The sampled :class:`Canopy` (with per-fruit base colours and branch indices).
    """
    rng = np.random.default_rng(seed)
    if variety is None:
        variety = "apple" if rng.random() < 0.5 else "pear"
    if variety not in ("apple", "pear"):
        raise PerceptionInputError(f"variety must be 'apple' or 'pear', got {variety!r}")
    palette = np.array(APPLE_RGB if variety == "apple" else PEAR_RGB, dtype=np.float64)
    b0, b1, br = [], [], []
    fc: list[np.ndarray] = []
    fr: list[float] = []
    fb: list[int] = []
    lc, ln, lr = [], [], []
    ys = np.linspace(*y_range_m, n_branches) + rng.uniform(-0.04, 0.04, n_branches)
    for b in range(n_branches):
        y = ys[b]
        z = rng.uniform(*z_range_m)
        xa = rng.uniform(x_range_m[0], x_range_m[0] + 0.15)
        xb = rng.uniform(x_range_m[1] - 0.15, x_range_m[1])
        p0 = np.array([xa, y + rng.uniform(-0.05, 0.05), z + rng.uniform(-0.05, 0.05)])
        p1 = np.array([xb, y + rng.uniform(-0.05, 0.05), z + rng.uniform(-0.05, 0.05)])
        b0.append(p0)
        b1.append(p1)
        br.append(rng.uniform(0.008, 0.018))
        length = float(np.linalg.norm(p1 - p0))
        n_f = int(rng.integers(fruits_per_branch[0], fruits_per_branch[1] + 1))
        for _ in range(n_f):
            for _attempt in range(30):
                s = rng.uniform(0.05, 0.95)
                r = rng.uniform(0.035, 0.055)
                c = p0 + s * (p1 - p0)
                c = c + np.array(
                    [rng.uniform(-0.02, 0.02), rng.uniform(-0.04, 0.04), -(r + br[-1] + 0.02)]
                )
                c[2] -= rng.uniform(0.0, 0.06)
                if all(
                    np.linalg.norm(c - q) > r + rq + 0.004 for q, rq in zip(fc, fr, strict=True)
                ):
                    fc.append(c)
                    fr.append(r)
                    fb.append(b)
                    break
        n_l = int(rng.poisson(leaves_per_m * length))
        for _ in range(n_l):
            s = rng.uniform(0.0, 1.0)
            c = p0 + s * (p1 - p0) + rng.normal(0.0, [0.03, 0.07, 0.05])
            nrm = rng.normal(size=3)
            nrm[2] += 1.0  # leaves tend to face up
            lc.append(c)
            ln.append(nrm / np.linalg.norm(nrm))
            lr.append(rng.uniform(0.025, 0.05))
    n = len(fc)
    cols = palette[rng.integers(0, len(palette), n)] + rng.normal(0.0, 12.0, (n, 3))
    return Canopy.from_dict(
        {
            "fruit_centres": np.array(fc).reshape(-1, 3),
            "fruit_radii": np.array(fr),
            "fruit_branch": np.array(fb, dtype=np.int64),
            "fruit_colours": np.clip(cols, 0, 255).reshape(-1, 3),
            "fruit_kind": np.array([variety] * n),
            "branch_p0": np.array(b0).reshape(-1, 3),
            "branch_p1": np.array(b1).reshape(-1, 3),
            "branch_radii": np.array(br),
            "leaf_centres": np.array(lc).reshape(-1, 3),
            "leaf_normals": np.array(ln).reshape(-1, 3),
            "leaf_radii": np.array(lr),
        }
    )
