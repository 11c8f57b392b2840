// Per-thread collision-checking state of one geometry model (Pinocchio kinematics buffers,
// Coal collision objects, pre-dispatched narrow-phase tests, broad-phase trees) behind
// hp::Checker. Private to checker_state.cpp (Pinocchio + Coal; never include OMPL here).
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "world_impl.hpp"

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

  NarrowTest(const coal::CollisionGeometry* a, const coal::CollisionGeometry* b)
      : exact(std::make_unique<coal::ComputeCollision>(a, b)) {
    if (needs_confirm(a, b)) {
      ex_a = a;
      ex_b = b;
    }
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

  static bool hit(const coal::ComputeCollision& f, const coal::CollisionGeometry* ga,
                  const coal::CollisionGeometry* gb, const coal::Transform3s& ta,
                  const coal::Transform3s& tb, const coal::CollisionRequest& req) {
    coal::CollisionResult r;
    if (f(ta, tb, req, r) > 0) return true;
    if (ga == nullptr) return false;
    // With contacts requested: without them Coal's GJK stops early and can miss the contact.
    coal::CollisionRequest confirm = req;
    confirm.enable_contact = true;
    coal::CollisionResult r2;
    return coal::collide(gb, tb, ga, ta, confirm, r2) > 0;
  }

  bool collides(const coal::Transform3s& ta, const coal::Transform3s& tb,
                const coal::CollisionRequest& req, bool use_pre = true) const {
    if (pre && use_pre && !hit(*pre, pre_a, pre_b, ta, tb, req)) return false;
    return hit(*exact, ex_a, ex_b, ta, tb, req);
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
  static constexpr size_t kHot = 8;
  std::vector<HotPair> hot;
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
  // Active pairs of a still object (first) and a moving one (second), grouped by the still
  // object: when the box around all moving objects misses a still object's box, its whole
  // group is skipped. Empty unless the checker is restricted to a joint group.
  std::vector<std::pair<int, std::vector<int>>> still_pairs;

  CheckerState(const World& world, GeomModel m, PairMethod pm, std::shared_ptr<const SceneData> sd)
      : w(world.impl()),
        scene(sd ? std::move(sd) : world.scene()),
        gs(&w->set(m)),
        model(m),
        method(pm),
        data(w->model) {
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
  }

  /// Joint placements of q; robot objects are placed on demand (ensure) or all (place_all).
  void kinematics(const double* q) {
    Eigen::Map<const Eigen::VectorXd> qm(q, w->model.nq);
    pinocchio::forwardKinematics(w->model, data, qm);
    if (++gen == 0) {  // stamps wrapped: forget them all
      std::fill(placed_gen.begin(), placed_gen.end(), 0);
      std::fill(tested_self.begin(), tested_self.end(), 0);
      std::fill(tested_scene.begin(), tested_scene.end(), 0);
      gen = 1;
    }
    if (!placed_still) std::fill(placed_once.begin(), placed_once.end(), 0);
    placed_still = true;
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
    for (size_t h = 0; h < hot.size(); ++h) {
      const int a = hot[h].a, b = hot[h].b;
      ensure(a);
      bool c;
      if (b >= kSceneTag) {
        const int k = static_cast<int>(b - kSceneTag);
        tested_scene[a * sc.size() + k] = gen;
        c = robot[a]->getAABB().overlap(sc[k]->getAABB()) && scene_collides(a, k);
      } else {
        ensure(b);
        tested_self[a * n + b] = tested_self[b * n + a] = gen;
        c = robot[a]->getAABB().overlap(robot[b]->getAABB()) && self_collides(a, b);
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

  /// Remember the pair the fixed order found (evicting the least frequent learned pair).
  void learn(int a, int b) {
    // Pairs with mesh geometry of the fast model stay last (a mesh traversal costs more than
    // all the cheap pairs together): only cheap pairs are learned.
    if (b < kSceneTag && (gs->objs[a].aux || gs->objs[b].aux)) return;
    for (auto& e : hot)
      if (e.a == a && e.b == b) {
        ++e.hits;
        return;
      }
    if (hot.size() < kHot)
      hot.push_back({a, b, 1});
    else
      hot.back() = {a, b, 1};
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
    coal::CollisionResult res;
    return coal::collide(a, b, req, res) > 0;
  }

  /// True when some guard pair of the auxiliary pair (i, j) touches (or it has no guard).
  bool guard_hit(int i, int j) {
    const int g = gs->guard_of[i * robot.size() + j];
    if (g < 0 || !shortcuts) return true;
    const auto& gp = gs->guards[g];
    bool hit = false;
    for (size_t k = 0; k < gp.size() && !hit; ++k) {
      const auto [a, b] = gp[k];
      ensure(a);  // placed lazily: a learned pair may be tested before the rest is placed
      ensure(b);
      if (!robot[a]->getAABB().overlap(robot[b]->getAABB())) continue;
      hit = guard_cc[g][k]->collides(robot[a]->getTransform(), robot[b]->getTransform(), req);
    }
    if (!hit) return false;
    // The capsules touch: the convex hulls (which contain the meshes) may still be apart.
    const auto& h = hull_cc[g];
    const auto [a, b] = gs->guarded[g];  // the order hull_cc[g] was built in
    return !h || h->collides(robot[a]->getTransform(), robot[b]->getTransform(), req);
  }

  bool self_collides(int i, int j) {
    if (!guard_hit(i, j)) return false;
    const auto* cc = self_cc_mat[i * robot.size() + j];
    const bool swap = i > j;  // functor was built for (first, second) of the pair
    if (cc == nullptr) return pair_collides(robot[i].get(), robot[j].get());
    // The functor of pair (a, b) takes the transforms in (a, b) order.
    const int a = swap ? j : i, b = swap ? i : j;
    return cc->collides(robot[a]->getTransform(), robot[b]->getTransform(), req, shortcuts);
  }

  bool scene_collides(int i, int k) {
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
    kinematics(q);
    if (ordering && method != PairMethod::Broad && hot_hit()) return true;
    place_all();
    // The broad phase needs every box: its learned pairs are tested after placing all.
    if (ordering && method == PairMethod::Broad && hot_hit()) return true;
    bool c = true;
    switch (method) {
      case PairMethod::Brute: c = self_and_scene(false); break;
      case PairMethod::Culled: c = self_and_scene(true); break;
      case PairMethod::Broad: c = broad(); break;
    }
    if (c && ordering && hit_a >= 0) learn(hit_a, hit_b);
    return c;
  }
};

}  // namespace hp
