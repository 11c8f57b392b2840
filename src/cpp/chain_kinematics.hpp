// Forward kinematics compiled per robot: the joint placements (world frame) of a configuration,
// from a table built once from the Pinocchio model (each joint's parent, fixed placement and
// axis). Faster than pinocchio::forwardKinematics because it does no per-joint dispatch, keeps
// no local placements, and takes all sines and cosines in one SIMD call. The results are
// checked against Pinocchio's (tests/planning/test_compiled_kinematics.py).
#pragma once

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <vector>

namespace hp {

class ChainKinematics {
 public:
  /// The table of `model`; ok() is false when a joint is neither revolute (about one axis,
  /// bounded or unbounded) nor prismatic (along one axis): callers then use Pinocchio.
  explicit ChainKinematics(const pinocchio::Model& model);

  bool ok() const { return ok_; }

  /// data.oMi[j] (j >= 1) of configuration q (model.nq values, rad and m). With `moving`
  /// (one flag per joint) and `keep_still`, joints whose flag is 0 keep their placements
  /// from the previous call; data.oMi[0] is never written (the world frame).
  void compute(const double* q, pinocchio::Data& data, const std::vector<char>* moving = nullptr,
               bool keep_still = false) const;

 private:
  enum class Kind : unsigned char { Revolute, RevoluteUnbounded, Prismatic };
  struct Joint {
    int parent;
    int iq;
    Kind kind;
    Eigen::Matrix3d R;  // fixed placement in the parent joint's frame
    Eigen::Vector3d t;
    Eigen::Matrix3d K1;  // R [a]x and R [a]x² (revolute: R exp(q [a]x) = R + sin K1 + (1-cos) K2)
    Eigen::Matrix3d K2;
    Eigen::Vector3d Ra;  // R a (prismatic: t + q R a)
  };
  std::vector<Joint> joints_;    // index j - 1 for Pinocchio joint j
  std::vector<int> angle_slot_;  // per joint: index into the angle buffer, or -1
  int n_angles_ = 0;
  bool ok_ = false;
};

}  // namespace hp
