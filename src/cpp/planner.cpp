// OMPL planning (Debian libompl 1.5, Boost 1.74 headers). Never include Pinocchio or Coal here.
#include <atomic>
#include "planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/OptimizationObjective.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/objectives/MaximizeMinClearanceObjective.h>
#include <ompl/base/objectives/MechanicalWorkOptimizationObjective.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateProjections.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/config.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/est/BiEST.h>
#include <ompl/geometric/planners/est/EST.h>
#include <ompl/geometric/planners/fmt/BFMT.h>
#include <ompl/geometric/planners/fmt/FMT.h>
#include <ompl/geometric/planners/informedtrees/ABITstar.h>
#include <ompl/geometric/planners/informedtrees/AITstar.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/kpiece/BKPIECE1.h>
#include <ompl/geometric/planners/kpiece/KPIECE1.h>
#include <ompl/geometric/planners/kpiece/LBKPIECE1.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/LazyPRMstar.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/BiTRRT.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/LBTRRT.h>
#include <ompl/geometric/planners/rrt/LazyRRT.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/geometric/planners/rrt/TRRT.h>
#include <ompl/geometric/planners/sbl/SBL.h>
#include <ompl/geometric/planners/stride/STRIDE.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace hp {

namespace {

// ---------------------------------------------------------------------------------------------
// Seeding. ompl::RNG::setSeed() is process-global and only effective before the first RNG is
// created (later calls just log an error), so it cannot give one repeatable run per seed, nor
// independent seeds in two planning threads. Instead every RNG that decides the outcome of a
// query gets a local seed derived from the query's seed: the state samplers (through the space's
// sampler allocator), the planner's own `rng_` (goal bias, T-RRT transition test; reached by
// deriving from the planner class) and the path simplifier's `rng_`.

std::uint32_t mix(std::uint32_t seed, std::uint32_t k) {
  // splitmix32-style mixing; never returns 0 (OMPL treats seed 0 as "unset" in places).
  std::uint64_t z = (static_cast<std::uint64_t>(seed) << 32) + k + 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  const auto r = static_cast<std::uint32_t>(z);
  return r == 0 ? 1u : r;
}

struct SeedSource {
  bool seeded = false;
  std::uint32_t seed = 0;
  std::uint32_t counter = 0;
  std::uint32_t next() { return mix(seed, ++counter); }
};

class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t s) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(s);
  }
};

template <class P>
class Seeded : public P {
 public:
  using P::P;
  void seed_rng(std::uint32_t s) {
    // clang-format 14 reads this requires-expression as a multiplication.
    // clang-format off
    if constexpr (requires(Seeded& x) { x.rng_.setLocalSeed(1u); }) this->rng_.setLocalSeed(s);
    // clang-format on
  }
};

class SeededSimplifier : public og::PathSimplifier {
 public:
  using og::PathSimplifier::PathSimplifier;
  void seed_rng(std::uint32_t s) { rng_.setLocalSeed(s); }

