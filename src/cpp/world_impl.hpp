// Internal data of the collision world (Pinocchio + Coal types): the robot's geometry sets, the
// World's shared state and scene snapshots. Private to the Pinocchio translation units
// (world.cpp, checker_state.cpp); never include it from OMPL code or the bindings.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/geometry.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <coal/broadphase/broadphase_callbacks.h>
#include <coal/broadphase/broadphase_dynamic_AABB_tree.h>
#include <coal/BVH/BVH_model.h>
#include <coal/collision.h>
#include <coal/collision_object.h>
#include <coal/distance.h>
#include <coal/shape/geometric_shapes.h>

#include "chain_kinematics.hpp"
#include "joint_table.hpp"
#include "sphere_tree.hpp"
#include "world.hpp"

namespace hp {

inline pinocchio::SE3 se3_from_mat4(const Mat4& m) {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = m[4 * r + c];
    t(r) = m[4 * r + 3];
  }
  return pinocchio::SE3(R, t);
}

inline coal::Transform3s tf_from_se3(const pinocchio::SE3& M) {
  return coal::Transform3s(M.rotation(), M.translation());
}

/// job(k) for every k in [0, n), on up to one thread per core (independent jobs); the first
/// exception of a job is thrown again once all are done.
template <class Job>
void parallel_for(size_t n, const Job& job) {
  std::vector<std::exception_ptr> failed(n);
  std::atomic<size_t> next{0};
  const auto work = [&] {
    for (size_t k; (k = next++) < n;) try {
        job(k);
      } catch (...) {
        failed[k] = std::current_exception();
      }
  };
  const size_t n_threads = std::min<size_t>(n, std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (size_t t = 1; t < n_threads; ++t) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  for (const auto& e : failed)
    if (e) std::rethrow_exception(e);
}

/// User-data tag of scene objects in the broad phase (robot objects carry their index).
constexpr std::intptr_t kSceneTag = 1 << 24;

struct RobotObj {
  int link;                     // index into WorldImpl::links
  pinocchio::JointIndex joint;  // parent joint
  pinocchio::SE3 placement;     // joint frame -> geometry
  std::shared_ptr<coal::CollisionGeometry> geom;
  std::string name;
  bool aux = false;  // fast model only: exact geometry used for mesh-checked pairs
  // Fast model, auxiliary meshes only: the mesh's convex hull, which contains it (null when
  // Coal cannot build one).
  std::shared_ptr<coal::CollisionGeometry> hull;
  // Auxiliary meshes of the fast model and every mesh of the exact model: the sphere tree
  // that holds the mesh's triangles (sphere_tree.hpp; null when the mesh has no triangle).
  std::shared_ptr<const layer::SphereTree> tree;
};

/// Leaf radius (m) of the auxiliary meshes' sphere trees.
constexpr double kAuxLeafRadius = 0.004;

struct GeomSet {
  std::vector<RobotObj> objs;
  std::vector<char> active;                // n*n, robot-robot pairs to check
  std::vector<std::pair<int, int>> pairs;  // i<j active
  // Fast model: for a pair of auxiliary (exact) objects, the pairs of the two links' ordinary
  // objects (capsules and exact primitives, which together contain each link's exact geometry).
  // When none of these guard pairs touch, the exact geometry cannot touch either, so the costly
  // exact check is skipped. guard_of[i*n+j] indexes guards and guarded (-1: no guard).
  std::vector<int> guard_of;
  std::vector<std::vector<std::pair<int, int>>> guards;
  std::vector<std::pair<int, int>> guarded;  // the auxiliary pair (i < j) of each guard
  // Fast model: the joint table of an auxiliary pair (n*n, symmetric; null: none), see
  // build_joint_tables.
  std::vector<std::shared_ptr<const layer::JointTable>> table_of;
};

/// Finest cell travel (m), most cells and most tests of a joint table's build (joint_table.hpp).
constexpr double kTableTravel = 0.002;
constexpr std::size_t kTableCells = std::size_t{1} << 22, kTableTests = 500000;
/// Version of the tables' build (part of their key): bumped whenever what a set cell proves,
/// or how, changes.
constexpr int kTableAlgorithm = 1;

struct WorldImpl;
/// The joint tables of the fast model's auxiliary (mesh-checked) pairs whose relative pose
/// depends on one or two revolute joints (pair_tables.cpp); built in parallel, kept in this
/// process by what they depend on.
void build_joint_tables(const WorldImpl& w, GeomSet& gs);

struct WorldImpl {
  pinocchio::Model model;
  // The model's compiled forward kinematics (its ok() false: Pinocchio's is used).
  std::shared_ptr<const ChainKinematics> chain;
  std::vector<std::string> links;  // all BODY frame names
  std::map<std::string, int> link_id;
  std::vector<JointInfo> joints;
  GeomSet exact, fast;
  bool has_fast = false;
  std::vector<NamePair> fast_link_pairs, fast_mesh_pairs;

  const GeomSet& set(GeomModel m) const { return m == GeomModel::Exact ? exact : fast; }
};

struct SceneData {
  std::vector<std::shared_ptr<coal::CollisionGeometry>> geoms;
  // Per object: a mesh's sphere tree (its frame; null for primitives and for a mesh of more
  // than layer::kMaxPieces triangles), for CheckerState::scene_tree_verdict.
  std::vector<std::shared_ptr<const layer::SphereTree>> trees;
  std::vector<coal::Transform3s> tfs;
  std::vector<std::string> names;
  std::vector<char> allowed;  // n_obj * n_links
  int n_links = 0;
  bool is_allowed(int obj, int link) const { return allowed[obj * n_links + link] != 0; }
};

}  // namespace hp
