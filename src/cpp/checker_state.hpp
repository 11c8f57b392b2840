// Per-thread collision-checking state of one geometry model (Pinocchio kinematics buffers,
// Coal collision objects, pre-dispatched narrow-phase tests, broad-phase trees) behind
// hp::Checker. Private to checker_state.cpp (Pinocchio + Coal; never include OMPL here).
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "capsule_layer.hpp"
#include "sphere_tree.hpp"
#include "world_impl.hpp"

// Stage counters for profiling (rdtsc; compiled in only with -DHP_PROFILE, printed to stderr when
// a checker state is destroyed). Never on in a release build.
#ifdef HP_PROFILE
#include <x86intrin.h>
#include <cstdio>
namespace hp::prof {
enum Stage {
  kKin,
  kSegs,
  kHot,
  kSlots,
  kPass,
  kScene,
  kMesh,
  kGuard,
  kTreeApart,
  kTreeCross,
  kHull,
  kExact,
  kExactMeshHit,
  kExactMeshFree,
  kExactPrimHit,
  kExactPrimFree,
  kHotTest,
  kN
};
inline const char* name(int k) {
  static const char* n[] = {"kinematics", "segments",   "hot",      "slots",      "layer_pass",
                            "scene",      "mesh_pairs", "guard",    "tree_apart", "tree_cross",
                            "hull",       "exact",      "mesh_hit", "mesh_free",  "prim_hit",
                            "prim_free",  "hot_test"};
  return n[k];
}
struct Counters {
  std::uint64_t cyc[kN] = {}, cnt[kN] = {}, checks = 0, hits = 0;
  ~Counters() {
    if (!checks) return;
    std::fprintf(stderr, "PROFILE checks %llu colliding %llu\n", (unsigned long long)checks,
                 (unsigned long long)hits);
    for (int k = 0; k < kN; ++k)
      std::fprintf(stderr, "  %-12s %9.0f cyc/check %9.3f calls/check %9.0f cyc/call\n", name(k),
                   double(cyc[k]) / checks, double(cnt[k]) / checks,
                   cnt[k] ? double(cyc[k]) / cnt[k] : 0.0);
  }
};
struct TypeCounters {
  std::map<std::tuple<int, int, int, int>, std::pair<std::uint64_t, std::uint64_t>> m;
  ~TypeCounters() {
    for (const auto& [k, v] : m)
      std::fprintf(stderr, "  narrow types %d/%d pre %d hit %d: %llu calls %.0f cyc/call\n",
                   std::get<0>(k), std::get<1>(k), std::get<2>(k), std::get<3>(k),
                   (unsigned long long)v.first, double(v.second) / v.first);
  }
};
inline TypeCounters& type_counters() {
  static thread_local TypeCounters c;
  return c;
}
inline Counters& counters() {
  static thread_local Counters c;
  return c;
}
struct Scope {
  int k;
  std::uint64_t t0;
  explicit Scope(int s) : k(s), t0(__rdtsc()) {}
  ~Scope() {
    counters().cyc[k] += __rdtsc() - t0;
    ++counters().cnt[k];
  }
};
}  // namespace hp::prof
#define HP_PROF(stage) ::hp::prof::Scope hp_prof_scope_##stage(::hp::prof::stage)
#else
#define HP_PROF(stage) \
  do {                 \
  } while (0)
#endif

namespace hp {

/// One pair's narrow phase: Coal's pre-dispatched functor (coal::collide looks the solver up on
/// every call). Where one side is a cylinder and neither is a mesh, the same test on the
/// cylinder's bounding capsule runs first: the capsule of the cylinder's radius and length
/// contains it, so a free capsule proves the cylinder free, and Coal solves capsule-capsule and
/// capsule-sphere in closed form where capsule-cylinder needs GJK.
///
/// Coal 3.0.3's GJK-based tests can miss a deep contact (seen here: a convex hull against a
/// capsule reported free at 60 mm penetration and found with the arguments swapped; two convex
/// hulls 15 mm deep reported free in both orders whenever the request asks for no contacts,
/// found when it asks for them; the library's issue #308 reports misses of the same kind). A
/// pair without a closed form (anything but spheres and capsules; meshes excepted) is
/// therefore called free only when coal::collide, with the arguments swapped and contacts
/// requested, calls it free too. Found 1 in 100k states per scene kind before (the fast
/// model's hull shortcut), 0 after (benchmarks/verify_verdicts.py).
struct NarrowTest {
  std::shared_ptr<coal::CollisionGeometry> bound_a, bound_b;  // owned by this test
  std::unique_ptr<coal::ComputeCollision> pre, exact;
  // The geometries of pre and exact, for the confirming coal::collide (null: not needed).
  const coal::CollisionGeometry *pre_a = nullptr, *pre_b = nullptr;
  const coal::CollisionGeometry *ex_a = nullptr, *ex_b = nullptr;
  // A mesh against a shape: Coal is asked for contacts. Without them, Coal 3.0.3 misses some
  // contacts of a triangle and a shape: a panda link mesh 2.3 mm deep in a box was called
  // free (found by comparing the exact model with and without its sphere trees on 20k
  // random panda states).
  bool mesh_shape = false;

  static std::shared_ptr<coal::CollisionGeometry> capsule_around(const coal::CollisionGeometry* g) {
    if (g->getNodeType() != coal::GEOM_CYLINDER) return nullptr;
    const auto* c = static_cast<const coal::Cylinder*>(g);
    return std::make_shared<coal::Capsule>(c->radius, 2 * c->halfLength);
  }
  static bool closed_form(const coal::CollisionGeometry* g) {
    return g->getNodeType() == coal::GEOM_SPHERE || g->getNodeType() == coal::GEOM_CAPSULE;
  }
  static bool is_bvh(const coal::CollisionGeometry* g) {
    return g->getObjectType() == coal::OT_BVH;
  }
  static bool needs_confirm(const coal::CollisionGeometry* a, const coal::CollisionGeometry* b) {
    return !(is_bvh(a) || is_bvh(b) || (closed_form(a) && closed_form(b)));
  }

#ifdef HP_PROFILE
  int type_a = 0, type_b = 0;
#endif
  NarrowTest(const coal::CollisionGeometry* a, const coal::CollisionGeometry* b)
      : exact(std::make_unique<coal::ComputeCollision>(a, b)) {
#ifdef HP_PROFILE
    type_a = a->getNodeType();
    type_b = b->getNodeType();
#endif
    if (needs_confirm(a, b)) {
      ex_a = a;
      ex_b = b;
    }
    mesh_shape = is_bvh(a) != is_bvh(b);
    if (is_bvh(a) || is_bvh(b)) return;
    bound_a = capsule_around(a);
    bound_b = capsule_around(b);
    if (!bound_a && !bound_b) return;
    const auto* pa = bound_a ? bound_a.get() : a;
    const auto* pb = bound_b ? bound_b.get() : b;
    pre = std::make_unique<coal::ComputeCollision>(pa, pb);
    if (needs_confirm(pa, pb)) {
      pre_a = pa;
      pre_b = pb;
    }
  }

  /// `req` with contacts requested (see mesh_shape and hit).
  static coal::CollisionRequest with_contacts(const coal::CollisionRequest& req) {
    coal::CollisionRequest r = req;
    r.enable_contact = true;
    return r;
  }

  static bool hit(const coal::ComputeCollision& f, const coal::CollisionGeometry* ga,
                  const coal::CollisionGeometry* gb, const coal::Transform3s& ta,
                  const coal::Transform3s& tb, const coal::CollisionRequest& req) {
    coal::CollisionResult r;
    if (f(ta, tb, req, r) > 0) return true;
    if (ga == nullptr) return false;
    // With contacts requested: without them Coal's GJK stops early and can miss the contact.
    coal::CollisionResult r2;
    return coal::collide(gb, tb, ga, ta, with_contacts(req), r2) > 0;
  }

