// Conservative capsule layer of the fast model: closed-form distance bounds between segments
// (capsule axes, sphere centres) and boxes, over structure-of-arrays double buffers, written so
// that the compiler vectorises the loops (GCC clones them for AVX2 and keeps a baseline x86-64
// version: target_clones, chosen at load time). Plain C++ (no Coal, Pinocchio or Eigen), so the
// kernels can be unit-tested and read on their own.
//
// A capsule is a segment (start p, direction d: the points p + s d, s in [0, 1]) and a radius.
// A sphere is a segment with d = 0. A pair is "apart" when the distance between the two
// segments exceeds the sum of the radii plus kLayerMargin; apart pairs are proven free, every
// other pair is "in doubt" and goes to the exact narrow phase.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

// Kernels built twice on GCC x86-64 Linux (AVX2 + FMA and baseline x86-64, picked at load time
// through an ifunc); elsewhere the plain loop, the same code.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define HP_LAYER_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define HP_LAYER_CLONES
#endif

namespace hp::layer {

/// Slack (m) added to every sum of radii: pairs closer than this are never proven free here,
/// so rounding in the closed forms (~1e-15 m on metre-sized segments) cannot call a touching
/// pair apart.
constexpr double kLayerMargin = 1e-5;

/// Segments in structure-of-arrays form (start, direction, radius, 1 / |d|² or 0 when d = 0).
struct Segs {
  std::vector<double> px, py, pz, dx, dy, dz, r, inv_dd;
  size_t size() const { return px.size(); }
  void resize(size_t n) {
    for (auto* v : {&px, &py, &pz, &dx, &dy, &dz, &r, &inv_dd}) v->assign(n, 0.0);
  }
  /// Set segment i (radius kept) from its start, direction and 1 / |d|² (0 when d = 0).
  void set_pd(size_t i, const double* p, const double* d, double inv) {
    px[i] = p[0];
    py[i] = p[1];
    pz[i] = p[2];
    dx[i] = d[0];
    dy[i] = d[1];
    dz[i] = d[2];
    inv_dd[i] = inv;
  }
  /// Set segment i from its two end points and radius.
  void set(size_t i, const double* a, const double* b, double radius) {
    px[i] = a[0];
    py[i] = a[1];
    pz[i] = a[2];
    dx[i] = b[0] - a[0];
    dy[i] = b[1] - a[1];
    dz[i] = b[2] - a[2];
    r[i] = radius;
    const double dd = dx[i] * dx[i] + dy[i] * dy[i] + dz[i] * dz[i];
    inv_dd[i] = dd > 0 ? 1.0 / dd : 0.0;
  }
};

/// Oriented boxes: centre, rotation (columns = box axes in the world), half extents.
struct Boxes {
  std::vector<double> cx, cy, cz, r00, r01, r02, r10, r11, r12, r20, r21, r22, hx, hy, hz;
  size_t size() const { return cx.size(); }
  void resize(size_t n) {
    for (auto* v :
         {&cx, &cy, &cz, &r00, &r01, &r02, &r10, &r11, &r12, &r20, &r21, &r22, &hx, &hy, &hz})
      v->assign(n, 0.0);
  }
  /// Set box i: c (3), R row-major (9), half extents h (3).
  void set(size_t i, const double* c, const double* R, const double* h) {
    cx[i] = c[0];
    cy[i] = c[1];
    cz[i] = c[2];
    r00[i] = R[0];
    r01[i] = R[1];
    r02[i] = R[2];
    r10[i] = R[3];
    r11[i] = R[4];
    r12[i] = R[5];
    r20[i] = R[6];
    r21[i] = R[7];
    r22[i] = R[8];
    hx[i] = h[0];
    hy[i] = h[1];
    hz[i] = h[2];
  }
  /// Append a box: c (3), R row-major (9), half extents h (3).
  void push(const double* c, const double* R, const double* h) {
    cx.push_back(c[0]);
    cy.push_back(c[1]);
    cz.push_back(c[2]);
    r00.push_back(R[0]);
    r01.push_back(R[1]);
    r02.push_back(R[2]);
    r10.push_back(R[3]);
    r11.push_back(R[4]);
    r12.push_back(R[5]);
    r20.push_back(R[6]);
    r21.push_back(R[7]);
    r22.push_back(R[8]);
    hx.push_back(h[0]);
    hy.push_back(h[1]);
    hz.push_back(h[2]);
  }
};

/// Axis-aligned boxes in structure-of-arrays form (lower and upper corners).
struct Aabbs {
  std::vector<double> lx, ly, lz, ux, uy, uz;
  size_t size() const { return lx.size(); }
  void push(const double* lo, const double* hi) {
    lx.push_back(lo[0]);
    ly.push_back(lo[1]);
    lz.push_back(lo[2]);
    ux.push_back(hi[0]);
    uy.push_back(hi[1]);
    uz.push_back(hi[2]);
  }
};

/// x clamped to [0, 1] (plain comparisons: the compiler turns them into vector min/max, where
/// std::fmin/fmax can stay library calls).
inline double clamp01(double x) { return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x); }

