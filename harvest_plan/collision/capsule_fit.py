"""Geometry of the conservative capsule fit: mesh access, triangle clipping, capsule fitting.

Used by :mod:`harvest_plan.collision.capsules`. For one link:

1. start from one piece holding all of the link's triangles (Coal BVH vertices, already
   scaled, in the link frame);
2. cut it into ``k`` pieces, two ways, keeping the one whose capsules' union is smaller:
   greedily (``k - 1`` times cut the piece whose best planar cut — 3 principal axes × 5
   positions — saves the most capsule volume) and as ``k`` slabs along the principal axis
   (cut positions searched jointly on a grid); cuts clip the convex polygons exactly
   (Sutherland–Hodgman), so a piece is always a set of convex polygons;
3. give each piece its smallest-volume capsule: the axis direction and position are
   optimised with Nelder–Mead from the piece's principal axis and, for a fixed axis, the
   radius/segment trade-off is solved on a radius grid (the segment then follows exactly);
4. verify every polygon corner inside, then add the margin.

A capsule is convex, so holding the corners of a convex polygon holds the polygon; every
point of every triangle lies in some piece's polygon, so the link's capsules hold every
triangle (and the solid they enclose).
"""

from __future__ import annotations

import itertools

import coal
import numpy as np

from harvest_plan.exceptions import RobotModelError
from harvest_plan.robot.mesh_arrays import bvh_arrays
from harvest_plan.robot.robot import Robot

__all__ = ["fit_link_capsules", "link_mesh_points", "mesh_vertex_bytes"]

_R_GRID = 1.0 + np.concatenate([np.linspace(0.0, 0.3, 31), np.linspace(0.32, 2.0, 43)])
_CUT_FRACTIONS = (0.2, 0.35, 0.5, 0.65, 0.8)
_SLAB_GRID = np.linspace(0.05, 0.95, 13)

_Piece = tuple[np.ndarray, np.ndarray]  # (polygons (m, V, 3) padded, corner counts (m,))


def T_link_geometry(robot: Robot, index: int) -> np.ndarray:
    """(4, 4) pose of collision geometry ``index`` in its link (body) frame."""
    go = robot.collision_model.geometryObjects[index]
    frame = robot.model.frames[go.parentFrame]
    return np.asarray((frame.placement.inverse() * go.placement).homogeneous)