  bool collides(const coal::Transform3s& ta, const coal::Transform3s& tb,
                const coal::CollisionRequest& req, bool use_pre = true) const {
#ifdef HP_PROFILE
    const std::uint64_t t0 = __rdtsc();
    bool r = collides_(ta, tb, req, use_pre);
    auto& e = prof::type_counters().m[{type_a, type_b, pre ? 1 : 0, r ? 1 : 0}];
    ++e.first;
    e.second += __rdtsc() - t0;
    return r;
  }
  bool collides_(const coal::Transform3s& ta, const coal::Transform3s& tb,
                 const coal::CollisionRequest& req, bool use_pre = true) const {
#endif
    if (pre && use_pre && !hit(*pre, pre_a, pre_b, ta, tb, req)) return false;
    return hit(*exact, ex_a, ex_b, ta, tb, mesh_shape ? with_contacts(req) : req);
  }
};

struct CheckerState {
  std::shared_ptr<const WorldImpl> w;
  std::shared_ptr<const SceneData> scene;
  const GeomSet* gs;
  GeomModel model;
  PairMethod method;
  pinocchio::Data data;
  std::vector<std::unique_ptr<coal::CollisionObject>> robot, sc;
  std::vector<int> robot_link;
  std::unique_ptr<coal::DynamicAABBTreeCollisionManager> robot_mgr, scene_mgr;
  coal::CollisionRequest req;
  int hit_a = -1,
      hit_b = -1;  // last colliding pair (robot index, robot or kSceneTag + scene index)
  // Pre-dispatched narrow-phase functors (coal::collide looks the solver up on every call).
  std::vector<std::unique_ptr<NarrowTest>> self_cc;                // parallel to gs->pairs
  std::vector<NarrowTest*> self_cc_mat;                            // n*n, null if inactive
  std::vector<std::unique_ptr<NarrowTest>> scene_cc;               // n_robot * n_scene, lazy
  std::vector<std::vector<std::unique_ptr<NarrowTest>>> guard_cc;  // parallel to gs->guards
  std::vector<std::unique_ptr<NarrowTest>> hull_cc;  // parallel to gs->guards; null: no hull
  bool placed_still = false;  // objects that do not move were placed (restricted checkers)
  bool shortcuts = true;      // the verdict-preserving shortcuts (off: for benchmarks only)
  // Forward kinematics compiled per robot (chain_kinematics.hpp; off: Pinocchio's
  // forwardKinematics, the path before it, for benchmarks). The same placements bit for bit.
  bool compiled_kinematics = true;
  // Per joint: moved by the planned joints (all when the checker is not restricted). With the
  // shortcuts, the other joints keep their placements from the first check.
  std::vector<char> joint_moving;
  // Online pair ordering (on by default; off: the fixed order, for benchmarks): the pairs
  // that collided in earlier checks are tested first, most frequent first, placing only the
  // objects they need (robot objects are placed lazily, on first use in a check). A state
  // that collides where the previous ones did (the samples along one motion, a planner's
  // samples near one obstacle) then costs the kinematics and one or two pair tests. The tests
  // are the same as in the fixed order, so the verdicts are too.
  bool ordering = true;
  struct HotPair {
    int a, b;  // robot object; robot object or kSceneTag + scene index
    std::uint32_t hits;
  };
  static constexpr size_t kHot = 32;
  std::vector<HotPair> hot;
  // The learned pairs are tried first only while they pay: while at least one check in eight
  // (kHotOn) collides at one of them, in a moving average over ~1 / kHotStep checks. Trying
  // them costs about a seventh of a free check and a hit saves about a whole check, so below
  // that rate a planner's mostly free checks pay more than the hits save. While they are not
  // tried, a collision that the fixed order finds at a learned pair still counts, so the rate
  // comes back with the collisions. The verdicts do not depend on it.
  static constexpr double kHotOn = 0.125, kHotStep = 1.0 / 32;
  double hot_rate = 1.0;
  std::uint32_t gen = 1;                    // check counter (placement and test stamps)
  std::vector<std::uint32_t> placed_gen;    // per robot object: placed in check `gen`
  std::vector<char> placed_once;            // per robot object: placed at least once
  std::vector<std::uint32_t> tested_self;   // n*n: pair tested in check `gen`
  std::vector<std::uint32_t> tested_scene;  // n_robot * n_scene
  // Objects that move with the planned joints; pairs of two still objects (and still objects
  // against the scene) are skipped when the checker is restricted to a joint group.
  std::vector<char> moving;
  std::vector<std::pair<int, int>> pairs;  // active pairs of two moving objects (no mesh)
  // Active pairs of two moving objects with a mesh among them: checked last, after the scene,
  // so that a state that collides anywhere else never pays for a mesh traversal.
  std::vector<std::pair<int, int>> mesh_pairs;
  // With the online ordering, the fast model's mesh pairs (those with its exact meshes are
  // never learned: see learn) are tried in an order of their own: a pair that collides moves ahead
  // of the pairs that collided less often (`mesh_order`: indices into mesh_pairs; `mesh_hits`: the
  // counts, parallel to it). Every mesh pair is tested unless one collides, so the verdict is the
  // same in any order; a state colliding at a mesh pair stops at the first one. Without the
  // ordering the loop keeps mesh_pairs' fixed order.
  std::vector<int> mesh_order;
  std::vector<std::uint32_t> mesh_hits;
  // Active pairs of a still object (first) and a moving one (second), grouped by the still
  // object: when the box around all moving objects misses a still object's box, its whole
  // group is skipped. Empty unless the checker is restricted to a joint group.
  std::vector<std::pair<int, std::vector<int>>> still_pairs;

  // --- Capsule layer (fast model, culled pairs; see capsule_layer.hpp) ---------------------
  // After the kinematics, every closed-form robot object (capsules; spheres; cylinders and
  // boxes through their bounding capsules) is a world segment, and each pair with a closed-form
  // scene object (spheres, capsules, cylinders through their bounding capsules, boxes) or an
  // active self pair is tested in vectorised loops. Pairs apart there are proven free; only
  // the pairs in doubt reach the Coal narrow phase, in the fixed order (or the learned order
  // first), so the first colliding pair, hence the verdict and the learned pairs, are the same
  // as without the layer. Robot objects are placed (Coal transforms and boxes) only when a pair
  // in doubt needs them. Off (`prefilter` false): the culled loops of before, for benchmarks.
  bool prefilter = true;
  bool layer_ok = false;    // the fast model, culled pairs, some robot object in the layer
  std::vector<int> obj_li;  // robot object -> layer segment (-1: not in the layer)
  std::vector<int> li_obj;  // layer segment -> robot object
  std::vector<Eigen::Vector3d> la, lb;  // segment end points in the parent joint frame
  std::vector<Eigen::Vector3d> ld;      // lb - la, and 1 / |lb - la|² (0 for a point): a
  std::vector<double> l_inv;            // rotation keeps the length, so they are set once
  layer::Segs segs;                     // world segments of the current check
  // Which layer segments are their object exactly (capsules, spheres), not a bound: pairs of
  // exact segments (and exact segments against boxes) can also be proven colliding here.
  std::vector<char> li_exact;
  // Cylinders: the capsule inscribed in each (its axis shortened by the radius at both ends;
  // a centred sphere of the half length when shorter), which proves collisions as an exact
  // capsule does: inner_segs, per check, for the layer segments with li_inner set.
  std::vector<char> li_inner;
  std::vector<Eigen::Vector3d> ia, ib;  // inner capsule end points in the joint frame
  std::vector<double> ir;
  layer::Segs inner_segs;
  // Robot boxes in the layer (their segments bound them): the box itself, per check in the
  // world (rboxes), for separating axes against other segments and collision proofs.
  std::vector<int> obj_box;  // robot object -> rboxes index (-1: not a box)
  struct RobotBox {
    int obj;
    pinocchio::JointIndex joint;
    Eigen::Matrix3d R;  // box axes in the joint frame
    Eigen::Vector3d c, h;
  };
  std::vector<RobotBox> rbox;
  layer::Boxes rboxes;
  std::vector<std::uint32_t> seg_gen, rbox_gen;  // segment / robot box placed in check `gen`
  struct Group {                                 // layer segments on one joint, inside one sphere
    pinocchio::JointIndex joint;
    std::vector<int> lis;
    Eigen::Vector3d c;  // sphere centre in the joint frame
    double R;
  };
  std::vector<Group> groups;
  std::vector<int> li_group;
  std::vector<char> group_moving;      // some segment of the group moves with the planned joints
  std::vector<double> gx, gy, gz, gr;  // group spheres of the current check (world)
  std::vector<double> grp_lo, grp_hi;  // group boxes of the current check (3 per group)
  // Scene objects in the layer: segments (spheres, capsules, cylinders) and boxes (boxes, and the
  // boxes of meshes' vertices), with their axis-aligned boxes, in leaves of at most kLeaf objects.
  static constexpr size_t kLeaf = 8;
  layer::Segs sc_segs;
  layer::Boxes sc_boxes;
  std::vector<char> sc_box_bound;  // a scene box that only bounds its object (a mesh's)
  layer::Aabbs sc_seg_box, sc_box_box, leaf_box;
  std::vector<int> sc_seg_k, sc_box_k;  // layer index -> scene index
  std::vector<char> sc_seg_exact;       // scene segment is its object (sphere, capsule)
  std::vector<char> sc_seg_inner;       // ... a cylinder: sc_inner holds its inner capsule
  layer::Segs sc_inner;
  std::vector<int> sc_li;  // scene index -> seg index, -2 - box index, -1: none
  struct Leaf {
    bool box;
    size_t begin, end;
  };
  std::vector<Leaf> leaves;
  std::vector<double> seg_lo, seg_hi;  // per check: 3 per layer segment (its axis-aligned box)
  std::vector<int> sc_off;             // scene objects not in the layer (checked as before)
  std::vector<int> robot_off;          // moving robot objects (not auxiliary) not in the layer
  // Self pairs of the ordered loops: slots [0, n_pair_slots) are `pairs`, then the still pairs
  // in still_pairs order. Layer slots are grouped by their two groups, and the fixed order of
  // the self pairs is group-major (`runs`): the group pairs (and the slots outside the layer)
  // in the order of their first slot, each group pair's slots in slot order, so that a group
  // pair whose spheres are apart is skipped in one test.
  std::vector<std::pair<int, int>> slots;
  size_t n_pair_slots = 0;
  struct GroupPair {
    int ga, gb;
    std::vector<int> slots;
  };
  std::vector<GroupPair> gpairs;
  std::vector<int> slot_gpair;  // slot -> group pair (-1: not in the layer)
  struct Run {
    int gp;          // group pair, or -1: the one slot `begin` (outside the layer)
    int begin, end;  // group pair: its slots run_slots[begin, end)
  };
  std::vector<Run> runs;
  // With the online ordering, a run whose slot collides moves ahead of the runs that
  // collided less often (`run_order`, `run_hits`), as the mesh pairs do (mesh_order): every
  // slot is tested unless one collides, so the verdict is the same in any order.
  std::vector<int> run_order;
  std::vector<std::uint32_t> run_hits;
  std::vector<int> run_slots;
  std::vector<int> run_la, run_lb;      // layer segments of run_slots' two objects
  std::vector<unsigned char> run_near;  // per check: the slots of a run whose boxes touch
  // Per check: the (scene index, robot object) pairs in doubt, sorted (the fixed order).
  std::vector<std::pair<int, int>> scene_doubt;
  std::vector<unsigned char> near_buf8;

  // --- Sphere trees of the meshes (see sphere_tree.hpp) ---------------------------------------
  // Fast model: a mesh-checked pair whose guard capsules touch is proven free when the sphere
  // trees of its meshes (or a tree and an auxiliary primitive's bounding capsule, or two such
  // capsules) are apart, and colliding when two of their triangles cross (or a triangle enters
  // the primitive); only the others go on to the hull and mesh tests. Exact model: every mesh
  // has its tree, and a pair of robot objects with a mesh among them (tree_pair) or a robot
  // mesh against a scene primitive (tree_scene_verdict) is decided on it in the same way
  // before Coal's test. Both proofs are of what the mesh test decides, so the verdicts, the
  // first colliding pair and the learned pairs are those of the chain without them. Off
  // (`aux_spheres` false): that chain, for benchmarks.
  bool aux_spheres = true;
  std::vector<char> aux_cap;                  // per robot object: aux_a, aux_b, aux_r set
  std::vector<Eigen::Vector3d> aux_a, aux_b;  // auxiliary primitives: bounding segment (joint)
  std::vector<double> aux_r;
  std::vector<std::uint32_t> tree_stack;

