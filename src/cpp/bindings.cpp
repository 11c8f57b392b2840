// nanobind module harvest_plan._core._ext: plain-data boundary over the collision world (world.cpp,
// Pinocchio + Coal) and the OMPL planners (planner.cpp). This file includes neither library.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "capsule_layer.hpp"
#include "sphere_tree.hpp"
#include "tree_cache.hpp"
#include "planner.hpp"
#include "world.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using Vec = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Mat = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Mat3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using IdxVec = nb::ndarray<const std::int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

hp::GeomModel parse_model(const std::string& m) {
  if (m == "exact") return hp::GeomModel::Exact;
  if (m == "fast") return hp::GeomModel::Fast;
  if (m == "hybrid") return hp::GeomModel::Hybrid;
  throw std::invalid_argument("collision model must be 'exact', 'fast' or 'hybrid', got '" + m +
                              "'");
}

hp::PairMethod parse_method(const std::string& m) {
  if (m == "brute") return hp::PairMethod::Brute;
  if (m == "broad") return hp::PairMethod::Broad;
  if (m == "culled") return hp::PairMethod::Culled;
  throw std::invalid_argument("pair method must be 'brute', 'broad' or 'culled', got '" + m + "'");
}

/// Most active robot pairs for which the exact model culls its pairs by their boxes by
/// default; above, Coal's dynamic-tree broad phase is faster (measured by
/// benchmarks/bench_pair_methods.py; docs/tuning.md).
constexpr int kCulledExactPairs = 200;

/// The model's default pair method: culled, but the broad phase for the exact model of a
/// robot with more than kCulledExactPairs active pairs.
hp::PairMethod default_method(const hp::World& w, hp::GeomModel m) {
  if (m == hp::GeomModel::Exact && w.n_self_pairs(m) > kCulledExactPairs)
    return hp::PairMethod::Broad;
  return hp::PairMethod::Culled;
}

hp::PairMethod method_or_default(const hp::World& w, const std::string& method, hp::GeomModel m) {
  return method.empty() ? default_method(w, m) : parse_method(method);
}

void need_cols(const Mat& a, size_t n, const char* what) {
  if (a.shape(1) != n)
    throw std::invalid_argument(std::string(what) + " must have " + std::to_string(n) +
                                " columns, got " + std::to_string(a.shape(1)));
}

hp::Mat4 mat4(const double* p) {
  hp::Mat4 m;
  std::copy(p, p + 16, m.begin());
  return m;
}

/// Joint-group view of a full-configuration checker.
struct GroupAdapter : hp::GroupChecker {
  hp::Checker& c;
  hp::Checker& cl;  // clearance (the fast model when there is one: cheap and a lower bound)
  std::vector<double> q;
  std::vector<std::int64_t> idx;
  double cap;
  GroupAdapter(hp::Checker& ch, hp::Checker& clr, std::vector<double> q_full,
               std::vector<std::int64_t> ix, double cap_m)
      : c(ch), cl(clr), q(std::move(q_full)), idx(std::move(ix)), cap(cap_m) {}
  void load(const double* g) {
    for (size_t i = 0; i < idx.size(); ++i) q[idx[i]] = g[i];
  }
  bool valid(const double* g) override {
    load(g);
    return c.valid(q.data());
  }
  double clearance(const double* g) override {
    load(g);
    return cl.clearance(q.data(), cap);
  }
};

/// Result of a dense path check.
struct PathCheck {
  bool ok = false;
  long first_bad_segment = -1;  // -1 when ok or when the first state collides
  std::vector<double> bad_q;    // full configuration of the first colliding state
  std::uint64_t n_checks = 0;
  std::string message;                   // names the first colliding segment and pair
  std::optional<hp::Contact> collision;  // the colliding pair (none when ok or empty)
};

PathCheck validate(const hp::World& w, const std::vector<double>& path, size_t n, size_t dof,
                   const std::vector<std::int64_t>& idx, std::vector<double> q, double step,
                   hp::GeomModel model, std::shared_ptr<const hp::SceneData> scene) {
  hp::Checker c(w, model, default_method(w, model), std::move(scene));
  std::vector<double> g(dof);
  auto check = [&](const double* gq) {
    for (size_t i = 0; i < dof; ++i) q[idx[i]] = gq[i];
    return c.valid(q.data());
  };
  const auto failed = [&](long segment, const std::string& where) {
    PathCheck r{false, segment, q, c.n_checks(), "", c.first_collision(q.data())};
    r.message = where + (r.collision ? r.collision->describe() : std::string());
    return r;
  };
  if (n == 0) return {false, -1, {}, 0, "empty path", std::nullopt};
  if (!check(&path[0])) return failed(0, "first state in collision: ");
  for (size_t s = 0; s + 1 < n; ++s) {
    const double* a = &path[s * dof];
    const double* b = &path[(s + 1) * dof];
    double m = 0;
    for (size_t i = 0; i < dof; ++i) m = std::max(m, std::fabs(b[i] - a[i]));
    const long k = std::max(1L, static_cast<long>(std::ceil(m / step)));
    for (long j = 1; j <= k; ++j) {
      const double t = static_cast<double>(j) / k;
      for (size_t i = 0; i < dof; ++i) g[i] = a[i] + t * (b[i] - a[i]);
      if (!check(g.data()))
        return failed(static_cast<long>(s), "segment " + std::to_string(s) +
                                                " in collision at t=" + std::to_string(t) + ": ");
    }
  }
  return {true, -1, {}, c.n_checks(), "", std::nullopt};
}