def link_mesh_points(robot: Robot) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Mesh vertices and triangles of every link that has mesh collision geometry.

    Returns:
        ``{link name: (vertices (n, 3) in the link frame, m; triangles (t, 3) int)}``,
        several meshes of one link concatenated.
    """
    out: dict[str, tuple[list[np.ndarray], list[np.ndarray], int]] = {}
    for i, go in enumerate(robot.collision_model.geometryObjects):
        g = go.geometry
        if not isinstance(g, coal.BVHModelBase):
            continue
        v, tris = bvh_arrays(g)
        T = T_link_geometry(robot, i)
        link = robot.link_of_geometry(i)
        verts, faces, n = out.get(link, ([], [], 0))
        verts.append(v @ T[:3, :3].T + T[:3, 3])
        faces.append(tris + n)
        out[link] = (verts, faces, n + len(v))
    return {k: (np.vstack(v), np.vstack(f)) for k, (v, f, _) in out.items()}


def mesh_vertex_bytes(robot: Robot) -> bytes:
    """The raw vertex data of every mesh (part of the capsule cache key)."""
    chunks = []
    for go in robot.collision_model.geometryObjects:
        g = go.geometry
        if isinstance(g, coal.BVHModelBase):
            chunks.append(
                np.ascontiguousarray(np.asarray(g.vertices(), dtype=np.float64)).tobytes()
            )
    return b"".join(chunks)


def _frame_from_axis(d: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose third column is the unit vector ``d``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, d)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(d, x), d])


def _capsule_for_line(
    points: np.ndarray, c: np.ndarray, d: np.ndarray
) -> tuple[float, float, float, float]:
    """Smallest-volume capsule around ``points`` with its axis on the line ``c + t d``.

    Returns:
        (volume m³, radius m, t0, t1): the segment runs from ``c + t0 d`` to ``c + t1 d``.
    """
    rel = points - c
    t = rel @ d
    rho2 = np.maximum(np.einsum("ij,ij->i", rel, rel) - t * t, 0.0)
    r = max(float(np.sqrt(rho2.max())), 1e-6) * _R_GRID
    reach = np.sqrt(np.maximum(r[:, None] ** 2 - rho2[None, :], 0.0))
    hi = np.max(t[None, :] - reach, axis=1)  # the segment must reach at least this far
    lo = np.min(t[None, :] + reach, axis=1)
    vol = np.pi * r**2 * np.maximum(hi - lo, 0.0) + 4.0 / 3.0 * np.pi * r**3
    k = int(np.argmin(vol))
    if hi[k] >= lo[k]:
        return float(vol[k]), float(r[k]), float(lo[k]), float(hi[k])
    mid = 0.5 * float(lo[k] + hi[k])  # a sphere: any point of [hi, lo] works
    return float(vol[k]), float(r[k]), mid, mid


def _hull(points: np.ndarray) -> np.ndarray:
    # scipy is imported where it is used: a robot whose fit is cached never pays its ~0.4 s
    # import (every CLI call would).
    from scipy.spatial import ConvexHull, QhullError

    if len(points) < 5:
        return points
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:  # flat or degenerate: keep every point
        return points


def fit_capsule(points: np.ndarray, refine: bool = True) -> tuple[float, np.ndarray, float, float]:
    """Smallest-volume capsule holding ``points`` (n, 3).

    Returns:
        (volume m³, T (4, 4) capsule pose with axis = local z, radius m, segment length m).
    """
    pts = _hull(points)
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    R0 = _frame_from_axis(vt[0] / np.linalg.norm(vt[0]))

    def line(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = R0 @ np.array([x[0], x[1], 1.0])
        return centre + R0[:, 0] * x[2] + R0[:, 1] * x[3], d / np.linalg.norm(d)

    def cost(x: np.ndarray) -> float:
        return _capsule_for_line(pts, *line(x))[0]

    x = np.zeros(4)
    if refine:
        from scipy.optimize import minimize

        scale = float(np.ptp(pts, axis=0).max())
        simplex = np.vstack([x, np.diag([0.2, 0.2, 0.1 * scale, 0.1 * scale])])
        res = minimize(
            cost,
            x,
            method="Nelder-Mead",
            options={"initial_simplex": simplex, "xatol": 1e-5, "fatol": 1e-10, "maxiter": 600},
        )
        if res.fun < cost(x):
            x = res.x
    c, d = line(x)
    vol, r, t0, t1 = _capsule_for_line(pts, c, d)
    T = np.eye(4)
    T[:3, :3] = _frame_from_axis(d)
    T[:3, 3] = c + 0.5 * (t0 + t1) * d
    return vol, T, r, t1 - t0


def clip_polygons(
    polys: np.ndarray, counts: np.ndarray, n: np.ndarray, c: float
) -> tuple[np.ndarray, np.ndarray]:
    """Clip convex polygons to the half-space ``n·x <= c`` (Sutherland–Hodgman, vectorised).

    Args:
        polys: (m, V, 3) corners in cyclic order, padded.
        counts: (m,) number of valid corners of each polygon.
        n: (3,) plane normal.
        c: Plane offset.

    Returns:
        (m', V + 1, 3) clipped polygons and their (m',) counts; empty ones dropped.
    """
    m, V, _ = polys.shape
    idx = np.arange(V)
    valid = idx[None, :] < counts[:, None]
    s = np.where(valid, polys @ n - c, 0.0)
    # Only the polygons the plane crosses need the clipping below: one wholly inside is kept as
    # it is (the same corners in the same order), one wholly outside is dropped.
    inside = np.all(~valid | (s <= 0.0), axis=1) & (counts > 0)
    outside = np.all(~valid | (s > 0.0), axis=1)
    crossed = ~(inside | outside)
    if crossed.all():
        out, cnt = _clip_crossed(polys, counts, s)
    else:
        out = np.zeros((m, V + 1, 3))
        cnt = np.zeros(m, dtype=np.int64)
        out[inside, :V] = polys[inside]
        cnt[inside] = counts[inside]
        if crossed.any():
            out[crossed], cnt[crossed] = _clip_crossed(polys[crossed], counts[crossed], s[crossed])
    keep = cnt > 0  # (a NaN offset counts as crossed and clips to nothing)
    return out[keep], cnt[keep]


def _clip_crossed(
    polys: np.ndarray, counts: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The Sutherland–Hodgman step of clip_polygons, given the corners' offsets ``s``.

    ``s`` is 0 on padding; every polygon is returned, an empty one with count 0.
    """
    m, V, _ = polys.shape
    idx = np.arange(V)
    valid = idx[None, :] < counts[:, None]
    nxt = (idx[None, :] + 1) % np.maximum(counts[:, None], 1)
    vn = np.take_along_axis(polys, nxt[..., None], axis=1)
    sn = np.take_along_axis(s, nxt, axis=1)
    inside = valid & (s <= 0.0)
    cross = valid & (((s < 0.0) & (sn > 0.0)) | ((s > 0.0) & (sn < 0.0)))
    t = np.where(cross, s / np.where(cross, s - sn, 1.0), 0.0)
    inter = polys + t[..., None] * (vn - polys)
    cand = np.stack([polys, inter], axis=2).reshape(m, 2 * V, 3)
    mask = np.stack([inside, cross], axis=2).reshape(m, 2 * V)
    order = np.argsort(~mask, axis=1, kind="stable")[:, : V + 1]
    out = np.take_along_axis(cand, order[..., None], axis=1)
    return out, np.minimum(mask.sum(axis=1), V + 1)


