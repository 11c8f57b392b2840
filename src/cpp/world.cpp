// Collision world: Pinocchio kinematics + Coal narrow/broad phase. Compiled against the cmeel
// (pip) Boost; never include OMPL here.
#include "world.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "tree_cache.hpp"
#include "world_impl.hpp"

namespace hp {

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
      if (ai != aj)
        on = false;
      else if (ai)
        on = mp[li * L + lj] != 0;
      else
        on = lp[li * L + lj] != 0 && mp[li * L + lj] == 0;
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

std::mutex& tree_memory_mutex() {
  static std::mutex m;
  return m;
}
/// Trees built or loaded in this process, by mesh content hash (at most kTreeCache).
std::vector<std::pair<std::uint64_t, std::shared_ptr<const layer::SphereTree>>>& tree_memory() {
  static std::vector<std::pair<std::uint64_t, std::shared_ptr<const layer::SphereTree>>> c;
  return c;
}

/// Mesh g without its triangles of exactly zero area (g itself when it has none, or when every
/// triangle has zero area: the Python Robot refuses such a mesh). Coal 3.0.3's sphere-triangle
/// test calls a zero-area triangle colliding at any distance; the sphere trees test the
/// geometry, so without this the two models disagreed. The Python Robot drops the same
/// triangles (harvest_plan/robot/zero_area.py).
std::shared_ptr<coal::CollisionGeometry> without_zero_area(
    const std::shared_ptr<coal::CollisionGeometry>& g) {
  const auto* bvh = dynamic_cast<const coal::BVHModelBase*>(g.get());
  if (!bvh || !bvh->vertices || !bvh->tri_indices || bvh->num_tris == 0) return g;
  const auto& V = *bvh->vertices;
  std::vector<coal::Triangle> keep;
  keep.reserve(bvh->num_tris);
  for (const auto& t : *bvh->tri_indices)
    if ((V[t[1]] - V[t[0]]).cross(V[t[2]] - V[t[0]]).norm() > 0) keep.push_back(t);
  if (keep.size() == bvh->tri_indices->size() || keep.empty()) return g;
  auto m = std::make_shared<coal::BVHModel<coal::OBBRSS>>();
  m->beginModel(static_cast<unsigned>(keep.size()), static_cast<unsigned>(V.size()));
  m->addSubModel(V, keep);
  m->endModel();
  return m;
}

/// The sphere tree of a mesh (null for other geometry or a mesh without triangles).
std::shared_ptr<const layer::SphereTree> tree_of(const coal::CollisionGeometry* g) {
  const auto* bvh = dynamic_cast<const coal::BVHModelBase*>(g);
  if (!bvh || !bvh->vertices || !bvh->tri_indices || bvh->num_tris == 0) return nullptr;
  std::vector<double> V;
  std::vector<int> T;
  V.reserve(3 * bvh->num_vertices);
  for (unsigned i = 0; i < bvh->num_vertices; ++i)
    for (int c = 0; c < 3; ++c) V.push_back((*bvh->vertices)[i][c]);
  T.reserve(3 * bvh->num_tris);
  for (unsigned i = 0; i < bvh->num_tris; ++i)
    for (int c = 0; c < 3; ++c) T.push_back(static_cast<int>((*bvh->tri_indices)[i][c]));
  // Process-wide cache by content (every Planner of a robot loads the same meshes again; a
  // build costs ~0.1 s per 1000 triangles): the hash picks the entry, equal vertices and
  // triangles confirm it. At most kTreeCache trees are kept, the oldest dropped first.
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&h](const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  mix(V.data(), V.size() * sizeof(double));
  mix(T.data(), T.size() * sizeof(int));
  {
    std::lock_guard<std::mutex> lock(tree_memory_mutex());
    for (const auto& [k, t] : tree_memory())
      if (k == h && t->V == V && t->T == T) return t;
  }
  // Not in this process yet: the disk cache (tree_cache.hpp), else a build (then written there).
  std::shared_ptr<const layer::SphereTree> t = layer::load_tree(h, V, T, kAuxLeafRadius);
  if (!t) {
    auto built =
        std::make_shared<layer::SphereTree>(layer::build_sphere_tree(V, T, kAuxLeafRadius));
    if (!built->size()) return nullptr;
    layer::save_tree(h, *built, kAuxLeafRadius);
    t = built;
  }
  std::lock_guard<std::mutex> lock(tree_memory_mutex());
  auto& cache = tree_memory();
  constexpr size_t kTreeCache = 64;
  if (cache.size() >= kTreeCache) cache.erase(cache.begin());
  cache.emplace_back(h, t);
  return t;
}

void rebuild_fast(WorldImpl& w) {
  auto& objs = w.fast.objs;
  // Sphere trees depend on the mesh only: keep those of the auxiliary objects of before.
  std::map<const coal::CollisionGeometry*, std::shared_ptr<const layer::SphereTree>> trees;
  for (const auto& o : objs)
    if (o.aux && o.tree) trees[o.geom.get()] = o.tree;
  objs.erase(std::remove_if(objs.begin(), objs.end(), [](const RobotObj& o) { return o.aux; }),
             objs.end());
  const auto mp = link_pair_matrix(w.fast_mesh_pairs, w, "fast mesh-checked");
  std::vector<char> in_mesh_pair(w.links.size(), 0);
  for (size_t a = 0; a < w.links.size(); ++a)
    for (size_t b = 0; b < w.links.size(); ++b)
      if (mp[a * w.links.size() + b]) in_mesh_pair[a] = 1;
  for (const auto& o : w.exact.objs)
    if (o.tree) trees[o.geom.get()] = o.tree;
  // The trees of meshes not seen before, built in parallel (independent, ~0.1 s per 1000
  // triangles; the first Planner of the dual arm waits for all of them). Every mesh of the
  // exact model gets one: its mesh pairs use them too (CheckerState::tree_pair).
  std::vector<const coal::CollisionGeometry*> todo;
  for (const auto& o : w.exact.objs)
    if (o.geom->getObjectType() == coal::OT_BVH && !trees.count(o.geom.get()) &&
        std::find(todo.begin(), todo.end(), o.geom.get()) == todo.end())
      todo.push_back(o.geom.get());
  std::vector<std::shared_ptr<const layer::SphereTree>> built(todo.size());
  parallel_for(todo.size(), [&](size_t k) { built[k] = tree_of(todo[k]); });
  for (size_t k = 0; k < todo.size(); ++k) trees[todo[k]] = built[k];
  for (auto& o : w.exact.objs)
    if (o.geom->getObjectType() == coal::OT_BVH) o.tree = trees[o.geom.get()];
  for (const auto& o : w.exact.objs)
    if (in_mesh_pair[o.link]) {
      RobotObj a = o;
      a.aux = true;
      a.tree = trees[o.geom.get()];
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
  build_joint_tables(w, w.fast);
}

}  // namespace

void clear_sphere_tree_memory() {
  std::lock_guard<std::mutex> lock(tree_memory_mutex());
  tree_memory().clear();
}

World::World(const WorldSpec& spec)
    : impl_(std::make_shared<WorldImpl>()), mutex_(std::make_shared<std::mutex>()) {
  WorldImpl& w = *impl_;
  try {
    pinocchio::urdf::buildModelFromXML(spec.urdf_xml, w.model);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("cannot parse URDF: ") + e.what());
  }
  w.chain = std::make_shared<const ChainKinematics>(w.model);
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
  for (auto& go : gm.geometryObjects) go.geometry = without_zero_area(go.geometry);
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
    w.fast.objs.push_back({it->second, fr.parentJoint,
                           fr.placement * se3_from_mat4(c.T_link_capsule), geom,
                           c.link + "_capsule"});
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

std::vector<JointTableInfo> World::joint_tables() const {
  const GeomSet& gs = impl_->fast;
  const int n = static_cast<int>(gs.objs.size());
  std::vector<JointTableInfo> out;
  if (gs.table_of.empty()) return out;
  for (const auto& [i, j] : gs.pairs) {
    const auto& t = gs.table_of[i * n + j];
    if (!t) continue;
    JointTableInfo info;
    const bool i_first = gs.objs[i].joint < gs.objs[j].joint;
    info.object_a = gs.objs[i_first ? i : j].name;
    info.object_b = gs.objs[i_first ? j : i].name;
    for (int d = 0; d < t->dims; ++d)
      info.joints.push_back(impl_->model.names[static_cast<size_t>(t->joint[d])]);
    info.cells = t->cells();
    info.set = t->n_set;
    out.push_back(std::move(info));
  }
  return out;
}

int World::joint_table_apart(const std::string& a, const std::string& b, const double* q) const {
  const GeomSet& gs = impl_->fast;
  const int n = static_cast<int>(gs.objs.size());
  if (gs.table_of.empty()) return -1;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (!gs.objs[i].aux || !gs.objs[j].aux || gs.objs[i].name != a || gs.objs[j].name != b)
        continue;
      const auto& t = gs.table_of[i * n + j];
      if (t) return t->apart(q) ? 1 : 0;
    }
  return -1;
}
int World::n_self_pairs(GeomModel m) const { return static_cast<int>(impl_->set(m).pairs.size()); }
bool World::compiled_kinematics() const { return impl_->chain->ok(); }

