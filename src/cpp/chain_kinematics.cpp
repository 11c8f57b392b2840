// The compiled forward kinematics (chain_kinematics.hpp).
#include "chain_kinematics.hpp"

#include <pinocchio/multibody/joint/joint-generic.hpp>

#include <string>

#include "sincos_batch.hpp"

namespace hp {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d S;
  S << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return S;
}

/// The unit axis of a one-axis joint from its Pinocchio short name ('' when not one).
bool joint_axis(const pinocchio::JointModel& jm, Eigen::Vector3d* axis, std::string* family) {
  const std::string name = jm.shortname();
  const auto principal = [&](const std::string& prefix) -> bool {
    if (name.size() != prefix.size() + 1 || name.compare(0, prefix.size(), prefix) != 0)
      return false;
    const char c = name.back();
    if (c < 'X' || c > 'Z') return false;
    *axis = Eigen::Vector3d::Unit(c - 'X');
    return true;
  };
  if (principal("JointModelR")) return *family = "R", true;
  if (principal("JointModelRUB")) return *family = "RUB", true;
  if (principal("JointModelP")) return *family = "P", true;
  const auto& v = jm.toVariant();
  if (const auto* r = boost::get<pinocchio::JointModelRevoluteUnaligned>(&v))
    return *axis = r->axis, *family = "R", true;
  if (const auto* r = boost::get<pinocchio::JointModelRevoluteUnboundedUnaligned>(&v))
    return *axis = r->axis, *family = "RUB", true;
  if (const auto* p = boost::get<pinocchio::JointModelPrismaticUnaligned>(&v))
    return *axis = p->axis, *family = "P", true;
  return false;
}

}  // namespace

ChainKinematics::ChainKinematics(const pinocchio::Model& model) {
  const int nj = static_cast<int>(model.njoints);
  joints_.resize(nj > 0 ? nj - 1 : 0);
  angle_slot_.assign(nj, -1);
  ok_ = true;
  for (int j = 1; j < nj; ++j) {
    Eigen::Vector3d a;
    std::string family;
    if (!joint_axis(model.joints[j], &a, &family)) {
      ok_ = false;
      return;
    }
    Joint& J = joints_[j - 1];
    J.parent = static_cast<int>(model.parents[j]);
    J.iq = model.joints[j].idx_q();
    J.R = model.jointPlacements[j].rotation();
    J.t = model.jointPlacements[j].translation();
    const Eigen::Matrix3d S = skew(a);
    J.K1 = J.R * S;
    J.K2 = J.R * S * S;
    J.Ra = J.R * a;
    J.kind = family == "R"     ? Kind::Revolute
             : family == "RUB" ? Kind::RevoluteUnbounded
                               : Kind::Prismatic;
    if (J.kind == Kind::Revolute) angle_slot_[j] = n_angles_++;
  }
}

void ChainKinematics::compute(const double* q, pinocchio::Data& data,
                              const std::vector<char>* moving, bool keep_still) const {
  // All sines and cosines first, in one SIMD call (at most 64 revolute joints on the stack).
  constexpr int kStack = 64;
  double angle_buf[kStack], s_buf[kStack], c_buf[kStack];
  std::vector<double> heap;
  double *ang = angle_buf, *sn = s_buf, *cs = c_buf;
  if (n_angles_ > kStack) {
    heap.resize(3 * static_cast<size_t>(n_angles_));
    ang = heap.data();
    sn = ang + n_angles_;
    cs = sn + n_angles_;
  }
  const int nj = static_cast<int>(joints_.size()) + 1;
  for (int j = 1; j < nj; ++j)
    if (angle_slot_[j] >= 0) ang[angle_slot_[j]] = q[joints_[j - 1].iq];
  sincos_batch(ang, sn, cs, n_angles_);

  for (int j = 1; j < nj; ++j) {
    if (keep_still && moving != nullptr && !(*moving)[j]) continue;
    const Joint& J = joints_[j - 1];
    Eigen::Matrix3d Rl;
    Eigen::Vector3d tl = J.t;
    switch (J.kind) {
      case Kind::Revolute: {
        const int k = angle_slot_[j];
        Rl = J.R + sn[k] * J.K1 + (1.0 - cs[k]) * J.K2;
        break;
      }
      case Kind::RevoluteUnbounded:  // q holds (cos, sin), as in Pinocchio
        Rl = J.R + q[J.iq + 1] * J.K1 + (1.0 - q[J.iq]) * J.K2;
        break;
      case Kind::Prismatic:
        Rl = J.R;
        tl += q[J.iq] * J.Ra;
        break;
    }
    auto& M = data.oMi[j];
    if (J.parent == 0) {
      M.rotation() = Rl;
      M.translation() = tl;
    } else {
      const auto& P = data.oMi[J.parent];
      M.translation().noalias() = P.rotation() * tl;
      M.translation() += P.translation();
      M.rotation().noalias() = P.rotation() * Rl;
    }
  }
}

}  // namespace hp
