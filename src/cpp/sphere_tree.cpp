// Sphere trees of the auxiliary meshes (see sphere_tree.hpp): build, containment check and
// the two traversals (cloned for AVX2 and the baseline, as the capsule layer's kernels).
#include "sphere_tree.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "capsule_layer.hpp"

namespace hp::layer {

namespace {

double dist2(const double* a, const double* b) {
  const double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return x * x + y * y + z * z;
}

/// Cut every triangle into pieces with edges <= rho (halving the longest edge); false when
/// that makes more than kMaxPieces.
bool cut(const std::vector<double>& V, const std::vector<int>& T, double rho,
         std::vector<double>& P, std::vector<std::uint32_t>& ptri) {
  P.clear();
  ptri.clear();
  const double rr = rho * rho;
  std::vector<double> st;
  for (size_t f = 0; 3 * f < T.size(); ++f) {
    st.clear();
    for (int v = 0; v < 3; ++v)
      for (int c = 0; c < 3; ++c) st.push_back(V[3 * static_cast<size_t>(T[3 * f + v]) + c]);
    while (!st.empty()) {
      double t[9];
      std::copy(st.end() - 9, st.end(), t);
      st.resize(st.size() - 9);
      const double e[3] = {dist2(t, t + 3), dist2(t + 3, t + 6), dist2(t + 6, t)};
      const int k = static_cast<int>(std::max_element(e, e + 3) - e);
      if (e[k] <= rr) {
        P.insert(P.end(), t, t + 9);
        ptri.push_back(static_cast<std::uint32_t>(f));
        if (ptri.size() > kMaxPieces) return false;
        continue;
      }
      // Edge (a, b) = vertices k, k+1; c the third: (a, m, c) and (m, b, c).
      const double* a = t + 3 * k;
      const double* b = t + 3 * ((k + 1) % 3);
      const double* c = t + 3 * ((k + 2) % 3);
      const double m[3] = {0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])};
      for (const double* q : {a, m, c, m, b, c}) st.insert(st.end(), q, q + 3);
    }
  }
  return true;
}

struct Builder {
  const std::vector<double>& P;  // pieces, 9 each
  double rho;
  SphereTree& t;
  std::vector<std::uint32_t> idx;  // piece order
  std::vector<double> cen;         // piece centroids
  std::vector<std::uint32_t> parent, piece_leaf;

  /// Smallest of two enclosing spheres of the pieces idx[b, e): around the centre of their
  /// box, around the mean of their vertices.
  void sphere(size_t b, size_t e, double* c, double& r) const {
    double lo[3], hi[3], mean[3] = {0, 0, 0};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::numeric_limits<double>::infinity();
      hi[a] = -lo[a];
    }
    for (size_t i = b; i < e; ++i)
      for (int v = 0; v < 3; ++v)
        for (int a = 0; a < 3; ++a) {
          const double x = P[9 * idx[i] + 3 * v + a];
          lo[a] = std::min(lo[a], x);
          hi[a] = std::max(hi[a], x);
          mean[a] += x;
        }
    double best = std::numeric_limits<double>::infinity();
    const double nv = 3.0 * static_cast<double>(e - b);
    const double box[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
    const double avg[3] = {mean[0] / nv, mean[1] / nv, mean[2] / nv};
    for (const double* cc : {box, avg}) {
      double m2 = 0;
      for (size_t i = b; i < e; ++i)
        for (int v = 0; v < 3; ++v) m2 = std::max(m2, dist2(&P[9 * idx[i] + 3 * v], cc));
      if (m2 < best) {
        best = m2;
        std::copy(cc, cc + 3, c);
      }
    }
    // Outward rounding: sqrt and the sums above are within a few ulp.
    r = std::sqrt(best) * (1 + 1e-12) + 1e-12;
  }

  size_t add() {
    for (auto* v : {&t.x, &t.y, &t.z, &t.r}) v->push_back(0.0);
    t.first.push_back(0);
    t.count.push_back(0);
    parent.push_back(0);
    return t.size() - 1;
  }

  void fill(size_t k, size_t b, size_t e) {
    double c[3], r;
    sphere(b, e, c, r);
    t.x[k] = c[0];
    t.y[k] = c[1];
    t.z[k] = c[2];
    t.r[k] = r;
    if (r <= rho || e - b == 1) {
      for (size_t i = b; i < e; ++i) piece_leaf[idx[i]] = static_cast<std::uint32_t>(k);
      return;
    }
    // Up to 8 children: three rounds of median splits along the widest spread of centroids.
    std::vector<std::pair<size_t, size_t>> parts{{b, e}}, next;
    for (int round = 0; round < 3; ++round) {
      next.clear();
      for (const auto& [pb, pe] : parts) {
        if (pe - pb < 2) {
          next.emplace_back(pb, pe);
          continue;
        }
        double lo[3], hi[3];
        for (int a = 0; a < 3; ++a) lo[a] = hi[a] = cen[3 * idx[pb] + a];
        for (size_t i = pb; i < pe; ++i)
          for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], cen[3 * idx[i] + a]);
            hi[a] = std::max(hi[a], cen[3 * idx[i] + a]);
          }
        int ax = 0;
        for (int a = 1; a < 3; ++a)
          if (hi[a] - lo[a] > hi[ax] - lo[ax]) ax = a;
        const size_t mid = pb + (pe - pb) / 2;
        std::nth_element(
            idx.begin() + static_cast<std::ptrdiff_t>(pb),
            idx.begin() + static_cast<std::ptrdiff_t>(mid),
            idx.begin() + static_cast<std::ptrdiff_t>(pe),
            [&](std::uint32_t u, std::uint32_t w) { return cen[3 * u + ax] < cen[3 * w + ax]; });
        next.emplace_back(pb, mid);
        next.emplace_back(mid, pe);
      }
      parts.swap(next);
    }
    const size_t f = t.size();
    for (size_t i = 0; i < parts.size(); ++i) parent[add()] = static_cast<std::uint32_t>(k);
    t.first[k] = static_cast<std::uint32_t>(f);
    t.count[k] = static_cast<std::uint8_t>(parts.size());
    for (size_t i = 0; i < parts.size(); ++i) fill(f + i, parts[i].first, parts[i].second);
  }
};

