// Collision world: Pinocchio kinematics + Coal narrow/broad phase. Compiled against the cmeel
// (pip) Boost; never include OMPL here.
#include "world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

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

namespace hp {

namespace {

pinocchio::SE3 se3_from_mat4(const Mat4& m) {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = m[4 * r + c];
    t(r) = m[4 * r + 3];
  }
  return pinocchio::SE3(R, t);
}

coal::Transform3s tf_from_se3(const pinocchio::SE3& M) {
  return coal::Transform3s(M.rotation(), M.translation());
}

constexpr std::intptr_t kSceneTag = 1 << 24;

}  // namespace

struct RobotObj {
  int link;                    // index into WorldImpl::links
  pinocchio::JointIndex joint; // parent joint
  pinocchio::SE3 placement;    // joint frame -> geometry
  std::shared_ptr<coal::CollisionGeometry> geom;
  std::string name;
  bool aux = false;            // fast model only: exact geometry used for mesh-checked pairs
  // Fast model, auxiliary meshes only: the mesh's convex hull, which contains it (null when
  // Coal cannot build one).
  std::shared_ptr<coal::CollisionGeometry> hull;
};

struct GeomSet {
  std::vector<RobotObj> objs;
  std::vector<char> active;               // n*n, robot-robot pairs to check
  std::vector<std::pair<int, int>> pairs; // i<j active
  // Fast model: for a pair of auxiliary (exact) objects, the pairs of the two links' ordinary
  // objects (capsules and exact primitives, which together contain each link's exact geometry).
  // When none of these guard pairs touch, the exact geometry cannot touch either, so the costly
  // exact check is skipped. guard_of[i*n+j] indexes guards and guarded (-1: no guard).
  std::vector<int> guard_of;
  std::vector<std::vector<std::pair<int, int>>> guards;
  std::vector<std::pair<int, int>> guarded;  // the auxiliary pair (i < j) of each guard
};

struct WorldImpl {
  pinocchio::Model model;
  std::vector<std::string> links;   // all BODY frame names
  std::map<std::string, int> link_id;
  std::vector<JointInfo> joints;
  GeomSet exact, fast;
  bool has_fast = false;
  std::vector<NamePair> fast_link_pairs, fast_mesh_pairs;

  const GeomSet& set(GeomModel m) const { return m == GeomModel::Exact ? exact : fast; }
};

struct SceneData {
  std::vector<std::shared_ptr<coal::CollisionGeometry>> geoms;
  std::vector<coal::Transform3s> tfs;
  std::vector<std::string> names;
  std::vector<char> allowed;  // n_obj * n_links
  int n_links = 0;
  bool is_allowed(int obj, int link) const { return allowed[obj * n_links + link] != 0; }
};

namespace {

std::vector<char> link_pair_matrix(const std::vector<NamePair>& link_pairs, const WorldImpl& w,
                                   const char* what) {
  std::vector<char> lp(w.links.size() * w.links.size(), 0);
  for (const auto& p : link_pairs) {
    auto a = w.link_id.find(p.first), b = w.link_id.find(p.second);
    if (a == w.link_id.end() || b == w.link_id.end())
      throw std::invalid_argument(std::string("unknown link in ") + what + " link pair (" +
                                  p.first + ", " + p.second + ")");
    lp[a->second * w.links.size() + b->second] = 1;
    lp[b->second * w.links.size() + a->second] = 1;
  }
  return lp;
}

// Active object pairs: normal objects of `link_pairs` (except `mesh_pairs`), and auxiliary
// (exact) objects of `mesh_pairs`.
void build_pairs(GeomSet& gs, const std::vector<NamePair>& link_pairs, const WorldImpl& w,
                 const char* what, const std::vector<NamePair>& mesh_pairs = {}) {
  const int n = static_cast<int>(gs.objs.size());
  gs.active.assign(static_cast<size_t>(n) * n, 0);
  gs.pairs.clear();
  const auto lp = link_pair_matrix(link_pairs, w, what);
  const auto mp = link_pair_matrix(mesh_pairs, w, what);
  const size_t L = w.links.size();
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const int li = gs.objs[i].link, lj = gs.objs[j].link;
      if (li == lj) continue;
      const bool ai = gs.objs[i].aux, aj = gs.objs[j].aux;
      bool on;
      if (ai != aj) on = false;
      else if (ai) on = mp[li * L + lj] != 0;
      else on = lp[li * L + lj] != 0 && mp[li * L + lj] == 0;
      if (on) {
        gs.active[i * n + j] = gs.active[j * n + i] = 1;
        gs.pairs.emplace_back(i, j);
      }
    }
  gs.guard_of.assign(static_cast<size_t>(n) * n, -1);
  gs.guards.clear();
  gs.guarded.clear();
  for (const auto& [i, j] : gs.pairs) {
    if (!gs.objs[i].aux) continue;
    std::vector<std::pair<int, int>> g;
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b)
        if (!gs.objs[a].aux && !gs.objs[b].aux && gs.objs[a].link == gs.objs[i].link &&
            gs.objs[b].link == gs.objs[j].link)
          g.emplace_back(a, b);
    if (g.empty()) continue;
    gs.guard_of[i * n + j] = gs.guard_of[j * n + i] = static_cast<int>(gs.guards.size());
    gs.guards.push_back(std::move(g));
    gs.guarded.emplace_back(i, j);
  }
}

