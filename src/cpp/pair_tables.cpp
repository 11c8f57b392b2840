// The fast model's joint tables (joint_table.hpp): which mesh-checked pairs get one, the reach
// of their joints, the clearance test on the sphere trees, and a process-wide memory of them.
#include <cmath>
#include <cstring>
#include <algorithm>
#include <mutex>
#include <string>

#include "checker_state.hpp"
#include "joint_table.hpp"
#include "tree_cache.hpp"

namespace hp {

namespace {

constexpr double kAxisTol = 1e-9;

/// The unit axis (joint frame) of joint k when it is one of Pinocchio's bounded revolute joints
/// (about a frame axis or not), a rotation about an axis through its frame's origin; false for
/// any other joint.
bool revolute_axis(const pinocchio::Model& model, const pinocchio::Data& data,
                   pinocchio::JointIndex k, Eigen::Vector3d& axis) {
  const auto& jm = model.joints[k];
  const std::string kind = jm.shortname();
  if (kind != "JointModelRX" && kind != "JointModelRY" && kind != "JointModelRZ" &&
      kind != "JointModelRevoluteUnaligned")
    return false;  // no composite or custom joint: their inner placements are not in the bound
  const Eigen::Matrix<double, 6, Eigen::Dynamic> S = data.joints[k].S().matrix();
  const Eigen::Vector3d lin = S.col(0).head<3>(), ang = S.col(0).tail<3>();
  if (lin.norm() > kAxisTol || std::abs(ang.norm() - 1.0) > kAxisTol) return false;
  axis = ang.normalized();
  return true;
}

/// True when the body (geometry g placed at P in its joint's frame) is the same set however far
/// the joint turns about `axis` through the frame's origin: a sphere centred on the axis, or a
/// capsule, cylinder or cone on it.
bool turns_into_itself(const coal::CollisionGeometry* g, const pinocchio::SE3& P,
                       const Eigen::Vector3d& axis) {
  const Eigen::Vector3d c = P.translation();
  const bool centred = (c - c.dot(axis) * axis).norm() < kAxisTol;
  switch (g->getNodeType()) {
    case coal::GEOM_SPHERE: return centred;
    case coal::GEOM_CAPSULE:
    case coal::GEOM_CYLINDER:
    case coal::GEOM_CONE: return centred && P.rotation().col(2).cross(axis).norm() < kAxisTol;
    default: return false;
  }
}

/// A sphere (centre in the geometry's frame, radius) holding object o's geometry: the root of
/// its sphere tree, else the one around the solid (centred on its frame's origin); false for
/// other geometry.
bool bounding_sphere(const RobotObj& o, Eigen::Vector3d& c, double& r) {
  if (o.tree && o.tree->size()) {
    c = Eigen::Vector3d(o.tree->x[0], o.tree->y[0], o.tree->z[0]);
    r = o.tree->r[0];
    return true;
  }
  layer::Solid s{};
  if (!CheckerState::solid_shape(o.geom.get(), s)) return false;
  c.setZero();
  switch (s.kind) {
    case layer::Solid::kSphere: r = s.r; break;
    case layer::Solid::kCapsule: r = s.r + s.h; break;
    case layer::Solid::kCylinder: r = std::hypot(s.r, s.h); break;
    case layer::Solid::kBox: r = std::sqrt(s.hx * s.hx + s.hy * s.hy + s.hz * s.hz); break;
  }
  return true;
}

struct TableJob {
  int i = -1, j = -1;  // objects: i on the joint nearer the root (a), j on the moving one (b)
  std::vector<layer::TableAxis> axes;  // the table's joints, nearer the root first
  std::string key;
  std::shared_ptr<const layer::JointTable> table;
};

std::mutex& table_memory_mutex() {
  static std::mutex m;
  return m;
}
/// Tables built or loaded in this process, by what they depend on (TableJob::key). At most
/// kTableMemory, the oldest dropped first.
struct TableEntry {
  std::string key;
  std::shared_ptr<const layer::JointTable> table;
};
std::vector<TableEntry>& table_memory() {
  static std::vector<TableEntry> m;
  return m;
}
constexpr size_t kTableMemory = 256;

template <class T>
void put(std::string& s, const T& v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
void put_se3(std::string& s, const pinocchio::SE3& M) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) put(s, M.rotation()(r, c));
    put(s, M.translation()(r));
  }
}
/// What a geometry's table depends on: its mesh (two 64-bit hashes of the vertices and
/// triangles its tree was built from) or its kind and dimensions.
void put_geom(std::string& s, const RobotObj& o) {
  put(s, static_cast<int>(o.tree != nullptr));
  if (o.tree) {
    std::uint64_t h1 = 1469598103934665603ull, h2 = 0x84222325cbf29ce4ull;
    const auto mix = [&](const void* p, size_t n) {
      const auto* b = static_cast<const unsigned char*>(p);
      for (size_t i = 0; i < n; ++i) {
        h1 = (h1 ^ b[i]) * 1099511628211ull;
        h2 = (h2 + b[i] + 1) * 0x9e3779b97f4a7c15ull;  // another multiplier, another hash
        h2 ^= h2 >> 29;
      }
    };
    mix(o.tree->V.data(), o.tree->V.size() * sizeof(double));
    mix(o.tree->T.data(), o.tree->T.size() * sizeof(int));
    put(s, o.tree->V.size());
    put(s, o.tree->T.size());
    put(s, o.tree->leaf_radius);
    put(s, h1);
    put(s, h2);
  }
  layer::Solid sol{};
  if (!o.tree && CheckerState::solid_shape(o.geom.get(), sol)) {
    put(s, static_cast<int>(sol.kind));
    for (double v : {sol.r, sol.h, sol.hx, sol.hy, sol.hz}) put(s, v);
  }
}