  /// Partial shortcuts (Geraerts & Overmars, "Creating high-quality paths for motion
  /// planning", IJRR 2007): a shortcut in one joint only. Two random points of the path and one
  /// random joint are drawn; between the points that joint moves linearly (in path length)
  /// while the others keep their motion. It is kept when the path gets shorter and the moved
  /// vertices and every new motion are valid. OMPL's shortcuts move all joints at once, so they
  /// cannot remove one joint's needless swing while another joint still has to go around an
  /// obstacle; these can. Ends after `max_steps` attempts, `max_empty` failed ones in a row, or
  /// when `stop()` says so. Returns whether the path changed.
  bool partialShortcutPath(og::PathGeometric& path, unsigned max_steps, unsigned max_empty,
                           const std::function<bool()>& stop) {
    const unsigned dof = si_->getStateDimension();
    const auto values = [](ob::State* q) {
      return q->as<ob::RealVectorStateSpace::StateType>()->values;
    };
    bool changed = false;
    unsigned empty = 0;
    for (unsigned step = 0; step < max_steps && empty < max_empty && !stop(); ++step) {
      std::vector<ob::State*>& st = path.getStates();
      const std::size_t n = st.size();
      if (n < 3) break;
      std::vector<double> cum(n, 0.0);  // path length up to each vertex
      for (std::size_t k = 1; k < n; ++k) cum[k] = cum[k - 1] + si_->distance(st[k - 1], st[k]);
      double t1 = rng_.uniformReal(0.0, cum.back()), t2 = rng_.uniformReal(0.0, cum.back());
      if (t1 > t2) std::swap(t1, t2);
      const auto j = static_cast<unsigned>(rng_.uniformInt(0, static_cast<int>(dof) - 1));
      const auto segment_at = [&](double t) {
        const auto above = std::upper_bound(cum.begin(), cum.end(), t);
        return std::min<std::size_t>(static_cast<std::size_t>(above - cum.begin()) - 1, n - 2);
      };
      const std::size_t i1 = segment_at(t1), i2 = segment_at(t2);
      ++empty;
      if (i1 == i2) continue;
      const auto point_at = [&](std::size_t i, double t) {
        ob::State* q = si_->allocState();
        const double len = cum[i + 1] - cum[i];
        si_->getStateSpace()->interpolate(st[i], st[i + 1], len > 0 ? (t - cum[i]) / len : 0.0, q);
        return q;
      };
      // The new stretch: the point at t1, vertices i1+1..i2 with joint j re-timed, the point at t2.
      std::vector<ob::State*> fresh{point_at(i1, t1)};
      for (std::size_t k = i1 + 1; k <= i2; ++k) fresh.push_back(si_->cloneState(st[k]));
      fresh.push_back(point_at(i2, t2));
      const double a = values(fresh.front())[j], b = values(fresh.back())[j];
      double old_len = 0.0, travel = 0.0;
      for (std::size_t k = 1; k < fresh.size(); ++k) {
        old_len += si_->distance(fresh[k - 1], fresh[k]);
        travel += std::abs(values(fresh[k])[j] - values(fresh[k - 1])[j]);
      }
      bool keep = travel - std::abs(b - a) > 1e-9;  // joint j does not move monotonically here
      if (keep) {
        for (std::size_t k = 1; k + 1 < fresh.size(); ++k)
          values(fresh[k])[j] = a + (cum[i1 + k] - t1) / (t2 - t1) * (b - a);
        double new_len = 0.0;
        for (std::size_t k = 1; k < fresh.size(); ++k)
          new_len += si_->distance(fresh[k - 1], fresh[k]);
        keep = new_len < old_len;
        for (std::size_t k = 1; k + 1 < fresh.size() && keep; ++k) keep = si_->isValid(fresh[k]);
        for (std::size_t k = 1; k < fresh.size() && keep; ++k)
          keep = si_->checkMotion(fresh[k - 1], fresh[k]);
      }
      if (!keep) {
        for (ob::State* q : fresh) si_->freeState(q);
        continue;
      }
      for (std::size_t k = i1 + 1; k <= i2; ++k) si_->freeState(st[k]);
      const auto first = st.begin() + static_cast<std::ptrdiff_t>(i1 + 1);
      const auto gap = st.erase(first, first + static_cast<std::ptrdiff_t>(i2 - i1));
      st.insert(gap, fresh.begin(), fresh.end());
      changed = true;
      empty = 0;
    }
    return changed;
  }
};

// ---------------------------------------------------------------------------------------------
// Validity and motion checking.

class ValidityChecker : public ob::StateValidityChecker {
 public:
  ValidityChecker(const ob::SpaceInformationPtr& si, GroupChecker& c, unsigned dof)
      : ob::StateValidityChecker(si), c_(c), dof_(dof) {
    specs_.clearanceComputationType = ob::StateValidityCheckerSpecs::APPROXIMATE;
  }
  bool isValid(const ob::State* s) const override {
    calls_.fetch_add(1, std::memory_order_relaxed);
    const auto t0 =
        timing_ ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point();
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    const bool ok = si_->satisfiesBounds(s) && c_.valid(v);
    if (timing_) add(check_ns_, t0);
    return ok;
  }
  /// isValid() calls so far (atomic: PRM checks from two threads).
  std::uint64_t calls() const { return calls_.load(std::memory_order_relaxed); }
  double clearance(const ob::State* s) const override {
    const auto t0 =
        timing_ ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point();
    const double d = c_.clearance(s->as<ob::RealVectorStateSpace::StateType>()->values);
    if (timing_) add(clear_ns_, t0);
    return d;
  }
  /// Time validity and clearance calls from now on (a steady-clock pair per call).
  void set_timing(bool on) { timing_ = on; }
  double check_s() const { return 1e-9 * static_cast<double>(check_ns_.load()); }
  double clearance_s() const { return 1e-9 * static_cast<double>(clear_ns_.load()); }