void rebuild_fast(WorldImpl& w) {
  auto& objs = w.fast.objs;
  objs.erase(std::remove_if(objs.begin(), objs.end(), [](const RobotObj& o) { return o.aux; }),
             objs.end());
  const auto mp = link_pair_matrix(w.fast_mesh_pairs, w, "fast mesh-checked");
  std::vector<char> in_mesh_pair(w.links.size(), 0);
  for (size_t a = 0; a < w.links.size(); ++a)
    for (size_t b = 0; b < w.links.size(); ++b)
      if (mp[a * w.links.size() + b]) in_mesh_pair[a] = 1;
  for (const auto& o : w.exact.objs)
    if (in_mesh_pair[o.link]) {
      RobotObj a = o;
      a.aux = true;
      if (auto* bvh = dynamic_cast<coal::BVHModelBase*>(o.geom.get())) {
        try {
          if (!bvh->convex) bvh->buildConvexHull(false, "Qt");
          if (bvh->convex) {
            bvh->convex->computeLocalAABB();
            a.hull = bvh->convex;
          }
        } catch (const std::exception&) {
          a.hull = nullptr;  // no hull: the mesh itself decides, as before
        }
      }
      objs.push_back(a);
    }
  build_pairs(w.fast, w.fast_link_pairs, w, "fast", w.fast_mesh_pairs);
}

}  // namespace