/// Spheres [0, n) of (x, y, z, r) against the sphere c, rc: near[k] (inlined into each clone
/// of the traversal, where it vectorises).
inline void children_near(const double* __restrict x, const double* __restrict y,
                          const double* __restrict z, const double* __restrict r, size_t n,
                          const double* c, double rc, unsigned char* __restrict near) {
  const double cx = c[0], cy = c[1], cz = c[2], r1 = rc + kLayerMargin;
  for (size_t k = 0; k < n; ++k) {
    const double ex = x[k] - cx, ey = y[k] - cy, ez = z[k] - cz;
    const double s = r1 + r[k];
    near[k] = ex * ex + ey * ey + ez * ez > s * s ? 0 : 1;
  }
}

}  // namespace

size_t SphereTree::n_leaves() const {
  return static_cast<size_t>(std::count(count.begin(), count.end(), 0));
}

SphereTree build_sphere_tree(const std::vector<double>& V, const std::vector<int>& T,
                             double leaf_radius, SphereTreeProof* proof) {
  SphereTree t;
  // Every triangle is at least one piece: a mesh of more than kMaxPieces triangles gets no
  // tree (its pairs go to Coal's mesh tests), where the radius retries below would never end.
  if (T.size() < 3 || !(leaf_radius > 0) || T.size() / 3 > kMaxPieces) return t;
  // A vertex that is NaN or infinite never cuts (the Python side refuses such meshes first).
  for (double v : V)
    if (!std::isfinite(v)) return t;
  std::vector<double> P;
  std::vector<std::uint32_t> ptri;
  double rho = leaf_radius;
  while (!cut(V, T, rho, P, ptri)) rho *= 1.5;
  const size_t n = ptri.size();
  Builder bd{P, rho, t, {}, {}, {}, {}};
  bd.idx.resize(n);
  bd.cen.resize(3 * n);
  bd.piece_leaf.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    bd.idx[i] = static_cast<std::uint32_t>(i);
    for (int a = 0; a < 3; ++a)
      bd.cen[3 * i + a] = (P[9 * i + a] + P[9 * i + 3 + a] + P[9 * i + 6 + a]) / 3.0;
  }
  bd.add();
  bd.fill(0, 0, n);
  t.leaf_radius = rho;
  // Leaf -> the triangles cut into it (each once).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> lt(n);
  for (size_t i = 0; i < n; ++i) lt[i] = {bd.piece_leaf[i], ptri[i]};
  std::sort(lt.begin(), lt.end());
  lt.erase(std::unique(lt.begin(), lt.end()), lt.end());
  t.tri_off.assign(t.size() + 1, 0);
  for (const auto& [leaf, tri] : lt) ++t.tri_off[leaf + 1];
  for (size_t k = 0; k < t.size(); ++k) t.tri_off[k + 1] += t.tri_off[k];
  t.tris.reserve(lt.size());
  for (const auto& [leaf, tri] : lt) t.tris.push_back(tri);
  t.V = V;
  t.T = T;
  if (proof) {
    proof->pieces = std::move(P);
    proof->piece_tri = std::move(ptri);
    proof->piece_leaf = std::move(bd.piece_leaf);
    proof->parent = std::move(bd.parent);
  }
  return t;
}

std::pair<double, double> sphere_tree_excess(const SphereTree& t, const SphereTreeProof& p,
                                             const std::vector<double>& V,
                                             const std::vector<int>& T) {
  double excess = -std::numeric_limits<double>::infinity();
  const size_t n = p.piece_tri.size();
  const auto area = [](const double* a, const double* b, const double* c) {
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double x = u[1] * v[2] - u[2] * v[1], y = u[2] * v[0] - u[0] * v[2],
                 z = u[0] * v[1] - u[1] * v[0];
    return 0.5 * std::sqrt(x * x + y * y + z * z);
  };
  std::vector<double> sum(T.size() / 3, 0.0);
  std::vector<char> seen(T.size() / 3, 0);
  for (size_t i = 0; i < n; ++i) {
    const double* q = &p.pieces[9 * i];
    sum[p.piece_tri[i]] += area(q, q + 3, q + 6);
    seen[p.piece_tri[i]] = 1;
    for (std::uint32_t k = p.piece_leaf[i];; k = p.parent[k]) {
      const double c[3] = {t.x[k], t.y[k], t.z[k]};
      for (int v = 0; v < 3; ++v)
        excess = std::max(excess, std::sqrt(dist2(q + 3 * v, c)) - t.r[k]);
      if (k == 0) break;
    }
  }
  double gap = 0;
  for (size_t f = 0; f < sum.size(); ++f) {
    const double* a = &V[3 * static_cast<size_t>(T[3 * f])];
    const double* b = &V[3 * static_cast<size_t>(T[3 * f + 1])];
    const double* c = &V[3 * static_cast<size_t>(T[3 * f + 2])];
    const double A = area(a, b, c);
    if (!seen[f]) return {std::numeric_limits<double>::infinity(), 1.0};
    gap = std::max(gap, std::fabs(sum[f] - A) / std::max(A, 1e-300));
  }
  return {excess, gap};
}

