// Collision world over Pinocchio + Coal, exposed through plain C++ types only.
//
// This header must stay free of Pinocchio, Coal, Eigen and Boost includes: it is included by the
// OMPL translation unit, which is compiled against Debian's Boost 1.74, while world.cpp is compiled
// against the cmeel Boost 1.90 that the pip Pinocchio/Coal wheels ship.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace hp {

/// Forget the sphere trees built or loaded in this process (the disk cache stays; for tests).
void clear_sphere_tree_memory();

/// Which robot geometry a check uses.
/// Hybrid: the fast model first; where it reports a collision the exact model decides, so the
/// verdict is the exact one (the fast model is conservative) at the fast model's cost in free
/// space.
enum class GeomModel : int { Exact = 0, Fast = 1, Hybrid = 2 };
/// How pairs are enumerated. Brute: every active pair, no culling. Broad: Coal dynamic AABB trees
/// (robot tree against itself and against the scene tree). Culled: every active pair after an
/// axis-aligned bounding-box overlap test (cheap for the few primitives of the fast model).
enum class PairMethod : int { Brute = 0, Broad = 1, Culled = 2 };

using Mat4 = std::array<double, 16>;  // row-major homogeneous transform
using NamePair = std::pair<std::string, std::string>;

/// One capsule of the fast model, in the frame of a link (axis = local z, centred).
struct CapsuleSpec {
  std::string link;  // link (Pinocchio BODY frame) name
  Mat4 T_link_capsule;
  double radius_m;
  double length_m;  // length of the cylindrical part
};

/// One scene primitive in the world (URDF root) frame.
struct ScenePrim {
  int kind;                    // 0 sphere, 1 box, 2 cylinder, 3 capsule, 4 mesh
  std::array<double, 3> size;  // sphere (r,0,0); box (x,y,z); cylinder/capsule (r,length,0)
  Mat4 pose;                   // T_world_object
  std::string name;
  std::vector<double> vertices;  // mesh: 3 per vertex, m, in the object's frame
  std::vector<int> triangles;    // mesh: 3 vertex indices per triangle
};

struct WorldSpec {
  std::string urdf_xml;
  std::vector<std::string> package_dirs;
  std::vector<NamePair> exact_link_pairs;  // active link pairs for the mesh model
  std::vector<NamePair> fast_link_pairs;   // active link pairs for the capsule model
  std::vector<CapsuleSpec> capsules;       // may be empty (then the fast model is unavailable)
};

struct JointInfo {
  std::string name;
  int idx_q;
  double lower, upper, velocity;
};

/// A joint table of the fast model (joint_table.hpp): a mesh-checked pair of objects whose
/// relative pose depends on one or two revolute joints, and the cells of those joints' grid
/// where the pair is proven apart.
struct JointTableInfo {
  std::string object_a, object_b;   // a: on the joint nearer the root
  std::vector<std::string> joints;  // the table's joints, nearer the root first
  std::size_t cells = 0, set = 0;
};

/// The first colliding pair a check found: a robot collision object and either another robot
/// object (kind "robot-robot") or a scene object (kind "robot-scene").
struct Contact {
  std::string link;          // link of the robot object
  std::string object;        // robot collision object (URDF geometry or capsule) name
  std::string other;         // the other link (robot-robot) or the scene object's name
  std::string other_object;  // the other robot collision object (robot-robot) or the scene object
  bool with_scene = false;
  std::string kind() const { return with_scene ? "robot-scene" : "robot-robot"; }
  /// "object (link L) vs scene object 'O'" or "object (link L) vs object2 (link L2)".
  std::string describe() const {
    const std::string a = object + " (link " + link + ")";
    if (with_scene) return a + " vs scene object '" + other + "'";
    return a + " vs " + other_object + " (link " + other + ")";
  }
};

struct WorldImpl;
struct SceneData;

/// Immutable robot geometry plus a replaceable scene. Thread-safe: checkers snapshot the scene.
class World {
 public:
  explicit World(const WorldSpec& spec);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  int nq() const;
  /// All one-degree-of-freedom revolute/prismatic joints in model order.
  const std::vector<JointInfo>& joints() const;
  std::vector<std::string> link_names() const;       // links that carry exact geometry
  std::vector<std::string> fast_link_names() const;  // links that carry capsules
  int n_exact_objects() const;
  int n_fast_objects() const;
  bool has_fast() const;
  /// The fast model's joint tables.
  std::vector<JointTableInfo> joint_tables() const;
  /// 1 when the joint table of objects a and b (fast model, either order) proves them apart at
  /// q (nq values, rad), 0 when it does not, -1 when the two have no table.
  int joint_table_apart(const std::string& a, const std::string& b, const double* q) const;
  /// Number of active robot-robot object pairs of one model.
  int n_self_pairs(GeomModel m) const;
  /// True when the robot's forward kinematics is compiled (chain_kinematics.hpp: every joint
  /// revolute or prismatic about a frame axis); false: the checkers use Pinocchio's.
  bool compiled_kinematics() const;
  /// The world placement of every joint 1..njoints-1 of q (nq values), row-major 4x4 each
  /// (m), from the compiled kinematics (`compiled`) or from Pinocchio's.
  std::vector<double> joint_placements(const double* q, bool compiled) const;