World::World(const WorldSpec& spec) : impl_(std::make_shared<WorldImpl>()), mutex_(std::make_shared<std::mutex>()) {
  WorldImpl& w = *impl_;
  try {
    pinocchio::urdf::buildModelFromXML(spec.urdf_xml, w.model);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("cannot parse URDF: ") + e.what());
  }
  for (pinocchio::FrameIndex f = 0; f < w.model.frames.size(); ++f) {
    const auto& fr = w.model.frames[f];
    if (fr.type == pinocchio::BODY && !w.link_id.count(fr.name)) {
      w.link_id[fr.name] = static_cast<int>(w.links.size());
      w.links.push_back(fr.name);
    }
  }
  for (pinocchio::JointIndex j = 1; j < w.model.joints.size(); ++j) {
    const auto& jm = w.model.joints[j];
    if (jm.nq() == 1 && jm.nv() == 1) {
      const int iq = jm.idx_q(), iv = jm.idx_v();
      w.joints.push_back({w.model.names[j], iq, w.model.lowerPositionLimit[iq],
                          w.model.upperPositionLimit[iq], w.model.velocityLimit[iv]});
    }
  }
  // Exact model: the URDF collision meshes.
  pinocchio::GeometryModel gm;
  {
    std::istringstream xml(spec.urdf_xml);
    try {
      pinocchio::urdf::buildGeom(w.model, xml, pinocchio::COLLISION, gm, spec.package_dirs);
    } catch (const std::exception& e) {
      throw std::invalid_argument(std::string("cannot load collision geometry: ") + e.what());
    }
  }
  for (const auto& go : gm.geometryObjects) {
    const std::string& link = w.model.frames[go.parentFrame].name;
    auto it = w.link_id.find(link);
    if (it == w.link_id.end()) throw std::runtime_error("geometry on unknown link " + link);
    go.geometry->computeLocalAABB();
    w.exact.objs.push_back({it->second, go.parentJoint, go.placement, go.geometry, go.name});
  }
  build_pairs(w.exact, spec.exact_link_pairs, w, "exact");
  // Fast model: capsules.
  for (const auto& c : spec.capsules) {
    auto it = w.link_id.find(c.link);
    if (it == w.link_id.end()) throw std::invalid_argument("capsule on unknown link " + c.link);
    if (!(c.radius_m > 0) || !(c.length_m >= 0))
      throw std::invalid_argument("capsule on " + c.link + " needs radius > 0 and length >= 0");
    const auto fid = w.model.getFrameId(c.link, pinocchio::BODY);
    const auto& fr = w.model.frames[fid];
    auto geom = std::make_shared<coal::Capsule>(c.radius_m, c.length_m);
    geom->computeLocalAABB();
    w.fast.objs.push_back({it->second, fr.parentJoint, fr.placement * se3_from_mat4(c.T_link_capsule),
                           geom, c.link + "_capsule"});
  }
  // A robot without meshes has a fast model without capsules: its primitives, exactly.
  bool any_mesh = false;
  for (const auto& o : w.exact.objs) any_mesh = any_mesh || o.geom->getObjectType() == coal::OT_BVH;
  w.has_fast = !w.fast.objs.empty() || !any_mesh;
  w.fast_link_pairs = spec.fast_link_pairs;
  if (w.has_fast) {
    // Links with exact geometry but no capsule keep their exact geometry in the fast model, so
    // that the fast model covers every link the exact model covers.
    // Non-mesh geometry (URDF boxes, cylinders, spheres) is always kept exactly.
    std::vector<char> has_capsule(w.links.size(), 0);
    for (const auto& o : w.fast.objs) has_capsule[o.link] = 1;
    for (const auto& o : w.exact.objs)
      if (!has_capsule[o.link] || o.geom->getObjectType() != coal::OT_BVH) w.fast.objs.push_back(o);
  }
  rebuild_fast(w);
  set_scene({}, {});
}

World::~World() = default;

int World::nq() const { return impl_->model.nq; }
const std::vector<JointInfo>& World::joints() const { return impl_->joints; }
bool World::has_fast() const { return impl_->has_fast; }
int World::n_exact_objects() const { return static_cast<int>(impl_->exact.objs.size()); }
int World::n_fast_objects() const { return static_cast<int>(impl_->fast.objs.size()); }
int World::n_self_pairs(GeomModel m) const { return static_cast<int>(impl_->set(m).pairs.size()); }

static std::vector<std::string> links_of(const WorldImpl& w, const GeomSet& gs) {
  std::vector<std::string> out;
  for (const auto& o : gs.objs)
    if (std::find(out.begin(), out.end(), w.links[o.link]) == out.end()) out.push_back(w.links[o.link]);
  return out;
}
std::vector<std::string> World::link_names() const { return links_of(*impl_, impl_->exact); }
std::vector<std::string> World::fast_link_names() const { return links_of(*impl_, impl_->fast); }

void World::set_link_pairs(GeomModel m, const std::vector<NamePair>& link_pairs,
                           const std::vector<NamePair>& mesh_pairs) {
  auto copy = std::make_shared<WorldImpl>(*impl_);
  if (m == GeomModel::Exact) {
    if (!mesh_pairs.empty()) throw std::invalid_argument("mesh_pairs apply to the fast model only");
    build_pairs(copy->exact, link_pairs, *copy, "exact");
  } else {
    copy->fast_link_pairs = link_pairs;
    copy->fast_mesh_pairs = mesh_pairs;
    rebuild_fast(*copy);
  }
  std::lock_guard<std::mutex> lock(*std::static_pointer_cast<std::mutex>(mutex_));
  impl_ = copy;
}

