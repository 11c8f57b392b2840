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
  if (T.size() < 3 || !(leaf_radius > 0)) return t;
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