HP_LAYER_CLONES bool trees_apart(const SphereTree& a, const SphereTree& b, const double* R,
                                 const double* t, std::vector<std::uint32_t>& stack) {
  if (a.size() == 0 || b.size() == 0) return false;
  const double* __restrict ax = a.x.data(), * __restrict ay = a.y.data(), * __restrict az = a.z.data(), * __restrict ar = a.r.data();
  const double* __restrict bx = b.x.data(), * __restrict by = b.y.data(), * __restrict bz = b.z.data(), * __restrict br = b.r.data();
  unsigned char near[16];  // <= 8 children (16: room for a vector store)
  // Node j of b in a's frame, node i of a in b's frame.
  const auto in_a = [&](std::uint32_t j, double* c) {
    c[0] = R[0] * bx[j] + R[1] * by[j] + R[2] * bz[j] + t[0];
    c[1] = R[3] * bx[j] + R[4] * by[j] + R[5] * bz[j] + t[1];
    c[2] = R[6] * bx[j] + R[7] * by[j] + R[8] * bz[j] + t[2];
  };
  const auto in_b = [&](std::uint32_t i, double* c) {
    const double u = ax[i] - t[0], v = ay[i] - t[1], w = az[i] - t[2];
    c[0] = R[0] * u + R[3] * v + R[6] * w;
    c[1] = R[1] * u + R[4] * v + R[7] * w;
    c[2] = R[2] * u + R[5] * v + R[8] * w;
  };
  const auto test = [&](const double* x, const double* y, const double* z, const double* r,
                        size_t f, size_t n, const double* c,
                        double rc) { children_near(x + f, y + f, z + f, r + f, n, c, rc, near); };
  double c[3];
  in_a(0, c);
  test(ax, ay, az, ar, 0, 1, c, br[0]);
  if (!near[0]) return true;
  if (a.count[0] == 0 && b.count[0] == 0) return false;
  stack.clear();
  stack.push_back(0);
  stack.push_back(0);
  while (!stack.empty()) {
    const std::uint32_t j = stack.back();
    stack.pop_back();
    const std::uint32_t i = stack.back();
    stack.pop_back();
    const bool leaf_i = a.count[i] == 0, leaf_j = b.count[j] == 0;
    if (!leaf_i && (leaf_j || ar[i] >= br[j])) {  // open the node of a
      in_a(j, c);
      const size_t f = a.first[i], n = a.count[i];
      test(ax, ay, az, ar, f, n, c, br[j]);
      for (size_t k = 0; k < n; ++k) {
        if (!near[k]) continue;
        const auto ci = static_cast<std::uint32_t>(f + k);
        if (leaf_j && a.count[ci] == 0) return false;
        stack.push_back(ci);
        stack.push_back(j);
      }
    } else {  // open the node of b
      in_b(i, c);
      const size_t f = b.first[j], n = b.count[j];
      test(bx, by, bz, br, f, n, c, ar[i]);
      for (size_t k = 0; k < n; ++k) {
        if (!near[k]) continue;
        const auto cj = static_cast<std::uint32_t>(f + k);
        if (leaf_i && b.count[cj] == 0) return false;
        stack.push_back(i);
        stack.push_back(cj);
      }
    }
  }
  return true;
}

namespace {

void sub(const double* a, const double* b, double* o) {
  o[0] = a[0] - b[0];
  o[1] = a[1] - b[1];
  o[2] = a[2] - b[2];
}
void cross3(const double* a, const double* b, double* o) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}
double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// An edge of p through the interior of q, by more than the margin.
bool edge_through(const double* p, const double* q) {
  double e1[3], e2[3], n[3];
  sub(q + 3, q, e1);
  sub(q + 6, q, e2);
  cross3(e1, e2, n);
  const double nn = std::sqrt(dot3(n, n));
  if (!(nn > 1e-18)) return false;  // degenerate q
  for (int a = 0; a < 3; ++a) n[a] /= nn;
  double sd[3];
  for (int v = 0; v < 3; ++v) {
    double w[3];
    sub(p + 3 * v, q, w);
    sd[v] = dot3(n, w);  // signed distance of p's vertex v to q's plane
  }
  for (int e = 0; e < 3; ++e) {
    const int u = e, v = (e + 1) % 3;
    if (!((sd[u] > kCrossMargin && sd[v] < -kCrossMargin) ||
          (sd[u] < -kCrossMargin && sd[v] > kCrossMargin)))
      continue;
    const double s = sd[u] / (sd[u] - sd[v]);
    double x[3];
    for (int a = 0; a < 3; ++a) x[a] = p[3 * u + a] + s * (p[3 * v + a] - p[3 * u + a]);
    // Inside q by more than the margin from each edge line (in q's plane; x is in it up to
    // rounding).
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
      const double* a0 = q + 3 * k;
      const double* a1 = q + 3 * ((k + 1) % 3);
      double d[3], w[3], c[3];
      sub(a1, a0, d);
      sub(x, a0, w);
      cross3(d, w, c);
      const double len = std::sqrt(dot3(d, d));
      inside = dot3(c, n) > kCrossMargin * len;
    }
    if (inside) return true;
  }
  return false;
}

/// The point x (solid frame) inside the solid by more than the margin.
bool inside(const Solid& s, const double* x) {
  const double m = kCrossMargin;
  switch (s.kind) {
    case Solid::kSphere: return dot3(x, x) < (s.r - m) * (s.r - m) && s.r > m;
    case Solid::kCapsule: {
      const double z = std::max(-s.h, std::min(s.h, x[2]));
      const double w[3] = {x[0], x[1], x[2] - z};
      return s.r > m && dot3(w, w) < (s.r - m) * (s.r - m);
    }
    case Solid::kCylinder:
      return s.r > m && x[0] * x[0] + x[1] * x[1] < (s.r - m) * (s.r - m) &&
             std::fabs(x[2]) < s.h - m;
    case Solid::kBox:
      return std::fabs(x[0]) < s.hx - m && std::fabs(x[1]) < s.hy - m && std::fabs(x[2]) < s.hz - m;
  }
  return false;
}

