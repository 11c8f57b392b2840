"""CPU ray-cast RGB-D renderer of a canopy (fruit spheres, leaf discs, branch cylinders).

Every object is intersected analytically with the camera rays inside its projected bounding
box only and written to a z-buffer (vectorised numpy), so a 640×480 frame with a few hundred
leaves renders in tens of milliseconds. Shading is Lambertian with a specular highlight on the
fruit, two-sided leaves with light transmission in back light, a sky or far-foliage background,
then exposure, glare, sensor noise and a small optical blur. Depth is the exact optical-axis
depth plus D435-like noise (σ ∝ z², holes at depth edges and random dropouts, 1 mm quantisation,
0 = no depth).

Lighting conditions are defined relative to the camera: ``"front"`` puts the light behind the
camera (the visible faces are lit), ``"back"`` puts it behind the scene (the camera looks into
the sun: bright sky, dark silhouettes, translucent leaves, veiling glare).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import cv2
import numpy as np
import numpy.typing as npt

from perception.camera import Camera
from perception.errors import PerceptionInputError
from perception.synthetic.canopy import APPLE_RGB, PEAR_RGB, Canopy

Lighting = Literal["front", "back"]
LIGHTINGS: tuple[Lighting, ...] = ("front", "back")

_KIND_FRUIT, _KIND_LEAF, _KIND_BRANCH = 0, 1, 2
_NEAR_M = 0.05
#: D435-like stereo depth noise: σ_z = k·z² with k = subpixel / (f·baseline) ≈ 0.08/(383·0.05)/…
DEPTH_NOISE_K = 0.0026  # 1/m: σ = 2.6 mm at 1 m
DEPTH_MIN_M = 0.17
DEPTH_MAX_M = 8.0


@dataclass(frozen=True, eq=False)
class FruitGroundTruth:
    """Exact per-fruit ground truth of one rendered frame (n = fruits in the canopy).

    Attributes:
        centres_cam: (n, 3) sphere centres in the camera optical frame, m.
        centres_arm: (n, 3) sphere centres in the canopy (arm) frame, m.
        radii: (n,) sphere radii, m.
        visible_fraction: (n,) visible pixels / pixels of the unoccluded projection (counting
            the part outside the image as hidden), in [0, 1].
        visible_px: (n,) number of visible pixels.
        boxes_xyxy: (n, 4) box of the visible pixels ``(x_min, y_min, x_max, y_max)`` px
            (exclusive max), NaN where nothing is visible.
        full_boxes_xyxy: (n, 4) box of the whole projected sphere as if nothing occluded it,
            clipped to the image, px; NaN where nothing is visible.
    """

    centres_cam: np.ndarray
    centres_arm: np.ndarray
    radii: np.ndarray
    visible_fraction: np.ndarray
    visible_px: np.ndarray
    boxes_xyxy: np.ndarray
    full_boxes_xyxy: np.ndarray


@dataclass(frozen=True, eq=False)
class RenderedFrame:
    """One synthetic RGB-D frame with its ground truth.

    Attributes:
        rgb: (H, W, 3) uint8 colour image (RGB order).
        depth_m: (H, W) float32 noisy depth along the optical axis, m (0 = no depth).
        depth_true_m: (H, W) float32 exact depth, m (0 = background).
        object_index: (H, W) int32 index of the object seen at each pixel: fruit i is i,
            -1 background, -2 leaf, -3 branch.
        gt: Per-fruit ground truth.
        camera: The camera the frame was rendered with.
        lighting: ``"front"`` or ``"back"``.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    depth_true_m: np.ndarray
    object_index: np.ndarray
    gt: FruitGroundTruth
    camera: Camera
    lighting: Lighting