/// (n, dof) float64 numpy copy of a row-major buffer.
nb::ndarray<nb::numpy, double, nb::ndim<2>> rows(const std::vector<double>& v, size_t n,
                                                 size_t dof) {
  auto* data = new std::vector<double>(v);
  nb::capsule owner(data, [](void* p) noexcept { delete static_cast<std::vector<double>*>(p); });
  return nb::ndarray<nb::numpy, double, nb::ndim<2>>(data->data(), {n, dof}, owner);
}

/// An immutable scene snapshot built by World.make_scene (thread-safe to share).
struct PyScene {
  std::shared_ptr<const hp::SceneData> sd;
  int size() const { return sd ? hp::World::scene_size(*sd) : 0; }
};

std::shared_ptr<const hp::SceneData> sd_of(const PyScene* s) { return s ? s->sd : nullptr; }

class PyWorld {
 public:
  PyWorld(const std::string& urdf_xml, const std::vector<std::string>& package_dirs,
          const std::vector<hp::NamePair>& exact_pairs, const std::vector<hp::NamePair>& fast_pairs,
          const std::vector<std::string>& capsule_links, Mat3 capsule_T, Vec capsule_radius,
          Vec capsule_length) {
    hp::WorldSpec spec;
    spec.urdf_xml = urdf_xml;
    spec.package_dirs = package_dirs;
    spec.exact_link_pairs = exact_pairs;
    spec.fast_link_pairs = fast_pairs;
    const size_t n = capsule_links.size();
    if (capsule_T.shape(0) != n || capsule_T.shape(1) != 4 || capsule_T.shape(2) != 4 ||
        capsule_radius.shape(0) != n || capsule_length.shape(0) != n)
      throw std::invalid_argument("capsule arrays must be (n,4,4), (n,), (n,) for n capsule links");
    for (size_t i = 0; i < n; ++i)
      spec.capsules.push_back({capsule_links[i], mat4(capsule_T.data() + 16 * i), capsule_radius(i),
                               capsule_length(i)});
    w_ = std::make_unique<hp::World>(spec);
  }

  hp::World& w() { return *w_; }

  using IMat = nb::ndarray<const std::int32_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
  PyScene make_scene(
      nb::ndarray<const std::int32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> kind, Mat size,
      Mat3 pose, const std::vector<std::string>& names, const std::vector<hp::NamePair>& allowed,
      const std::vector<std::tuple<int, Mat, IMat>>& meshes) {
    const size_t n = kind.shape(0);
    if (size.shape(0) != n || size.shape(1) != 3 || pose.shape(0) != n || pose.shape(1) != 4 ||
        pose.shape(2) != 4 || names.size() != n)
      throw std::invalid_argument(
          "scene arrays must be kind (n,), size (n,3), pose (n,4,4), names n");
    std::vector<hp::ScenePrim> prims;
    for (size_t i = 0; i < n; ++i)
      prims.push_back({static_cast<int>(kind(i)),
                       {size(i, 0), size(i, 1), size(i, 2)},
                       mat4(pose.data() + 16 * i),
                       names[i],
                       {},
                       {}});
    for (const auto& [i, V, T] : meshes) {
      if (i < 0 || static_cast<size_t>(i) >= n || V.shape(1) != 3 || T.shape(1) != 3)
        throw std::invalid_argument("meshes must be (index < n, vertices (k,3), triangles (t,3))");
      prims[i].vertices.assign(V.data(), V.data() + V.size());
      prims[i].triangles.assign(T.data(), T.data() + T.size());
    }
    return PyScene{w_->make_scene(prims, allowed)};
  }

  void set_scene(const PyScene& sc) { w_->set_scene(sc.sd); }

  void need_q(const Mat& q) { need_cols(q, static_cast<size_t>(w_->nq()), "q"); }

  /// `moving` holds valid q indices, and the rows of q differ only in those joints.
  static void need_moving_rows(const Mat& q, const std::vector<int>& moving) {
    const size_t nq = q.shape(1);
    std::vector<char> is_moving(nq, 0);
    for (int iq : moving) {
      if (iq < 0 || static_cast<size_t>(iq) >= nq)
        throw std::invalid_argument("moving index " + std::to_string(iq) + " is out of range");
      is_moving[iq] = 1;
    }
    if (!moving.empty())
      for (size_t i = 1; i < q.shape(0); ++i)
        for (size_t k = 0; k < nq; ++k)
          if (!is_moving[k] && q(i, k) != q(0, k))
            throw std::invalid_argument("rows of q differ in joint index " + std::to_string(k) +
                                        ", which is not in moving");
  }

  std::vector<bool> check(Mat q, const std::string& model, const std::string& method,
                          const PyScene* scene, const std::vector<int>& moving) {
    need_q(q);
    const auto m = parse_model(model);
    need_moving_rows(q, moving);
    std::vector<bool> out(q.shape(0));
    {
      nb::gil_scoped_release rel;
      hp::Checker c(*w_, m, method_or_default(*w_, method, m), sd_of(scene));
      if (!moving.empty()) c.restrict_to_joints(moving);
      for (size_t i = 0; i < q.shape(0); ++i) out[i] = c.valid(q.data() + i * q.shape(1));
    }
    return out;
  }