/// Squared distance between the segments p1 + s d1 and p2 + t d2 (s, t in [0, 1]), given
/// 1/|d1|² and 1/|d2|² (0 for a point). Ericson, Real-Time Collision Detection, 5.1.9,
/// branch-free: parallel segments take s = 0 first, then the clamped t, then s again.
inline double seg_seg_dist2(double p1x, double p1y, double p1z, double d1x, double d1y, double d1z,
                            double inv_a, double p2x, double p2y, double p2z, double d2x,
                            double d2y, double d2z, double inv_e) {
  const double rx = p1x - p2x, ry = p1y - p2y, rz = p1z - p2z;
  const double a = d1x * d1x + d1y * d1y + d1z * d1z;
  const double e = d2x * d2x + d2y * d2y + d2z * d2z;
  const double b = d1x * d2x + d1y * d2y + d1z * d2z;
  const double c = d1x * rx + d1y * ry + d1z * rz;
  const double f = d2x * rx + d2y * ry + d2z * rz;
  const double denom = a * e - b * b;  // >= 0 up to rounding
  const double num = b * f - c * e;
  // Parallel (or a point): s = 0. A relative threshold keeps the quotient meaningful.
  // (Bitwise & and a select on the divisor keep the loop free of branches.)
  const bool general = (denom > 1e-12 * a * e) & (denom > 0);
  const double q = num / (general ? denom : 1.0);
  double s = clamp01(general ? q : 0.0);
  double t = (b * s + f) * inv_e;
  const bool clamp_t = !((t > 0.0) & (t < 1.0));
  t = clamp01(t);
  const double s2 = clamp01((b * t - c) * inv_a);
  s = clamp_t ? s2 : s;
  const double x = rx + d1x * s - d2x * t;
  const double y = ry + d1y * s - d2y * t;
  const double z = rz + d1z * s - d2z * t;
  return x * x + y * y + z * z;
}

/// Segment i of `a` against segment j of `b`: true when apart (proven free).
inline bool apart(const Segs& a, size_t i, const Segs& b, size_t j) {
  const double d2 =
      seg_seg_dist2(a.px[i], a.py[i], a.pz[i], a.dx[i], a.dy[i], a.dz[i], a.inv_dd[i], b.px[j],
                    b.py[j], b.pz[j], b.dx[j], b.dy[j], b.dz[j], b.inv_dd[j]);
  const double rr = a.r[i] + b.r[j] + kLayerMargin;
  return d2 > rr * rr;
}

/// Segment i of `a` against segment j of `b`, both exact capsules (or spheres): true when they
/// provably touch, i.e. the distance between the segments is below the sum of the radii minus
/// kLayerMargin (so that rounding cannot call a pair that only grazes colliding).
inline bool overlap(const Segs& a, size_t i, const Segs& b, size_t j) {
  const double rr = a.r[i] + b.r[j] - kLayerMargin;
  if (!(rr > 0)) return false;
  const double d2 =
      seg_seg_dist2(a.px[i], a.py[i], a.pz[i], a.dx[i], a.dy[i], a.dz[i], a.inv_dd[i], b.px[j],
                    b.py[j], b.pz[j], b.dx[j], b.dy[j], b.dz[j], b.inv_dd[j]);
  return d2 < rr * rr;
}

/// Capsule (segment i of `a`, an exact capsule or sphere) against box j of `b`: true when they
/// provably touch: some point of the segment lies inside the box shrunk by kLayerMargin on
/// every side, or within the radius minus kLayerMargin of the box. The points tried are the
/// segment's stretch inside the shrunk box (slab clipping) and the minimiser of the distance to
/// the box along the segment (golden-section search on that convex function; any point of the
/// segment is a valid witness, so an inexact minimiser only weakens the proof).
bool overlap_box(const Segs& a, size_t i, const Boxes& b, size_t j);

/// Capsule (segment i of `a`) against segments [begin, end) of `s`: near[k - begin] = 1 when
/// in doubt, 0 when apart. Vectorised over k.
void segs_near(const Segs& a, size_t i, const Segs& s, size_t begin, size_t end,
               unsigned char* near);
/// Capsule (segment i of `a`) against boxes [begin, end): near[k - begin] = 1 when in doubt.
/// A separating axis (the 3 box axes and the 3 cross products with the segment) between the
/// segment and the box grown by the radius on every side (which contains the box swept by the
/// ball) proves the pair apart. Vectorised over k.
void boxes_near(const Segs& a, size_t i, const Boxes& b, size_t begin, size_t end,
                unsigned char* near);
/// Boxes [begin, end) of `b` against the box lo, hi: near[k - begin] = 1 when they overlap
/// (or come within the margin). Vectorised over k.
void aabbs_near(const double* lo, const double* hi, const Aabbs& b, size_t begin, size_t end,
                unsigned char* near);
/// Pairs of axis-aligned boxes, box b being lo[3b .. 3b+2], hi[3b .. 3b+2]: near[k] = 1 unless
/// boxes la[k] and lb[k] are apart by more than the margin on some axis (k in [0, n)).
/// Vectorised over k (gathered loads).
void box_pairs_near(const double* lo, const double* hi, const int* la, const int* lb, size_t n,
                    unsigned char* near);
/// Spheres (x, y, z, r)[begin, end) against one sphere c, rc: near[k - begin] = 1 unless the
/// centres are farther apart than the radii (plus the margin). Vectorised over k.
void spheres_near(const double* c, double rc, const double* x, const double* y, const double* z,
                  const double* r, size_t begin, size_t end, unsigned char* near);

}  // namespace hp::layer
