// Joint tables: for a pair of bodies whose relative pose depends on one or two revolute joints
// only (a forearm and its wrist, a base and its upper arm), a bit per cell of those joints'
// grid that is set where the pair is proven apart for every configuration in the cell. A
// check then decides the pair with one lookup instead of a sphere-tree walk.
// Plain C++ (no Coal, Pinocchio or Eigen), so the build and its bound can be tested alone.
//
// Bound: a rotation by d rad about an axis through o moves a point p by at most |d| |p - o|,
// so in a cell of half widths h_k around its centre every point of the moving body lies within
// sum_k reach_k h_k of where it is at the centre (reach_k: the largest |p - o_k| over the body
// in any configuration, TableAxis::reach). A cell is set when the two bodies at the cell's
// centre are apart by more than that travel (the caller's ClearTest, with the sphere trees'
// own margin): then they are apart everywhere in it.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace hp::layer {

/// One joint of a table: its configuration index, its own index (the caller's numbering),
/// range (rad) and reach (m per rad).
struct TableAxis {
  int iq = -1, joint = -1;
  double lo = 0, hi = 0;
  double reach = 0;
};

/// The grid of one or two joints (row-major over the axes, the first one slowest) and its bits.
struct JointTable {
  int dims = 0;
  int iq[2] = {-1, -1};
  int joint[2] = {-1, -1};               // the joints' own indices (the caller's numbering)
  double lo[2] = {0, 0}, w[2] = {1, 1};  // grid origin and cell width (rad)
  double span[2] = {0, 0};               // the joint's range: hi - lo (rad)
  std::int64_t n[2] = {1, 1};            // cells per axis
  bool periodic[2] = {false, false};     // a full turn (2 pi) of a joint covers its range
  std::vector<std::uint64_t> bits;       // 1: the pair is apart everywhere in the cell
  std::size_t n_set = 0;                 // cells set

  /// True when the cell holding configuration q (the model's q vector) is set; false outside
  /// the joints' ranges (and for NaN).
  bool apart(const double* q) const {
    std::int64_t idx = 0;
    for (int d = 0; d < dims; ++d) {
      double x = q[iq[d]] - lo[d];
      if (!(x >= 0.0 && x <= span[d])) return false;
      if (periodic[d]) x -= kTwoPi * std::floor(x / kTwoPi);
      const double c = x / w[d];
      if (!(c >= 0.0 && c < static_cast<double>(n[d]))) return false;
      idx = idx * n[d] + static_cast<std::int64_t>(c);
    }
    return (bits[static_cast<std::size_t>(idx) >> 6] >> (idx & 63)) & 1u;
  }
  std::size_t cells() const { return static_cast<std::size_t>(n[0] * n[1]); }
  static constexpr double kTwoPi = 6.283185307179586;
};

/// True when the two bodies, with the table's joints at `centre` (one value per axis, rad) and
/// every other joint anywhere, are apart by more than `clearance` (m).
using ClearTest = std::function<bool(const double* centre, double clearance)>;

/// The table over `axes` (1 or 2, the one nearer the root first) whose finest cells move the
/// body by at most `cell_travel` (m) from their centre; at most `max_cells` cells (coarser
/// cells where the range needs more). Blocks of cells are tried from the whole grid down,
/// breadth first, for at most `max_tests` tests (the blocks left are not set): a block the
/// test proves clear by its own travel is set; one of at most `kContactBlock` cells a side
/// whose centre is not even clear by a finest cell's travel is not split further.
JointTable build_joint_table(const std::vector<TableAxis>& axes, double cell_travel,
                             std::size_t max_cells, std::size_t max_tests, const ClearTest& clear);

/// Blocks near contact are split no smaller than this many cells a side.
constexpr std::int64_t kContactBlock = 4;

}  // namespace hp::layer
