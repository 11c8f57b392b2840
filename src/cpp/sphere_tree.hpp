// Sphere trees of the fast model's auxiliary meshes: a conservative test that proves a
// mesh-checked pair free before Coal's hull and mesh tests (see CheckerState::aux_apart).
// Plain C++ (no Coal, Pinocchio or Eigen), so the build and its containment proof can be
// tested on their own.
//
// Containment: every triangle is cut into pieces by halving its longest edge until every
// edge is at most the leaf radius; the pieces together are the triangle. Each piece belongs to
// one leaf, and every node's sphere holds every vertex of every piece below it, hence (a
// sphere is convex) the pieces themselves. So the leaves below a node hold every point of the
// triangles cut into them, and two trees whose leaves are pairwise apart hold meshes whose
// triangles are pairwise apart, which is what Coal's mesh test tests. Rounding (the cut's
// midpoints, the transforms) is ~1e-15 m, far below layer::kLayerMargin.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace hp::layer {

/// Node spheres in structure-of-arrays form (mesh frame); the children of node k are the
/// nodes [first[k], first[k] + count[k]) (count 0: a leaf); node 0 is the root.
struct SphereTree {
  std::vector<double> x, y, z, r;
  std::vector<std::uint32_t> first;
  std::vector<std::uint8_t> count;
  double leaf_radius = 0;  // the radius the leaves were built to (m)
  // The triangles cut into leaf k: tris[tri_off[k], tri_off[k + 1]) (empty for inner nodes),
  // indices into T; the mesh itself (V: 3 coordinates per vertex, T: 3 indices per triangle).
  std::vector<std::uint32_t> tri_off, tris;
  std::vector<double> V;
  std::vector<int> T;
  size_t size() const { return x.size(); }
  size_t n_leaves() const;
};

/// What a build assigned (for the containment check): the pieces (9 coordinates each), the
/// triangle each was cut from, its leaf, and every node's parent (the root's is itself).
struct SphereTreeProof {
  std::vector<double> pieces;
  std::vector<std::uint32_t> piece_tri, piece_leaf, parent;
};

/// Maximum pieces per mesh: a build that would cut more retries with a 1.5x leaf radius.
constexpr size_t kMaxPieces = 200000;

/// The tree of the triangles T (3 vertex indices each) over the vertices V (3 coordinates
/// each), leaves of radius <= leaf_radius where a piece allows it (fan-out <= 8). Empty when
/// there is no triangle, or more than kMaxPieces of them.
SphereTree build_sphere_tree(const std::vector<double>& V, const std::vector<int>& T,
                             double leaf_radius, SphereTreeProof* proof = nullptr);

/// Containment check of a build: the largest amount (m) by which a piece vertex lies outside
/// its leaf or one of the leaf's ancestors (<= 0: contained), and the largest relative gap
/// between a triangle's area and the sum of its pieces' areas (the cut covers the triangle).
std::pair<double, double> sphere_tree_excess(const SphereTree& t, const SphereTreeProof& p,
                                             const std::vector<double>& V,
                                             const std::vector<int>& T);

/// Tree b placed in a's frame by x_a = R x_b + t (R row-major): true when the two are apart
/// (every leaf of a farther than the radii + kLayerMargin from every leaf of b). Depth first;
/// returns false at the first pair of leaves in doubt. `stack` is scratch space.
bool trees_apart(const SphereTree& a, const SphereTree& b, const double* R, const double* t,
                 std::vector<std::uint32_t>& stack);

/// A solid primitive in its own frame (Coal's conventions: capsule and cylinder along z of
/// half length h, box of half sides hx, hy, hz, sphere), placed so that x_solid = R x + t for
/// a point x of a tree's frame (R row-major).
struct Solid {
  enum Kind { kSphere, kCapsule, kCylinder, kBox } kind;
  double r = 0, h = 0, hx = 0, hy = 0, hz = 0;
  double R[9], t[3];
};

/// Verdicts of tree_solid_test.
enum SolidVerdict { kSolidApart = 0, kSolidHit = 1, kSolidDoubt = 2 };