def _bbox(corners_cam: np.ndarray, cam: Camera, clamp: int) -> tuple[int, int, int, int] | None:
    """Pixel box (u0, v0, u1, v1) of 3-D points, clamped to [-clamp, W+clamp]."""
    if np.any(corners_cam[:, 2] <= _NEAR_M):
        return None
    k = cam.intrinsics
    u = k.fx * corners_cam[:, 0] / corners_cam[:, 2] + k.cx
    v = k.fy * corners_cam[:, 1] / corners_cam[:, 2] + k.cy
    u0 = max(int(np.floor(u.min())), -clamp)
    v0 = max(int(np.floor(v.min())), -clamp)
    u1 = min(int(np.ceil(u.max())) + 1, k.width + clamp)
    v1 = min(int(np.ceil(v.max())) + 1, k.height + clamp)
    if u1 <= u0 or v1 <= v0:
        return None
    return u0, v0, u1, v1


def _cube(c: np.ndarray, half: np.ndarray) -> np.ndarray:
    s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=np.float64)
    return c + s * half


class _ZBuffer:
    def __init__(self, cam: Camera) -> None:
        k = cam.intrinsics
        self.cam = cam
        self.W, self.H = k.width, k.height
        self.z = np.full((self.H, self.W), np.inf, dtype=np.float32)
        self.gid = np.full((self.H, self.W), -1, dtype=np.int32)
        self.n = np.zeros((self.H, self.W, 3), dtype=np.float32)

    def rays(self, box: tuple[int, int, int, int]) -> tuple[np.ndarray, np.ndarray]:
        k = self.cam.intrinsics
        u0, v0, u1, v1 = box
        dx = ((np.arange(u0, u1, dtype=np.float32) - k.cx) / k.fx)[None, :]
        dy = ((np.arange(v0, v1, dtype=np.float32) - k.cy) / k.fy)[:, None]
        return np.broadcast_to(dx, (v1 - v0, u1 - u0)), np.broadcast_to(dy, (v1 - v0, u1 - u0))

    def write(
        self,
        box: tuple[int, int, int, int],
        t: np.ndarray,
        hit: np.ndarray,
        normal: np.ndarray,
        gid: int,
    ) -> None:
        u0, v0, u1, v1 = box
        cu0, cv0 = max(u0, 0), max(v0, 0)
        cu1, cv1 = min(u1, self.W), min(v1, self.H)
        if cu1 <= cu0 or cv1 <= cv0:
            return
        sl = (slice(cv0 - v0, cv1 - v0), slice(cu0 - u0, cu1 - u0))
        ti, hi = t[sl], hit[sl]
        zs = self.z[cv0:cv1, cu0:cu1]
        closer = hi & (ti < zs)
        if not closer.any():
            return
        zs[closer] = ti[closer]
        self.gid[cv0:cv1, cu0:cu1][closer] = gid
        self.n[cv0:cv1, cu0:cu1][closer] = normal[sl][closer]


def _split_segments(
    p0: np.ndarray, p1: np.ndarray, r: np.ndarray, max_len_m: float = 0.12
) -> list[tuple[np.ndarray, np.ndarray, float, int]]:
    out = []
    for i in range(p0.shape[0]):
        n = max(1, int(np.ceil(np.linalg.norm(p1[i] - p0[i]) / max_len_m)))
        for j in range(n):
            a = p0[i] + (p1[i] - p0[i]) * (j / n)
            b = p0[i] + (p1[i] - p0[i]) * ((j + 1) / n)
            out.append((a, b, float(r[i]), i))
    return out


