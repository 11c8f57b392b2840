"""Collision proofs of the fast model: capsule-box and capsule-capsule, mesh tree against a solid.

Each proof must be sound (a pair proven colliding touches, one proven apart does not, against a
brute force) and not vacuous (clear cases are decided), so that a mutation that makes a proof
unsound or empty fails here.
"""

from __future__ import annotations

import numpy as np

from harvest_plan._core import _ext


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _point_box_distance(p: np.ndarray, T: np.ndarray, half: np.ndarray) -> np.ndarray:
    local = (p - T[:3, 3]) @ T[:3, :3]
    return np.linalg.norm(local - np.clip(local, -half, half), axis=-1)


def test_capsule_box_collision_proof_is_sound_and_not_vacuous():
    rng = np.random.default_rng(11)
    hit_seen = clear_seen = 0
    for _ in range(2000):
        T = np.eye(4)
        T[:3, :3] = _rotation(rng)
        T[:3, 3] = rng.normal(0.0, 0.1, 3)
        half = rng.uniform(0.01, 0.3, 3)
        a0 = rng.normal(0.0, 0.4, 3)
        a1 = a0 + rng.normal(0.0, 0.3, 3)
        r = rng.uniform(0.005, 0.1)
        n = 4001
        s = np.linspace(0.0, 1.0, n)[:, None]
        dist = float(np.min(_point_box_distance(a0 + s * (a1 - a0), T, half)))
        slack = 0.5 * float(np.linalg.norm(a1 - a0)) / (n - 1)  # the sampled minimum's error
        hit = _ext.capsule_box_overlap(a0, a1, r, T, half)
        if hit:
            hit_seen += 1
            assert dist - slack < r, (a0, a1, r, T, half)  # proven colliding must collide
        if dist < r - slack - 1e-4:
            clear_seen += 1
            assert hit, (a0, a1, r, T, half)  # clearly colliding: the proof must find it
        assert not (hit and _ext.capsule_box_apart(a0, a1, r, T, half))
    assert hit_seen > 200 and clear_seen > 200


def test_capsule_collision_proof_is_sound_and_not_vacuous():
    rng = np.random.default_rng(12)
    hits = 0
    for k in range(3000):
        a0, a1, b0 = (rng.normal(0.0, 0.3, 3) for _ in range(3))
        b1 = b0 + rng.normal(0.0, 0.3, 3) if k % 3 else b0.copy()  # a sphere every third
        ra, rb = rng.uniform(0.005, 0.15, 2)
        n = 4001
        s = np.linspace(0.0, 1.0, n)[:, None]
        d = float(np.min([_ext.segment_distance(a0, a1, b0, b1)]))
        p = a0 + s * (a1 - a0)
        e = b1 - b0
        t = np.clip((p - b0) @ e / max(float(e @ e), 1e-300), 0.0, 1.0)
        brute = float(np.min(np.linalg.norm(p - (b0 + t[:, None] * e), axis=1)))
        assert abs(brute - d) < 1e-3
        hit = _ext.capsules_overlap(a0, a1, ra, b0, b1, rb)
        hits += hit
        if hit:
            assert brute - 0.5 * np.linalg.norm(a1 - a0) / (n - 1) < ra + rb
        if brute < ra + rb - 1e-4:
            assert hit
    assert hits > 300


