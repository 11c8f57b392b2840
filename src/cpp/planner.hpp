// OMPL planning over a joint group, exposed through plain C++ types only (no OMPL, Boost or
// Pinocchio headers), so that bindings and the collision world never see Debian's Boost.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace hp {

/// Validity and clearance of a joint-group configuration (dof values, rad).
struct GroupChecker {
  virtual ~GroupChecker() = default;
  virtual bool valid(const double* q_group) = 0;
  /// Distance (m) to the nearest scene obstacle, capped at the objective's safety distance.
  virtual double clearance(const double* q_group) = 0;
};

/// Settings of one planning query: the one place their defaults are defined (the Python
/// PlanOptions reads them from here). Bound to Python as harvest_plan._core.PlanSettings.
struct PlanSettings {
  std::string planner = "TRRT";
  std::map<std::string, std::string> params;  // OMPL ParamSet name -> value (applied in order)
  double time_limit_s = 1.0;
  // Deterministic budget: stop solve() after this many state-validity checks (0: none).
  std::uint64_t max_checks = 0;
  std::optional<std::uint32_t> seed;  // none: unseeded (OMPL's own random seeds)
  bool simplify = true;
  double simplify_time_limit_s = 1.0;  // safety budget of simplification, checked between steps
  int simplify_rounds = 3;             // shortcut + reduce-vertices rounds (a further round
                                       // runs only while the last one gained >= 0.1 %)
  unsigned shortcut_attempts = 20;     // shortcutPath maxSteps per round (maxEmptySteps = 1/4)
  double shortcut_range_ratio = 0.5;   // shortcutPath rangeRatio (fraction of the path length)
  unsigned partial_shortcut_attempts = 20;  // one-joint shortcuts per round (0: none)
  double motion_step_rad = 0.02;            // max joint change between checked states of a motion
  double validation_step_rad = 0.01;        // step of the simplified path's self-check (> 0)
  std::string objective = "default";        // default | path_length | clearance | max_min_clearance
  double clearance_safe_m = 0.05;           // clearance objective: cost is 0 beyond this distance
  double clearance_weight = 1.0;            // clearance objective: cost at contact
  double path_length_weight = 1e-5;  // clearance objective: weight of joint-space length (per rad)
  std::string collision = "fast";    // checker model: fast | hybrid | exact (read by the bindings)
  std::string pair_method;           // brute | broad | culled; empty: the model's default
  bool pair_ordering = true;         // learned pairs first (false: the fixed order; same verdicts)
  bool capsule_prefilter = true;     // fast model: the capsule layer first (same verdicts)
  bool sphere_trees = true;  // mesh pairs tried on the meshes' sphere trees first (same verdicts)
  bool compiled_kinematics = true;  // forward kinematics compiled per robot (false: Pinocchio's)
  bool time_checker = false;  // time every validity and clearance call of solve() (steady clock)
};

/// One query of a joint group: bounds and end states (rad) plus its settings.
struct PlanSpec {
  std::vector<double> lower, upper;  // joint bounds, rad
  std::vector<double> start, goal;   // rad
  PlanSettings settings;
};

struct PlanOutcome {
  int status = 0;  // ompl::base::PlannerStatus::StatusType value
  std::string status_name;
  std::vector<double> path;  // n * dof, row-major
  int n_states = 0, dof = 0;
  double planning_time_s = 0, simplify_time_s = 0, cost = 0;
  std::string objective;
  std::string message;
  std::uint64_t n_checks = 0;  // state-validity checks while planning and simplifying
  // solve() alone: validity calls, and (time_checker) the seconds spent in them and in
  // clearance calls; planning_time_s minus both is the planner's own work.
  std::uint64_t solve_checks = 0;
  double solve_check_time_s = 0, solve_clearance_time_s = 0;
};

struct ParamInfo {
  std::string name, value, range;
};

PlanOutcome plan_group(const PlanSpec& spec, GroupChecker& checker);
std::vector<std::string> planner_names();
/// Parameters a planner declares through OMPL's ParamSet, with their default values for a
/// space of `dof` joints bounded by [-pi, pi] (values that setup() derives read as 0).
std::vector<ParamInfo> planner_params(const std::string& planner, int dof);
void set_ompl_log_level(int level);  // 0 debug, 1 info, 2 warn, 3 error, 4 none
std::string ompl_version();

}  // namespace hp