 private:
  static void add(std::atomic<std::int64_t>& acc, std::chrono::steady_clock::time_point t0) {
    acc.fetch_add(
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0)
            .count(),
        std::memory_order_relaxed);
  }
  GroupChecker& c_;
  unsigned dof_;
  bool timing_ = false;
  mutable std::atomic<std::uint64_t> calls_{0};
  mutable std::atomic<std::int64_t> check_ns_{0}, clear_ns_{0};
};

/// Checks a straight joint-space motion at states spaced at most `step` rad apart on every
/// joint (infinity norm), in bisection order so that collisions are found early.
class StepMotionValidator : public ob::MotionValidator {
 public:
  StepMotionValidator(const ob::SpaceInformationPtr& si, double step)
      : ob::MotionValidator(si), step_(step), dof_(si->getStateDimension()) {}

  unsigned segments(const ob::State* a, const ob::State* b) const {
    const auto* va = a->as<ob::RealVectorStateSpace::StateType>()->values;
    const auto* vb = b->as<ob::RealVectorStateSpace::StateType>()->values;
    double m = 0;
    for (unsigned i = 0; i < dof_; ++i) m = std::max(m, std::fabs(vb[i] - va[i]));
    return std::max(1u, static_cast<unsigned>(std::ceil(m / step_)));
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    if (!si_->isValid(s2)) {
      ++invalid_;
      return false;
    }
    const unsigned n = segments(s1, s2);
    if (n > 1) {
      ob::State* t = si_->allocState();
      // Bisection order over the interior points 1..n-1.
      std::vector<std::pair<unsigned, unsigned>> q{{1, n - 1}};
      bool ok = true;
      for (size_t h = 0; h < q.size() && ok; ++h) {
        const auto [lo, hi] = q[h];
        if (lo > hi) continue;
        const unsigned mid = (lo + hi) / 2;
        si_->getStateSpace()->interpolate(s1, s2, static_cast<double>(mid) / n, t);
        if (!si_->isValid(t)) ok = false;
        if (mid > lo) q.emplace_back(lo, mid - 1);
        if (mid < hi) q.emplace_back(mid + 1, hi);
      }
      si_->freeState(t);
      if (!ok) {
        ++invalid_;
        return false;
      }
    }
    ++valid_;
    return true;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const unsigned n = segments(s1, s2);
    ob::State* t = si_->allocState();
    for (unsigned j = 1; j <= n; ++j) {
      si_->getStateSpace()->interpolate(s1, s2, static_cast<double>(j) / n, t);
      if (!si_->isValid(t)) {
        const double f = static_cast<double>(j - 1) / n;
        if (last_valid.first != nullptr)
          si_->getStateSpace()->interpolate(s1, s2, f, last_valid.first);
        last_valid.second = f;
        si_->freeState(t);
        ++invalid_;
        return false;
      }
    }
    si_->freeState(t);
    ++valid_;
    return true;
  }

 private:
  double step_;
  unsigned dof_;
};

/// T-RRT style objective: mechanical work over a state cost that rises as clearance falls.
/// c(q) = weight * max(0, 1 - d(q) / d_safe), d = distance to the nearest scene obstacle (m).
/// Motion cost = max(0, c(q2) - c(q1)) + path_length_weight * |q2 - q1|.
class ClearanceWorkObjective : public ob::MechanicalWorkOptimizationObjective {
 public:
  ClearanceWorkObjective(const ob::SpaceInformationPtr& si, double d_safe, double weight, double lw)
      : ob::MechanicalWorkOptimizationObjective(si, lw), d_safe_(d_safe), weight_(weight) {
    description_ = "clearance mechanical work";
  }
  ob::Cost stateCost(const ob::State* s) const override {
    // T-RRT asks for the cost of the same states several times (child cost, then the motion
    // cost from its parent); clearance queries dominate its run time, so memoise by value.
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    std::string key(reinterpret_cast<const char*>(v), sizeof(double) * dof_);
    auto it = cache_.find(key);
    if (it != cache_.end()) return ob::Cost(it->second);
    const double d = si_->getStateValidityChecker()->clearance(s);
    const double c = weight_ * std::max(0.0, 1.0 - d / d_safe_);
    if (cache_.size() > 200000) cache_.clear();
    cache_.emplace(std::move(key), c);
    return ob::Cost(c);
  }