def _smooth_noise(rng: np.random.Generator, h: int, w: int, cell: int) -> np.ndarray:
    small = rng.standard_normal((max(2, h // cell), max(2, w // cell))).astype(np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)


def render_rgbd(
    canopy: Canopy | Mapping[str, Any],
    camera: Camera,
    *,
    lighting: Lighting = "front",
    seed: int = 0,
    depth_noise: bool = True,
    up: npt.ArrayLike = (0.0, 0.0, 1.0),
) -> RenderedFrame:
    """Render a canopy from a camera pose with exact ground truth.

    Args:
        canopy: Canopy geometry in the arm frame (a :class:`Canopy` or its plain dict).
        camera: Camera intrinsics and pose ``T_arm_cam`` (canopy frame ← optical frame).
        lighting: ``"front"`` (light behind the camera) or ``"back"`` (camera faces the sun).
        seed: Seed of all appearance randomness (colours, light jitter, noise).
        depth_noise: Add D435-like depth noise and holes (False: ``depth_m`` is exact).
        up: (3,) sky direction in the canopy frame (for the sky/foliage background).

    Returns:
        The rendered frame.

    Raises:
        PerceptionInputError: an unknown lighting, or a camera with lens distortion.
    """
    if lighting not in LIGHTINGS:
        raise PerceptionInputError(f"lighting must be one of {LIGHTINGS}, got {lighting!r}")
    if camera.intrinsics.distorted:
        raise PerceptionInputError(
            "render_rgbd draws pinhole images; give the camera zero distortion coefficients "
            "(a lens model would be applied when localising, and the two would disagree)"
        )
    can = Canopy.from_dict(canopy) if not isinstance(canopy, Canopy) else canopy
    rng = np.random.default_rng(seed)
    k = camera.intrinsics
    W, H = k.width, k.height
    zb = _ZBuffer(camera)
    nf = can.n_fruits
    fc_cam = camera.arm_to_cam(can.fruit_centres) if nf else np.zeros((0, 3))
    total_px = np.zeros(nf, dtype=np.int64)
    full_boxes = np.full((nf, 4), np.nan)
    fruit_boxes: list[tuple[int, int, int, int] | None] = [None] * nf

    # Fruits (gid = i).
    for i in range(nf):
        c = fc_cam[i]
        r = float(can.fruit_radii[i])
        if c[2] - r <= _NEAR_M:
            continue
        box = _bbox(_cube(c, np.full(3, r)), camera, clamp=W)
        if box is None:
            continue
        dx, dy = zb.rays(box)
        a = dx * dx + dy * dy + 1.0
        b = dx * c[0] + dy * c[1] + c[2]
        disc = b * b - a * (c @ c - r * r)
        hit = disc > 0
        total_px[i] = int(hit.sum())
        if not total_px[i]:
            continue
        hy, hx = np.nonzero(hit)
        full_boxes[i] = (
            np.clip(hx.min() + box[0], 0, W),
            np.clip(hy.min() + box[1], 0, H),
            np.clip(hx.max() + box[0] + 1, 0, W),
            np.clip(hy.max() + box[1] + 1, 0, H),
        )
        t = (b - np.sqrt(np.maximum(disc, 0))) / a
        nrm = np.stack([(t * dx - c[0]) / r, (t * dy - c[1]) / r, (t - c[2]) / r], axis=-1)
        zb.write(box, t.astype(np.float32), hit, nrm.astype(np.float32), i)
        fruit_boxes[i] = box

    # Leaves (two-sided discs).
    leaf_gid0 = nf
    nl = can.leaf_radii.shape[0]
    if nl:
        lc_cam = camera.arm_to_cam(can.leaf_centres)
        ln_cam = can.leaf_normals @ camera.T_arm_cam[:3, :3]
    for j in range(nl):
        c, n, r = lc_cam[j], ln_cam[j], float(can.leaf_radii[j])
        box = _bbox(_cube(c, np.full(3, r)), camera, clamp=0)
        if box is None:
            continue
        dx, dy = zb.rays(box)
        den = dx * n[0] + dy * n[1] + n[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (c @ n) / den
        px, py, pz = t * dx - c[0], t * dy - c[1], t - c[2]
        hit = (t > _NEAR_M) & (px * px + py * py + pz * pz <= r * r)
        if not hit.any():
            continue
        sgn = np.where(den > 0, -1.0, 1.0)[..., None]
        nrm = (sgn * n).astype(np.float32)
        nrm = np.broadcast_to(nrm, (*t.shape, 3))
        zb.write(box, t.astype(np.float32), hit, nrm, leaf_gid0 + j)

    # Branches (cylinder pieces).
    br_gid0 = nf + nl
    segs = _split_segments(can.branch_p0, can.branch_p1, can.branch_radii)
    nb = can.branch_radii.shape[0]
    segs += [
        (a, b, r, nb + i)
        for a, b, r, i in _split_segments(can.structure_p0, can.structure_p1, can.structure_radii)
    ]
    for a_arm, b_arm, r, bi in segs:
        pa, pb = camera.arm_to_cam(np.stack([a_arm, b_arm]))
        lo, hi_ = np.minimum(pa, pb) - r, np.maximum(pa, pb) + r
        box = _bbox(_cube((lo + hi_) / 2, (hi_ - lo) / 2), camera, clamp=0)
        if box is None:
            continue
        dx, dy = zb.rays(box)
        ba = pb - pa
        oa = -pa
        baba = ba @ ba
        bard = ba[0] * dx + ba[1] * dy + ba[2]
        baoa = ba @ oa
        rdoa = oa[0] * dx + oa[1] * dy + oa[2]
        dd = dx * dx + dy * dy + 1.0
        aq = baba * dd - bard * bard
        bq = baba * rdoa - baoa * bard
        cq = baba * (oa @ oa) - baoa * baoa - r * r * baba
        h = bq * bq - aq * cq
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (-bq - np.sqrt(np.maximum(h, 0))) / aq
        y = baoa + t * bard
        hit = (h > 0) & (t > _NEAR_M) & (y > 0) & (y < baba)
        if not hit.any():
            continue
        q = y / baba
        nrm = np.stack(
            [
                (t * dx - pa[0] - ba[0] * q) / r,
                (t * dy - pa[1] - ba[1] * q) / r,
                (t - pa[2] - ba[2] * q) / r,
            ],
            axis=-1,
        )
        zb.write(box, t.astype(np.float32), hit, nrm.astype(np.float32), br_gid0 + bi)

    rgb = _shade(zb, can, camera, lighting, rng, np.asarray(up, dtype=np.float64))

    # Ground truth.
    gid = zb.gid
    vis_px = np.zeros(nf, dtype=np.int64)
    boxes = np.full((nf, 4), np.nan)
    for i in range(nf):
        fb = fruit_boxes[i]
        if fb is None:
            continue
        u0, v0 = max(fb[0], 0), max(fb[1], 0)
        u1, v1 = min(fb[2], W), min(fb[3], H)
        if u1 <= u0 or v1 <= v0:
            continue
        ys, xs = np.nonzero(gid[v0:v1, u0:u1] == i)
        if xs.size:
            vis_px[i] = xs.size
            boxes[i] = (xs.min() + u0, ys.min() + v0, xs.max() + u0 + 1, ys.max() + v0 + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        vis_frac = np.where(total_px > 0, vis_px / np.maximum(total_px, 1), 0.0)
    gt = FruitGroundTruth(
        centres_cam=fc_cam,
        centres_arm=np.array(can.fruit_centres),
        radii=np.array(can.fruit_radii),
        visible_fraction=np.clip(vis_frac, 0.0, 1.0),
        visible_px=vis_px,
        boxes_xyxy=boxes,
        full_boxes_xyxy=np.where(np.isnan(boxes), np.nan, full_boxes),
    )

    depth_true = np.where(np.isfinite(zb.z), zb.z, 0.0).astype(np.float32)
    depth = (
        add_depth_noise(depth_true, np.random.default_rng(seed + 7919))
        if depth_noise
        else depth_true.copy()
    )
    obj = np.where(gid < 0, -1, np.where(gid < nf, gid, np.where(gid < br_gid0, -2, -3)))
    return RenderedFrame(rgb, depth, depth_true, obj.astype(np.int32), gt, camera, lighting)


def add_depth_noise(
    depth_true_m: np.ndarray,
    rng: np.random.Generator,
    *,
    k_per_m: float = DEPTH_NOISE_K,
    edge_jump_m: float = 0.03,
    edge_hole_prob: float = 0.6,
    dropout_prob: float = 0.003,
) -> np.ndarray:
    """Apply D435-like noise to an exact depth map (0 = no depth).

    Args:
        depth_true_m: (H, W) exact depth, m.
        rng: Random generator.
        k_per_m: Noise coefficient: σ = k·z², 1/m.
        edge_jump_m: Depth jump inside a 3×3 neighbourhood that makes an edge pixel, m.
        edge_hole_prob: Probability that an edge pixel has no depth.
        dropout_prob: Probability of a random missing pixel.

    Returns:
        (H, W) float32 noisy depth quantised to 1 mm, m (0 = no depth).
    """
    z = depth_true_m.astype(np.float32)
    valid = (z >= DEPTH_MIN_M) & (z <= DEPTH_MAX_M)
    noisy = z + rng.standard_normal(z.shape).astype(np.float32) * (k_per_m * z * z)
    zf = np.where(valid, z, np.float32(DEPTH_MAX_M * 2))
    kern = np.ones((3, 3), np.uint8)
    jump = cv2.dilate(zf, kern) - cv2.erode(zf, kern)
    edge = jump > edge_jump_m
    holes = (edge & (rng.random(z.shape) < edge_hole_prob)) | (rng.random(z.shape) < dropout_prob)
    out = np.where(valid & ~holes, np.round(noisy * 1000.0) / 1000.0, 0.0)
    return out.astype(np.float32)


def _shade(
    zb: _ZBuffer,
    can: Canopy,
    cam: Camera,
    lighting: Lighting,
    rng: np.random.Generator,
    up_arm: np.ndarray,
) -> np.ndarray:
    H, W = zb.H, zb.W
    k = cam.intrinsics
    nf, nl = can.n_fruits, can.leaf_radii.shape[0]
    nb = can.branch_radii.shape[0]
    n_obj = nf + nl + nb + can.structure_radii.shape[0]
    # Per-object base colours (linear 0..1) and kinds.
    base = np.zeros((n_obj + 1, 3), dtype=np.float32)  # last row: background placeholder
    if nf:
        if can.fruit_colours is not None:
            fcol = np.asarray(can.fruit_colours, dtype=np.float32) / 255.0
        else:
            apple = np.array([k == "apple" for k in can.fruit_kind] or [False] * nf)
            pal_a = np.array(APPLE_RGB, np.float32) / 255.0
            pal_p = np.array(PEAR_RGB, np.float32) / 255.0
            pick = rng.integers(0, len(APPLE_RGB), nf)
            fcol = np.where(apple[:, None], pal_a[pick], pal_p[pick])
            fcol = fcol + rng.normal(0, 0.05, (nf, 3)).astype(np.float32)
        base[:nf] = np.clip(fcol * rng.uniform(0.9, 1.1, (nf, 1)), 0, 1)
    if nl:
        leaf = np.array([0.20, 0.42, 0.12], np.float32) * rng.uniform(0.7, 1.25, (nl, 1))
        leaf += rng.normal(0, 0.03, (nl, 3)).astype(np.float32)
        base[nf : nf + nl] = np.clip(leaf, 0, 1)
    base[nf + nl : nf + nl + nb] = np.array([0.33, 0.26, 0.19]) * rng.uniform(0.7, 1.2, (nb, 1))
    base[nf + nl + nb : n_obj] = np.array([0.55, 0.56, 0.58], np.float32)  # galvanised steel
    kind = np.full(n_obj + 1, -1, dtype=np.int8)
    kind[:nf], kind[nf : nf + nl], kind[nf + nl : n_obj] = _KIND_FRUIT, _KIND_LEAF, _KIND_BRANCH

    gid = zb.gid
    g = np.where(gid < 0, n_obj, gid)
    kd = kind[g]
    col = base[g]
    n = zb.n
    # Light direction (towards the light) in the optical frame.
    jit = rng.normal(0.0, 0.35, 2)
    l_cam = np.array([jit[0], jit[1], -1.0 if lighting == "front" else 1.0], dtype=np.float32)
    l_cam /= np.linalg.norm(l_cam)
    ndl = n @ l_cam
    # View direction towards the camera at each pixel.
    uu = (np.arange(W, dtype=np.float32) - k.cx) / k.fx
    vv = (np.arange(H, dtype=np.float32) - k.cy) / k.fy
    dirs = np.stack(np.broadcast_arrays(uu[None, :], vv[:, None], np.float32(1.0)), -1)
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    ndv = -(n * dirs).sum(-1)
    tex = _smooth_noise(rng, H, W, 6) * 0.06 + _smooth_noise(rng, H, W, 24) * 0.08
    fine = rng.standard_normal((H, W)).astype(np.float32) * 0.02

    if lighting == "front":
        amb, dif = rng.uniform(0.30, 0.45), rng.uniform(0.55, 0.75)
    else:
        amb, dif = rng.uniform(0.22, 0.38), rng.uniform(0.35, 0.55)
    shade = amb + dif * np.maximum(ndl, 0.0)
    img = col * (shade * (1.0 + tex))[..., None]
    fruit = kd == _KIND_FRUIT
    if lighting == "front":
        h_vec = l_cam - dirs
        h_vec /= np.linalg.norm(h_vec, axis=-1, keepdims=True) + 1e-9
        spec = np.maximum((n * h_vec).sum(-1), 0.0) ** 40 * rng.uniform(0.2, 0.5)
        img += (spec * fruit)[..., None]
    else:
        rim = np.clip(1.0 - np.abs(ndv), 0, 1) ** 3 * rng.uniform(0.3, 0.6)
        img += (rim * (kd >= 0))[..., None] * np.array([1.0, 0.95, 0.85], np.float32)
        leafm = kd == _KIND_LEAF
        trans = np.clip(-ndl, 0, 1) * leafm * rng.uniform(0.25, 0.5)
        img += trans[..., None] * np.array([0.55, 0.75, 0.2], np.float32)
    # Background: sky above the horizon, far foliage below.
    R = cam.T_arm_cam[:3, :3]
    up_cam = (up_arm / np.linalg.norm(up_arm)) @ R
    elev = dirs @ up_cam.astype(np.float32)
    bg = kd < 0
    if lighting == "front":
        sky_top = np.array([0.45, 0.62, 0.88], np.float32) * rng.uniform(0.85, 1.1)
        sky_hor = np.array([0.75, 0.82, 0.92], np.float32)
    else:
        sky_top = np.array([0.90, 0.93, 0.98], np.float32)
        sky_hor = np.array([1.0, 1.0, 1.0], np.float32)
    w_el = np.clip(elev, 0, 1)[..., None]
    sky = sky_hor * (1 - w_el) + sky_top * w_el
    foliage = np.array([0.12, 0.22, 0.08], np.float32) * (1.0 + 2.5 * tex)[..., None]
    bgcol = np.where((elev > -0.05)[..., None], sky, foliage)
    if lighting == "back":
        # Sun disc and glow where the rays point at the light.
        cosang = dirs @ l_cam
        glow = np.clip((cosang - 0.85) / 0.15, 0, 1) ** 2
        bgcol = bgcol + glow[..., None] * 0.8
    img = np.where(bg[..., None], bgcol, img)
    if lighting == "back":
        expo = rng.uniform(0.55, 0.8)
        img = np.where(bg[..., None], img, img * expo)
        bright = cv2.GaussianBlur((bg * np.clip(elev > -0.05, 0, 1)).astype(np.float32), (0, 0), 4)
        img += (bright * rng.uniform(0.15, 0.3))[..., None] * np.array([1, 1, 1], np.float32)
        img = img * (1 - 0.12) + 0.12 * np.array([0.9, 0.9, 0.95], np.float32)  # veiling glare
    gain = rng.uniform(0.85, 1.15) * rng.uniform(0.93, 1.07, 3).astype(np.float32)
    img = img * gain + fine[..., None]
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.7)
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