def _icosphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    t = (1 + 5**0.5) / 2
    V = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t]]
    V += [[0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    F = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4]]
    F += [[11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8]]
    F += [[3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = [np.array(v, dtype=float) / np.linalg.norm(v) for v in V]
    cache: dict[tuple[int, int], int] = {}  # edge -> its midpoint's index (edges are unique)

    def mid(i: int, j: int) -> int:
        key = (min(i, j), max(i, j))
        if key not in cache:
            m = verts[i] + verts[j]
            verts.append(m / np.linalg.norm(m))
            cache[key] = len(verts) - 1
        return cache[key]

    for _ in range(level):
        F = [
            tri
            for a, b, c in F
            for tri in ([a, mid(a, b), mid(c, a)], [b, mid(b, c), mid(a, b)],
                        [c, mid(c, a), mid(b, c)], [mid(a, b), mid(b, c), mid(c, a)])
        ]  # fmt: skip
    return np.array(verts), np.array(F, dtype=np.int32)


def _solid_signed_distance(x: np.ndarray, kind: int, dims: np.ndarray) -> np.ndarray:
    """Signed distance (negative inside) of points x (solid frame) to the solid."""
    if kind == 0:
        return np.linalg.norm(x, axis=1) - dims[0]
    if kind == 1:
        z = np.clip(x[:, 2], -dims[1], dims[1])
        return np.linalg.norm(x - np.c_[0 * z, 0 * z, z], axis=1) - dims[0]
    if kind == 2:
        a = np.hypot(x[:, 0], x[:, 1]) - dims[0]
        b = np.abs(x[:, 2]) - dims[1]
        out = np.hypot(np.maximum(a, 0), np.maximum(b, 0))
        return np.where((a > 0) | (b > 0), out, np.maximum(a, b))
    q = np.abs(x) - dims
    out = np.linalg.norm(np.maximum(q, 0), axis=1)
    return np.where(np.any(q > 0, axis=1), out, np.max(q, axis=1))


def test_tree_against_solid_is_sound_and_not_vacuous():
    # An ellipsoidal mesh of 80 triangles (edges of ~2-4 cm, larger than the 4 mm leaves: the
    # triangles in doubt are subdivided) against spheres, capsules, cylinders and boxes near
    # its surface, half of them nearly tangent to a triangle (the cases the triangle-level
    # tests leave to the subdivision); the brute force samples every triangle on a 48-step
    # barycentric grid.
    V, F = _icosphere(1)
    V = np.ascontiguousarray(V * np.array([0.06, 0.04, 0.05]))
    n = 48
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    keep = i + j <= n
    u, v = i[keep] / n, j[keep] / n
    P = (
        V[F[:, 0]][:, None] * (1 - u - v)[None, :, None]
        + V[F[:, 1]][:, None] * u[None, :, None]
        + V[F[:, 2]][:, None] * v[None, :, None]
    ).reshape(-1, 3)
    edge = max(np.linalg.norm(V[F[:, a]] - V[F[:, b]], axis=1).max() for a, b in ((0, 1), (1, 2)))
    grid = edge / n  # a surface point is within this of a sample
    rng = np.random.default_rng(13)
    seen = {0: 0, 1: 0, 2: 0}
    for k in range(160):
        kind = k % 4
        dims = np.array(
            [
                rng.uniform(0.003, 0.025),
                rng.uniform(0.0, 0.025) if kind in (1, 2) else rng.uniform(0.003, 0.025),
                rng.uniform(0.003, 0.025),
            ]
        )
        T = np.eye(4)
        T[:3, :3] = _rotation(rng)
        if k % 8 < 4:  # anywhere around the surface
            d = rng.normal(size=3)
            T[:3, 3] = d / np.linalg.norm(d) * rng.uniform(0.02, 0.09)
        else:  # nearly tangent: its support plane -1.5..2.5 mm off a triangle's plane
            f = F[rng.integers(len(F))]
            bary = rng.dirichlet(np.full(3, 0.7))
            p = bary @ V[f]  # a random point of the triangle
            nrm = np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])
            nrm *= np.sign(nrm @ p) / np.linalg.norm(nrm)  # outwards
            w = T[:3, :3].T @ nrm  # the normal in the solid's frame
            sup = {
                0: dims[0],
                1: dims[1] * abs(w[2]) + dims[0],
                2: dims[1] * abs(w[2]) + dims[0] * np.hypot(w[0], w[1]),
                3: float(np.abs(w) @ dims),
            }[kind]
            T[:3, 3] = p + nrm * (sup + rng.uniform(-1.5e-3, 2.5e-3))
        sd = float(np.min(_solid_signed_distance((P - T[:3, 3]) @ T[:3, :3], kind, dims)))
        verdict = _ext.tree_solid_test(V, F, 0.004, kind, dims, T, 100000)
        seen[verdict] += 1
        if verdict == 0:
            assert sd > 0.0, (k, sd)  # proven apart: no surface sample inside the solid
        elif verdict == 1:
            assert sd < grid, (k, sd)  # proven touching: some surface point inside
        if sd > 2e-3:
            assert verdict == 0, (k, sd, verdict)  # clearly apart: decided
        if sd < -grid - 1e-3:
            assert verdict == 1, (k, sd, verdict)  # clearly entering: decided
    assert seen[0] > 30 and seen[1] > 30, seen