 private:
  double d_safe_, weight_;
  unsigned dof_ = si_->getStateDimension();
  mutable std::unordered_map<std::string, double> cache_;
};

// ---------------------------------------------------------------------------------------------
// Planner registry.

using Factory = std::function<ob::PlannerPtr(const ob::SpaceInformationPtr&, SeedSource&)>;

template <class P>
Factory make() {
  return [](const ob::SpaceInformationPtr& si, SeedSource& seeds) -> ob::PlannerPtr {
    auto p = std::make_shared<Seeded<P>>(si);
    if (seeds.seeded) p->seed_rng(seeds.next());
    return p;
  };
}

const std::map<std::string, Factory>& registry() {
  static const std::map<std::string, Factory> r = {
      {"ABITstar", make<og::ABITstar>()},
      {"AITstar", make<og::AITstar>()},
      {"BFMT", make<og::BFMT>()},
      {"BiEST", make<og::BiEST>()},
      {"BiTRRT", make<og::BiTRRT>()},
      {"BITstar", make<og::BITstar>()},
      {"BKPIECE1", make<og::BKPIECE1>()},
      {"EST", make<og::EST>()},
      {"FMT", make<og::FMT>()},
      {"InformedRRTstar", make<og::InformedRRTstar>()},
      {"KPIECE1", make<og::KPIECE1>()},
      {"LazyPRM", make<og::LazyPRM>()},
      {"LazyPRMstar", make<og::LazyPRMstar>()},
      {"LazyRRT", make<og::LazyRRT>()},
      {"LBKPIECE1", make<og::LBKPIECE1>()},
      {"LBTRRT", make<og::LBTRRT>()},
      {"PRM", make<og::PRM>()},
      {"PRMstar", make<og::PRMstar>()},
      {"RRT", make<og::RRT>()},
      {"RRTConnect", make<og::RRTConnect>()},
      {"RRTstar", make<og::RRTstar>()},
      {"SBL", make<og::SBL>()},
      {"STRIDE", make<og::STRIDE>()},
      {"TRRT", make<og::TRRT>()},
  };
  return r;
}

const Factory& factory(const std::string& name) {
  const auto& r = registry();
  auto it = r.find(name);
  if (it == r.end()) {
    std::string valid;
    for (const auto& kv : r) valid += (valid.empty() ? "" : ", ") + kv.first;
    throw std::invalid_argument("unknown planner '" + name + "'; valid planners: " + valid);
  }
  return it->second;
}

struct Setup {
  std::shared_ptr<ob::RealVectorStateSpace> space;
  ob::SpaceInformationPtr si;
};

Setup make_space(const std::vector<double>& lo, const std::vector<double>& hi, SeedSource* seeds) {
  const unsigned dof = static_cast<unsigned>(lo.size());
  Setup s;
  s.space = std::make_shared<ob::RealVectorStateSpace>(dof);
  ob::RealVectorBounds b(dof);
  for (unsigned i = 0; i < dof; ++i) {
    b.setLow(i, lo[i]);
    b.setHigh(i, hi[i]);
  }
  s.space->setBounds(b);
  // The projection of KPIECE/SBL/STRIDE-type planners: the first (up to) 3 joints, cells of a
  // 20th of each joint's range (OMPL's own default for this projection), set explicitly. Set cell
  // sizes make it user-configured, so StateSpace::setup() keeps it; otherwise setup() replaces it
  // with OMPL's default: for more than 2 joints a random linear projection drawn from an unseeded
  // RNG (a seeded KPIECE1 run did not repeat), for 1-2 joints OMPL 1.5's identity projection,
  // whose project() aborts the process (it copies a size in bytes as a size in values).
  std::vector<unsigned> comps;
  std::vector<double> cells;
  for (unsigned i = 0; i < std::min(3u, dof); ++i) {
    comps.push_back(i);
    cells.push_back((hi[i] - lo[i]) / 20.0);
  }
  auto projection =
      std::make_shared<ob::RealVectorOrthogonalProjectionEvaluator>(s.space.get(), comps);
  projection->setCellSizes(cells);
  s.space->registerDefaultProjection(projection);
  // OMPL's random projection drew one sampler from the space to infer its cells: draw its seed
  // still, so that a seed gives the paths it gave before this projection was kept.
  if (seeds != nullptr && seeds->seeded && dof > 2) seeds->next();
  if (seeds != nullptr && seeds->seeded)
    s.space->setStateSamplerAllocator([seeds](const ob::StateSpace* sp) -> ob::StateSamplerPtr {
      return std::make_shared<SeededSampler>(sp, seeds->next());
    });
  s.si = std::make_shared<ob::SpaceInformation>(s.space);
  return s;
}