/// The segment c0-c1 through the interior of triangle q at a point inside the solid.
bool segment_through(const Solid& s, const double* c0, const double* c1, const double* q) {
  double e1[3], e2[3], n[3];
  sub(q + 3, q, e1);
  sub(q + 6, q, e2);
  cross3(e1, e2, n);
  const double nn = std::sqrt(dot3(n, n));
  if (!(nn > 1e-18)) return false;
  for (int a = 0; a < 3; ++a) n[a] /= nn;
  double w0[3], w1[3];
  sub(c0, q, w0);
  sub(c1, q, w1);
  const double s0 = dot3(n, w0), s1 = dot3(n, w1);
  if (!((s0 > kCrossMargin && s1 < -kCrossMargin) || (s0 < -kCrossMargin && s1 > kCrossMargin)))
    return false;
  const double f = s0 / (s0 - s1);
  double x[3];
  for (int a = 0; a < 3; ++a) x[a] = c0[a] + f * (c1[a] - c0[a]);
  for (int k = 0; k < 3; ++k) {
    const double* a0 = q + 3 * k;
    const double* a1 = q + 3 * ((k + 1) % 3);
    double d[3], w[3], c[3];
    sub(a1, a0, d);
    sub(x, a0, w);
    cross3(d, w, c);
    if (!(dot3(c, n) > kCrossMargin * std::sqrt(dot3(d, d)))) return false;
  }
  return inside(s, x);
}

/// The solid's axis c0-c1 in its own frame: a capsule's or cylinder's, a box's longest
/// middle line, a sphere's centre (c0 = c1); its points lie inside the solid.
void solid_axis(const Solid& s, double* c0, double* c1) {
  for (int c = 0; c < 3; ++c) c0[c] = c1[c] = 0;
  if (s.kind == Solid::kCapsule || s.kind == Solid::kCylinder) {
    c0[2] = -s.h;
    c1[2] = s.h;
  } else if (s.kind == Solid::kBox) {
    const double hs[3] = {s.hx, s.hy, s.hz};
    const int k = static_cast<int>(std::max_element(hs, hs + 3) - hs);
    c0[k] = -hs[k];
    c1[k] = hs[k];
  }
}

}  // namespace