int World::scene_size(const SceneData& s) { return static_cast<int>(s.geoms.size()); }

void World::set_scene(std::shared_ptr<const SceneData> scene) {
  if (!scene) throw std::invalid_argument("scene must not be null");
  std::lock_guard<std::mutex> lock(*std::static_pointer_cast<std::mutex>(mutex_));
  scene_ = std::move(scene);
}

std::shared_ptr<const SceneData> World::make_scene(const std::vector<ScenePrim>& prims,
                                                   const std::vector<NamePair>& allowed) const {
  auto sd = std::make_shared<SceneData>();
  sd->n_links = static_cast<int>(impl_->links.size());
  std::map<std::string, int> by_name;
  for (const auto& p : prims) {
    std::shared_ptr<coal::CollisionGeometry> g;
    const auto& s = p.size;
    auto bad = [&](const char* what) {
      throw std::invalid_argument("scene object '" + p.name + "': " + what);
    };
    switch (p.kind) {
      case 0:
        if (!(s[0] > 0)) bad("sphere radius must be > 0");
        g = std::make_shared<coal::Sphere>(s[0]);
        break;
      case 1:
        if (!(s[0] > 0 && s[1] > 0 && s[2] > 0)) bad("box sizes must be > 0");
        g = std::make_shared<coal::Box>(s[0], s[1], s[2]);
        break;
      case 2:
        if (!(s[0] > 0 && s[1] > 0)) bad("cylinder radius and length must be > 0");
        g = std::make_shared<coal::Cylinder>(s[0], s[1]);
        break;
      case 3:
        if (!(s[0] > 0 && s[1] >= 0)) bad("capsule radius must be > 0, length >= 0");
        g = std::make_shared<coal::Capsule>(s[0], s[1]);
        break;
      default:
        bad("kind must be 0 (sphere), 1 (box), 2 (cylinder) or 3 (capsule)");
    }
    g->computeLocalAABB();
    by_name[p.name] = static_cast<int>(sd->geoms.size());
    sd->geoms.push_back(g);
    sd->tfs.push_back(tf_from_se3(se3_from_mat4(p.pose)));
    sd->names.push_back(p.name);
  }
  sd->allowed.assign(sd->geoms.size() * sd->n_links, 0);
  for (const auto& a : allowed) {
    auto o = by_name.find(a.first);
    auto l = impl_->link_id.find(a.second);
    if (o == by_name.end())
      throw std::invalid_argument("allowed entry names unknown scene object '" + a.first + "'");
    if (l == impl_->link_id.end())
      throw std::invalid_argument("allowed entry names unknown link '" + a.second + "'");
    sd->allowed[o->second * sd->n_links + l->second] = 1;
  }
  return sd;
}

std::shared_ptr<const SceneData> World::scene() const {
  std::lock_guard<std::mutex> lock(*std::static_pointer_cast<std::mutex>(mutex_));
  return scene_;
}

int World::n_scene_objects() const { return static_cast<int>(scene()->geoms.size()); }

// ---------------------------------------------------------------------------------------------

/// One pair's narrow phase: Coal's pre-dispatched functor (coal::collide looks the solver up on
/// every call). Where one side is a cylinder and neither is a mesh, the same test on the
/// cylinder's bounding capsule runs first: the capsule of the cylinder's radius and length
/// contains it, so a free capsule proves the cylinder free, and Coal solves capsule-capsule and
/// capsule-sphere in closed form where capsule-cylinder needs GJK.
struct NarrowTest {
  std::shared_ptr<coal::CollisionGeometry> bound_a, bound_b;  // owned by this test
  std::unique_ptr<coal::ComputeCollision> pre, exact;

  static std::shared_ptr<coal::CollisionGeometry> capsule_around(const coal::CollisionGeometry* g) {
    if (g->getNodeType() != coal::GEOM_CYLINDER) return nullptr;
    const auto* c = static_cast<const coal::Cylinder*>(g);
    return std::make_shared<coal::Capsule>(c->radius, 2 * c->halfLength);
  }