/// The job for pair (i, j) when their relative pose depends on one or two revolute joints
/// (the joints between them, without a last one the moving body turns into itself about),
/// and the pair has a sphere tree on one side and a tree or a solid on the other.
bool job_of(const WorldImpl& w, const GeomSet& gs, const pinocchio::Data& data, int i, int j,
            TableJob& job) {
  const auto& model = w.model;
  const auto ancestor_path = [&](pinocchio::JointIndex top, pinocchio::JointIndex k,
                                 std::vector<pinocchio::JointIndex>& path) {
    path.clear();
    for (; k != top; k = model.parents[k]) {
      if (k == 0) return false;
      path.push_back(k);
    }
    std::reverse(path.begin(), path.end());
    return true;
  };
  std::vector<pinocchio::JointIndex> path;
  if (!ancestor_path(gs.objs[i].joint, gs.objs[j].joint, path)) {
    std::swap(i, j);
    if (!ancestor_path(gs.objs[i].joint, gs.objs[j].joint, path)) return false;
  }
  const RobotObj &a = gs.objs[i], &b = gs.objs[j];
  layer::Solid sol{};
  const bool a_ok = a.tree || CheckerState::solid_shape(a.geom.get(), sol);
  const bool b_ok = b.tree || CheckerState::solid_shape(b.geom.get(), sol);
  if (!(a.tree || b.tree) || !a_ok || !b_ok || path.empty()) return false;
  std::vector<Eigen::Vector3d> axes(path.size());
  for (size_t k = 0; k < path.size(); ++k)
    if (!revolute_axis(model, data, path[k], axes[k])) return false;
  // The distances along the chain (rotation invariant): origin of each joint to the next one's,
  // the last joint's origin to b's bounding sphere, then its radius.
  Eigen::Vector3d c;
  double r = 0;
  if (!bounding_sphere(b, c, r)) return false;
  const double tail = b.placement.act(c).norm() + r;
  std::vector<double> reach(path.size());
  double acc = tail;
  for (size_t k = path.size(); k-- > 0;) {
    reach[k] = acc;
    acc += model.jointPlacements[path[k]].translation().norm();
  }
  std::vector<pinocchio::JointIndex> joints = path;
  if (joints.back() == b.joint && turns_into_itself(b.geom.get(), b.placement, axes.back())) {
    joints.pop_back();
    reach.pop_back();
  }
  if (joints.empty() || joints.size() > 2) return false;
  job.i = i;
  job.j = j;
  job.axes.clear();
  job.key.clear();
  put_geom(job.key, a);
  put_geom(job.key, b);
  put_se3(job.key, a.placement);
  put_se3(job.key, b.placement);
  for (size_t k = 0; k < path.size(); ++k) {
    put_se3(job.key, model.jointPlacements[path[k]]);
    for (int d = 0; d < 3; ++d) put(job.key, axes[k](d));
  }
  for (size_t k = 0; k < joints.size(); ++k) {
    const int iq = model.joints[joints[k]].idx_q();
    layer::TableAxis ax;
    ax.iq = iq;
    ax.joint = static_cast<int>(joints[k]);
    ax.lo = model.lowerPositionLimit[iq];
    ax.hi = model.upperPositionLimit[iq];
    ax.reach = reach[k];
    if (!(std::isfinite(ax.lo) && std::isfinite(ax.hi) && ax.hi > ax.lo)) return false;
    put(job.key, ax.iq);
    put(job.key, ax.lo);
    put(job.key, ax.hi);
    put(job.key, ax.reach);
    job.axes.push_back(ax);
  }
  put(job.key, kTableAlgorithm);
  put(job.key, layer::kLayerMargin);
  put(job.key, kTableTravel);
  put(job.key, kTableCells);
  put(job.key, kTableTests);
  return true;
}