namespace {

/// Distance (>= 0) from x (solid frame) to the solid, and the depth (>= 0) of x inside it:
/// the distance from x to the solid's boundary when x is inside.
void solid_dist(const Solid& s, const double* x, double& out, double& in) {
  double d = 0;
  switch (s.kind) {
    case Solid::kSphere: d = std::sqrt(dot3(x, x)) - s.r; break;
    case Solid::kCapsule: {
      const double z = std::max(-s.h, std::min(s.h, x[2]));
      const double w[3] = {x[0], x[1], x[2] - z};
      d = std::sqrt(dot3(w, w)) - s.r;
      break;
    }
    case Solid::kCylinder: {
      const double a = std::sqrt(x[0] * x[0] + x[1] * x[1]) - s.r, b = std::fabs(x[2]) - s.h;
      const double pa = std::max(a, 0.0), pb = std::max(b, 0.0);
      d = pa > 0 || pb > 0 ? std::sqrt(pa * pa + pb * pb) : std::max(a, b);
      break;
    }
    case Solid::kBox: {
      const double q[3] = {std::fabs(x[0]) - s.hx, std::fabs(x[1]) - s.hy, std::fabs(x[2]) - s.hz};
      const double p[3] = {std::max(q[0], 0.0), std::max(q[1], 0.0), std::max(q[2], 0.0)};
      d = p[0] > 0 || p[1] > 0 || p[2] > 0 ? std::sqrt(dot3(p, p))
                                           : std::max(q[0], std::max(q[1], q[2]));
      break;
    }
  }
  out = std::max(d, 0.0);
  in = std::max(-d, 0.0);
}

/// The point of the solid closest to x (solid frame; x outside it).
void solid_closest(const Solid& s, const double* x, double* p) {
  switch (s.kind) {
    case Solid::kSphere: {
      const double n = std::sqrt(dot3(x, x));
      for (int c = 0; c < 3; ++c) p[c] = n > 0 ? x[c] * s.r / n : 0.0;
      return;
    }
    case Solid::kCapsule: {
      const double z = std::max(-s.h, std::min(s.h, x[2]));
      const double w[3] = {x[0], x[1], x[2] - z};
      const double n = std::sqrt(dot3(w, w));
      for (int c = 0; c < 3; ++c) p[c] = n > 0 ? w[c] * s.r / n : 0.0;
      p[2] += z;
      return;
    }
    case Solid::kCylinder: {
      const double rho = std::sqrt(x[0] * x[0] + x[1] * x[1]);
      const double f = rho > s.r ? s.r / rho : 1.0;
      p[0] = x[0] * f;
      p[1] = x[1] * f;
      p[2] = std::max(-s.h, std::min(s.h, x[2]));
      return;
    }
    case Solid::kBox:
      p[0] = std::max(-s.hx, std::min(s.hx, x[0]));
      p[1] = std::max(-s.hy, std::min(s.hy, x[1]));
      p[2] = std::max(-s.hz, std::min(s.hz, x[2]));
      return;
  }
}

/// max over the solid of w . x (the solids are symmetric about their origin).
double support(const Solid& s, const double* w) {
  switch (s.kind) {
    case Solid::kSphere: return s.r * std::sqrt(dot3(w, w));
    case Solid::kCapsule: return s.h * std::fabs(w[2]) + s.r * std::sqrt(dot3(w, w));
    case Solid::kCylinder:
      return s.h * std::fabs(w[2]) + s.r * std::sqrt(w[0] * w[0] + w[1] * w[1]);
    case Solid::kBox:
      return s.hx * std::fabs(w[0]) + s.hy * std::fabs(w[1]) + s.hz * std::fabs(w[2]);
  }
  return 0;
}

/// The plane w . x = support(w) + margin separates the triangle q (solid frame) from the
/// solid: every vertex beyond it (w need not be a unit vector).
bool separates(const Solid& s, const double* w, const double* q) {
  const double ww = dot3(w, w);
  if (!(ww > 1e-30)) return false;
  const double lo = std::min(dot3(w, q), std::min(dot3(w, q + 3), dot3(w, q + 6)));
  return lo > support(s, w) + kLayerMargin * std::sqrt(ww);
}

/// The parameters (s, t) of the closest points of the segments p1 + s d1, p2 + t d2 (both in
/// [0, 1]; Ericson 5.1.9). Any pair of points is a valid witness for the callers.
void closest_params(const double* p1, const double* d1, const double* p2, const double* d2,
                    double& s, double& t) {
  double r[3];
  sub(p1, p2, r);
  const double a = dot3(d1, d1), e = dot3(d2, d2), f = dot3(d2, r);
  if (a <= 1e-30 && e <= 1e-30) {
    s = t = 0;
    return;
  }
  if (a <= 1e-30) {
    s = 0;
    t = clamp01(f / e);
    return;
  }
  const double c = dot3(d1, r);
  if (e <= 1e-30) {
    t = 0;
    s = clamp01(-c / a);
    return;
  }
  const double b = dot3(d1, d2), den = a * e - b * b;
  s = den > 1e-12 * a * e ? clamp01((b * f - c * e) / den) : 0.0;
  t = (b * s + f) / e;
  if (t < 0) {
    t = 0;
    s = clamp01(-c / a);
  } else if (t > 1) {
    t = 1;
    s = clamp01((b - c) / a);
  }
}

/// Subdivision levels of a triangle in doubt (subdivided).
constexpr int kMaxSplit = 6;

/// The part of triangle q (solid frame) inside the leaf sphere leaf = (x, y, z, r) against the
/// solid, by subdividing q (midpoints, 4 children) down to kMaxSplit levels: a piece whose
/// bounding sphere (centroid, farthest vertex) misses the leaf sphere holds none of the leaf's
/// pieces of q (they lie in the leaf sphere) and is skipped; a piece whose bounding sphere is
/// apart from the solid (by the margin), or below the top level beyond the plane through the
/// solid's point closest to its centroid (normal: their offset), is apart; a piece vertex, its
/// centroid or its bounding sphere inside the solid (by kCrossMargin) proves a hit; a piece
/// left at the last level leaves the doubt.
int subdivided(const Solid& s, const double* q, const double* leaf) {
  struct Piece {
    double v[9];
    int level;
  };
  Piece st[4 * kMaxSplit + 4];
  int n = 0;
  std::copy(q, q + 9, st[n].v);
  st[n++].level = 0;
  bool doubt = false;
  while (n > 0) {
    const Piece p = st[--n];
    double c[3], rr = 0;
    for (int k = 0; k < 3; ++k) c[k] = (p.v[k] + p.v[3 + k] + p.v[6 + k]) / 3.0;
    for (int v = 0; v < 3; ++v) rr = std::max(rr, dist2(c, p.v + 3 * v));
    const double R = std::sqrt(rr) * (1 + 1e-12) + 1e-15;
    if (std::sqrt(dist2(c, leaf)) > R + leaf[3] + kLayerMargin) continue;
    double out, in;
    solid_dist(s, c, out, in);
    if (out > R + kLayerMargin) continue;
    if (in > R + kCrossMargin) return kSolidHit;
    if (in > kCrossMargin) return kSolidHit;  // the centroid
    if (p.level > 0) {
      // The plane through the solid's point closest to the centroid, normal to their offset.
      double x[3], w[3];
      solid_closest(s, c, x);
      sub(c, x, w);
      if (out > 0 && separates(s, w, p.v)) continue;
      for (int v = 0; v < 3; ++v) {
        solid_dist(s, p.v + 3 * v, out, in);
        if (in > kCrossMargin) return kSolidHit;
      }
    }
    if (p.level >= kMaxSplit) {
      doubt = true;
      continue;
    }
    double m[9];  // edge midpoints: 01, 12, 20
    for (int e = 0; e < 3; ++e)
      for (int k = 0; k < 3; ++k)
        m[3 * e + k] = 0.5 * (p.v[3 * e + k] + p.v[3 * ((e + 1) % 3) + k]);
    const double* a = p.v;
    const double* b = p.v + 3;
    const double* cc = p.v + 6;
    const double* kids[4][3] = {
        {a, m, m + 6}, {m, b, m + 3}, {m + 6, m + 3, cc}, {m, m + 3, m + 6}};
    for (const auto& kid : kids) {
      for (int v = 0; v < 3; ++v) std::copy(kid[v], kid[v] + 3, st[n].v + 3 * v);
      st[n++].level = p.level + 1;
    }
  }
  return doubt ? kSolidDoubt : kSolidApart;
}

/// Triangle q (solid frame) against the solid with axis c0-c1: kSolidHit when a point of it
/// lies inside the solid by more than kCrossMargin, kSolidApart when a plane separates them by
/// more than kLayerMargin, else the part of it inside the leaf sphere `leaf` decides
/// (subdivided).
int triangle_solid(const Solid& s, const double* q, const double* c0, const double* c1,
                   const double* leaf) {
  // Witness points: the vertices, the centroid, and the point of each edge closest to the axis.
  double pts[7][3];
  for (int v = 0; v < 3; ++v)
    for (int c = 0; c < 3; ++c) pts[v][c] = q[3 * v + c];
  for (int c = 0; c < 3; ++c) pts[3][c] = (q[c] + q[3 + c] + q[6 + c]) / 3.0;
  double ax[3];
  sub(c1, c0, ax);
  for (int e = 0; e < 3; ++e) {
    const double* u = q + 3 * e;
    const double* w = q + 3 * ((e + 1) % 3);
    double d[3];
    sub(w, u, d);
    double se, ta;
    closest_params(u, d, c0, ax, se, ta);
    for (int c = 0; c < 3; ++c) pts[4 + e][c] = u[c] + se * d[c];
  }
  double out[7];
  int best = 0;
  for (int k = 0; k < 7; ++k) {
    double in;
    solid_dist(s, pts[k], out[k], in);
    if (in > kCrossMargin) return kSolidHit;
    if (out[k] < out[best]) best = k;
  }
  if (s.kind != Solid::kSphere && segment_through(s, c0, c1, q)) return kSolidHit;
  // Separating directions: the triangle's normal, the solid's axes, and from the solid's
  // closest point to each witness point outside it.
  double e1[3], e2[3], n[3];
  sub(q + 3, q, e1);
  sub(q + 6, q, e2);
  cross3(e1, e2, n);
  const double mn[3] = {-n[0], -n[1], -n[2]};
  if (separates(s, n, q) || separates(s, mn, q)) return kSolidApart;
  for (int c = 0; c < 3; ++c) {
    double w[3] = {0, 0, 0};
    w[c] = 1;
    if (separates(s, w, q)) return kSolidApart;
    w[c] = -1;
    if (separates(s, w, q)) return kSolidApart;
  }
  for (int k = 0; k < 7; ++k) {
    if (!(out[k] > 0)) continue;
    double p[3], w[3];
    solid_closest(s, pts[k], p);
    sub(pts[k], p, w);
    if (separates(s, w, q)) return kSolidApart;
  }
  return subdivided(s, q, leaf);
}

/// tree_solid_test; with `doubt`, the triangles left in doubt are appended to it (cleared
/// when the budget runs out).
int solid_walk(const SphereTree& a, const Solid& s, std::vector<std::uint32_t>& stack, int budget,
               std::vector<std::uint32_t>* doubt_tris) {
  if (a.size() == 0 || a.tri_off.empty()) return kSolidDoubt;
  double c0[3], c1[3];
  solid_axis(s, c0, c1);
  const auto to_solid = [&](const double* x, double* y) {
    for (int c = 0; c < 3; ++c)
      y[c] = s.R[3 * c] * x[0] + s.R[3 * c + 1] * x[1] + s.R[3 * c + 2] * x[2] + s.t[c];
  };
  // A node whose sphere lies inside the solid holds pieces of triangles there (every node has
  // leaves below it, and every leaf pieces; the sphere holds them), so the mesh touches it.
  const auto has_piece = [&](std::uint32_t i) {
    while (a.count[i] > 0) i = a.first[i];
    return a.tri_off[i] < a.tri_off[i + 1];
  };
  bool doubt = false;
  stack.clear();
  stack.push_back(0);
  while (!stack.empty()) {
    const std::uint32_t i = stack.back();
    stack.pop_back();
    const double c[3] = {a.x[i], a.y[i], a.z[i]};
    double y[3], out, in;
    to_solid(c, y);
    solid_dist(s, y, out, in);
    if (out > a.r[i] + kLayerMargin) continue;  // apart
    if (in > a.r[i] + kCrossMargin && has_piece(i)) return kSolidHit;
    if (a.count[i] > 0) {
      for (std::uint32_t k = a.first[i]; k < a.first[i] + a.count[i]; ++k) stack.push_back(k);
      continue;
    }
    if (budget-- <= 0) {
      if (doubt_tris) doubt_tris->clear();
      return kSolidDoubt;
    }
    for (std::uint32_t u = a.tri_off[i]; u < a.tri_off[i + 1]; ++u) {
      double q[9];
      const size_t f = a.tris[u];
      for (int v = 0; v < 3; ++v)
        to_solid(&a.V[3 * static_cast<size_t>(a.T[3 * f + v])], q + 3 * v);
      const double leaf[4] = {y[0], y[1], y[2], a.r[i]};
      const int r = triangle_solid(s, q, c0, c1, leaf);
      if (r == kSolidHit) return kSolidHit;
      if (r == kSolidDoubt) {
        doubt = true;
        if (doubt_tris) doubt_tris->push_back(static_cast<std::uint32_t>(f));
      }
    }
  }
  return doubt ? kSolidDoubt : kSolidApart;
}

}  // namespace