  CheckerState(const World& world, GeomModel m, PairMethod pm, std::shared_ptr<const SceneData> sd)
      : w(world.impl()),
        scene(sd ? std::move(sd) : world.scene()),
        gs(&w->set(m)),
        model(m),
        method(pm),
        data(w->model),
        joint_moving(w->model.njoints, 1) {
    req.num_max_contacts = 1;
    req.enable_contact = false;
    for (size_t i = 0; i < gs->objs.size(); ++i) {
      auto co =
          std::make_unique<coal::CollisionObject>(gs->objs[i].geom, coal::Transform3s(), false);
      co->setUserData(reinterpret_cast<void*>(static_cast<std::intptr_t>(i)));
      robot_link.push_back(gs->objs[i].link);
      robot.push_back(std::move(co));
    }
    for (size_t k = 0; k < scene->geoms.size(); ++k) {
      auto co = std::make_unique<coal::CollisionObject>(scene->geoms[k], scene->tfs[k], false);
      co->computeAABB();
      co->setUserData(reinterpret_cast<void*>(kSceneTag + static_cast<std::intptr_t>(k)));
      sc.push_back(std::move(co));
    }
    const size_t n = robot.size();
    self_cc_mat.assign(n * n, nullptr);
    for (const auto& p : gs->pairs) {
      self_cc.push_back(std::make_unique<NarrowTest>(gs->objs[p.first].geom.get(),
                                                     gs->objs[p.second].geom.get()));
      self_cc_mat[p.first * n + p.second] = self_cc_mat[p.second * n + p.first] =
          self_cc.back().get();
    }
    scene_cc.resize(n * sc.size());
    for (size_t g = 0; g < gs->guards.size(); ++g) {
      guard_cc.emplace_back();
      for (const auto& [a, b] : gs->guards[g])
        guard_cc.back().push_back(
            std::make_unique<NarrowTest>(gs->objs[a].geom.get(), gs->objs[b].geom.get()));
      const auto& oi = gs->objs[gs->guarded[g].first];
      const auto& oj = gs->objs[gs->guarded[g].second];
      hull_cc.push_back(oi.hull || oj.hull
                            ? std::make_unique<NarrowTest>(oi.hull ? oi.hull.get() : oi.geom.get(),
                                                           oj.hull ? oj.hull.get() : oj.geom.get())
                            : nullptr);
    }
    moving.assign(n, 1);
    placed_gen.assign(n, 0);
    placed_once.assign(n, 0);
    tested_self.assign(n * n, 0);
    tested_scene.assign(n * sc.size(), 0);
    aux_cap.assign(n, 0);
    aux_a.assign(n, Eigen::Vector3d::Zero());
    aux_b = aux_a;
    aux_r.assign(n, 0.0);
    for (size_t i = 0; i < n; ++i) {
      const auto& o = gs->objs[i];
      if (o.aux && !o.tree)
        aux_cap[i] = bound_segment(o.geom.get(), o.placement.rotation(), o.placement.translation(),
                                   aux_a[i], aux_b[i], aux_r[i]);
    }
    build_layer();
    split_pairs();
    if (pm == PairMethod::Broad) {
      robot_mgr = std::make_unique<coal::DynamicAABBTreeCollisionManager>();
      scene_mgr = std::make_unique<coal::DynamicAABBTreeCollisionManager>();
      for (auto& co : robot) robot_mgr->registerObject(co.get());
      for (auto& co : sc) scene_mgr->registerObject(co.get());
      robot_mgr->setup();
      scene_mgr->setup();
    }
  }

  /// Sort the active pairs by what moves (see `pairs`, `mesh_pairs`, `still_pairs`).
  void split_pairs() {
    hot.clear();  // learned under other moving flags
    pairs.clear();
    mesh_pairs.clear();
    still_pairs.clear();
    std::map<int, std::vector<int>> by_still;
    const auto is_mesh = [&](int i) { return gs->objs[i].geom->getObjectType() == coal::OT_BVH; };
    for (const auto& [a, b] : gs->pairs) {
      if (moving[a] && moving[b])
        (is_mesh(a) || is_mesh(b) ? mesh_pairs : pairs).emplace_back(a, b);
      else if (moving[a])
        by_still[b].push_back(a);
      else if (moving[b])
        by_still[a].push_back(b);
    }
    still_pairs.assign(by_still.begin(), by_still.end());
    mesh_order.resize(mesh_pairs.size());
    std::iota(mesh_order.begin(), mesh_order.end(), 0);
    mesh_hits.assign(mesh_pairs.size(), 0);
    if (layer_ok) build_layer_pairs();
  }

  /// Closed-form bound of a geometry as a segment (end points in `T`'s parent frame) and a
  /// radius; false when it has none (meshes, hulls).
  static bool bound_segment(const coal::CollisionGeometry* g, const Eigen::Matrix3d& R,
                            const Eigen::Vector3d& t, Eigen::Vector3d& a, Eigen::Vector3d& b,
                            double& r) {
    Eigen::Vector3d h = Eigen::Vector3d::Zero();
    switch (g->getNodeType()) {
      case coal::GEOM_SPHERE: r = static_cast<const coal::Sphere*>(g)->radius; break;
      case coal::GEOM_CAPSULE: {
        const auto* c = static_cast<const coal::Capsule*>(g);
        r = c->radius;
        h.z() = c->halfLength;
        break;
      }
      case coal::GEOM_CYLINDER: {  // the capsule of its radius and length contains it
        const auto* c = static_cast<const coal::Cylinder*>(g);
        r = c->radius;
        h.z() = c->halfLength;
        break;
      }
      case coal::GEOM_BOX: {  // along its longest side, radius = the other half sides' diagonal
        const Eigen::Vector3d hs = static_cast<const coal::Box*>(g)->halfSide;
        int k = 0;
        hs.maxCoeff(&k);
        h[k] = hs[k];
        r = std::sqrt(hs.squaredNorm() - hs[k] * hs[k]);
        break;
      }
      default: return false;
    }
    a = t - R * h;
    b = t + R * h;
    return true;
  }

  /// The capsule inscribed in the cylinder whose bounding capsule is a-b, radius r (in place):
  /// the axis shortened by r at both ends, or, for a cylinder shorter than its diameter, the
  /// sphere of its half length at its centre. Every point of it is in the cylinder.
  static void inner_capsule(Eigen::Vector3d& a, Eigen::Vector3d& b, double& r) {
    const Eigen::Vector3d d = b - a;
    const double len = d.norm();  // the cylinder's length
    if (len > 2 * r) {
      const Eigen::Vector3d u = d / len;
      a += r * u;
      b -= r * u;
    } else {
      a = b = 0.5 * (a + b);
      r = 0.5 * len;
    }
  }

  /// A scene box at T: a box itself, or a mesh by the box of its vertices in its own frame
  /// (which bounds it: it proves the mesh apart, never colliding). Its centre c in the world
  /// and half extents h along T's axes; false for any other geometry.
  static bool scene_box(const coal::CollisionGeometry* g, const coal::Transform3s& T,
                        Eigen::Vector3d& c, Eigen::Vector3d& h) {
    if (g->getNodeType() == coal::GEOM_BOX) {
      c = T.getTranslation();
      h = static_cast<const coal::Box*>(g)->halfSide;
      return true;
    }
    if (dynamic_cast<const coal::BVHModelBase*>(g) == nullptr) return false;
    c = T.transform(g->aabb_local.center());
    h = 0.5 * (g->aabb_local.max_ - g->aabb_local.min_);
    return true;
  }