  NarrowTest(const coal::CollisionGeometry* a, const coal::CollisionGeometry* b)
      : exact(std::make_unique<coal::ComputeCollision>(a, b)) {
    if (a->getObjectType() == coal::OT_BVH || b->getObjectType() == coal::OT_BVH) return;
    bound_a = capsule_around(a);
    bound_b = capsule_around(b);
    if (!bound_a && !bound_b) return;
    pre = std::make_unique<coal::ComputeCollision>(bound_a ? bound_a.get() : a,
                                                   bound_b ? bound_b.get() : b);
  }

  bool collides(const coal::Transform3s& ta, const coal::Transform3s& tb,
                const coal::CollisionRequest& req, bool use_pre = true) const {
    if (pre && use_pre) {
      coal::CollisionResult r0;
      if ((*pre)(ta, tb, req, r0) == 0) return false;
    }
    coal::CollisionResult res;
    return (*exact)(ta, tb, req, res) > 0;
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
  int hit_a = -1, hit_b = -1;  // last colliding pair (robot index, robot or kSceneTag + scene index)
  // Pre-dispatched narrow-phase functors (coal::collide looks the solver up on every call).
  std::vector<std::unique_ptr<NarrowTest>> self_cc;  // parallel to gs->pairs
  std::vector<NarrowTest*> self_cc_mat;              // n*n, null if inactive
  std::vector<std::unique_ptr<NarrowTest>> scene_cc; // n_robot * n_scene, lazy
  std::vector<std::vector<std::unique_ptr<NarrowTest>>> guard_cc;  // parallel to gs->guards
  std::vector<std::unique_ptr<NarrowTest>> hull_cc;  // parallel to gs->guards; null: no hull
  bool placed_still = false;  // objects that do not move were placed (restricted checkers)
  bool shortcuts = true;      // the verdict-preserving shortcuts (off: for benchmarks only)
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
      : w(world.impl()), scene(sd ? std::move(sd) : world.scene()), gs(&w->set(m)), model(m), method(pm), data(w->model) {
    req.num_max_contacts = 1;
    req.enable_contact = false;
    for (size_t i = 0; i < gs->objs.size(); ++i) {
      auto co = std::make_unique<coal::CollisionObject>(gs->objs[i].geom, coal::Transform3s(), false);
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
      self_cc_mat[p.first * n + p.second] = self_cc_mat[p.second * n + p.first] = self_cc.back().get();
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
    pairs.clear();
    mesh_pairs.clear();
    still_pairs.clear();
    std::map<int, std::vector<int>> by_still;
    const auto is_mesh = [&](int i) { return gs->objs[i].geom->getObjectType() == coal::OT_BVH; };
    for (const auto& [a, b] : gs->pairs) {
      if (moving[a] && moving[b]) (is_mesh(a) || is_mesh(b) ? mesh_pairs : pairs).emplace_back(a, b);
      else if (moving[a]) by_still[b].push_back(a);
      else if (moving[b]) by_still[a].push_back(b);
    }
    still_pairs.assign(by_still.begin(), by_still.end());
  }

  void place(const double* q) {
    Eigen::Map<const Eigen::VectorXd> qm(q, w->model.nq);
    pinocchio::forwardKinematics(w->model, data, qm);
    // Objects that the planned joints do not move keep their placement from the first call.
    for (size_t i = 0; i < robot.size(); ++i) {
      if (shortcuts && placed_still && !moving[i]) continue;
      const auto& o = gs->objs[i];
      robot[i]->setTransform(tf_from_se3(data.oMi[o.joint] * o.placement));
      robot[i]->computeAABB();
    }
    placed_still = true;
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
      if (!any) out = robot[i]->getAABB();
      else out += robot[i]->getAABB();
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
      } else if (!s->gs->active[a * n + b] || !(s->moving[a] || s->moving[b])) {
        return false;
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
    place(q);
    switch (method) {
      case PairMethod::Brute:
        return self_and_scene(false);
      case PairMethod::Culled:
        return self_and_scene(true);
      case PairMethod::Broad:
        return broad();
    }
    return true;
  }
};

Checker::Checker(const World& world, GeomModel model, PairMethod method,
                 std::shared_ptr<const SceneData> scene) {
  if (model != GeomModel::Exact && !world.has_fast())
    throw std::invalid_argument("the fast (capsule) model was not given to this world");
  model_ = model;
  if (model == GeomModel::Hybrid) {
    auto sd = scene ? scene : world.scene();
    st_ = std::make_unique<CheckerState>(world, GeomModel::Fast, PairMethod::Culled, sd);
    exact_ = std::make_unique<CheckerState>(world, GeomModel::Exact, PairMethod::Broad, sd);
  } else {
    st_ = std::make_unique<CheckerState>(world, model, method, std::move(scene));
  }
}
Checker::~Checker() = default;

void Checker::restrict_to_joints(const std::vector<int>& q_indices) {
  for (CheckerState* s : {st_.get(), exact_.get()}) {
    if (s == nullptr) continue;
    const auto& model = s->w->model;
    std::vector<char> planned(model.njoints, 0);
    for (pinocchio::JointIndex j = 1; j < model.joints.size(); ++j)
      for (int iq : q_indices)
        if (model.joints[j].idx_q() <= iq && iq < model.joints[j].idx_q() + model.joints[j].nq())
          planned[j] = 1;
    for (size_t i = 0; i < s->robot.size(); ++i) {
      char m = 0;
      for (auto j : model.supports[s->gs->objs[i].joint]) m |= planned[j];
      s->moving[i] = m;
    }
    s->placed_still = false;
    s->split_pairs();
  }
}
GeomModel Checker::model() const { return model_; }

void Checker::set_shortcuts(bool on) {
  for (CheckerState* s : {st_.get(), exact_.get()})
    if (s != nullptr) s->shortcuts = on;
}

bool Checker::valid(const double* q) {
  ++n_checks_;
  if (!st_->in_collision(q)) return true;
  return exact_ ? !exact_->in_collision(q) : false;
}

double Checker::clearance(const double* q, double cap_m) {
  auto& s = *st_;
  s.place(q);
  double best = cap_m;
  coal::DistanceRequest dreq;
  s.near_scene(cap_m, s.near_buf);
  for (int k : s.near_buf)
    for (size_t i = 0; i < s.robot.size(); ++i) {
      if (!s.moving[i] || s.gs->objs[i].aux ||
          s.scene->is_allowed(static_cast<int>(k), s.robot_link[i]))
        continue;
      if (s.robot[i]->getAABB().distance(s.sc[k]->getAABB()) >= best) continue;
      coal::DistanceResult dres;
      coal::distance(s.robot[i].get(), s.sc[k].get(), dreq, dres);
      best = std::min(best, std::max(0.0, dres.min_distance));
      if (best <= 0.0) return 0.0;
    }
  return best;
}

std::string Checker::explain(const double* q) {
  auto& s = exact_ ? *exact_ : *st_;
  if (!s.in_collision(q)) return "";
  const auto& a = s.gs->objs[s.hit_a];
  std::string out = a.name + " (link " + s.w->links[a.link] + ")";
  if (s.hit_b >= kSceneTag)
    return out + " vs scene object '" + s.scene->names[s.hit_b - kSceneTag] + "'";
  const auto& b = s.gs->objs[s.hit_b];
  return out + " vs " + b.name + " (link " + s.w->links[b.link] + ")";
}

std::vector<NamePair> Checker::colliding_link_pairs(const double* q, const std::vector<NamePair>& only) {
  auto& s = *st_;
  s.place(q);
  std::vector<NamePair> out;
  for (const auto& p : s.gs->pairs) {
    NamePair np{s.w->links[s.gs->objs[p.first].link], s.w->links[s.gs->objs[p.second].link]};
    if (np.first > np.second) std::swap(np.first, np.second);
    if (!only.empty() && std::find(only.begin(), only.end(), np) == only.end()) continue;
    if (std::find(out.begin(), out.end(), np) != out.end()) continue;
    if (s.pair_collides(s.robot[p.first].get(), s.robot[p.second].get())) {
      if (std::find(out.begin(), out.end(), np) == out.end()) out.push_back(np);
    }
  }
  return out;
}

}  // namespace hp