/// Tree a against the solid s (exact, not its bounding capsule): kSolidHit when a node's
/// sphere lies inside the solid (by more than kCrossMargin; the pieces below it are there) or
/// a triangle provably enters it (a vertex, the centroid, an edge's point closest to the
/// solid's axis, or the axis' crossing point inside it by more than kCrossMargin);
/// kSolidApart when every node sphere is apart from the solid (exact distance, by more than
/// the radius + kLayerMargin) or, at the leaves, every triangle cut into them is separated from
/// the solid by a plane (normal: the triangle's, the solid's axes, or from the solid's closest
/// point to a witness point) with kLayerMargin to spare; else kSolidDoubt (also after `budget`
/// leaves). Both proofs are of what a mesh-against-primitive test decides (triangles touching).
int tree_solid_test(const SphereTree& a, const Solid& s, std::vector<std::uint32_t>& stack,
                    int budget);

/// Tree a against the solid as tree_solid_test, listing what it leaves in doubt: a
/// kSolidDoubt verdict reached within the budget puts in `doubt` the triangles (indices into
/// a.T, each once, ascending) that no test decided; every other triangle is apart from the
/// solid. After the budget runs out, or with another verdict, `doubt` is empty.
int tree_solid_doubt(const SphereTree& a, const Solid& s, std::vector<std::uint32_t>& stack,
                     int budget, std::vector<std::uint32_t>& doubt);

/// True when a plane separates triangles p and q (9 coordinates each, one frame) with
/// `margin` (m) to spare; the planes tried are normal to either triangle or to an edge of each.
bool triangles_apart(const double* p, const double* q, double margin);

/// Tree b placed in a's frame as for trees_apart, down to every pair of leaves in doubt (at
/// most `budget` of them): kSolidApart when every pair of their triangles is apart
/// (triangles_apart, kLayerMargin), kSolidHit when two provably cross (triangles_cross), else
/// kSolidDoubt with the pairs of triangles (indices into a.T and b.T, each pair once) that no
/// test decided in `doubt`: every other pair is apart. After the budget runs out, kSolidDoubt
/// with `doubt` empty.
int trees_doubt(const SphereTree& a, const SphereTree& b, const double* R, const double* t,
                std::vector<std::uint32_t>& stack, int budget,
                std::vector<std::pair<std::uint32_t, std::uint32_t>>& doubt);

/// Tree b placed in a's frame as for trees_apart: true when every pair of their triangles is
/// farther apart than `clearance` + kLayerMargin (m), by the leaf spheres and then a plane
/// between each pair of triangles in doubt (triangles_apart). Not vectorised: for builds.
bool trees_clear(const SphereTree& a, const SphereTree& b, const double* R, const double* t,
                 double clearance, std::vector<std::uint32_t>& stack);

/// The solid grown by `clearance` (m) on every side (a larger radius, half length or half
/// side), which holds every point within `clearance` of s.
Solid grown(const Solid& s, double clearance);

/// Margin (m) of the crossing tests (triangles_cross, tree_solid_test's proofs of a hit):
/// rounding in them is ~1e-15 m.
constexpr double kCrossMargin = 1e-9;

/// True when an edge of triangle p (9 coordinates) passes through triangle q's interior or an
/// edge of q through p's, by more than kCrossMargin (the triangles then intersect).
bool triangles_cross(const double* p, const double* q);

/// Tree a against the capsule p + s d (s in [0, 1]; a's frame) of radius rc: true when apart.
bool tree_segment_apart(const SphereTree& a, const double* p, const double* d, double rc,
                        std::vector<std::uint32_t>& stack);

/// Spheres (x, y, z, r)[begin, end) against the capsule p + s d of radius rc: near[k - begin]
/// = 1 unless apart (by more than the radii + kLayerMargin). Vectorised over k.
void seg_spheres_near(const double* p, const double* d, double rc, const double* x, const double* y,
                      const double* z, const double* r, size_t begin, size_t end,
                      unsigned char* near);

}  // namespace hp::layer