  /// Build a scene snapshot. `allowed` holds (object name, link name) pairs that may touch.
  std::shared_ptr<const SceneData> make_scene(const std::vector<ScenePrim>& prims,
                                              const std::vector<NamePair>& allowed) const;
  /// Replace the default scene (used by checkers built without an explicit scene).
  void set_scene(std::shared_ptr<const SceneData> scene);
  void set_scene(const std::vector<ScenePrim>& prims, const std::vector<NamePair>& allowed) {
    set_scene(make_scene(prims, allowed));
  }
  int n_scene_objects() const;
  static int scene_size(const SceneData& s);
  /// Replace the active robot link pairs of one model (checkers built before keep the old ones).
  /// Fast model only: `mesh_pairs` are link pairs checked with the exact geometry of both links
  /// instead of their capsules (pairs whose capsules always overlap but whose meshes can touch).
  void set_link_pairs(GeomModel m, const std::vector<NamePair>& link_pairs,
                      const std::vector<NamePair>& mesh_pairs = {});

  std::shared_ptr<const WorldImpl> impl() const { return impl_; }
  std::shared_ptr<const SceneData> scene() const;

 private:
  std::shared_ptr<WorldImpl> impl_;
  std::shared_ptr<const SceneData> scene_;
  mutable std::shared_ptr<void> mutex_;
};

struct CheckerState;

/// Per-thread collision checker (owns kinematics buffers and broad-phase trees).
class Checker {
 public:
  Checker(const World& world, GeomModel model, PairMethod method,
          std::shared_ptr<const SceneData> scene = nullptr);
  ~Checker();
  Checker(const Checker&) = delete;
  Checker& operator=(const Checker&) = delete;

  /// True when the full configuration `q` (nq values, rad) is collision-free.
  bool valid(const double* q);
  /// Distance (m) from the robot to the nearest non-allowed scene object, capped at `cap_m`;
  /// 0 in contact. Objects whose bounding boxes are farther than `cap_m` are skipped.
  double clearance(const double* q, double cap_m);
  /// The first colliding pair at q (exact model in a hybrid checker); empty when free.
  std::optional<Contact> first_collision(const double* q);
  /// Active robot link pairs (sorted names) in collision at q; restricted to `only` if not empty.
  std::vector<NamePair> colliding_link_pairs(const double* q, const std::vector<NamePair>& only);

  /// Check only pairs that involve an object moved by these configuration indices (and those
  /// objects against the scene). Valid when the other joints stay fixed at a configuration
  /// already known to be collision-free (planning a joint group from a checked start).
  void restrict_to_joints(const std::vector<int>& q_indices);

  /// Turn the narrow-phase shortcuts off or on (default on): the capsule and convex-hull
  /// guards of mesh-checked pairs, the bounding capsule of cylinders, placing still objects
  /// once and culling their pairs as a group. Verdicts are the same either way; off is for
  /// benchmarks that measure what the shortcuts save, side by side.
  void set_shortcuts(bool on);
  /// Online pair ordering (default on): pairs that collided in earlier checks are tested
  /// first, placing only the objects they need. Same verdicts either way; off is the fixed
  /// order, for benchmarks. Collision reports (first_collision) always use the fixed order.
  void set_ordering(bool on);
  /// The capsule layer of the fast model (default on): after the kinematics, vectorised
  /// closed-form tests of the capsules against the closed-form scene objects and each other
  /// (robot boxes as boxes) prove most pairs free, and pairs of exact capsules (or a capsule
  /// and a box) that overlap colliding; only the pairs in doubt reach Coal (the self pairs
  /// group pair by group pair). Same verdicts either way; off is the culled loops of before,
  /// for benchmarks.
  void set_prefilter(bool on);
  /// The sphere trees of the fast model's mesh-checked pairs (default on): a pair whose guard
  /// capsules touch is decided on the sphere trees around its two meshes (apart, two triangles
  /// crossing, or every pair of nearby triangles apart by a separating plane:
  /// layer::trees_doubt), a mesh against a primitive on the exact solid
  /// (layer::tree_solid_doubt); what they leave in doubt goes to Coal's own triangle tests on
  /// those triangles only, or past a budget to the convex-hull and mesh tests. The exact model
  /// decides its mesh pairs the same way (two robot meshes on their trees; a robot mesh against
  /// a scene primitive on the exact solid) before Coal's mesh test. A mesh-checked pair with a
  /// joint table (joint_tables) is looked up there first. Same verdicts either way; off is for
  /// benchmarks.
  void set_sphere_trees(bool on);
  /// Forward kinematics compiled per robot (chain_kinematics.hpp; default on) instead of
  /// pinocchio::forwardKinematics: the same placements bit for bit, without Pinocchio's
  /// per-joint dispatch. Robots with joints other than revolute or prismatic ones about a
  /// frame axis always use Pinocchio's. Off is for benchmarks.
  void set_compiled_kinematics(bool on);

  std::uint64_t n_checks() const { return n_checks_; }
  GeomModel model() const;

 private:
  std::unique_ptr<CheckerState> st_;
  std::unique_ptr<CheckerState> exact_;  // hybrid only
  std::uint64_t n_checks_ = 0;
  GeomModel model_;
};

}  // namespace hp