const char* status_name(ob::PlannerStatus::StatusType t) {
  switch (t) {
    case ob::PlannerStatus::UNKNOWN: return "UNKNOWN";
    case ob::PlannerStatus::INVALID_START: return "INVALID_START";
    case ob::PlannerStatus::INVALID_GOAL: return "INVALID_GOAL";
    case ob::PlannerStatus::UNRECOGNIZED_GOAL_TYPE: return "UNRECOGNIZED_GOAL_TYPE";
    case ob::PlannerStatus::TIMEOUT: return "TIMEOUT";
    case ob::PlannerStatus::APPROXIMATE_SOLUTION: return "APPROXIMATE_SOLUTION";
    case ob::PlannerStatus::EXACT_SOLUTION: return "EXACT_SOLUTION";
    case ob::PlannerStatus::CRASH: return "CRASH";
    case ob::PlannerStatus::ABORT: return "ABORT";
    default: return "UNKNOWN";
  }
}

void set_params(ob::Planner& p, const std::map<std::string, std::string>& params) {
  for (const auto& kv : params) {
    if (!p.params().hasParam(kv.first)) {
      std::vector<std::string> names;
      p.params().getParamNames(names);
      std::string valid;
      for (const auto& n : names) valid += (valid.empty() ? "" : ", ") + n;
      throw std::invalid_argument("unknown parameter '" + kv.first + "' for planner " +
                                  p.getName() + "; valid parameters: " + valid);
    }
    if (!p.params().setParam(kv.first, kv.second))
      throw std::invalid_argument("planner " + p.getName() + " rejected value '" + kv.second +
                                  "' for parameter '" + kv.first + "'");
  }
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void check_spec(const PlanSpec& spec) {
  const PlanSettings& o = spec.settings;
  const std::size_t dof = spec.lower.size();
  if (spec.upper.size() != dof || spec.start.size() != dof || spec.goal.size() != dof || dof == 0)
    throw std::invalid_argument("bounds, start and goal must have the same (non-zero) length");
  if (!(o.motion_step_rad > 0)) throw std::invalid_argument("motion_step_rad must be > 0");
  if (!(o.validation_step_rad > 0)) throw std::invalid_argument("validation_step_rad must be > 0");
  if (!(o.time_limit_s > 0)) throw std::invalid_argument("time_limit_s must be > 0");
  if (!(o.clearance_safe_m > 0)) throw std::invalid_argument("clearance_safe_m must be > 0");
  if (o.simplify_rounds < 1) throw std::invalid_argument("simplify_rounds must be >= 1");
  if (o.shortcut_attempts < 1) throw std::invalid_argument("shortcut_attempts must be >= 1");
  if (!(o.shortcut_range_ratio > 0 && o.shortcut_range_ratio <= 1))
    throw std::invalid_argument("shortcut_range_ratio must be in (0, 1]");
}

/// The optimisation objective named by the settings ("default": T-RRT's clearance cost for
/// TRRT/BiTRRT, path length for the rest); `name` receives the resolved name.
ob::OptimizationObjectivePtr make_objective(const ob::SpaceInformationPtr& si,
                                            const PlanSettings& o, std::string& name) {
  name = o.objective;
  if (name == "default")
    name = (o.planner == "TRRT" || o.planner == "BiTRRT") ? "clearance" : "path_length";
  if (name == "clearance")
    return std::make_shared<ClearanceWorkObjective>(si, o.clearance_safe_m, o.clearance_weight,
                                                    o.path_length_weight);
  if (name == "path_length") return std::make_shared<ob::PathLengthOptimizationObjective>(si);
  if (name == "max_min_clearance") return std::make_shared<ob::MaximizeMinClearanceObjective>(si);
  throw std::invalid_argument("unknown objective '" + o.objective +
                              "'; valid: default, path_length, clearance, max_min_clearance");
}

/// The time limit, or-ed with the budget of validity checks when there is one.
ob::PlannerTerminationCondition termination(const PlanSettings& o,
                                            const std::shared_ptr<ValidityChecker>& validity) {
  ob::PlannerTerminationCondition ptc = ob::timedPlannerTerminationCondition(o.time_limit_s);
  if (o.max_checks == 0) return ptc;
  // A budget of checks ends a seeded run at the same point on any machine, at any load
  // (single-threaded planners; the time limit stays as a safety net).
  const std::uint64_t budget = validity->calls() + o.max_checks;
  return ob::plannerOrTerminationCondition(ptc, ob::PlannerTerminationCondition([validity, budget] {
                                             return validity->calls() >= budget;
                                           }));
}

/// Simplifies `p` (an exact solution) in place with a fixed, seeded sequence of steps and keeps
/// the result only where it passes its own check at the validation step; the time budget counts
/// from `t1`; notes go to `message`.
void simplify_checked(og::PathGeometric& p, const PlanSettings& o,
                      const ob::SpaceInformationPtr& si, const ob::ProblemDefinitionPtr& pdef,
                      const ob::OptimizationObjectivePtr& obj, const ob::State* goal,
                      std::uint32_t seed, Clock::time_point t1, std::string& message) {
  const og::PathGeometric raw(p);
  // A fixed sequence of OMPL's simplification steps (not simplify(ptc), whose result
  // depends on the wall clock): repeatable for a seed. The budget is checked between steps.
  // Rounds of random shortcuts then vertex reduction, as OMPL's simplify() loops them.
  // No smoothBSpline: every B-spline pass doubles the vertex count, and a rest-to-rest
  // timing of the validated polyline stops at each vertex (see docs/tuning.md).
  const auto over = [&] { return seconds_since(t1) > o.simplify_time_limit_s; };
  const unsigned empty = std::max(1u, o.shortcut_attempts / 4);
  const auto simplified = [&](int rounds) {
    SeededSimplifier simp(si, pdef->getGoal(), obj);
    simp.seed_rng(seed);
    og::PathGeometric q(raw);
    simp.reduceVertices(q);
    if (!over()) simp.collapseCloseVertices(q);
    for (int r = 0; r < rounds && !over(); ++r) {
      const double before = q.length();
      simp.shortcutPath(q, o.shortcut_attempts, empty, o.shortcut_range_ratio);
      if (o.partial_shortcut_attempts > 0 && !over())
        simp.partialShortcutPath(q, o.partial_shortcut_attempts,
                                 std::max(1u, o.partial_shortcut_attempts / 2), over);
      if (!over()) simp.reduceVertices(q);
      if (r > 0 && q.length() > before * 0.999) break;  // a further round gained < 0.1 %
    }
    return q;
  };
  // Every step applies only motions it checked, but a shortcut keeps pieces of old
  // segments whose sampled states differ from the ones the planner checked, so a piece
  // can fail the check its whole segment passed. A result that fails its own check (or
  // stopped reaching the goal) is redone with one round fewer — the same random draws, so
  // the same path as that many rounds — down to none, then the planner's path is kept.
  // The check is made at the validation step: the model is conservative, so a path that
  // passes it at the very states the exact validation will sample passes that too.
  const StepMotionValidator fine(si, o.validation_step_rad);
  const auto self_check = [&](og::PathGeometric& path) {
    const auto& st = path.getStates();
    if (!si->isValid(st.front())) return false;
    for (std::size_t k = 0; k + 1 < st.size(); ++k)
      if (!fine.checkMotion(st[k], st[k + 1])) return false;
    return si->distance(st.back(), goal) < 1e-9;
  };
  bool done = false;
  for (int rounds = o.simplify_rounds; rounds >= 0 && !done; --rounds) {
    p = simplified(rounds);
    done = self_check(p);
    if (!done)
      message += "simplification with " + std::to_string(rounds) +
                 " shortcut rounds failed its own check; ";
  }
  if (!done) {
    p = raw;
    message += "simplification discarded; ";
  }
}

}  // namespace

