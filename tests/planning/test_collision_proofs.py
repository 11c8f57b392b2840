"""Collision proofs of the fast model: capsule-box and capsule-capsule, mesh tree against a solid.

Each proof must be sound (a pair proven colliding touches, one proven apart does not, against a
brute force) and not vacuous (clear cases are decided), so that a mutation that makes a proof
unsound or empty fails here.
"""

from __future__ import annotations

import coal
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
        verdict, doubt = _ext.tree_solid_test(V, F, 0.004, kind, dims, T, 100000)
        assert (verdict == 2) == (len(doubt) > 0), (k, verdict, doubt)  # the budget is ample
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


def _coal_shape(kind: int, dims: np.ndarray) -> coal.ShapeBase:
    if kind == 0:
        return coal.Sphere(dims[0])
    if kind == 1:
        return coal.Capsule(dims[0], 2 * dims[1])
    if kind == 2:
        return coal.Cylinder(dims[0], 2 * dims[1])
    return coal.Box(*(2 * dims))


def _bvh(V: np.ndarray, F: np.ndarray) -> coal.BVHModelOBBRSS:
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(F), len(V))
    m.addVertices(V)
    m.addTriangles(F.astype(np.int64))
    m.endModel()
    return m


def _collides(g1, T1: np.ndarray, g2, T2: np.ndarray, contacts: bool) -> bool:
    req = coal.CollisionRequest()
    req.enable_contact = contacts
    tf1 = coal.Transform3s(T1[:3, :3], T1[:3, 3])
    tf2 = coal.Transform3s(T2[:3, :3], T2[:3, 3])
    return coal.collide(g1, tf1, g2, tf2, req, coal.CollisionResult()) > 0


def _distance(g1, T1: np.ndarray, g2, T2: np.ndarray) -> float:
    tf1 = coal.Transform3s(T1[:3, :3], T1[:3, 3])
    tf2 = coal.Transform3s(T2[:3, :3], T2[:3, 3])
    return coal.distance(g1, tf1, g2, tf2, coal.DistanceRequest(), coal.DistanceResult())


def _tri(V: np.ndarray, f: np.ndarray) -> coal.TriangleP:
    return coal.TriangleP(V[f[0]], V[f[1]], V[f[2]])


def test_the_triangles_a_solid_test_leaves_in_doubt_decide_as_coal_on_the_whole_mesh():
    # What the checker does with a doubt (CheckerState::tree_solid_at): Coal's test of each
    # triangle in doubt against the shape must give Coal's verdict on the whole mesh, so every
    # triangle left out of the list is apart. Solids moved to contact (Coal's distance), then
    # 1 um-0.1 mm in or out: the cases the trees leave to the triangle tests.
    V, F = _icosphere(2)
    V = np.ascontiguousarray(V * np.array([0.06, 0.04, 0.05]))
    mesh = _bvh(V, F)
    rng = np.random.default_rng(17)
    n_list = 0
    for k in range(240):
        kind = k % 4
        dims = rng.uniform(0.004, 0.04, 3)
        shape = _coal_shape(kind, dims)
        T = np.eye(4)
        T[:3, :3] = _rotation(rng)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        T[:3, 3] = 0.3 * u
        for _ in range(6):
            T[:3, 3] -= u * _distance(mesh, np.eye(4), shape, T)
        T[:3, 3] += u * rng.choice([1e-4, 2e-5, 5e-6, 1e-6]) * rng.uniform(-1, 1)
        verdict, doubt = _ext.tree_solid_test(V, F, 0.004, kind, dims, T, 100000)
        whole = _collides(mesh, np.eye(4), shape, T, contacts=True)
        if verdict == 2:
            assert doubt, k  # the budget is ample
            n_list += 1
            listed = any(_collides(_tri(V, F[t]), np.eye(4), shape, T, True) for t in doubt)
            assert listed == whole, (k, kind, doubt)
        else:
            assert (verdict == 1) == whole, (k, kind, verdict)
    assert n_list > 20, n_list  # the lists were exercised


def test_triangles_apart_is_sound_and_not_vacuous():
    rng = np.random.default_rng(19)
    seen = {True: 0, False: 0}
    margin = 1e-5
    for _ in range(3000):
        P = rng.normal(0.0, 0.02, (3, 3))
        Q = rng.normal(0.0, 0.02, (3, 3)) + rng.normal(0.0, 0.01, 3)
        apart = _ext.triangles_apart(P, Q, margin)
        seen[apart] += 1
        one = np.array([[0, 1, 2]])
        d = _distance(_bvh(P, one), np.eye(4), _bvh(Q, one), np.eye(4))
        if apart:
            assert d > margin * (1 - 1e-6), d
        elif d > 0.004:  # far apart: some plane of the eleven separates them
            raise AssertionError(f"not proven apart at {d} m")
    assert seen[True] > 300 and seen[False] > 300, seen
    # The margin: parallel copies 20 um apart are proven apart, 5 um apart are not.
    for _ in range(200):
        P = rng.normal(0.0, 0.02, (3, 3))
        n = np.cross(P[1] - P[0], P[2] - P[0])
        n /= np.linalg.norm(n)
        assert _ext.triangles_apart(P, P + 2e-5 * n, margin)
        assert not _ext.triangles_apart(P, P + 5e-6 * n, margin)


def test_the_pairs_two_trees_leave_in_doubt_decide_as_coal_on_the_whole_meshes():
    # What the checker does with a doubt of two meshes (CheckerState::trees_verdict): Coal's
    # triangle-triangle test on the listed pairs must give Coal's verdict on the whole meshes.
    V, F = _icosphere(1)
    Va = np.ascontiguousarray(V * np.array([0.06, 0.04, 0.05]))
    Vb = np.ascontiguousarray(V * np.array([0.03, 0.05, 0.02]))
    A, B = _bvh(Va, F), _bvh(Vb, F)
    rng = np.random.default_rng(23)
    seen = {0: 0, 1: 0, 2: 0}
    for k in range(300):
        T = np.eye(4)
        T[:3, :3] = _rotation(rng)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        T[:3, 3] = 0.2 * u
        if k % 3:  # moved in along u to contact, then to within 20 um of it
            for _ in range(4):
                T[:3, 3] -= u * _distance(A, np.eye(4), B, T)
            T[:3, 3] += u * rng.uniform(-2e-5, 2e-5)
        else:  # anywhere
            T[:3, 3] = u * rng.uniform(0.02, 0.12)
        verdict, doubt = _ext.trees_doubt(Va, F, Vb, F, 0.004, T, 100000)
        whole = _collides(A, np.eye(4), B, T, contacts=False)
        seen[verdict] += 1
        if verdict == 2:
            assert doubt, k  # the budget is ample
            listed = any(
                _collides(_tri(Va, F[i]), np.eye(4), _tri(Vb, F[j]), T, False) for i, j in doubt
            )
            assert listed == whole, (k, doubt)
        else:
            assert (verdict == 1) == whole, (k, verdict)
    assert seen[0] > 30 and seen[1] > 30 and seen[2] > 3, seen
