// hp::Checker over CheckerState: validity, clearance and collision reports of full
// configurations. Compiled against the cmeel (pip) Boost; never include OMPL here.
#include "checker_state.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hp {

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
    for (pinocchio::JointIndex j = 0; j < model.joints.size(); ++j) {  // 0: the world, still
      char m = 0;
      for (auto k : model.supports[j]) m |= planned[k];
      s->joint_moving[j] = m;
    }
    // An object moves with its joint.
    for (size_t i = 0; i < s->robot.size(); ++i)
      s->moving[i] = s->joint_moving[s->gs->objs[i].joint];
    s->placed_still = false;
    s->split_pairs();
  }
}
GeomModel Checker::model() const { return model_; }

void Checker::set_shortcuts(bool on) {
  for (CheckerState* s : {st_.get(), exact_.get()})
    if (s != nullptr) s->shortcuts = on;
}

void Checker::set_ordering(bool on) {
  for (CheckerState* s : {st_.get(), exact_.get()})
    if (s != nullptr) s->ordering = on;
}

void Checker::set_prefilter(bool on) {
  for (CheckerState* s : {st_.get(), exact_.get()})
    if (s != nullptr) s->prefilter = on;
}

void Checker::set_compiled_kinematics(bool on) {
  for (CheckerState* s : {st_.get(), exact_.get()})
    if (s != nullptr) s->compiled_kinematics = on;
}

void Checker::set_sphere_trees(bool on) {
  for (CheckerState* s : {st_.get(), exact_.get()})
    if (s != nullptr) s->aux_spheres = on;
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

std::optional<Contact> Checker::first_collision(const double* q) {
  auto& s = exact_ ? *exact_ : *st_;
  // The fixed order, so that the reported pair does not depend on earlier checks.
  const bool ordering = s.ordering;
  s.ordering = false;
  const bool hit = s.in_collision(q);
  s.ordering = ordering;
  if (!hit) return std::nullopt;
  const auto& a = s.gs->objs[s.hit_a];
  Contact c;
  c.link = s.w->links[a.link];
  c.object = a.name;
  if (s.hit_b >= kSceneTag) {
    c.with_scene = true;
    c.other = c.other_object = s.scene->names[s.hit_b - kSceneTag];
  } else {
    const auto& b = s.gs->objs[s.hit_b];
    c.other = s.w->links[b.link];
    c.other_object = b.name;
  }
  return c;
}

std::vector<NamePair> Checker::colliding_link_pairs(const double* q,
                                                    const std::vector<NamePair>& only) {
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