PlanOutcome plan_group(const PlanSpec& spec, GroupChecker& checker) {
  check_spec(spec);
  const PlanSettings& o = spec.settings;
  const unsigned dof = static_cast<unsigned>(spec.lower.size());
  const Factory& fac = factory(o.planner);

  SeedSource seeds{o.seed.has_value(), o.seed.value_or(0), 0};
  Setup s = make_space(spec.lower, spec.upper, &seeds);
  auto validity = std::make_shared<ValidityChecker>(s.si, checker, dof);
  s.si->setStateValidityChecker(validity);
  s.si->setMotionValidator(std::make_shared<StepMotionValidator>(s.si, o.motion_step_rad));
  s.si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(s.si);
  ob::ScopedState<> start(s.space), goal(s.space);
  for (unsigned i = 0; i < dof; ++i) {
    start[i] = spec.start[i];
    goal[i] = spec.goal[i];
  }
  pdef->setStartAndGoalStates(start, goal);
  PlanOutcome out;
  out.dof = static_cast<int>(dof);
  const ob::OptimizationObjectivePtr obj = make_objective(s.si, o, out.objective);
  pdef->setOptimizationObjective(obj);

  ob::PlannerPtr planner = fac(s.si, seeds);
  set_params(*planner, o.params);
  planner->setProblemDefinition(pdef);
  planner->setup();

  validity->set_timing(o.time_checker);
  const std::uint64_t calls0 = validity->calls();
  const auto t0 = Clock::now();
  ob::PlannerStatus st = planner->solve(termination(o, validity));
  out.planning_time_s = seconds_since(t0);
  validity->set_timing(false);
  out.solve_checks = validity->calls() - calls0;
  out.solve_check_time_s = validity->check_s();
  out.solve_clearance_time_s = validity->clearance_s();
  out.status = static_cast<int>(st.operator ob::PlannerStatus::StatusType());
  out.status_name = status_name(st);
  if (!pdef->hasSolution()) {
    out.cost = std::numeric_limits<double>::infinity();
    return out;
  }
  og::PathGeometric p(*std::static_pointer_cast<og::PathGeometric>(pdef->getSolutionPath()));
  if (o.simplify && st == ob::PlannerStatus::EXACT_SOLUTION && p.getStateCount() > 2) {
    const auto t1 = Clock::now();
    const std::uint32_t simp_seed =
        seeds.seeded
            ? seeds.next()
            : mix(0x5eed, static_cast<std::uint32_t>(Clock::now().time_since_epoch().count()));
    simplify_checked(p, o, s.si, pdef, obj, goal.get(), simp_seed, t1, out.message);
    out.simplify_time_s = seconds_since(t1);
  }
  out.n_states = static_cast<int>(p.getStateCount());
  out.path.resize(static_cast<size_t>(out.n_states) * dof);
  for (int k = 0; k < out.n_states; ++k) {
    const auto* v = p.getState(k)->as<ob::RealVectorStateSpace::StateType>()->values;
    std::copy(v, v + dof, out.path.begin() + static_cast<std::ptrdiff_t>(k) * dof);
  }
  out.cost = p.cost(obj).value();
  return out;
}

std::vector<std::string> planner_names() {
  std::vector<std::string> out;
  for (const auto& kv : registry()) out.push_back(kv.first);
  return out;
}

std::vector<ParamInfo> planner_params(const std::string& name, int dof) {
  if (dof <= 0) throw std::invalid_argument("dof must be > 0");
  std::vector<double> lo(dof, -M_PI), hi(dof, M_PI);
  Setup s = make_space(lo, hi, nullptr);
  SeedSource none;
  ob::PlannerPtr p = factory(name)(s.si, none);
  std::vector<ParamInfo> out;
  for (const auto& kv : p->params().getParams())
    out.push_back({kv.first, kv.second->getValue(), kv.second->getRangeSuggestion()});
  return out;
}

void set_ompl_log_level(int level) {
  ompl::msg::setLogLevel(static_cast<ompl::msg::LogLevel>(std::clamp(level, 0, 4)));
}

std::string ompl_version() {
  return std::to_string(OMPL_MAJOR_VERSION) + "." + std::to_string(OMPL_MINOR_VERSION) + "." +
         std::to_string(OMPL_PATCH_VERSION);
}

}  // namespace hp