  /// The layer's static part: robot segments in joint frames, their groups, scene leaves.
  void build_layer() {
    layer_ok = false;
    if (model != GeomModel::Fast || method != PairMethod::Culled) return;
    const size_t n = robot.size();
    obj_li.assign(n, -1);
    obj_box.assign(n, -1);
    std::map<pinocchio::JointIndex, int> by_joint;
    for (size_t i = 0; i < n; ++i) {
      const auto& o = gs->objs[i];
      if (o.aux) continue;
      Eigen::Vector3d a, b;
      double r;
      if (!bound_segment(o.geom.get(), o.placement.rotation(), o.placement.translation(), a, b, r))
        continue;
      obj_li[i] = static_cast<int>(li_obj.size());
      li_obj.push_back(static_cast<int>(i));
      const auto nt = o.geom->getNodeType();
      li_exact.push_back(nt == coal::GEOM_CAPSULE || nt == coal::GEOM_SPHERE);
      li_inner.push_back(nt == coal::GEOM_CYLINDER);
      Eigen::Vector3d a2 = a, b2 = b;
      double r2 = r;
      inner_capsule(a2, b2, r2);
      ia.push_back(a2);
      ib.push_back(b2);
      ir.push_back(r2);
      if (nt == coal::GEOM_BOX) {
        obj_box[i] = static_cast<int>(rbox.size());
        rbox.push_back({static_cast<int>(i), o.joint, o.placement.rotation(),
                        o.placement.translation(),
                        static_cast<const coal::Box*>(o.geom.get())->halfSide});
      }
      la.push_back(a);
      lb.push_back(b);
      ld.push_back(b - a);
      l_inv.push_back(ld.back().squaredNorm() > 0 ? 1.0 / ld.back().squaredNorm() : 0.0);
      segs.r.push_back(r);
      auto it = by_joint.find(o.joint);
      if (it == by_joint.end()) {
        it = by_joint.emplace(o.joint, static_cast<int>(groups.size())).first;
        groups.push_back({o.joint, {}, Eigen::Vector3d::Zero(), 0.0});
      }
      groups[it->second].lis.push_back(obj_li[i]);
      li_group.push_back(it->second);
    }
    if (li_obj.empty()) return;
    const std::vector<double> radii = segs.r;
    segs.resize(li_obj.size());
    segs.r = radii;
    inner_segs.resize(li_obj.size());
    for (auto& g : groups) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (int li : g.lis) c += 0.5 * (la[li] + lb[li]);
      c /= static_cast<double>(g.lis.size());
      double R = 0;
      for (int li : g.lis)
        R = std::max(R, std::max((la[li] - c).norm(), (lb[li] - c).norm()) + radii[li]);
      g.c = c;
      g.R = R;
    }
    rboxes.resize(rbox.size());
    rbox_gen.assign(rbox.size(), 0);
    gx.assign(groups.size(), 0.0);
    gy = gz = gx;
    gr.resize(groups.size());
    for (size_t g = 0; g < groups.size(); ++g) gr[g] = groups[g].R;
    // Scene: bounds, then leaves by median splits along the widest spread of the centres.
    sc_li.assign(sc.size(), -1);
    struct Prim {
      int k;
      Eigen::Vector3d c, lo, hi;
    };
    std::vector<Prim> seg_prims, box_prims;
    std::vector<Eigen::Vector3d> pa(sc.size()), pb(sc.size());
    std::vector<double> pr(sc.size(), 0.0);
    for (size_t k = 0; k < sc.size(); ++k) {
      const auto* g = scene->geoms[k].get();
      const auto& T = scene->tfs[k];
      Eigen::Vector3d c, hs;
      if (scene_box(g, T, c, hs)) {
        const Eigen::Vector3d ext = T.getRotation().cwiseAbs() * hs;
        box_prims.push_back({static_cast<int>(k), c, c - ext, c + ext});
        continue;
      }
      double r;
      if (!bound_segment(g, T.getRotation(), T.getTranslation(), pa[k], pb[k], r)) {
        sc_off.push_back(static_cast<int>(k));
        continue;
      }
      pr[k] = r;
      const Eigen::Vector3d rv = Eigen::Vector3d::Constant(r);
      seg_prims.push_back({static_cast<int>(k), 0.5 * (pa[k] + pb[k]), pa[k].cwiseMin(pb[k]) - rv,
                           pa[k].cwiseMax(pb[k]) + rv});
    }
    std::vector<Prim> order;
    const auto split = [&](auto&& self, std::vector<Prim> v, bool box) -> void {
      if (v.empty()) return;
      if (v.size() <= kLeaf) {
        Eigen::Vector3d lo = v[0].lo, hi = v[0].hi;
        const size_t begin = box ? sc_box_k.size() : sc_seg_k.size();
        for (const auto& p : v) {
          (box ? sc_box_k : sc_seg_k).push_back(p.k);
          (box ? sc_box_box : sc_seg_box).push(p.lo.data(), p.hi.data());
          lo = lo.cwiseMin(p.lo);
          hi = hi.cwiseMax(p.hi);
        }
        leaves.push_back({box, begin, begin + v.size()});
        leaf_box.push(lo.data(), hi.data());
        return;
      }
      Eigen::Vector3d lo = v[0].c, hi = v[0].c;
      for (const auto& p : v) {
        lo = lo.cwiseMin(p.c);
        hi = hi.cwiseMax(p.c);
      }
      int ax = 0;
      (hi - lo).maxCoeff(&ax);
      const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
      std::nth_element(v.begin(), mid, v.end(),
                       [ax](const Prim& x, const Prim& y) { return x.c[ax] < y.c[ax]; });
      self(self, std::vector<Prim>(v.begin(), mid), box);
      self(self, std::vector<Prim>(mid, v.end()), box);
    };
    split(split, seg_prims, false);
    split(split, box_prims, true);
    sc_segs.resize(sc_seg_k.size());
    sc_seg_exact.assign(sc_seg_k.size(), 0);
    sc_seg_inner.assign(sc_seg_k.size(), 0);
    sc_inner.resize(sc_seg_k.size());
    for (size_t j = 0; j < sc_seg_k.size(); ++j) {
      const int k = sc_seg_k[j];
      const auto nt = scene->geoms[k]->getNodeType();
      sc_seg_exact[j] = nt == coal::GEOM_CAPSULE || nt == coal::GEOM_SPHERE;
      sc_seg_inner[j] = nt == coal::GEOM_CYLINDER;
      Eigen::Vector3d a2 = pa[k], b2 = pb[k];
      double r2 = pr[k];
      inner_capsule(a2, b2, r2);
      sc_inner.set(j, a2.data(), b2.data(), r2);
      sc_segs.set(j, pa[k].data(), pb[k].data(), pr[k]);
      sc_li[k] = static_cast<int>(j);
    }
    sc_box_bound.assign(sc_box_k.size(), 0);
    for (size_t j = 0; j < sc_box_k.size(); ++j) {
      const int k = sc_box_k[j];
      const auto* g = scene->geoms[k].get();
      const auto& T = scene->tfs[k];
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = T.getRotation();
      sc_box_bound[j] = g->getNodeType() != coal::GEOM_BOX;
      Eigen::Vector3d c, h;
      scene_box(g, T, c, h);
      sc_boxes.push(c.data(), R.data(), h.data());
      sc_li[k] = -2 - static_cast<int>(j);
    }
    size_t longest = kLeaf;
    for (const auto& l : leaves) longest = std::max(longest, l.end - l.begin);
    near_buf8.assign(leaves.size() + 2 * longest, 0);
    seg_lo.assign(3 * li_obj.size(), 0.0);
    seg_gen.assign(li_obj.size(), 0);
    seg_hi = seg_lo;
    grp_lo.assign(3 * groups.size(), 0.0);
    grp_hi = grp_lo;
    layer_ok = true;
  }

  /// The layer's self slots (after split_pairs): `pairs`, then the still pairs, by groups.
  void build_layer_pairs() {
    slots.assign(pairs.begin(), pairs.end());
    n_pair_slots = slots.size();
    for (const auto& [still, partners] : still_pairs)
      for (int m : partners) slots.emplace_back(m, still);
    gpairs.clear();
    slot_gpair.assign(slots.size(), -1);
    std::map<std::pair<int, int>, int> gp_index;
    for (size_t s = 0; s < slots.size(); ++s) {
      const int la_ = obj_li[slots[s].first], lb_ = obj_li[slots[s].second];
      if (la_ < 0 || lb_ < 0) continue;  // not in the layer: always in doubt
      const int ga = li_group[la_], gb = li_group[lb_];
      const auto key = std::minmax(ga, gb);
      auto it = gp_index.find(key);
      if (it == gp_index.end()) {
        it = gp_index.emplace(key, static_cast<int>(gpairs.size())).first;
        gpairs.push_back({key.first, key.second, {}});
      }
      gpairs[it->second].slots.push_back(static_cast<int>(s));
      slot_gpair[s] = it->second;
    }
    runs.clear();
    run_slots.clear();
    std::vector<char> seen(gpairs.size(), 0);
    for (size_t s = 0; s < slots.size(); ++s) {
      const int g = slot_gpair[s];
      if (g < 0) {
        runs.push_back({-1, static_cast<int>(s), static_cast<int>(s) + 1});
      } else if (!seen[g]) {
        seen[g] = 1;
        const int b = static_cast<int>(run_slots.size());
        run_slots.insert(run_slots.end(), gpairs[g].slots.begin(), gpairs[g].slots.end());
        runs.push_back({g, b, static_cast<int>(run_slots.size())});
      }
    }
    run_la.clear();
    run_lb.clear();
    for (int s : run_slots) {
      run_la.push_back(obj_li[slots[s].first]);
      run_lb.push_back(obj_li[slots[s].second]);
    }
    run_order.resize(runs.size());
    std::iota(run_order.begin(), run_order.end(), 0);
    run_hits.assign(runs.size(), 0);
    size_t longest = 0;
    for (const auto& r : runs) longest = std::max(longest, static_cast<size_t>(r.end - r.begin));
    run_near.assign(longest, 0);
    group_moving.assign(groups.size(), 0);
    for (size_t li = 0; li < li_obj.size(); ++li)
      if (moving[li_obj[li]]) group_moving[li_group[li]] = 1;
    robot_off.clear();
    for (size_t i = 0; i < robot.size(); ++i)
      if (moving[i] && !gs->objs[i].aux && obj_li[i] < 0) robot_off.push_back(static_cast<int>(i));
  }

  /// World segments and group spheres of the current kinematics.
  /// World segment li (and its axis-aligned box) of the current kinematics, once per check:
  /// segments are placed on first use (a state that collides in a learned pair needs few).
  void seg(int li) {
    if (seg_gen[li] == gen) return;
    seg_gen[li] = gen;
    const auto& M = data.oMi[gs->objs[li_obj[li]].joint];
    const Eigen::Vector3d a = M.rotation() * la[li] + M.translation();
    const Eigen::Vector3d d = M.rotation() * ld[li];
    const Eigen::Vector3d b = a + d;
    segs.set_pd(li, a.data(), d.data(), l_inv[li]);
    const Eigen::Vector3d rv = Eigen::Vector3d::Constant(segs.r[li]);
    Eigen::Map<Eigen::Vector3d> lo(&seg_lo[3 * li]), hi(&seg_hi[3 * li]);
    lo = a.cwiseMin(b) - rv;
    hi = a.cwiseMax(b) + rv;
    if (li_inner[li]) {
      const Eigen::Vector3d a2 = M.rotation() * ia[li] + M.translation();
      const Eigen::Vector3d b2 = M.rotation() * ib[li] + M.translation();
      inner_segs.set(li, a2.data(), b2.data(), ir[li]);
    }
  }
  /// World box b of the robot boxes, once per check.
  void rbox_at(int b) {
    if (rbox_gen[b] == gen) return;
    rbox_gen[b] = gen;
    const auto& M = data.oMi[rbox[b].joint];
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = M.rotation() * rbox[b].R;
    const Eigen::Vector3d c = M.act(rbox[b].c);
    rboxes.set(b, c.data(), R.data(), rbox[b].h.data());
  }

  /// Group spheres of the current kinematics (segments and boxes follow on demand).
  void layer_segments() {
    for (size_t g = 0; g < groups.size(); ++g) {
      const auto& M = data.oMi[groups[g].joint];
      const Eigen::Vector3d c = M.rotation() * groups[g].c + M.translation();
      gx[g] = c.x();
      gy[g] = c.y();
      gz[g] = c.z();
    }
  }

  /// Every world segment (and its box) of the current kinematics.
  void place_segments() {
    for (int li = 0; li < static_cast<int>(li_obj.size()); ++li) seg(li);
  }
  /// Every segment and robot box, and the group boxes (for the vectorised scene pass).
  void all_segments() {
    place_segments();
    for (int b = 0; b < static_cast<int>(rbox.size()); ++b) rbox_at(b);
    for (size_t g = 0; g < groups.size(); ++g) {
      Eigen::Map<Eigen::Vector3d> lo(&grp_lo[3 * g]), hi(&grp_hi[3 * g]);
      lo = Eigen::Map<const Eigen::Vector3d>(&seg_lo[3 * groups[g].lis[0]]);
      hi = Eigen::Map<const Eigen::Vector3d>(&seg_hi[3 * groups[g].lis[0]]);
      for (int li : groups[g].lis) {
        lo = lo.cwiseMin(Eigen::Map<const Eigen::Vector3d>(&seg_lo[3 * li]));
        hi = hi.cwiseMax(Eigen::Map<const Eigen::Vector3d>(&seg_hi[3 * li]));
      }
    }
  }