/// True when a loaded table is laid out over the job's joints and ranges.
bool fits(const layer::JointTable& t, const TableJob& job) {
  if (t.dims != static_cast<int>(job.axes.size())) return false;
  for (int d = 0; d < t.dims; ++d) {
    const auto& a = job.axes[static_cast<size_t>(d)];
    if (t.iq[d] != a.iq || t.joint[d] != a.joint || t.lo[d] != a.lo || t.span[d] != a.hi - a.lo)
      return false;
  }
  return true;
}

/// Build the table of one job (its own Pinocchio data: the other joints at the neutral
/// configuration, which the pair's relative pose does not depend on).
std::shared_ptr<const layer::JointTable> build(const WorldImpl& w, const GeomSet& gs,
                                               const TableJob& job) {
  const auto& model = w.model;
  pinocchio::Data data(model);
  Eigen::VectorXd q = pinocchio::neutral(model);
  const RobotObj &a = gs.objs[job.i], &b = gs.objs[job.j];
  std::vector<std::uint32_t> stack;
  layer::Solid sa{}, sb{};
  if (!a.tree) CheckerState::solid_shape(a.geom.get(), sa);
  if (!b.tree) CheckerState::solid_shape(b.geom.get(), sb);
  const auto clear = [&](const double* centre, double clearance) {
    for (size_t k = 0; k < job.axes.size(); ++k) q[job.axes[k].iq] = centre[k];
    pinocchio::forwardKinematics(model, data, q);
    const pinocchio::SE3 Ma = data.oMi[a.joint] * a.placement, Mb = data.oMi[b.joint] * b.placement;
    if (a.tree && b.tree) {
      const pinocchio::SE3 Mab = Ma.actInv(Mb);
      const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = Mab.rotation();
      const Eigen::Vector3d t = Mab.translation();
      return layer::trees_clear(*a.tree, *b.tree, R.data(), t.data(), clearance, stack);
    }
    const bool tree_a = a.tree != nullptr;
    layer::Solid s = layer::grown(tree_a ? sb : sa, clearance);
    CheckerState::set_solid_pose(s, tree_a ? Mb.actInv(Ma) : Ma.actInv(Mb));  // tree -> solid
    return layer::tree_solid_test(tree_a ? *a.tree : *b.tree, s, stack, 1 << 30) ==
           layer::kSolidApart;
  };
  return std::make_shared<const layer::JointTable>(
      layer::build_joint_table(job.axes, kTableTravel, kTableCells, kTableTests, clear));
}

}  // namespace

void build_joint_tables(const WorldImpl& w, GeomSet& gs) {
  const int n = static_cast<int>(gs.objs.size());
  gs.table_of.assign(static_cast<size_t>(n) * n, nullptr);
  pinocchio::Data data(w.model);
  pinocchio::forwardKinematics(w.model, data, pinocchio::neutral(w.model));
  std::vector<TableJob> jobs;
  for (const auto& [i, j] : gs.pairs) {
    if (!gs.objs[i].aux) continue;
    TableJob job;
    if (job_of(w, gs, data, i, j, job)) jobs.push_back(std::move(job));
  }
  std::vector<size_t> todo;
  {
    std::lock_guard<std::mutex> lock(table_memory_mutex());
    for (size_t k = 0; k < jobs.size(); ++k) {
      for (const auto& e : table_memory())
        if (e.key == jobs[k].key) jobs[k].table = e.table;
      if (!jobs[k].table) todo.push_back(k);
    }
  }
  parallel_for(todo.size(), [&](size_t k) {
    auto& job = jobs[todo[k]];
    job.table = layer::load_table(job.key);  // the disk cache (tree_cache.hpp)
    if (job.table && fits(*job.table, job)) return;
    job.table = build(w, gs, job);
    layer::save_table(job.key, *job.table);
  });
  std::lock_guard<std::mutex> lock(table_memory_mutex());
  auto& memory = table_memory();
  for (const size_t k : todo) {
    if (memory.size() >= kTableMemory) memory.erase(memory.begin());
    const auto& job = jobs[k];
    memory.push_back({job.key, job.table});
  }
  for (const auto& job : jobs) {
    if (!job.table) continue;
    gs.table_of[job.i * n + job.j] = gs.table_of[job.j * n + job.i] = job.table;
  }
}

}  // namespace hp
