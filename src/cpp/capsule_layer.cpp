// Vectorised kernels of the capsule layer (see capsule_layer.hpp). GCC on x86-64 Linux builds
// each kernel twice, for x86-64-v3 (AVX2 + FMA) and for the baseline x86-64 (SSE2), and picks
// one at load time (ifunc); other compilers or targets build the plain loop, the same code.
#include "capsule_layer.hpp"

#include <algorithm>
#include <utility>

namespace hp::layer {

HP_LAYER_CLONES void segs_near(const Segs& a, size_t i, const Segs& s, size_t begin, size_t end,
                               unsigned char* __restrict near) {
  const double p1x = a.px[i], p1y = a.py[i], p1z = a.pz[i];
  const double d1x = a.dx[i], d1y = a.dy[i], d1z = a.dz[i];
  const double inv_a = a.inv_dd[i], r1 = a.r[i] + kLayerMargin;
  const double* __restrict px = s.px.data();
  const double* __restrict py = s.py.data();
  const double* __restrict pz = s.pz.data();
  const double* __restrict dx = s.dx.data();
  const double* __restrict dy = s.dy.data();
  const double* __restrict dz = s.dz.data();
  const double* __restrict ie = s.inv_dd.data();
  const double* __restrict rr = s.r.data();
  for (size_t k = begin; k < end; ++k) {
    const double d2 = seg_seg_dist2(p1x, p1y, p1z, d1x, d1y, d1z, inv_a, px[k], py[k], pz[k], dx[k],
                                    dy[k], dz[k], ie[k]);
    const double R = r1 + rr[k];
    near[k - begin] = d2 > R * R ? 0 : 1;
  }
}

HP_LAYER_CLONES void boxes_near(const Segs& a, size_t i, const Boxes& b, size_t begin, size_t end,
                                unsigned char* __restrict near) {
  // Segment midpoint and half vector in the world frame.
  const double mx = a.px[i] + 0.5 * a.dx[i], my = a.py[i] + 0.5 * a.dy[i],
               mz = a.pz[i] + 0.5 * a.dz[i];
  const double wx = 0.5 * a.dx[i], wy = 0.5 * a.dy[i], wz = 0.5 * a.dz[i];
  const double grow = a.r[i] + kLayerMargin;
  const double* __restrict cx = b.cx.data(), * __restrict cy = b.cy.data(), * __restrict cz = b.cz.data();
  const double *__restrict r00 = b.r00.data(), *__restrict r01 = b.r01.data(),
                           *__restrict r02 = b.r02.data(), *__restrict r10 = b.r10.data(),
                           *__restrict r11 = b.r11.data(), *__restrict r12 = b.r12.data(),
                           *__restrict r20 = b.r20.data(), *__restrict r21 = b.r21.data(),
                           *__restrict r22 = b.r22.data();
  const double* __restrict hx = b.hx.data(), * __restrict hy = b.hy.data(), * __restrict hz = b.hz.data();
  for (size_t k = begin; k < end; ++k) {
    // Into the box frame: R^T (m - c), R^T w (columns of R are the box axes).
    const double tx = mx - cx[k], ty = my - cy[k], tz = mz - cz[k];
    const double m0 = r00[k] * tx + r10[k] * ty + r20[k] * tz;
    const double m1 = r01[k] * tx + r11[k] * ty + r21[k] * tz;
    const double m2 = r02[k] * tx + r12[k] * ty + r22[k] * tz;
    const double w0 = r00[k] * wx + r10[k] * wy + r20[k] * wz;
    const double w1 = r01[k] * wx + r11[k] * wy + r21[k] * wz;
    const double w2 = r02[k] * wx + r12[k] * wy + r22[k] * wz;
    const double a0 = std::fabs(w0), a1 = std::fabs(w1), a2 = std::fabs(w2);
    const double h0 = hx[k] + grow, h1 = hy[k] + grow, h2 = hz[k] + grow;
    // Separating axes: the box axes, then (box axis) x (segment direction).
    // (Bitwise |: no branches in the loop.)
    const bool sep = (std::fabs(m0) > h0 + a0) | (std::fabs(m1) > h1 + a1) |
                     (std::fabs(m2) > h2 + a2) |
                     (std::fabs(m1 * w2 - m2 * w1) > h1 * a2 + h2 * a1) |
                     (std::fabs(m2 * w0 - m0 * w2) > h0 * a2 + h2 * a0) |
                     (std::fabs(m0 * w1 - m1 * w0) > h0 * a1 + h1 * a0);
    near[k - begin] = sep ? 0 : 1;
  }
}

HP_LAYER_CLONES void spheres_near(const double* c, double rc, const double* x, const double* y,
                                  const double* z, const double* r, size_t begin, size_t end,
                                  unsigned char* __restrict near) {
  const double cx = c[0], cy = c[1], cz = c[2], r1 = rc + kLayerMargin;
  for (size_t k = begin; k < end; ++k) {
    const double ex = x[k] - cx, ey = y[k] - cy, ez = z[k] - cz;
    const double R = r1 + r[k];
    near[k - begin] = ex * ex + ey * ey + ez * ez > R * R ? 0 : 1;
  }
}

HP_LAYER_CLONES void aabbs_near(const double* lo, const double* hi, const Aabbs& b, size_t begin,
                                size_t end, unsigned char* __restrict near) {
  const double l0 = lo[0] - kLayerMargin, l1 = lo[1] - kLayerMargin, l2 = lo[2] - kLayerMargin;
  const double u0 = hi[0] + kLayerMargin, u1 = hi[1] + kLayerMargin, u2 = hi[2] + kLayerMargin;
  const double* __restrict lx = b.lx.data(), * __restrict ly = b.ly.data(), * __restrict lz = b.lz.data();
  const double* __restrict ux = b.ux.data(), * __restrict uy = b.uy.data(), * __restrict uz = b.uz.data();
  for (size_t k = begin; k < end; ++k) {
    const bool apart =
        (lx[k] > u0) | (ly[k] > u1) | (lz[k] > u2) | (ux[k] < l0) | (uy[k] < l1) | (uz[k] < l2);
    near[k - begin] = apart ? 0 : 1;
  }
}

HP_LAYER_CLONES void box_pairs_near(const double* __restrict lo, const double* __restrict hi,
                                    const int* __restrict la, const int* __restrict lb, size_t n,
                                    unsigned char* __restrict near) {
  // Indexed loads (not pointers into the arrays): GCC vectorises this form, 1.5x faster.
  const double m = kLayerMargin;
  for (size_t k = 0; k < n; ++k) {
    const int a = 3 * la[k], b = 3 * lb[k];
    const bool apart = (lo[a] > hi[b] + m) | (lo[a + 1] > hi[b + 1] + m) |
                       (lo[a + 2] > hi[b + 2] + m) | (lo[b] > hi[a] + m) |
                       (lo[b + 1] > hi[a + 1] + m) | (lo[b + 2] > hi[a + 2] + m);
    near[k] = apart ? 0 : 1;
  }
}

bool overlap_box(const Segs& a, size_t i, const Boxes& b, size_t j) {
  // Into the box frame (columns of R are the box axes): start p, direction d.
  const double C[3] = {b.cx[j], b.cy[j], b.cz[j]};
  const double R[9] = {b.r00[j], b.r01[j], b.r02[j], b.r10[j], b.r11[j],
                       b.r12[j], b.r20[j], b.r21[j], b.r22[j]};
  const double h[3] = {b.hx[j], b.hy[j], b.hz[j]};
  const double pw[3] = {a.px[i] - C[0], a.py[i] - C[1], a.pz[i] - C[2]};
  const double dw[3] = {a.dx[i], a.dy[i], a.dz[i]};
  double p[3], d[3];
  for (int c = 0; c < 3; ++c) {
    p[c] = R[c] * pw[0] + R[3 + c] * pw[1] + R[6 + c] * pw[2];
    d[c] = R[c] * dw[0] + R[3 + c] * dw[1] + R[6 + c] * dw[2];
  }
  // 1. The segment crosses the box shrunk by the margin (Liang-Barsky clipping of [0, 1]).
  double t0 = 0.0, t1 = 1.0;
  bool inside = true;
  for (int c = 0; c < 3 && inside; ++c) {
    const double hs = h[c] - kLayerMargin;
    if (!(hs > 0)) {
      inside = false;
    } else if (d[c] == 0.0) {
      inside = std::fabs(p[c]) < hs;
    } else {
      double ta = (-hs - p[c]) / d[c], tb = (hs - p[c]) / d[c];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      inside = t0 < t1;
    }
  }
  if (inside) return true;
  // 2. A point of the segment within the radius (minus the margin) of the box.
  const double rr = a.r[i] - kLayerMargin;
  if (!(rr > 0)) return false;
  const auto dist2 = [&](double s) {
    double e = 0;
    for (int c = 0; c < 3; ++c) {
      const double x = p[c] + s * d[c];
      const double q = std::fabs(x) - h[c];
      e += q > 0 ? q * q : 0.0;
    }
    return e;
  };
  const double lim = rr * rr;
  double lo = 0.0, hi = 1.0;
  if (dist2(lo) < lim || dist2(hi) < lim) return true;
  constexpr double g = 0.6180339887498949;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = dist2(x1), f2 = dist2(x2);
  for (int it = 0; it < 24; ++it) {
    if (f1 < lim || f2 < lim) return true;
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = dist2(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = dist2(x2);
    }
  }
  return f1 < lim || f2 < lim;
}

}  // namespace hp::layer