int tree_solid_test(const SphereTree& a, const Solid& s, std::vector<std::uint32_t>& stack,
                    int budget) {
  return solid_walk(a, s, stack, budget, nullptr);
}

int tree_solid_doubt(const SphereTree& a, const Solid& s, std::vector<std::uint32_t>& stack,
                     int budget, std::vector<std::uint32_t>& doubt) {
  doubt.clear();
  const int v = solid_walk(a, s, stack, budget, &doubt);
  if (v != kSolidDoubt) {
    doubt.clear();
    return v;
  }
  std::sort(doubt.begin(), doubt.end());
  doubt.erase(std::unique(doubt.begin(), doubt.end()), doubt.end());
  return v;
}

bool triangles_cross(const double* p, const double* q) {
  return edge_through(p, q) || edge_through(q, p);
}

namespace {

/// A set of pairs of triangle indices, cleared in O(1) (generation stamps); open addressing.
class PairSet {
 public:
  void clear() {
    if (++gen_ == 0) {  // the stamps wrapped: start over
      std::fill(stamp_.begin(), stamp_.end(), 0);
      gen_ = 1;
    }
    n_ = 0;
  }
  /// True when (a, b) was not in the set (it is now).
  bool insert(std::uint32_t a, std::uint32_t b) {
    if (2 * (n_ + 1) > stamp_.size()) grow();
    const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | b;
    const size_t mask = stamp_.size() - 1;
    for (size_t h = hash(key) & mask;; h = (h + 1) & mask) {
      if (stamp_[h] != gen_) {
        stamp_[h] = gen_;
        key_[h] = key;
        ++n_;
        return true;
      }
      if (key_[h] == key) return false;
    }
  }