def _piece_points(piece: _Piece) -> np.ndarray:
    polys, counts = piece
    return polys[np.arange(polys.shape[1])[None, :] < counts[:, None]]


def _quick_volume(piece: _Piece) -> float:
    return fit_capsule(_piece_points(piece), refine=False)[0]


def _cuts(piece: _Piece) -> list[tuple[float, _Piece, _Piece]]:
    """Candidate cuts of a piece: (children's volume, left, right)."""
    pts = _piece_points(piece)
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    out = []
    for axis in vt:
        s = (pts - centre) @ axis
        lo, hi = float(s.min()), float(s.max())
        for f in _CUT_FRACTIONS:
            c = float(axis @ centre) + lo + f * (hi - lo)
            left = clip_polygons(*piece, axis, c)
            right = clip_polygons(*piece, -axis, -c)
            if len(left[0]) and len(right[0]):
                out.append((_quick_volume(left) + _quick_volume(right), left, right))
    return out


def _greedy_pieces(piece: _Piece, k: int) -> list[_Piece]:
    """Cut, k - 1 times, the piece whose best cut saves the most capsule volume."""
    pieces = [piece]
    volumes = [_quick_volume(piece)]
    while len(pieces) < k:
        best: tuple[float, int, _Piece, _Piece] | None = None
        for i, p in enumerate(pieces):
            for vol, left, right in _cuts(p):
                if best is None or volumes[i] - vol > best[0]:
                    best = (volumes[i] - vol, i, left, right)
        if best is None:
            break  # only degenerate pieces left
        _, i, left, right = best
        pieces[i : i + 1] = [left, right]
        volumes[i : i + 1] = [_quick_volume(left), _quick_volume(right)]
    return pieces