std::vector<double> World::joint_placements(const double* q, bool compiled) const {
  const auto& model = impl_->model;
  if (compiled && !impl_->chain->ok())
    throw std::invalid_argument(
        "this robot's kinematics is not compiled (a joint is not revolute or prismatic about "
        "a frame axis)");
  pinocchio::Data data(model);
  if (compiled)
    impl_->chain->compute(q, data);
  else
    pinocchio::forwardKinematics(model, data, Eigen::Map<const Eigen::VectorXd>(q, model.nq));
  std::vector<double> out;
  out.reserve(16 * (model.njoints - 1));
  for (pinocchio::JointIndex j = 1; j < model.joints.size(); ++j) {
    const Eigen::Matrix4d T = data.oMi[j].toHomogeneousMatrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) out.push_back(T(r, c));
  }
  return out;
}

static std::vector<std::string> links_of(const WorldImpl& w, const GeomSet& gs) {
  std::vector<std::string> out;
  for (const auto& o : gs.objs)
    if (std::find(out.begin(), out.end(), w.links[o.link]) == out.end())
      out.push_back(w.links[o.link]);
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
      case 4: {
        const size_t nv = p.vertices.size() / 3, nt = p.triangles.size() / 3;
        if (p.vertices.size() % 3 || p.triangles.size() % 3 || nv == 0 || nt == 0)
          bad("a mesh needs (n, 3) vertices and (m >= 1, 3) triangles");
        for (double v : p.vertices)
          if (!std::isfinite(v)) bad("mesh vertices must be finite");
        for (int t : p.triangles)
          if (t < 0 || static_cast<size_t>(t) >= nv) bad("mesh triangle index out of range");
        auto m = std::make_shared<coal::BVHModel<coal::OBBRSS>>();
        std::vector<coal::Vec3s> V(nv);
        std::vector<coal::Triangle> T(nt);
        for (size_t i = 0; i < nv; ++i)
          V[i] = coal::Vec3s(p.vertices[3 * i], p.vertices[3 * i + 1], p.vertices[3 * i + 2]);
        for (size_t i = 0; i < nt; ++i)
          T[i].set(p.triangles[3 * i], p.triangles[3 * i + 1], p.triangles[3 * i + 2]);
        m->beginModel(static_cast<unsigned>(nt), static_cast<unsigned>(nv));
        m->addSubModel(V, T);
        m->endModel();
        g = m;
        break;
      }
      default: bad("kind must be 0 (sphere), 1 (box), 2 (cylinder), 3 (capsule) or 4 (mesh)");
    }
    if (p.kind != 4 && (!p.vertices.empty() || !p.triangles.empty()))
      bad("only a mesh (kind 4) takes vertices and triangles");
    g->computeLocalAABB();
    sd->trees.push_back(p.kind == 4 ? tree_of(g.get()) : nullptr);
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

}  // namespace hp