 private:
  static size_t hash(std::uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    return static_cast<size_t>(k);
  }
  void grow() {
    std::vector<std::uint64_t> keys;
    for (size_t h = 0; h < stamp_.size(); ++h)
      if (stamp_[h] == gen_) keys.push_back(key_[h]);
    const size_t size = std::max<size_t>(1024, 2 * stamp_.size());
    key_.assign(size, 0);
    stamp_.assign(size, 0);
    gen_ = 1;
    n_ = 0;
    for (const auto k : keys)
      insert(static_cast<std::uint32_t>(k >> 32), static_cast<std::uint32_t>(k));
  }
  std::vector<std::uint64_t> key_;
  std::vector<std::uint32_t> stamp_;
  std::uint32_t gen_ = 1;
  size_t n_ = 0;
};

}  // namespace

bool triangles_apart(const double* p, const double* q, double margin) {
  double ep[3][3], eq[3][3];
  for (int e = 0; e < 3; ++e) {
    sub(p + 3 * ((e + 1) % 3), p + 3 * e, ep[e]);
    sub(q + 3 * ((e + 1) % 3), q + 3 * e, eq[e]);
  }
  // The projections of both triangles on w are apart by more than margin |w|.
  const auto apart_along = [&](const double* w) {
    const double ww = dot3(w, w);
    if (!(ww > 0)) return false;
    double p0 = dot3(w, p), p1 = p0, q0 = dot3(w, q), q1 = q0;
    for (int v = 1; v < 3; ++v) {
      const double a = dot3(w, p + 3 * v), b = dot3(w, q + 3 * v);
      p0 = std::min(p0, a);
      p1 = std::max(p1, a);
      q0 = std::min(q0, b);
      q1 = std::max(q1, b);
    }
    const double m = margin * std::sqrt(ww);
    return p1 + m < q0 || q1 + m < p0;
  };
  double w[3];
  cross3(ep[0], ep[1], w);
  if (apart_along(w)) return true;
  cross3(eq[0], eq[1], w);
  if (apart_along(w)) return true;
  for (const auto& a : ep)
    for (const auto& b : eq) {
      cross3(a, b, w);
      if (apart_along(w)) return true;
    }
  return false;
}

namespace {

/// x_a = R x_b + t (R row-major).
inline void place_in_a(const double* R, const double* t, const double* x, double* c) {
  c[0] = R[0] * x[0] + R[1] * x[1] + R[2] * x[2] + t[0];
  c[1] = R[3] * x[0] + R[4] * x[1] + R[5] * x[2] + t[1];
  c[2] = R[6] * x[0] + R[7] * x[1] + R[8] * x[2] + t[2];
}

/// Triangle f of tree m's mesh (9 coordinates, m's frame).
inline void triangle_coords(const SphereTree& m, std::uint32_t f, double* out) {
  for (int v = 0; v < 3; ++v)
    for (int c = 0; c < 3; ++c)
      out[3 * v + c] = m.V[3 * static_cast<size_t>(m.T[3 * static_cast<size_t>(f) + v]) + c];
}

constexpr int kWalkDone = -1;

/// Depth first over the pairs of leaves of a and b (b placed in a's frame by R, t) whose
/// spheres lie within `gap` (m) of each other: on_leaves(i, j) for each, which returns
/// kWalkDone to go on or a verdict to stop with. kWalkDone when the walk ends.
template <class OnLeaves>
int walk_near_leaves(const SphereTree& a, const SphereTree& b, const double* R, const double* t,
                     double gap, std::vector<std::uint32_t>& stack, OnLeaves&& on_leaves) {
  const auto near = [&](std::uint32_t i, std::uint32_t j) {
    const double cb[3] = {b.x[j], b.y[j], b.z[j]};
    double c[3];
    place_in_a(R, t, cb, c);
    const double ex = a.x[i] - c[0], ey = a.y[i] - c[1], ez = a.z[i] - c[2];
    const double s = a.r[i] + b.r[j] + gap;
    return ex * ex + ey * ey + ez * ez <= s * s;
  };
  if (!near(0, 0)) return kWalkDone;
  stack.clear();
  stack.push_back(0);
  stack.push_back(0);
  while (!stack.empty()) {
    const std::uint32_t j = stack.back();
    stack.pop_back();
    const std::uint32_t i = stack.back();
    stack.pop_back();
    const bool leaf_i = a.count[i] == 0, leaf_j = b.count[j] == 0;
    if (leaf_i && leaf_j) {
      const int v = on_leaves(i, j);
      if (v != kWalkDone) return v;
    } else if (!leaf_i && (leaf_j || a.r[i] >= b.r[j])) {
      for (std::uint32_t k = a.first[i]; k < a.first[i] + a.count[i]; ++k)
        if (near(k, j)) {
          stack.push_back(k);
          stack.push_back(j);
        }
    } else {
      for (std::uint32_t k = b.first[j]; k < b.first[j] + b.count[j]; ++k)
        if (near(i, k)) {
          stack.push_back(i);
          stack.push_back(k);
        }
    }
  }
  return kWalkDone;
}

}  // namespace