  std::pair<std::vector<bool>, double> time_checks(Mat q, const std::string& model,
                                                   const std::string& method, const PyScene* scene,
                                                   const std::vector<int>& moving, bool shortcuts,
                                                   bool ordering, bool prefilter, bool spheres,
                                                   bool compiled_kinematics) {
    need_q(q);
    const auto m = parse_model(model);
    need_moving_rows(q, moving);
    std::vector<bool> out(q.shape(0));
    double secs;
    {
      nb::gil_scoped_release rel;
      hp::Checker c(*w_, m, method_or_default(*w_, method, m), sd_of(scene));
      if (!moving.empty()) c.restrict_to_joints(moving);
      c.set_shortcuts(shortcuts);
      c.set_ordering(ordering);
      c.set_prefilter(prefilter);
      c.set_sphere_trees(spheres);
      c.set_compiled_kinematics(compiled_kinematics);
      const auto t0 = std::chrono::steady_clock::now();
      for (size_t i = 0; i < q.shape(0); ++i) out[i] = c.valid(q.data() + i * q.shape(1));
      secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return {out, secs};
  }

  std::vector<double> clearance(Mat q, const std::string& model, double cap_m, const PyScene* scene,
                                const std::vector<int>& moving) {
    need_q(q);
    const auto m = parse_model(model);
    std::vector<double> out(q.shape(0));
    hp::Checker c(*w_, m, default_method(*w_, m), sd_of(scene));
    if (!moving.empty()) c.restrict_to_joints(moving);
    for (size_t i = 0; i < q.shape(0); ++i) out[i] = c.clearance(q.data() + i * q.shape(1), cap_m);
    return out;
  }

  std::optional<hp::Contact> first_collision(Vec q, const std::string& model,
                                             const PyScene* scene) {
    if (q.shape(0) != static_cast<size_t>(w_->nq()))
      throw std::invalid_argument("q must have nq = " + std::to_string(w_->nq()) + " values");
    const auto m = parse_model(model);
    hp::Checker c(*w_, m, default_method(*w_, m), sd_of(scene));
    return c.first_collision(q.data());
  }

  std::map<hp::NamePair, int> pair_counts(Mat q, const std::string& model,
                                          const std::vector<hp::NamePair>& only) {
    need_q(q);
    std::map<hp::NamePair, int> out;
    nb::gil_scoped_release rel;
    hp::Checker c(*w_, parse_model(model), hp::PairMethod::Brute);
    for (size_t i = 0; i < q.shape(0); ++i)
      for (const auto& p : c.colliding_link_pairs(q.data() + i * q.shape(1), only)) ++out[p];
    return out;
  }

  PathCheck validate_path(Mat path, IdxVec q_indices, Vec q_fixed, double step_rad,
                          const std::string& model, const PyScene* scene) {
    const size_t dof = q_indices.shape(0);
    need_cols(path, dof, "path");
    if (q_fixed.shape(0) != static_cast<size_t>(w_->nq()))
      throw std::invalid_argument("q_fixed must have nq values");
    if (!(step_rad > 0)) throw std::invalid_argument("step_rad must be > 0");
    std::vector<double> p(path.data(), path.data() + path.shape(0) * dof);
    std::vector<std::int64_t> idx(q_indices.data(), q_indices.data() + dof);
    std::vector<double> q(q_fixed.data(), q_fixed.data() + q_fixed.shape(0));
    const auto m = parse_model(model);
    PathCheck v;
    {
      nb::gil_scoped_release rel;
      v = validate(*w_, p, path.shape(0), dof, idx, q, step_rad, m, sd_of(scene));
    }
    return v;
  }

  hp::PlanOutcome plan(IdxVec q_indices, Vec q_fixed, Vec lower, Vec upper, Vec start, Vec goal,
                       const hp::PlanSettings& settings, const PyScene* scene) {
    const size_t dof = q_indices.shape(0);
    if (lower.shape(0) != dof || upper.shape(0) != dof || start.shape(0) != dof ||
        goal.shape(0) != dof)
      throw std::invalid_argument(
          "lower, upper, start and goal must have one value per group joint");
    if (q_fixed.shape(0) != static_cast<size_t>(w_->nq()))
      throw std::invalid_argument("q_fixed must have nq values");
    for (size_t i = 0; i < dof; ++i)
      if (q_indices(i) < 0 || q_indices(i) >= w_->nq())
        throw std::invalid_argument("q index out of range");
    hp::PlanSpec spec;
    spec.lower.assign(lower.data(), lower.data() + dof);
    spec.upper.assign(upper.data(), upper.data() + dof);
    spec.start.assign(start.data(), start.data() + dof);
    spec.goal.assign(goal.data(), goal.data() + dof);
    spec.settings = settings;
    const auto m = parse_model(settings.collision);
    const auto pm = method_or_default(*w_, settings.pair_method, m);
    std::vector<std::int64_t> idx(q_indices.data(), q_indices.data() + dof);
    std::vector<double> q(q_fixed.data(), q_fixed.data() + q_fixed.shape(0));
    hp::PlanOutcome out;
    {
      nb::gil_scoped_release rel;
      hp::Checker c(*w_, m, pm, sd_of(scene));
      c.set_ordering(settings.pair_ordering);
      c.set_prefilter(settings.capsule_prefilter);
      c.set_sphere_trees(settings.sphere_trees);
      c.set_compiled_kinematics(settings.compiled_kinematics);
      const auto cm = w_->has_fast() ? hp::GeomModel::Fast : hp::GeomModel::Exact;
      hp::Checker cl(*w_, cm, default_method(*w_, cm), sd_of(scene));
      // The caller checked the start (hence the fixed joints) with the exact model.
      std::vector<int> moved(idx.begin(), idx.end());
      c.restrict_to_joints(moved);
      cl.restrict_to_joints(moved);
      GroupAdapter ga(c, cl, q, idx, settings.clearance_safe_m);
      out = hp::plan_group(spec, ga);
      out.n_checks = c.n_checks();
    }
    out.dof = static_cast<int>(dof);
    return out;
  }

 private:
  std::unique_ptr<hp::World> w_;
};

}  // namespace