  /// True when the layer proves robot objects i and j apart (both must be in the layer).
  bool self_apart(int i, int j) {
    const int a = obj_li[i], b = obj_li[j];
    if (a < 0 || b < 0) return false;
    seg(a);
    seg(b);
    return (aabbs_apart(a, b) || layer::apart(segs, a, segs, b) || box_apart(i, j));
  }
  /// The axis-aligned boxes of layer segments a and b (their capsules inside) apart by more
  /// than the margin: a cheap first test before the segment distance.
  bool aabbs_apart(int a, int b) const {
    const double* la_ = &seg_lo[3 * a];
    const double* ha = &seg_hi[3 * a];
    const double* lb_ = &seg_lo[3 * b];
    const double* hb = &seg_hi[3 * b];
    const double m = layer::kLayerMargin;
    return (la_[0] > hb[0] + m) | (la_[1] > hb[1] + m) | (la_[2] > hb[2] + m) |
           (lb_[0] > ha[0] + m) | (lb_[1] > ha[1] + m) | (lb_[2] > ha[2] + m);
  }
  /// One of robot objects i and j a box, the other not: true when a separating axis proves
  /// the other's segment (exact or a bound) apart from the box.
  bool box_apart(int i, int j) {
    const int bi = obj_box[i], bj = obj_box[j];
    if ((bi >= 0) == (bj >= 0)) return false;
    seg(obj_li[i]);
    seg(obj_li[j]);
    rbox_at(bi >= 0 ? bi : bj);
    unsigned char nb = 1;
    if (bj >= 0)
      layer::boxes_near(segs, obj_li[i], rboxes, bj, bj + 1, &nb);
    else
      layer::boxes_near(segs, obj_li[j], rboxes, bi, bi + 1, &nb);
    return nb == 0;
  }
  /// True when the layer proves robot objects i and j colliding (exact capsules or spheres,
  /// or the capsules inscribed in cylinders, touching each other or a robot box); false proves
  /// nothing.
  bool self_hit(int i, int j) {
    const int a = obj_li[i], b = obj_li[j];
    if (a < 0 || b < 0) return false;
    seg(a);
    seg(b);
    if (obj_box[i] >= 0) rbox_at(obj_box[i]);
    if (obj_box[j] >= 0) rbox_at(obj_box[j]);
    // Each side by a capsule inside it: itself (capsules, spheres) or a cylinder's inner one.
    const layer::Segs* sa = li_exact[a] ? &segs : li_inner[a] ? &inner_segs : nullptr;
    const layer::Segs* sb = li_exact[b] ? &segs : li_inner[b] ? &inner_segs : nullptr;
    if (sa && sb) return layer::overlap(*sa, a, *sb, b);
    if (sa && obj_box[j] >= 0) return layer::overlap_box(*sa, a, rboxes, obj_box[j]);
    if (sb && obj_box[i] >= 0) return layer::overlap_box(*sb, b, rboxes, obj_box[i]);
    return false;
  }
  /// True when the layer proves robot object i colliding with scene object k.
  bool scene_hit(int i, int k) {
    const int a = obj_li[i], j = sc_li[k];
    if (a < 0 || j == -1 || !(li_exact[a] || li_inner[a])) return false;
    seg(a);
    const layer::Segs& sa = li_exact[a] ? segs : inner_segs;
    if (j >= 0) {
      if (sc_seg_exact[j]) return layer::overlap(sa, a, sc_segs, j);
      return sc_seg_inner[j] && layer::overlap(sa, a, sc_inner, j);
    }
    return !sc_box_bound[-2 - j] && layer::overlap_box(sa, a, sc_boxes, -2 - j);
  }
  /// True when the layer proves robot object i and scene object k apart.
  bool scene_apart(int i, int k) {
    const int a = obj_li[i], j = sc_li[k];
    if (a < 0 || j == -1) return false;
    seg(a);
    // The two boxes first (the scene pass's first test: boxes apart by more than the margin
    // prove the pair apart), then the closed form.
    if (seg_box_apart(a, j >= 0 ? sc_seg_box : sc_box_box,
                      static_cast<size_t>(j >= 0 ? j : -2 - j)))
      return true;
    if (j >= 0) return layer::apart(segs, a, sc_segs, j);
    unsigned char nb;
    layer::boxes_near(segs, a, sc_boxes, -2 - j, -1 - j, &nb);
    return nb == 0;
  }

  /// True when the box of layer segment li and the box of scene leaf l are apart by more than
  /// the margin: the test of layer::aabbs_near, so it holds for every object box of the leaf.
  bool leaf_apart(int li, size_t l) const { return seg_box_apart(li, leaf_box, l); }
  /// True when the box of layer segment li and box l of `b` are apart by more than the margin
  /// (the test of layer::aabbs_near).
  bool seg_box_apart(int li, const layer::Aabbs& b, size_t l) const {
    const double* lo = &seg_lo[3 * li];
    const double* hi = &seg_hi[3 * li];
    const double m = layer::kLayerMargin;
    return (b.lx[l] > hi[0] + m) | (b.ly[l] > hi[1] + m) | (b.lz[l] > hi[2] + m) |
           (b.ux[l] < lo[0] - m) | (b.uy[l] < lo[1] - m) | (b.uz[l] < lo[2] - m);
  }

  /// True when the spheres of group pair g are apart (all its slots then are).
  bool gpair_apart(int g) const {
    const auto& gp = gpairs[g];
    const double ex = gx[gp.ga] - gx[gp.gb], ey = gy[gp.ga] - gy[gp.gb], ez = gz[gp.ga] - gz[gp.gb];
    const double R = gr[gp.ga] + gr[gp.gb] + layer::kLayerMargin;
    return gp.ga != gp.gb && ex * ex + ey * ey + ez * ez > R * R;
  }

  /// Self slot s of the ordered loop (its group pair not apart): true (hit_a, hit_b set) when
  /// it collides.
  bool slot_collides(int s) {
    const int n = static_cast<int>(robot.size());
    const auto [a, b] = slots[s];
    if (tested_self[a * n + b] == gen) return false;
    if (slot_gpair[s] >= 0) {
      if (self_apart(a, b)) return false;
      if (self_hit(a, b)) {
        hit_a = a;
        hit_b = b;
        return true;
      }
    }
    ensure(a);
    ensure(b);
    if (!robot[a]->getAABB().overlap(robot[b]->getAABB())) return false;
    if (!self_collides(a, b)) return false;
    hit_a = a;
    hit_b = b;
    return true;
  }

  /// The scene pairs in doubt of the current check (scene_doubt, in the fixed order).
  void layer_pass() {
    all_segments();
    scene_doubt.clear();
    unsigned char* near = near_buf8.data();
    for (size_t g = 0; g < groups.size() && !leaves.empty(); ++g) {
      if (!group_moving[g]) continue;
      layer::aabbs_near(&grp_lo[3 * g], &grp_hi[3 * g], leaf_box, 0, leaves.size(), near);
      for (size_t l = 0; l < leaves.size(); ++l) {
        if (!near[l]) continue;
        const auto& lf = leaves[l];
        const size_t m = lf.end - lf.begin;
        unsigned char* nb = near + leaves.size();  // box overlaps
        unsigned char* nk = nb + m;                // closed-form tests
        // The group's box against the leaf's objects first: every segment's box lies in it,
        // so no segment of the group reaches an object the group's box misses (a leaf is the
        // union of its objects, and a group near the union is often near none of them).
        const layer::Aabbs& obj_box = lf.box ? sc_box_box : sc_seg_box;
        layer::aabbs_near(&grp_lo[3 * g], &grp_hi[3 * g], obj_box, lf.begin, lf.end, nk);
        unsigned near_group = 0;
        for (size_t j = 0; j < m; ++j) near_group |= nk[j];
        if (!near_group) continue;
        for (int li : groups[g].lis) {
          const int i = li_obj[li];
          if (!moving[i]) continue;
          // The segment's box against the leaf's (the union of its objects' boxes) first: most
          // segments of a near group miss the leaf, and then miss each of its objects.
          if (leaf_apart(li, l)) continue;
          layer::aabbs_near(&seg_lo[3 * li], &seg_hi[3 * li], obj_box, lf.begin, lf.end, nb);
          unsigned any = 0;
          for (size_t j = 0; j < m; ++j) any |= nb[j];
          if (!any) continue;
          if (lf.box)
            layer::boxes_near(segs, li, sc_boxes, lf.begin, lf.end, nk);
          else
            layer::segs_near(segs, li, sc_segs, lf.begin, lf.end, nk);
          for (size_t j = 0; j < m; ++j)
            if (nb[j] & nk[j])
              scene_doubt.emplace_back(lf.box ? sc_box_k[lf.begin + j] : sc_seg_k[lf.begin + j], i);
        }
      }
    }
    // Objects outside the layer on either side: their boxes decide, as in the culled loops.
    for (int k : sc_off) {
      const auto& box = sc[k]->getAABB();
      for (int li = 0; li < static_cast<int>(li_obj.size()); ++li) {
        const coal::AABB seg_box(Eigen::Map<const Eigen::Vector3d>(&seg_lo[3 * li]),
                                 Eigen::Map<const Eigen::Vector3d>(&seg_hi[3 * li]));
        if (moving[li_obj[li]] && seg_box.overlap(box)) scene_doubt.emplace_back(k, li_obj[li]);
      }
    }
    for (int i : robot_off) {
      ensure(i);
      for (int k = 0; k < static_cast<int>(sc.size()); ++k)
        if (robot[i]->getAABB().overlap(sc[k]->getAABB())) scene_doubt.emplace_back(k, i);
    }
    std::sort(scene_doubt.begin(), scene_doubt.end());
  }