def _slab_pieces(piece: _Piece, k: int) -> list[_Piece]:
    """Slabs along the principal axis, the k - 1 cut positions searched jointly on a grid."""
    pts = _piece_points(piece)
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    axis = vt[0]
    s = (pts - centre) @ axis
    lo, hi = float(s.min()), float(s.max())
    base = float(axis @ centre)
    # Cut positions by index: 0 is lo, 1..len(_SLAB_GRID) the grid, the last hi. A slab between
    # two positions recurs in many combinations: each is clipped and fitted once.
    cuts = [lo, *[lo + f * (hi - lo) for f in _SLAB_GRID], hi]
    slab_of: dict[tuple[int, int], tuple[_Piece, float]] = {}
    below: dict[int, _Piece] = {}  # the piece below cut j, shared by every slab ending there

    def slab(i: int, j: int) -> tuple[_Piece, float]:
        if (i, j) not in slab_of:
            if j not in below:
                below[j] = clip_polygons(*piece, axis, base + cuts[j])
            p = clip_polygons(*below[j], -axis, -(base + cuts[i]))
            slab_of[i, j] = (p, _quick_volume(p) if len(p[0]) else np.inf)
        return slab_of[i, j]

    best: tuple[float, list[_Piece]] | None = None
    for inner in itertools.combinations(range(1, len(cuts) - 1), k - 1):
        ends = [0, *inner, len(cuts) - 1]
        slabs = [slab(i, j) for i, j in zip(ends[:-1], ends[1:], strict=True)]
        if any(len(p[0]) == 0 for p, _ in slabs):
            continue
        vol = sum(v for _, v in slabs)
        if best is None or vol < best[0]:
            best = (vol, [p for p, _ in slabs])
    return best[1] if best is not None else [piece]


def _union_volume(caps: list[tuple[np.ndarray, float, float]], pts: np.ndarray) -> float:
    """Monte-Carlo volume of a union of capsules (seeded, 20,000 samples in the padded box)."""
    rng = np.random.default_rng(0)
    r_max = max(r for _, r, _ in caps)
    lo, hi = pts.min(axis=0) - r_max, pts.max(axis=0) + r_max
    samples = rng.uniform(lo, hi, size=(20000, 3))
    inside = np.zeros(len(samples), dtype=bool)
    for T, r, length in caps:
        p0 = T[:3, 3] - 0.5 * length * T[:3, 2]
        seg = length * T[:3, 2]
        t = np.clip(((samples - p0) @ seg) / max(length * length, 1e-18), 0.0, 1.0)
        inside |= np.linalg.norm(p0 + t[:, None] * seg - samples, axis=1) <= r
    return float(inside.mean() * np.prod(hi - lo))


def fit_link_capsules(
    verts: np.ndarray, tris: np.ndarray, k: int, margin_m: float
) -> list[tuple[np.ndarray, float, float]]:
    """``k`` capsules holding every triangle of one link (module docstring).

    Two decompositions are fitted, greedy cuts and joint slabs along the principal axis; the
    one whose capsule union has the smaller volume wins.

    Args:
        verts: (n, 3) vertices in the link frame, m.
        tris: (t, 3) triangle vertex indices.
        k: Number of capsules.
        margin_m: Added to every radius, m.

    Returns:
        ``(T_link_capsule (4, 4), radius_m, length_m)`` per capsule.

    Raises:
        RobotModelError: If a fitted capsule misses a corner (a bug, never expected).
    """
    whole: _Piece = (verts[tris].copy(), np.full(len(tris), 3))
    options = [_greedy_pieces(whole, k)]
    if k > 1:
        options.append(_slab_pieces(whole, k))
    best: tuple[float, list[tuple[np.ndarray, float, float]]] | None = None
    for pieces in options:
        caps = []
        for piece in pieces:
            pts = _piece_points(piece)
            _, T, r, length = fit_capsule(pts)
            p0 = T[:3, 3] - 0.5 * length * T[:3, 2]
            seg = length * T[:3, 2]
            tt = np.clip(((pts - p0) @ seg) / max(length * length, 1e-18), 0.0, 1.0)
            worst = float(np.max(np.linalg.norm(p0 + tt[:, None] * seg - pts, axis=1)))
            if worst > r + 1e-9:
                raise RobotModelError(
                    f"capsule fit failed verification: a corner is {worst - r:.2e} m out"
                )
            caps.append((T, r, length))
        vol = _union_volume(caps, verts)
        if best is None or vol < best[0]:
            best = (vol, caps)
    if best is None:  # unreachable: options always holds the greedy decomposition
        raise RobotModelError("capsule fit produced no decomposition")
    return [(T, r + margin_m, length) for T, r, length in best[1]]