int trees_doubt(const SphereTree& a, const SphereTree& b, const double* R, const double* t,
                std::vector<std::uint32_t>& stack, int budget,
                std::vector<std::pair<std::uint32_t, std::uint32_t>>& doubt) {
  doubt.clear();
  if (a.size() == 0 || b.size() == 0 || a.tri_off.empty() || b.tri_off.empty()) return kSolidDoubt;
  static thread_local PairSet seen;
  seen.clear();
  const int v =
      walk_near_leaves(a, b, R, t, kLayerMargin, stack, [&](std::uint32_t i, std::uint32_t j) {
        if (budget-- <= 0) {
          doubt.clear();
          return static_cast<int>(kSolidDoubt);
        }
        for (std::uint32_t u = a.tri_off[i]; u < a.tri_off[i + 1]; ++u) {
          double p[9];
          triangle_coords(a, a.tris[u], p);
          for (std::uint32_t w = b.tri_off[j]; w < b.tri_off[j + 1]; ++w) {
            if (!seen.insert(a.tris[u], b.tris[w])) continue;  // a pair cut into several leaves
            double qb[9], q[9];
            triangle_coords(b, b.tris[w], qb);
            for (int k = 0; k < 3; ++k) place_in_a(R, t, qb + 3 * k, q + 3 * k);
            if (triangles_cross(p, q)) {
              doubt.clear();
              return static_cast<int>(kSolidHit);
            }
            if (!triangles_apart(p, q, kLayerMargin)) doubt.emplace_back(a.tris[u], b.tris[w]);
          }
        }
        return kWalkDone;
      });
  if (v != kWalkDone) return v;
  if (doubt.empty()) return kSolidApart;
  std::sort(doubt.begin(), doubt.end());
  doubt.erase(std::unique(doubt.begin(), doubt.end()), doubt.end());
  return kSolidDoubt;
}

bool trees_clear(const SphereTree& a, const SphereTree& b, const double* R, const double* t,
                 double clearance, std::vector<std::uint32_t>& stack) {
  if (a.size() == 0 || b.size() == 0 || a.tri_off.empty() || b.tri_off.empty()) return false;
  const double gap = clearance + kLayerMargin;
  return walk_near_leaves(a, b, R, t, gap, stack, [&](std::uint32_t i, std::uint32_t j) {
           for (std::uint32_t u = a.tri_off[i]; u < a.tri_off[i + 1]; ++u) {
             double p[9];
             triangle_coords(a, a.tris[u], p);
             for (std::uint32_t w = b.tri_off[j]; w < b.tri_off[j + 1]; ++w) {
               double qb[9], q[9];
               triangle_coords(b, b.tris[w], qb);
               for (int k = 0; k < 3; ++k) place_in_a(R, t, qb + 3 * k, q + 3 * k);
               if (!triangles_apart(p, q, gap)) return 0;
             }
           }
           return kWalkDone;
         }) == kWalkDone;
}

Solid grown(const Solid& s, double clearance) {
  Solid g = s;
  if (s.kind != Solid::kBox) g.r += clearance;
  if (s.kind == Solid::kCylinder) g.h += clearance;
  if (s.kind == Solid::kBox) {
    g.hx += clearance;
    g.hy += clearance;
    g.hz += clearance;
  }
  return g;
}

HP_LAYER_CLONES bool tree_segment_apart(const SphereTree& a, const double* p, const double* d,
                                        double rc, std::vector<std::uint32_t>& stack) {
  if (a.size() == 0) return false;
  unsigned char near[16];  // <= 8 children (16: room for a vector store)
  seg_spheres_near(p, d, rc, a.x.data(), a.y.data(), a.z.data(), a.r.data(), 0, 1, near);
  if (!near[0]) return true;
  if (a.count[0] == 0) return false;
  stack.clear();
  stack.push_back(0);
  while (!stack.empty()) {
    const std::uint32_t i = stack.back();
    stack.pop_back();
    const size_t f = a.first[i], n = a.count[i];
    seg_spheres_near(p, d, rc, a.x.data(), a.y.data(), a.z.data(), a.r.data(), f, f + n, near);
    for (size_t k = 0; k < n; ++k) {
      if (!near[k]) continue;
      if (a.count[f + k] == 0) return false;
      stack.push_back(static_cast<std::uint32_t>(f + k));
    }
  }
  return true;
}

HP_LAYER_CLONES void seg_spheres_near(const double* p, const double* d, double rc, const double* x,
                                      const double* y, const double* z, const double* r,
                                      size_t begin, size_t end, unsigned char* __restrict near) {
  const double px = p[0], py = p[1], pz = p[2], dx = d[0], dy = d[1], dz = d[2];
  const double dd = dx * dx + dy * dy + dz * dz;
  const double inv = dd > 0 ? 1.0 / dd : 0.0, r1 = rc + kLayerMargin;
  for (size_t k = begin; k < end; ++k) {
    const double ex = x[k] - px, ey = y[k] - py, ez = z[k] - pz;
    const double s = clamp01((ex * dx + ey * dy + ez * dz) * inv);
    const double fx = ex - s * dx, fy = ey - s * dy, fz = ez - s * dz;
    const double R = r1 + r[k];
    near[k - begin] = fx * fx + fy * fy + fz * fz > R * R ? 0 : 1;
  }
}

}  // namespace hp::layer