  /// The check with the layer after the learned pairs: the pairs in doubt in the fixed order.
  bool layered_collides() {
    const int n = static_cast<int>(robot.size());
    {
      HP_PROF(kSlots);
      bool placed = false;
      for (size_t ri = 0; ri < runs.size(); ++ri) {
        const Run& r = runs[ordering ? run_order[ri] : ri];
        if (r.gp < 0) {
          if (slot_collides(r.begin)) return run_hit(ri);
          continue;
        }
        if (gpair_apart(r.gp)) continue;
        if (!placed) {  // every segment's box, once: most slots are apart by their boxes alone
          place_segments();
          placed = true;
        }
        // The boxes of the run's slots in one vectorised pass (aabbs_apart's test: a slot
        // whose boxes are apart is one self_apart proves free), then the rest in order.
        layer::box_pairs_near(seg_lo.data(), seg_hi.data(), &run_la[r.begin], &run_lb[r.begin],
                              static_cast<size_t>(r.end - r.begin), run_near.data());
        for (int k = r.begin; k < r.end; ++k)
          if (run_near[k - r.begin] && slot_collides(run_slots[k])) return run_hit(ri);
      }
    }
    {
      HP_PROF(kPass);
      layer_pass();
    }
    {
      HP_PROF(kScene);
      for (const auto& [k, i] : scene_doubt) {
        if (!moving[i] || gs->objs[i].aux || scene->is_allowed(k, robot_link[i])) continue;
        if (tested_scene[i * sc.size() + k] == gen) continue;
        const bool proven = scene_hit(i, k);
        if (!proven) ensure(i);
        if (!proven && !robot[i]->getAABB().overlap(sc[k]->getAABB())) continue;
        if (proven || scene_collides(i, k)) {
          hit_a = i;
          hit_b = static_cast<int>(kSceneTag + k);
          return true;
        }
      }
    }
    HP_PROF(kMesh);
    for (size_t m = 0; m < mesh_pairs.size(); ++m) {
      const auto [a, b] = mesh_pairs[ordering ? mesh_order[m] : m];
      if (tested_self[a * n + b] == gen) continue;
      if (table_apart(a, b)) continue;
      ensure(a);
      ensure(b);
      if (!robot[a]->getAABB().overlap(robot[b]->getAABB())) continue;
      if (untabled_collides(a, b)) {  // its table was looked up above
        hit_a = a;
        hit_b = b;
        if (ordering) move_up(mesh_order, mesh_hits, m);
        return true;
      }
    }
    return false;
  }

  /// Count a collision at position m of an order (counts in `hits`, parallel to it) and move
  /// it ahead of the items that collided less often.
  static void move_up(std::vector<int>& order, std::vector<std::uint32_t>& hits, size_t m) {
    if (++hits[m] >= (1u << 20))
      for (auto& h : hits) h /= 2;
    for (; m > 0 && hits[m - 1] < hits[m]; --m) {
      std::swap(hits[m - 1], hits[m]);
      std::swap(order[m - 1], order[m]);
    }
  }
  /// A slot of run ri collided: with the online ordering, move the run up; true.
  bool run_hit(size_t ri) {
    if (ordering) move_up(run_order, run_hits, ri);
    return true;
  }

  bool use_layer() const { return layer_ok && prefilter; }

  // Lazy kinematics (the fast model's layer with the learned pairs tried first, the compiled
  // kinematics, a robot of several branches: ChainKinematics::branch): the learned pairs
  // place the branches of their objects on demand (need_joint), so that a state colliding at
  // a learned pair of one arm never places the other arm; every later stage runs after
  // all_branches(). The placements are compute()'s, joint by joint.
  const double* lazy_q = nullptr;         // the configuration of the branches still to place
  std::vector<std::uint32_t> branch_gen;  // per branch: placed in check `gen`

  /// Joint placements of q; robot objects are placed on demand (ensure) or all (place_all).
  /// With `lazy` (where allowed), the joints are placed by need_joint and all_branches.
  void kinematics(const double* q, bool lazy = false) {
    const bool compiled = compiled_kinematics && w->chain->ok();
    // A first call with the shortcuts on places every joint: the still ones are kept from it.
    lazy = lazy && compiled && (placed_still || !shortcuts) && w->chain->n_branches() > 1;
    {
      HP_PROF(kKin);
      if (lazy) {
        branch_gen.resize(static_cast<size_t>(w->chain->n_branches()), 0);
      } else if (compiled) {
        w->chain->compute(q, data, &joint_moving, shortcuts && placed_still);
      } else {
        Eigen::Map<const Eigen::VectorXd> qm(q, w->model.nq);
        pinocchio::forwardKinematics(w->model, data, qm);
      }
    }
    if (++gen == 0) {  // stamps wrapped: forget them all
      std::fill(placed_gen.begin(), placed_gen.end(), 0);
      std::fill(tested_self.begin(), tested_self.end(), 0);
      std::fill(tested_scene.begin(), tested_scene.end(), 0);
      std::fill(seg_gen.begin(), seg_gen.end(), 0);
      std::fill(rbox_gen.begin(), rbox_gen.end(), 0);
      std::fill(branch_gen.begin(), branch_gen.end(), 0);
      gen = 1;
    }
    if (!placed_still) std::fill(placed_once.begin(), placed_once.end(), 0);
    placed_still = true;
    lazy_q = lazy ? q : nullptr;
    cur_q = q;
  }
  const double* cur_q = nullptr;  // the configuration of the check in progress (kinematics)

  /// True when pair (i, j)'s joint table (GeomSet::table_of) proves it apart at cur_q: the
  /// meshes are apart everywhere in q's cell. Off with the shortcuts or the sphere trees, and
  /// in a restricted checker for a table over a joint that does not move (its objects keep the
  /// placement of the first check, whatever q says).
  bool table_apart(int i, int j) const {
    if (!shortcuts || !aux_spheres || cur_q == nullptr || gs->table_of.empty()) return false;
    const auto& t = gs->table_of[static_cast<size_t>(i) * robot.size() + j];
    if (!t) return false;
    for (int d = 0; d < t->dims; ++d)
      if (!joint_moving[static_cast<size_t>(t->joint[d])]) return false;
    return t->apart(cur_q);
  }

  /// With lazy kinematics: place the branch of Pinocchio joint j (0, the world: nothing).
  void need_joint(int j) {
    if (lazy_q != nullptr && j != 0) place_branch(w->chain->branch(j));
  }
  /// With lazy kinematics: place every branch not placed yet, and stop being lazy.
  void all_branches() {
    if (lazy_q == nullptr) return;
    for (int b = 0; b < w->chain->n_branches(); ++b) place_branch(b);
    lazy_q = nullptr;
  }
  /// Branch b of lazy_q, once per check.
  void place_branch(int b) {
    if (branch_gen[b] == gen) return;
    branch_gen[b] = gen;
    HP_PROF(kKin);
    // lazy implies placed_still or no shortcuts: the keep flag of kinematics() is `shortcuts`
    w->chain->compute_branch(b, lazy_q, data, &joint_moving, shortcuts);
  }

  /// Place robot object i for the current check (once per check).
  void ensure(int i) {
    if (placed_gen[i] == gen) return;
    placed_gen[i] = gen;
    // Objects that the planned joints do not move keep their placement from the first call.
    if (shortcuts && !moving[i] && placed_once[i]) return;
    const auto& o = gs->objs[i];
    robot[i]->setTransform(tf_from_se3(data.oMi[o.joint] * o.placement));
    robot[i]->computeAABB();
    placed_once[i] = 1;
  }

  void place_all() {
    for (int i = 0; i < static_cast<int>(robot.size()); ++i) ensure(i);
  }

  void place(const double* q) {
    kinematics(q);
    place_all();
  }

  /// Test the learned pairs first; true (hit_a, hit_b set) when one collides.
  bool hot_hit() {
    const size_t n = robot.size();
    const bool layer = use_layer();
    for (size_t h = 0; h < hot.size(); ++h) {
#ifdef HP_PROFILE
      ++prof::counters().cnt[prof::kHotTest];
#endif
      const int a = hot[h].a, b = hot[h].b;
      // Every placement a pair test reads is of its objects' joints (lazy kinematics).
      need_joint(gs->objs[a].joint);
      if (b < kSceneTag) need_joint(gs->objs[b].joint);
      if (!layer) ensure(a);
      bool c;
      if (b >= kSceneTag) {
        const int k = static_cast<int>(b - kSceneTag);
        tested_scene[a * sc.size() + k] = gen;
        c = !(layer && scene_apart(a, k)) &&
            ((layer && scene_hit(a, k)) ||
             ((ensure(a), true) && robot[a]->getAABB().overlap(sc[k]->getAABB()) &&
              scene_collides(a, k)));
      } else {
        tested_self[a * n + b] = tested_self[b * n + a] = gen;
        c = !(layer && self_apart(a, b)) &&
            ((layer && self_hit(a, b)) ||
             ((ensure(a), ensure(b), true) && robot[a]->getAABB().overlap(robot[b]->getAABB()) &&
              self_collides(a, b)));
      }
      if (c) {
        hit_a = a;
        hit_b = b;
        if (++hot[h].hits >= (1u << 20))
          for (auto& e : hot) e.hits /= 2;
        for (; h > 0 && hot[h - 1].hits < hot[h].hits; --h) std::swap(hot[h - 1], hot[h]);
        return true;
      }
    }
    return false;
  }

  /// Count one check in the moving average of collisions at a learned pair.
  void note_hot(bool at_hot) { hot_rate += ((at_hot ? 1.0 : 0.0) - hot_rate) * kHotStep; }
  /// Remember the pair the fixed order found (evicting the least frequent learned pair);
  /// true when it was a learned pair already.
  bool learn(int a, int b) {
    // Pairs with mesh geometry of the fast model stay last (a mesh traversal costs more than
    // all the cheap pairs together): only cheap pairs are learned.
    if (b < kSceneTag && (gs->objs[a].aux || gs->objs[b].aux)) return false;
    for (auto& e : hot)
      if (e.a == a && e.b == b) {
        ++e.hits;
        return true;
      }
    if (hot.size() < kHot)
      hot.push_back({a, b, 1});
    else
      hot.back() = {a, b, 1};
    return false;
  }

  /// Scene objects whose boxes come within `margin` of the box around all moving objects.
  void near_scene(double margin, std::vector<int>& out) const {
    out.clear();
    coal::AABB u;
    if (!moving_box(false, u)) return;
    if (margin > 0) u.expand(margin);
    for (size_t k = 0; k < sc.size(); ++k)
      if (u.overlap(sc[k]->getAABB())) out.push_back(static_cast<int>(k));
  }

  /// Box around the moving objects (auxiliary ones too when `with_aux`); false if none moves.
  bool moving_box(bool with_aux, coal::AABB& out) const {
    bool any = false;
    for (size_t i = 0; i < robot.size(); ++i) {
      if (!moving[i] || (!with_aux && gs->objs[i].aux)) continue;
      if (!any)
        out = robot[i]->getAABB();
      else
        out += robot[i]->getAABB();
      any = true;
    }
    return any;
  }