NB_MODULE(_ext, m) {
  m.doc() = "Compiled planning core: Pinocchio/Coal collision world and OMPL planners.";
  hp::set_ompl_log_level(3);

  nb::class_<hp::Contact>(m, "Contact",
                          "The first colliding pair of a check: a robot collision object and "
                          "another robot object (kind 'robot-robot') or a scene object "
                          "(kind 'robot-scene').")
      .def_ro("link", &hp::Contact::link, "Link of the robot collision object.")
      .def_ro("object", &hp::Contact::object, "Robot collision object (geometry) name.")
      .def_ro("other", &hp::Contact::other,
              "The other link (robot-robot) or the scene object's name (robot-scene).")
      .def_ro("other_object", &hp::Contact::other_object,
              "The other robot collision object (robot-robot) or the scene object.")
      .def_prop_ro("kind", &hp::Contact::kind, "'robot-robot' or 'robot-scene'.")
      .def("__str__", &hp::Contact::describe)
      .def("__repr__", [](const hp::Contact& c) {
        return "Contact(link='" + c.link + "', other='" + c.other + "', kind='" + c.kind() + "')";
      });

  nb::class_<PathCheck>(m, "PathCheck", "Result of World.validate_path.")
      .def_ro("ok", &PathCheck::ok)
      .def_ro("first_bad_segment", &PathCheck::first_bad_segment,
              "Index of the first colliding segment (-1 when ok; 0 also when the first state "
              "collides).")
      .def_ro("bad_q", &PathCheck::bad_q, "Full configuration of the first colliding state, rad.")
      .def_ro("n_checks", &PathCheck::n_checks)
      .def_ro("message", &PathCheck::message)
      .def_ro("collision", &PathCheck::collision, "The colliding pair (None when ok).");

  nb::class_<hp::PlanSettings>(m, "PlanSettings",
                               "Settings of one planning query; its defaults are the package's "
                               "(PlanOptions reads them from here).")
      .def(nb::init<>())
      .def_rw("planner", &hp::PlanSettings::planner, "OMPL planner name.")
      .def_rw("params", &hp::PlanSettings::params, "OMPL ParamSet values by name (strings).")
      .def_rw("time_limit_s", &hp::PlanSettings::time_limit_s, "Planner time limit, s.")
      .def_rw("max_checks", &hp::PlanSettings::max_checks,
              "Stop after this many state-validity checks (0: time limit only).")
      .def_rw("seed", &hp::PlanSettings::seed, "Seed (None: unseeded).")
      .def_rw("simplify", &hp::PlanSettings::simplify, "Run the path simplifier.")
      .def_rw("simplify_time_limit_s", &hp::PlanSettings::simplify_time_limit_s,
              "Safety budget of simplification, s.")
      .def_rw("simplify_rounds", &hp::PlanSettings::simplify_rounds)
      .def_rw("shortcut_attempts", &hp::PlanSettings::shortcut_attempts)
      .def_rw("shortcut_range_ratio", &hp::PlanSettings::shortcut_range_ratio)
      .def_rw("partial_shortcut_attempts", &hp::PlanSettings::partial_shortcut_attempts)
      .def_rw("motion_step_rad", &hp::PlanSettings::motion_step_rad,
              "Largest joint change between checked states of a motion, rad.")
      .def_rw("validation_step_rad", &hp::PlanSettings::validation_step_rad,
              "Joint step of the simplified path's self-check, rad.")
      .def_rw("objective", &hp::PlanSettings::objective)
      .def_rw("clearance_safe_m", &hp::PlanSettings::clearance_safe_m)
      .def_rw("clearance_weight", &hp::PlanSettings::clearance_weight)
      .def_rw("path_length_weight", &hp::PlanSettings::path_length_weight)
      .def_rw("collision", &hp::PlanSettings::collision, "'fast', 'hybrid' or 'exact'.")
      .def_rw("pair_method", &hp::PlanSettings::pair_method,
              "'brute', 'broad', 'culled' or '' (the model's default).")
      .def_rw("pair_ordering", &hp::PlanSettings::pair_ordering,
              "Test the pairs that collided in earlier checks first (same verdicts).")
      .def_rw("capsule_prefilter", &hp::PlanSettings::capsule_prefilter,
              "Fast model: prove pairs free with the vectorised capsule layer first (same "
              "verdicts).")
      .def_rw("sphere_trees", &hp::PlanSettings::sphere_trees,
              "Fast model: prove mesh-checked pairs free with the meshes' sphere trees before "
              "the hull and mesh tests; exact model: decide mesh pairs (and a mesh against a "
              "scene primitive) on the trees before Coal's mesh test (same verdicts).")
      .def_rw("compiled_kinematics", &hp::PlanSettings::compiled_kinematics,
              "Forward kinematics compiled per robot instead of Pinocchio's (the same "
              "placements bit for bit; robots with other joint kinds use Pinocchio's).")
      .def_rw("time_checker", &hp::PlanSettings::time_checker,
              "Time every validity and clearance call of solve() (PlanOutcome.solve_*).");

  nb::class_<hp::PlanOutcome>(m, "PlanOutcome", "Result of World.plan.")
      .def_ro("status", &hp::PlanOutcome::status, "ompl::base::PlannerStatus::StatusType value.")
      .def_ro("status_name", &hp::PlanOutcome::status_name)
      .def_prop_ro(
          "path",
          [](const hp::PlanOutcome& o) {
            return rows(o.path, static_cast<size_t>(o.n_states), static_cast<size_t>(o.dof));
          },
          nb::rv_policy::move,
          "(n, dof) waypoints in the order planned (start to goal of the query), rad.")
      .def_ro("planning_time_s", &hp::PlanOutcome::planning_time_s)
      .def_ro("simplify_time_s", &hp::PlanOutcome::simplify_time_s)
      .def_ro("cost", &hp::PlanOutcome::cost, "Path cost under the objective (inf: no path).")
      .def_ro("objective", &hp::PlanOutcome::objective, "Objective used (resolved name).")
      .def_ro("n_checks", &hp::PlanOutcome::n_checks,
              "State-validity checks while planning and simplifying.")
      .def_ro("solve_checks", &hp::PlanOutcome::solve_checks,
              "State-validity checks of solve() alone (planning, not simplifying).")
      .def_ro("solve_check_time_s", &hp::PlanOutcome::solve_check_time_s,
              "Seconds of solve() spent in validity checks (PlanSettings.time_checker; else 0).")
      .def_ro("solve_clearance_time_s", &hp::PlanOutcome::solve_clearance_time_s,
              "Seconds of solve() spent in clearance calls (PlanSettings.time_checker; else 0).")
      .def_ro("message", &hp::PlanOutcome::message);

  nb::class_<PyScene>(m, "SceneHandle", "Immutable scene snapshot of one World.")
      .def_prop_ro("n_objects", &PyScene::size);

  nb::class_<PyWorld>(m, "World", "Robot collision geometry (exact meshes, fast capsules) + scene.")
      .def(nb::init<const std::string&, const std::vector<std::string>&,
                    const std::vector<hp::NamePair>&, const std::vector<hp::NamePair>&,
                    const std::vector<std::string>&, Mat3, Vec, Vec>(),
           "urdf_xml"_a, "package_dirs"_a, "exact_link_pairs"_a, "fast_link_pairs"_a,
           "capsule_links"_a, "capsule_T"_a, "capsule_radius"_a, "capsule_length"_a)
      .def_prop_ro("nq", [](PyWorld& s) { return s.w().nq(); })
      .def_prop_ro(
          "joints",
          [](PyWorld& s) {
            std::vector<std::tuple<std::string, int, double, double, double>> out;
            for (const auto& j : s.w().joints())
              out.emplace_back(j.name, j.idx_q, j.lower, j.upper, j.velocity);
            return out;
          },
          "(name, idx_q, lower rad, upper rad, velocity rad/s) of every 1-DoF joint")
      .def_prop_ro("link_names", [](PyWorld& s) { return s.w().link_names(); })
      .def_prop_ro("fast_link_names", [](PyWorld& s) { return s.w().fast_link_names(); })
      .def_prop_ro("n_exact_objects", [](PyWorld& s) { return s.w().n_exact_objects(); })
      .def_prop_ro("n_fast_objects", [](PyWorld& s) { return s.w().n_fast_objects(); })
      .def_prop_ro("has_fast", [](PyWorld& s) { return s.w().has_fast(); })
      .def_prop_ro(
          "joint_tables",
          [](PyWorld& s) {
            std::vector<
                std::tuple<std::string, std::string, std::vector<std::string>, size_t, size_t>>
                out;
            for (const auto& t : s.w().joint_tables())
              out.emplace_back(t.object_a, t.object_b, t.joints, t.cells, t.set);
            return out;
          },
          "The fast model's joint tables: (object a, object b, joints nearer the root first, "
          "cells, cells proven apart) per mesh-checked pair whose relative pose depends on one "
          "or two revolute joints.")
      .def(
          "joint_table_apart",
          [](PyWorld& s, const std::string& a, const std::string& b, Vec q) -> std::optional<bool> {
            if (q.shape(0) != static_cast<size_t>(s.w().nq()))
              throw std::invalid_argument("q must have nq = " + std::to_string(s.w().nq()) +
                                          " values");
            const int v = s.w().joint_table_apart(a, b, q.data());
            if (v < 0) return std::nullopt;
            return v == 1;
          },
          "object_a"_a, "object_b"_a, "q"_a,
          "True when the joint table of the two fast-model objects proves them apart at q (rad), "
          "False when it does not, None when they have no table.")
      .def_prop_ro("n_scene_objects", [](PyWorld& s) { return s.w().n_scene_objects(); })
      .def_prop_ro(
          "compiled_kinematics", [](PyWorld& s) { return s.w().compiled_kinematics(); },
          "True when the checkers use the forward kinematics compiled for this robot (every "
          "joint revolute or prismatic about a frame axis); false: Pinocchio's.")
      .def(
          "joint_placements",
          [](PyWorld& s, Vec q, bool compiled) {
            if (q.shape(0) != static_cast<size_t>(s.w().nq()))
              throw std::invalid_argument("q must have nq = " + std::to_string(s.w().nq()) +
                                          " values");
            const auto v = s.w().joint_placements(q.data(), compiled);
            return rows(v, v.size() / 16, 16);
          },
          "q"_a, "compiled"_a = true,
          "World placement of every joint (Pinocchio order, universe excluded) of q: rows of "
          "16 (row-major 4x4, m), from the compiled kinematics or from Pinocchio's.")
      .def(
          "n_self_pairs",
          [](PyWorld& s, const std::string& model) {
            return s.w().n_self_pairs(parse_model(model));
          },
          "model"_a)
      .def("make_scene", &PyWorld::make_scene, "kind"_a, "size"_a, "pose"_a, "names"_a, "allowed"_a,
           "meshes"_a = std::vector<std::tuple<int, Mat, PyWorld::IMat>>{},
           "Scene snapshot from Scene.to_arrays() data; allowed = (object, link) pairs; meshes "
           "= (object index, vertices (k,3) m, triangles (t,3) int32) of the kind-4 objects.")
      .def("set_scene", &PyWorld::set_scene, "scene"_a, "Default scene of checks without scene=.")
      .def(
          "set_link_pairs",
          [](PyWorld& s, const std::string& model, const std::vector<hp::NamePair>& pairs,
             const std::vector<hp::NamePair>& mesh_pairs) {
            s.w().set_link_pairs(parse_model(model), pairs, mesh_pairs);
          },
          "model"_a, "link_pairs"_a, "mesh_pairs"_a = std::vector<hp::NamePair>{},
          "Replace the active robot link pairs of one model; fast only: mesh_pairs are checked "
          "with the exact geometry of both links instead of their capsules.")
      .def("check", &PyWorld::check, "q"_a, "model"_a = "exact", "method"_a = "",
           "scene"_a = nb::none(), "moving"_a = std::vector<int>{},
           "Collision-free verdict per row of q (m, nq). With `moving` (q indices), the checker "
           "is restricted to those joints, as when planning a joint group: every row must "
           "share the other joints' values.")
      .def("time_checks", &PyWorld::time_checks, "q"_a, "model"_a, "method"_a,
           "scene"_a = nb::none(), "moving"_a = std::vector<int>{}, "shortcuts"_a = true,
           "ordering"_a = true, "prefilter"_a = true, "spheres"_a = true,
           "compiled_kinematics"_a = true,
           "Verdicts and total wall time (s) of checking every row of q in one C++ loop "
           "(`moving` as for check; `shortcuts=False` turns the verdict-preserving "
           "narrow-phase shortcuts off, to measure what they save; `ordering=False` tests "
           "the pairs in the fixed order instead of the learned pairs first; "
           "`prefilter=False` skips the fast model's capsule layer; `spheres=False` the sphere "
           "trees of its mesh-checked pairs; `compiled_kinematics=False` uses Pinocchio's "
           "forward kinematics).")
      .def("clearance", &PyWorld::clearance, "q"_a, "model"_a = "fast", "cap_m"_a = 1.0,
           "scene"_a = nb::none(), "moving"_a = std::vector<int>{},
           "Per row of q, the distance (capped at cap_m, m) from the robot links to the "
           "nearest scene object they may not touch; `moving` (q indices) keeps only the "
           "links those joints carry.")
      .def("first_collision", &PyWorld::first_collision, "q"_a, "model"_a = "exact",
           "scene"_a = nb::none(), "The first colliding pair at full configuration q (None: free).")
      .def("pair_counts", &PyWorld::pair_counts, "q"_a, "model"_a,
           "only"_a = std::vector<hp::NamePair>{},
           "How often each active robot link pair (sorted names) collides over the rows of q.")
      .def("validate_path", &PyWorld::validate_path, "path"_a, "q_indices"_a, "q_fixed"_a,
           "step_rad"_a = 0.01, "model"_a = "exact", "scene"_a = nb::none())
      .def("plan", &PyWorld::plan, "q_indices"_a, "q_fixed"_a, "lower"_a, "upper"_a, "start"_a,
           "goal"_a, "settings"_a, "scene"_a = nb::none(),
           "Plan a joint group from start to goal within [lower, upper] (the other joints at "
           "q_fixed); the caller has checked start and goal.");

  m.def("planner_names", &hp::planner_names);
  m.def(
      "planner_params",
      [](const std::string& name, int dof) {
        std::vector<std::tuple<std::string, std::string, std::string>> out;
        for (const auto& p : hp::planner_params(name, dof))
          out.emplace_back(p.name, p.value, p.range);
        return out;
      },
      "planner"_a, "dof"_a = 6);
  // The capsule layer's closed forms, for tests.
  const auto point3 = [](const Vec& v, const char* what) {
    if (v.shape(0) != 3) throw std::invalid_argument(std::string(what) + " must have 3 values");
    return std::array<double, 3>{v(0), v(1), v(2)};
  };
  m.def(
      "segment_distance",
      [point3](Vec a0, Vec a1, Vec b0, Vec b1) {
        hp::layer::Segs s;
        s.resize(2);
        const auto p0 = point3(a0, "a0"), p1 = point3(a1, "a1");
        const auto q0 = point3(b0, "b0"), q1 = point3(b1, "b1");
        s.set(0, p0.data(), p1.data(), 0.0);
        s.set(1, q0.data(), q1.data(), 0.0);
        return std::sqrt(hp::layer::seg_seg_dist2(s.px[0], s.py[0], s.pz[0], s.dx[0], s.dy[0],
                                                  s.dz[0], s.inv_dd[0], s.px[1], s.py[1], s.pz[1],
                                                  s.dx[1], s.dy[1], s.dz[1], s.inv_dd[1]));
      },
      "a0"_a, "a1"_a, "b0"_a, "b1"_a,
      "Distance (m) between the segments a0-a1 and b0-b1 by the capsule layer's closed form.");
  // One capsule (axis a0-a1, radius) and one box (pose T_world_box, half extents) in the
  // capsule layer's form.
  const auto capsule_box = [point3](Vec a0, Vec a1, double radius, Mat pose, Vec half) {
    if (pose.shape(0) != 4 || pose.shape(1) != 4) throw std::invalid_argument("pose must be 4x4");
    hp::layer::Segs s;
    s.resize(1);
    const auto p0 = point3(a0, "a0"), p1 = point3(a1, "a1"), h = point3(half, "half");
    s.set(0, p0.data(), p1.data(), radius);
    const double c[3] = {pose(0, 3), pose(1, 3), pose(2, 3)};
    const double R[9] = {pose(0, 0), pose(0, 1), pose(0, 2), pose(1, 0), pose(1, 1),
                         pose(1, 2), pose(2, 0), pose(2, 1), pose(2, 2)};
    hp::layer::Boxes b;
    b.push(c, R, h.data());
    return std::make_pair(std::move(s), std::move(b));
  };
  m.def(
      "capsule_box_apart",
      [capsule_box](Vec a0, Vec a1, double radius, Mat pose, Vec half) {
        const auto [s, b] = capsule_box(a0, a1, radius, pose, half);
        unsigned char near = 1;
        hp::layer::boxes_near(s, 0, b, 0, 1, &near);
        return near == 0;
      },
      "a0"_a, "a1"_a, "radius"_a, "pose"_a, "half_extents"_a,
      "True when the capsule layer proves the capsule (axis a0-a1, radius m) apart from the box "
      "(pose T_world_box, half extents m).");
  m.def(
      "capsule_box_overlap",
      [capsule_box](Vec a0, Vec a1, double radius, Mat pose, Vec half) {
        const auto [s, b] = capsule_box(a0, a1, radius, pose, half);
        return hp::layer::overlap_box(s, 0, b, 0);
      },
      "a0"_a, "a1"_a, "radius"_a, "pose"_a, "half_extents"_a,
      "True when the capsule layer proves the capsule (axis a0-a1, radius m) and the box (pose "
      "T_world_box, half extents m) colliding.");
  m.def(
      "capsules_overlap",
      [point3](Vec a0, Vec a1, double ra, Vec b0, Vec b1, double rb) {
        hp::layer::Segs s;
        s.resize(2);
        const auto p0 = point3(a0, "a0"), p1 = point3(a1, "a1");
        const auto q0 = point3(b0, "b0"), q1 = point3(b1, "b1");
        s.set(0, p0.data(), p1.data(), ra);
        s.set(1, q0.data(), q1.data(), rb);
        return hp::layer::overlap(s, 0, s, 1);
      },
      "a0"_a, "a1"_a, "ra"_a, "b0"_a, "b1"_a, "rb"_a,
      "True when the capsule layer proves the two capsules (axes, radii m) colliding.");
  m.def(
      "tree_solid_test",
      [](Mat V, nb::ndarray<const int, nb::ndim<2>, nb::c_contig, nb::device::cpu> F,
         double leaf_radius, int kind, Vec dims, Mat pose, int budget) {
        if (V.shape(1) != 3 || F.shape(1) != 3)
          throw std::invalid_argument("V must be (n, 3) and F (m, 3)");
        if (pose.shape(0) != 4 || pose.shape(1) != 4)
          throw std::invalid_argument("pose must be 4x4");
        if (kind < 0 || kind > 3 || dims.shape(0) != 3)
          throw std::invalid_argument("kind must be 0..3 and dims 3 values");
        std::vector<double> v(V.data(), V.data() + V.size());
        std::vector<int> f(F.data(), F.data() + F.size());
        for (int i : f)
          if (i < 0 || static_cast<size_t>(i) >= V.shape(0))
            throw std::invalid_argument("F indexes a vertex out of range");
        const auto t = hp::layer::build_sphere_tree(v, f, leaf_radius);
        hp::layer::Solid s{};
        s.kind = static_cast<hp::layer::Solid::Kind>(kind);
        s.r = dims(0);
        s.h = dims(1);
        s.hx = dims(0);
        s.hy = dims(1);
        s.hz = dims(2);
        // x_solid = R^T (x - c) for the pose T_mesh_solid = (R, c).
        for (int r = 0; r < 3; ++r) {
          s.t[r] = 0;
          for (int c = 0; c < 3; ++c) {
            s.R[3 * r + c] = pose(c, r);
            s.t[r] -= pose(c, r) * pose(c, 3);
          }
        }
        std::vector<std::uint32_t> stack, doubt;
        const int verdict = hp::layer::tree_solid_doubt(t, s, stack, budget, doubt);
        if (verdict != hp::layer::tree_solid_test(t, s, stack, budget))
          throw std::logic_error("tree_solid_doubt and tree_solid_test disagree");
        return std::make_tuple(verdict, doubt);
      },
      "V"_a, "F"_a, "leaf_radius"_a, "kind"_a, "dims"_a, "pose"_a, "budget"_a = 64,
      "The sphere tree of a mesh against a solid (kind 0 sphere (r), 1 capsule (r, half "
      "length), 2 cylinder (r, half length), 3 box (half sides); pose T_mesh_solid): (0 proven "
      "apart, 1 proven touching, 2 in doubt; the triangles left in doubt, empty when the "
      "budget ran out).");
  m.def(
      "triangles_apart",
      [](Mat P, Mat Q, double margin) {
        if (P.shape(0) != 3 || P.shape(1) != 3 || Q.shape(0) != 3 || Q.shape(1) != 3)
          throw std::invalid_argument("P and Q must be (3, 3): a triangle's vertices (m)");
        return hp::layer::triangles_apart(P.data(), Q.data(), margin);
      },
      "P"_a, "Q"_a, "margin"_a,
      "True when a plane separates triangles P and Q (rows: vertices, m) with margin (m) to "
      "spare.");
  m.def(
      "trees_doubt",
      [](Mat Va, nb::ndarray<const int, nb::ndim<2>, nb::c_contig, nb::device::cpu> Fa, Mat Vb,
         nb::ndarray<const int, nb::ndim<2>, nb::c_contig, nb::device::cpu> Fb, double leaf_radius,
         Mat pose, int budget) {
        if (Va.shape(1) != 3 || Fa.shape(1) != 3 || Vb.shape(1) != 3 || Fb.shape(1) != 3)
          throw std::invalid_argument("V must be (n, 3) and F (m, 3)");
        if (pose.shape(0) != 4 || pose.shape(1) != 4)
          throw std::invalid_argument("pose must be 4x4");
        const auto tree = [&](Mat V, const auto& F) {
          std::vector<double> v(V.data(), V.data() + V.size());
          std::vector<int> f(F.data(), F.data() + F.size());
          for (int i : f)
            if (i < 0 || static_cast<size_t>(i) >= V.shape(0))
              throw std::invalid_argument("F indexes a vertex out of range");
          return hp::layer::build_sphere_tree(v, f, leaf_radius);
        };
        const auto a = tree(Va, Fa), b = tree(Vb, Fb);
        double R[9], t[3];  // x_a = R x_b + t for the pose T_a_b
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) R[3 * r + c] = pose(r, c);
          t[r] = pose(r, 3);
        }
        std::vector<std::uint32_t> stack;
        std::vector<std::pair<std::uint32_t, std::uint32_t>> doubt;
        const int v = hp::layer::trees_doubt(a, b, R, t, stack, budget, doubt);
        return std::make_tuple(v, doubt);
      },
      "Va"_a, "Fa"_a, "Vb"_a, "Fb"_a, "leaf_radius"_a, "pose"_a, "budget"_a = 256,
      "Two meshes' sphere trees (mesh b placed in a's frame by pose T_a_b): (0 proven apart, 1 "
      "proven touching, 2 in doubt; the pairs of triangles left in doubt, empty when the "
      "budget ran out).");
  m.def(
      "sphere_tree_check",
      [](Mat V, nb::ndarray<const int, nb::ndim<2>, nb::c_contig, nb::device::cpu> F,
         double leaf_radius) {
        if (V.shape(1) != 3 || F.shape(1) != 3)
          throw std::invalid_argument("V must be (n, 3) and F (m, 3)");
        std::vector<double> v(V.data(), V.data() + V.size());
        std::vector<int> f(F.data(), F.data() + F.size());
        for (int i : f)
          if (i < 0 || static_cast<size_t>(i) >= V.shape(0))
            throw std::invalid_argument("F indexes a vertex out of range");
        hp::layer::SphereTreeProof proof;
        const auto t = hp::layer::build_sphere_tree(v, f, leaf_radius, &proof);
        const auto [excess, gap] = hp::layer::sphere_tree_excess(t, proof, v, f);
        return std::make_tuple(t.size(), t.n_leaves(), t.leaf_radius, proof.piece_tri.size(),
                               excess, gap);
      },
      "V"_a, "F"_a, "leaf_radius"_a,
      "Build the sphere tree of a mesh and check its containment: (nodes, leaves, leaf radius "
      "used, pieces, largest excess of a piece vertex over its leaf's or an ancestor's radius "
      "(m; <= 0: contained), largest relative area gap between a triangle and its pieces).");
  m.def("set_sphere_tree_cache_dir", &hp::layer::set_tree_cache_dir, "path"_a,
        "Folder of the sphere trees' disk cache (\"\": off). A valid file is used instead of a "
        "build; a new build is written there (src/cpp/tree_cache.hpp).");
  m.def("sphere_tree_cache_dir", &hp::layer::tree_cache_dir);
  m.def("clear_sphere_tree_memory", &hp::clear_sphere_tree_memory,
        "Forget the trees built or loaded in this process (the disk cache stays).");
  m.def(
      "triangles_cross",
      [](Mat p, Mat q) {
        if (p.shape(0) != 3 || p.shape(1) != 3 || q.shape(0) != 3 || q.shape(1) != 3)
          throw std::invalid_argument("p and q must be (3, 3) vertex rows");
        return hp::layer::triangles_cross(p.data(), q.data());
      },
      "p"_a, "q"_a,
      "True when the sphere trees' crossing test proves the triangles p and q (vertex rows) "
      "intersect: an edge of one through the other's interior by more than 1 nm.");
  m.def("set_ompl_log_level", &hp::set_ompl_log_level, "level"_a);
  m.def("ompl_version", &hp::ompl_version);
}
