#include "joint_table.hpp"

#include <algorithm>
#include <deque>
#include <stdexcept>

namespace hp::layer {

namespace {

struct Builder {
  const std::vector<TableAxis>& axes;
  const ClearTest& clear;
  JointTable& t;
  double cell_travel = 0;  // of the finest cells
  std::size_t tests = 0;

  void set(std::int64_t i0, std::int64_t i1, std::int64_t j0, std::int64_t j1) {
    for (std::int64_t i = i0; i < i1; ++i)
      for (std::int64_t j = j0; j < j1; ++j) {
        const auto k = static_cast<std::size_t>(i * t.n[1] + j);
        t.bits[k >> 6] |= std::uint64_t{1} << (k & 63);
      }
    t.n_set += static_cast<std::size_t>((i1 - i0) * (j1 - j0));
  }

  struct Block {
    std::int64_t i0, i1, j0, j1;
  };
  std::deque<Block> todo;

  // Block b (cells [i0, i1) x [j0, j1); j: the second axis, one cell wide for one axis): set,
  // dropped or split into the queue (breadth first, so that a test budget that runs out leaves
  // the finest cells undecided everywhere alike).
  void visit(const Block& b) {
    const std::int64_t e[2] = {b.i1 - b.i0, b.j1 - b.j0}, s[2] = {b.i0, b.j0};
    double centre[2] = {0, 0}, travel = 0;
    for (int d = 0; d < t.dims; ++d) {
      centre[d] = t.lo[d] + (static_cast<double>(s[d]) + 0.5 * static_cast<double>(e[d])) * t.w[d];
      travel += axes[d].reach * 0.5 * static_cast<double>(e[d]) * t.w[d];
    }
    ++tests;
    if (clear(centre, travel)) {
      set(b.i0, b.i1, b.j0, b.j1);
      return;
    }
    const std::int64_t side = std::max(e[0], e[1]);
    if (side == 1) return;
    if (side <= kContactBlock) {  // not even the centre's own cell can be proven: stop here
      ++tests;
      if (!clear(centre, cell_travel)) return;
    }
    const std::int64_t im = e[0] > 1 ? b.i0 + e[0] / 2 : b.i1;
    const std::int64_t jm = e[1] > 1 ? b.j0 + e[1] / 2 : b.j1;
    todo.push_back({b.i0, im, b.j0, jm});
    if (jm < b.j1) todo.push_back({b.i0, im, jm, b.j1});
    if (im < b.i1) {
      todo.push_back({im, b.i1, b.j0, jm});
      if (jm < b.j1) todo.push_back({im, b.i1, jm, b.j1});
    }
  }

  void run(std::size_t budget) {
    todo.push_back({0, t.n[0], 0, t.n[1]});
    while (!todo.empty() && tests < budget) {
      const Block b = todo.front();
      todo.pop_front();
      visit(b);
    }
  }
};

}  // namespace

JointTable build_joint_table(const std::vector<TableAxis>& axes, double cell_travel,
                             std::size_t max_cells, std::size_t max_tests, const ClearTest& clear) {
  if (axes.empty() || axes.size() > 2) throw std::invalid_argument("a joint table has 1 or 2 axes");
  if (!(cell_travel > 0) || max_cells == 0)
    throw std::invalid_argument("a joint table needs a positive cell travel and cells");
  JointTable t;
  t.dims = static_cast<int>(axes.size());
  for (;; cell_travel *= 1.5) {
    std::size_t total = 1;
    for (int d = 0; d < t.dims; ++d) {
      const auto& a = axes[d];
      if (!(a.hi > a.lo) || !(a.reach >= 0))
        throw std::invalid_argument("a joint table axis needs hi > lo and a reach >= 0");
      t.iq[d] = a.iq;
      t.joint[d] = a.joint;
      t.lo[d] = a.lo;
      t.span[d] = a.hi - a.lo;
      t.periodic[d] = a.hi - a.lo >= JointTable::kTwoPi;
      const double span = t.periodic[d] ? JointTable::kTwoPi : a.hi - a.lo;
      // Each axis takes an equal share of the travel: reach * w / 2 = cell_travel / dims.
      const double w = a.reach > 0 ? 2.0 * cell_travel / (t.dims * a.reach) : span;
      t.n[d] = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(span / w)));
      t.w[d] = span / static_cast<double>(t.n[d]);
      total *= static_cast<std::size_t>(t.n[d]);
    }
    if (total <= max_cells) break;
  }
  t.bits.assign((t.cells() + 63) / 64, 0);
  Builder b{axes, clear, t};
  for (int d = 0; d < t.dims; ++d) b.cell_travel += axes[d].reach * 0.5 * t.w[d];
  b.run(max_tests);
  return t;
}

}  // namespace hp::layer