  std::vector<int> near_buf;

  bool pair_collides(coal::CollisionObject* a, coal::CollisionObject* b) {
    coal::CollisionResult res;  // with contacts: see NarrowTest::mesh_shape
    return coal::collide(a, b, NarrowTest::with_contacts(req), res) > 0;
  }

  /// True when the sphere trees prove the auxiliary objects i and j apart (see aux_spheres).
  bool aux_apart(int i, int j) {
    const auto& oi = gs->objs[i];
    const auto& oj = gs->objs[j];
    if (!(oi.tree || aux_cap[i]) || !(oj.tree || aux_cap[j])) return false;
    if (!oi.tree && oj.tree) return aux_apart(j, i);
    const auto& Ji = data.oMi[oi.joint];
    const auto& Jj = data.oMi[oj.joint];
    if (oi.tree) {
      const pinocchio::SE3 Mi = Ji * oi.placement;
      if (oj.tree) {  // j's mesh frame in i's
        const pinocchio::SE3 Mij = Mi.actInv(Jj * oj.placement);
        const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = Mij.rotation();
        const Eigen::Vector3d t = Mij.translation();
        return layer::trees_apart(*oi.tree, *oj.tree, R.data(), t.data(), tree_stack);
      }
      const Eigen::Vector3d a = Mi.actInv(Jj.act(aux_a[j]));
      const Eigen::Vector3d d = Mi.actInv(Jj.act(aux_b[j])) - a;
      return layer::tree_segment_apart(*oi.tree, a.data(), d.data(), aux_r[j], tree_stack);
    }
    const Eigen::Vector3d a0 = Ji.act(aux_a[i]), da = Ji.act(aux_b[i]) - a0;
    const Eigen::Vector3d b0 = Jj.act(aux_a[j]), db = Jj.act(aux_b[j]) - b0;
    const double ia = da.squaredNorm() > 0 ? 1.0 / da.squaredNorm() : 0.0;
    const double ib = db.squaredNorm() > 0 ? 1.0 / db.squaredNorm() : 0.0;
    const double d2 = layer::seg_seg_dist2(a0.x(), a0.y(), a0.z(), da.x(), da.y(), da.z(), ia,
                                           b0.x(), b0.y(), b0.z(), db.x(), db.y(), db.z(), ib);
    const double rr = aux_r[i] + aux_r[j] + layer::kLayerMargin;
    return d2 > rr * rr;
  }

  /// The kind and dimensions of a Coal sphere, capsule, cylinder or box as a layer::Solid
  /// (false for any other geometry); the caller sets its pose.
  static bool solid_shape(const coal::CollisionGeometry* g, layer::Solid& s) {
    switch (g->getNodeType()) {
      case coal::GEOM_SPHERE:
        s.kind = layer::Solid::kSphere;
        s.r = static_cast<const coal::Sphere*>(g)->radius;
        break;
      case coal::GEOM_CAPSULE:
        s.kind = layer::Solid::kCapsule;
        s.r = static_cast<const coal::Capsule*>(g)->radius;
        s.h = static_cast<const coal::Capsule*>(g)->halfLength;
        break;
      case coal::GEOM_CYLINDER:
        s.kind = layer::Solid::kCylinder;
        s.r = static_cast<const coal::Cylinder*>(g)->radius;
        s.h = static_cast<const coal::Cylinder*>(g)->halfLength;
        break;
      case coal::GEOM_BOX: {
        s.kind = layer::Solid::kBox;
        const Eigen::Vector3d hs = static_cast<const coal::Box*>(g)->halfSide;
        s.hx = hs.x();
        s.hy = hs.y();
        s.hz = hs.z();
        break;
      }
      default: return false;
    }
    return true;
  }

  /// The solid's pose: the mesh frame in the solid's (mesh -> solid).
  static void set_solid_pose(layer::Solid& s, const pinocchio::SE3& M) {
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = M.rotation();
    std::copy(R.data(), R.data() + 9, s.R);
    for (int c = 0; c < 3; ++c) s.t[c] = M.translation()[c];
  }

  /// Sphere-tree verdict of the auxiliary pair (i, j) (kFree, kHit or kDoubt): a mesh against
  /// a solid primitive by tree_solid_at, two meshes by trees_verdict (both end in Coal's own
  /// tests of the triangles in doubt), a mesh against another primitive (or two primitives) by
  /// aux_apart.
  int aux_verdict(int i, int j) {
    const auto& oi = gs->objs[i];
    const auto& oj = gs->objs[j];
    if (!oi.tree && oj.tree) return aux_verdict(j, i);
    layer::Solid s{};
    if (oi.tree && !oj.tree && solid_shape(oj.geom.get(), s))
      return tree_solid_at(*oi.tree, pose_of(i), oj.geom.get(), pose_of(j));
    if (oi.tree && oj.tree) {  // in the order of the pair's exact test (see self_collides)
      return i < j ? trees_verdict(*oi.tree, pose_of(i), *oj.tree, pose_of(j))
                   : trees_verdict(*oj.tree, pose_of(j), *oi.tree, pose_of(i));
    }
    return aux_apart(i, j) ? kFree : kDoubt;
  }

  /// Robot object i's placement in the world (its Coal transform, once placed: see ensure).
  pinocchio::SE3 pose_of(int i) const {
    const auto& o = gs->objs[i];
    return data.oMi[o.joint] * o.placement;
  }

  /// Verdict of the shortcuts for the auxiliary pair (i, j): kFree when no guard pair touches
  /// or the sphere trees (aux_verdict) or the convex hulls are apart, kHit when aux_verdict
  /// proves a contact, else kDoubt (also without a guard and without shortcuts).
  enum { kFree = 0, kHit = 1, kDoubt = 2 };
  int guard_hit(int i, int j) {
    const int g = gs->guard_of[i * robot.size() + j];
    if (!shortcuts) return kDoubt;
    const bool spheres = aux_spheres && (gs->objs[i].aux ? gs->objs[j].aux : tree_pair(i, j));
    if (g < 0) return spheres ? aux_verdict(i, j) : kDoubt;
    const auto& gp = gs->guards[g];
    bool hit = false;
#ifdef HP_PROFILE
    auto* gscope = new prof::Scope(prof::kGuard);
#endif
    for (size_t k = 0; k < gp.size() && !hit; ++k) {
      const auto [a, b] = gp[k];
      if (use_layer() && self_apart(a, b)) continue;
      if (use_layer() && self_hit(a, b)) {
        hit = true;
        break;
      }
      ensure(a);  // placed lazily: a learned pair may be tested before the rest is placed
      ensure(b);
      if (!robot[a]->getAABB().overlap(robot[b]->getAABB())) continue;
      hit = guard_cc[g][k]->collides(robot[a]->getTransform(), robot[b]->getTransform(), req);
    }
#ifdef HP_PROFILE
    delete gscope;
#endif
    if (!hit) return kFree;
    if (spheres) {
      HP_PROF(kTreeApart);
      const int v = aux_verdict(i, j);
      if (v != kDoubt) return v;
    }
    HP_PROF(kHull);
    // The capsules touch: the convex hulls (which contain the meshes) may still be apart.
    const auto& h = hull_cc[g];
    const auto [a, b] = gs->guarded[g];  // the order hull_cc[g] was built in
    return !h || h->collides(robot[a]->getTransform(), robot[b]->getTransform(), req) ? kDoubt
                                                                                      : kFree;
  }

  bool self_collides(int i, int j) { return !table_apart(i, j) && untabled_collides(i, j); }
  /// Pair (i, j) by its guard, sphere trees, hull and exact test (self_collides without the
  /// joint table).
  bool untabled_collides(int i, int j) {
    const int v = guard_hit(i, j);
    if (v != kDoubt) return v == kHit;
    HP_PROF(kExact);
    const auto* cc = self_cc_mat[i * robot.size() + j];
    const bool swap = i > j;  // functor was built for (first, second) of the pair
    if (cc == nullptr) return pair_collides(robot[i].get(), robot[j].get());
    // The functor of pair (a, b) takes the transforms in (a, b) order.
    const int a = swap ? j : i, b = swap ? i : j;
#ifdef HP_PROFILE
    const std::uint64_t t0 = __rdtsc();
    const bool res =
        cc->collides(robot[a]->getTransform(), robot[b]->getTransform(), req, shortcuts);
    const bool mesh = gs->objs[a].aux;
    const int st = mesh ? (res ? prof::kExactMeshHit : prof::kExactMeshFree)
                        : (res ? prof::kExactPrimHit : prof::kExactPrimFree);
    prof::counters().cyc[st] += __rdtsc() - t0;
    ++prof::counters().cnt[st];
    return res;
#endif
    return cc->collides(robot[a]->getTransform(), robot[b]->getTransform(), req, shortcuts);
  }

  /// Two ordinary objects (the exact model's), one of them a mesh with its sphere tree: the
  /// pair is decided on the tree first (aux_verdict), as the fast model's mesh-checked pairs.
  bool tree_pair(int i, int j) const {
    const auto& oi = gs->objs[i];
    const auto& oj = gs->objs[j];
    return !oi.aux && !oj.aux && (oi.tree || oj.tree);
  }

  /// A robot mesh with its sphere tree against a scene primitive: kFree, kHit or kDoubt by the
  /// exact solid (layer::tree_solid_test), as a mesh-checked pair against a primitive.
  int tree_scene_verdict(int i, int k) {
    const auto& o = gs->objs[i];
    return tree_solid_at(*o.tree, data.oMi[o.joint] * o.placement, scene->geoms[k].get(),
                         scene_pose(k));
  }

  /// Robot object i against scene mesh k with its sphere tree: kFree, kHit or kDoubt. A
  /// primitive by the exact solid (layer::tree_solid_test); a mesh with its own tree by the
  /// two trees (apart, or two crossing triangles). Both prove what the mesh test decides.
  int scene_tree_verdict(int i, int k) {
    const auto& tree = scene->trees[k];
    if (!tree) return kDoubt;
    const auto& o = gs->objs[i];
    const pinocchio::SE3 Mi = data.oMi[o.joint] * o.placement, Mk = scene_pose(k);
    const int v = tree_solid_at(*tree, Mk, o.geom.get(), Mi);  // kDoubt for a mesh
    return v != kDoubt || !o.tree ? v : trees_verdict(*o.tree, Mi, *tree, Mk);
  }

