// The compiled forward kinematics (chain_kinematics.hpp).
#include "chain_kinematics.hpp"

#include <pinocchio/math/sincos.hpp>
#include <pinocchio/multibody/joint/joint-generic.hpp>

#include <string>

namespace hp {
namespace {

/// Pinocchio's liMi of a revolute joint about `axis`: placement * its joint transform.
template <int axis>
pinocchio::SE3 revolute(const pinocchio::SE3& placement, double q) {
  double sa, ca;
  pinocchio::SINCOS(q, &sa, &ca);
  return placement * pinocchio::TransformRevoluteTpl<double, 0, axis>(sa, ca);
}

/// Pinocchio's liMi of a prismatic joint along `axis`.
template <int axis>
pinocchio::SE3 prismatic(const pinocchio::SE3& placement, double q) {
  return placement * pinocchio::TransformPrismaticTpl<double, 0, axis>(q);
}

}  // namespace

ChainKinematics::ChainKinematics(const pinocchio::Model& model) {
  const int nj = static_cast<int>(model.njoints);
  joints_.resize(nj > 0 ? nj - 1 : 0);
  ok_ = true;
  for (int j = 1; j < nj; ++j) {
    const std::string name = model.joints[j].shortname();  // e.g. "JointModelRZ"
    const std::string prefix = "JointModel";
    const bool one_axis = name.size() == prefix.size() + 2 && name.rfind(prefix, 0) == 0 &&
                          (name[prefix.size()] == 'R' || name[prefix.size()] == 'P') &&
                          name.back() >= 'X' && name.back() <= 'Z';
    if (!one_axis) {
      ok_ = false;
      return;
    }
    joints_[j - 1] = {static_cast<int>(model.parents[j]), model.joints[j].idx_q(),
                      name[prefix.size()] == 'R', name.back() - 'X', model.jointPlacements[j]};
  }
  // Pinocchio numbers a parent before its children, so one pass assigns the branches.
  branch_of_.assign(joints_.size(), 0);
  for (int j = 1; j < nj; ++j) {
    const int parent = joints_[j - 1].parent;
    if (parent == 0) {
      branch_of_[j - 1] = static_cast<int>(branches_.size());
      branches_.emplace_back();
    } else {
      branch_of_[j - 1] = branch_of_[parent - 1];
    }
    branches_[branch_of_[j - 1]].push_back(j);
  }
}

void ChainKinematics::place(int j, const double* q, pinocchio::Data& data) const {
  const Joint& J = joints_[j - 1];
  const pinocchio::SE3& P = J.placement;
  const double qj = q[J.iq];
  pinocchio::SE3 L;
  if (J.revolute)
    L = J.axis == 0 ? revolute<0>(P, qj) : J.axis == 1 ? revolute<1>(P, qj) : revolute<2>(P, qj);
  else
    L = J.axis == 0 ? prismatic<0>(P, qj) : J.axis == 1 ? prismatic<1>(P, qj) : prismatic<2>(P, qj);
  // As pinocchio::forwardKinematics: oMi = oMi[parent] * liMi (liMi itself for the root).
  if (J.parent > 0)
    data.oMi[j] = data.oMi[J.parent] * L;
  else
    data.oMi[j] = L;
}

void ChainKinematics::compute(const double* q, pinocchio::Data& data,
                              const std::vector<char>* moving, bool keep_still) const {
  const int nj = static_cast<int>(joints_.size()) + 1;
  for (int j = 1; j < nj; ++j) {
    if (keep_still && moving != nullptr && !(*moving)[j]) continue;
    place(j, q, data);
  }
}

void ChainKinematics::compute_branch(int b, const double* q, pinocchio::Data& data,
                                     const std::vector<char>* moving, bool keep_still) const {
  for (int j : branches_[b]) {
    if (keep_still && moving != nullptr && !(*moving)[j]) continue;
    place(j, q, data);
  }
}

}  // namespace hp