  /// Scene object k's placement in the world.
  pinocchio::SE3 scene_pose(int k) const {
    const auto& T = sc[k]->getTransform();
    return pinocchio::SE3(T.getRotation(), T.getTranslation());
  }

  /// A mesh's tree placed at M_tree against geometry g placed at M_g (world frame): kFree,
  /// kHit or kDoubt by layer::tree_solid_doubt, then the triangles it leaves in doubt; kDoubt
  /// when g is not a solid primitive or the doubt outgrows kDoubtBudget leaves.
  int tree_solid_at(const layer::SphereTree& tree, const pinocchio::SE3& M_tree,
                    const coal::CollisionGeometry* g, const pinocchio::SE3& M_g) {
    layer::Solid s{};
    if (!solid_shape(g, s)) return kDoubt;
    set_solid_pose(s, M_g.actInv(M_tree));  // mesh -> solid
    const int v = layer::tree_solid_doubt(tree, s, tree_stack, kDoubtBudget, doubt_tris);
    if (v != layer::kSolidDoubt) return v == layer::kSolidHit ? kHit : kFree;
    if (doubt_tris.empty()) return kDoubt;
    // The triangles in doubt, each by Coal's own test of a triangle against a shape: what its
    // mesh test runs on each triangle near the shape (triangle first, the mesh's transform;
    // contacts requested, as NarrowTest::mesh_shape).
    const coal::Transform3s tm = tf_from_se3(M_tree), tg = tf_from_se3(M_g);
    const coal::CollisionRequest r = NarrowTest::with_contacts(req);
    for (const auto f : doubt_tris) {
      const auto tri = triangle_of(tree, f);
      coal::CollisionResult res;
      if (coal::collide(&tri, tm, g, tg, r, res) > 0) return kHit;
    }
    return kFree;
  }
  // Leaves (a mesh against a primitive) and pairs of leaves (two meshes) whose triangles the
  // trees test before the doubt is left to Coal's test of the whole meshes.
  static constexpr int kDoubtBudget = 256, kPairBudget = 256;
  std::vector<std::uint32_t> doubt_tris;  // scratch: triangles (pairs) in doubt
  std::vector<std::pair<std::uint32_t, std::uint32_t>> doubt_pairs;

  /// Triangle f of a tree's mesh (its frame), as Coal's mesh tests build it.
  static coal::TriangleP triangle_of(const layer::SphereTree& tree, std::uint32_t f) {
    const auto v = [&](int k) {
      const double* x = &tree.V[3 * static_cast<size_t>(tree.T[3 * static_cast<size_t>(f) + k])];
      return coal::Vec3s(x[0], x[1], x[2]);
    };
    return coal::TriangleP(v(0), v(1), v(2));
  }

  /// Two meshes' trees placed at Ma and Mb (world frame; a is the first of the pair's exact
  /// test): kFree when apart, kHit when two of their triangles cross, kDoubt when the trees
  /// leave more in doubt than kPairBudget pairs of leaves; else the pairs of triangles in doubt
  /// decide, each by Coal's own triangle-triangle test (what its mesh test runs on each pair near
  /// contact).
  int trees_verdict(const layer::SphereTree& a, const pinocchio::SE3& Ma,
                    const layer::SphereTree& b, const pinocchio::SE3& Mb) {
    const pinocchio::SE3 Mab = Ma.actInv(Mb);  // b's frame in a's
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = Mab.rotation();
    const Eigen::Vector3d t = Mab.translation();
    if (layer::trees_apart(a, b, R.data(), t.data(), tree_stack)) return kFree;
    const int v =
        layer::trees_doubt(a, b, R.data(), t.data(), tree_stack, kPairBudget, doubt_pairs);
    if (v != layer::kSolidDoubt) return v == layer::kSolidHit ? kHit : kFree;
    if (doubt_pairs.empty()) return kDoubt;
    const coal::Transform3s ta = tf_from_se3(Ma), tb = tf_from_se3(Mb);
    for (const auto& [fa, fb] : doubt_pairs) {
      const auto p = triangle_of(a, fa), q = triangle_of(b, fb);
      coal::CollisionResult res;
      if (coal::collide(&p, ta, &q, tb, req, res) > 0) return kHit;
    }
    return kFree;
  }

  bool scene_collides(int i, int k) {
    if (shortcuts && aux_spheres && gs->objs[i].tree && !gs->objs[i].aux) {
      const int v = tree_scene_verdict(i, k);
      if (v != kDoubt) return v == kHit;
    }
    if (shortcuts && aux_spheres && scene->trees[k]) {
      const int v = scene_tree_verdict(i, k);
      if (v != kDoubt) return v == kHit;
    }
    auto& cc = scene_cc[static_cast<size_t>(i) * sc.size() + k];
    if (!cc) cc = std::make_unique<NarrowTest>(gs->objs[i].geom.get(), scene->geoms[k].get());
    return cc->collides(robot[i]->getTransform(), sc[k]->getTransform(), req, shortcuts);
  }

  // Returns true when in collision.
  bool self_and_scene(bool cull) {
    const int n = static_cast<int>(robot.size());
    const auto any_pair_collides = [&](const std::vector<std::pair<int, int>>& list) {
      for (const auto& [a, b] : list) {
        if (tested_self[a * n + b] == gen) continue;  // a learned pair, already tested
        if (cull && !robot[a]->getAABB().overlap(robot[b]->getAABB())) continue;
        if (self_collides(a, b)) {
          hit_a = a;
          hit_b = b;
          return true;
        }
      }
      return false;
    };
    if (any_pair_collides(pairs)) return true;
    if (!still_pairs.empty()) {
      coal::AABB moved;
      moving_box(true, moved);  // still pairs exist only when something moves
      for (const auto& [still, partners] : still_pairs) {
        const auto& box = robot[still]->getAABB();
        if (cull && shortcuts && !moved.overlap(box)) continue;
        for (int m : partners) {
          if (tested_self[m * n + still] == gen) continue;
          if (cull && !robot[m]->getAABB().overlap(box)) continue;
          if (self_collides(m, still)) {
            hit_a = m;
            hit_b = still;
            return true;
          }
        }
      }
    }
    if (cull) near_scene(0.0, near_buf);
    const size_t n_sc = cull ? near_buf.size() : sc.size();
    for (size_t kk = 0; kk < n_sc; ++kk)
      for (int i = 0; i < n; ++i) {
        const size_t k = cull ? static_cast<size_t>(near_buf[kk]) : kk;
        if (!moving[i] || gs->objs[i].aux || scene->is_allowed(static_cast<int>(k), robot_link[i]))
          continue;
        if (tested_scene[i * sc.size() + k] == gen) continue;
        if (cull && !robot[i]->getAABB().overlap(sc[k]->getAABB())) continue;
        if (scene_collides(i, static_cast<int>(k))) {
          hit_a = i;
          hit_b = static_cast<int>(kSceneTag + k);
          return true;
        }
      }
    return any_pair_collides(mesh_pairs);
  }

  struct CB : coal::CollisionCallBackBase {
    CheckerState* s;
    bool hit = false;
    explicit CB(CheckerState* st) : s(st) {}
    bool collide(coal::CollisionObject* o1, coal::CollisionObject* o2) override {
      std::intptr_t a = reinterpret_cast<std::intptr_t>(o1->getUserData());
      std::intptr_t b = reinterpret_cast<std::intptr_t>(o2->getUserData());
      if (a >= kSceneTag) std::swap(a, b);
      const int n = static_cast<int>(s->robot.size());
      if (b >= kSceneTag) {
        if (a >= kSceneTag || !s->moving[a] || s->gs->objs[a].aux) return false;
        if (s->scene->is_allowed(static_cast<int>(b - kSceneTag), s->robot_link[a])) return false;
        if (s->tested_scene[a * s->sc.size() + (b - kSceneTag)] == s->gen) return false;
      } else if (!s->gs->active[a * n + b] || !(s->moving[a] || s->moving[b])) {
        return false;
      } else if (s->tested_self[a * n + b] == s->gen) {
        return false;  // a learned pair, already tested in this check
      }
      const bool c = b >= kSceneTag
                         ? s->scene_collides(static_cast<int>(a), static_cast<int>(b - kSceneTag))
                         : s->self_collides(static_cast<int>(a), static_cast<int>(b));
      if (c) {
        hit = true;
        s->hit_a = static_cast<int>(a);
        s->hit_b = static_cast<int>(b);
        return true;
      }
      return false;
    }
  };

  bool broad() {
    robot_mgr->update();
    CB cb(this);
    robot_mgr->collide(&cb);
    if (cb.hit) return true;
    if (!sc.empty()) robot_mgr->collide(scene_mgr.get(), &cb);
    return cb.hit;
  }

  bool in_collision(const double* q) {
    hit_a = hit_b = -1;
    const bool try_hot = ordering && hot_rate >= kHotOn;
    kinematics(q, try_hot && use_layer());
    if (use_layer()) {
#ifdef HP_PROFILE
      ++prof::counters().checks;
#endif
      bool c;
      {
        HP_PROF(kHot);
        c = try_hot && hot_hit();
      }
      if (c) {
        note_hot(true);
      } else {
        all_branches();
        {
          HP_PROF(kSegs);
          layer_segments();
        }
        c = layered_collides();
        if (ordering) after_fixed_order(c);
      }
#ifdef HP_PROFILE
      prof::counters().hits += c;
#endif
      return c;
    }
    bool hot_first = try_hot && method != PairMethod::Broad && hot_hit();
    if (!hot_first) {
      place_all();
      // The broad phase needs every box: its learned pairs are tested after placing all.
      hot_first = try_hot && method == PairMethod::Broad && hot_hit();
    }
    if (hot_first) {
      note_hot(true);
      return true;
    }
    bool c = true;
    switch (method) {
      case PairMethod::Brute: c = self_and_scene(false); break;
      case PairMethod::Culled: c = self_and_scene(true); break;
      case PairMethod::Broad: c = broad(); break;
    }
    if (ordering) after_fixed_order(c);
    return c;
  }
  /// After the fixed order decided a check: count it (a free one or one colliding elsewhere
  /// lowers the rate) and learn the pair it collided at.
  void after_fixed_order(bool collided) { note_hot(collided && hit_a >= 0 && learn(hit_a, hit_b)); }
};

}  // namespace hp
