// Forward kinematics compiled per robot: the joint placements (world frame) of a configuration,
// from a table built once from the Pinocchio model (each joint's parent, fixed placement and
// axis). Each joint runs Pinocchio's own arithmetic (its sincos, joint transform and SE3
// products, in the same order), so the placements are Pinocchio's bit for bit; what it saves
// is the per-joint dispatch over Pinocchio's joint variant and the local placements it keeps.
// Checked against pinocchio::forwardKinematics in tests/planning/test_compiled_kinematics.py.
#pragma once

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <vector>

namespace hp {

class ChainKinematics {
 public:
  /// The table of `model`; ok() is false when a joint is not revolute or prismatic about one
  /// of its frame's axes (Pinocchio's RX, RY, RZ, PX, PY, PZ): callers then use Pinocchio's.
  explicit ChainKinematics(const pinocchio::Model& model);

  bool ok() const { return ok_; }

  /// data.oMi[j] (j >= 1) of configuration q (model.nq values, rad and m). With `moving`
  /// (one flag per joint) and `keep_still`, joints whose flag is 0 keep their placements
  /// from the previous call; data.oMi[0] is never written (the world frame).
  void compute(const double* q, pinocchio::Data& data, const std::vector<char>* moving = nullptr,
               bool keep_still = false) const;

  /// Branches: the subtrees of the root's children (a dual-arm robot on a fixed body has one
  /// per arm). branch(j) of Pinocchio joint j >= 1; compute_branch places the joints of one
  /// branch only, as compute does (a joint's parent is in its branch), so a caller that needs
  /// the joints of one arm can leave the other's for later.
  int n_branches() const { return static_cast<int>(branches_.size()); }
  int branch(int j) const { return branch_of_[j - 1]; }
  void compute_branch(int b, const double* q, pinocchio::Data& data,
                      const std::vector<char>* moving = nullptr, bool keep_still = false) const;

 private:
  struct Joint {
    int parent;
    int iq;
    bool revolute;             // else prismatic
    int axis;                  // 0, 1, 2: x, y, z of the joint frame
    pinocchio::SE3 placement;  // in the parent joint's frame (model.jointPlacements)
  };
  // Index j - 1 for Pinocchio joint j (a copy: the table outlives no model it points into).
  std::vector<Joint, Eigen::aligned_allocator<Joint>> joints_;
  std::vector<int> branch_of_;              // per joint j - 1: its branch
  std::vector<std::vector<int>> branches_;  // per branch: its joints, parents first
  void place(int j, const double* q, pinocchio::Data& data) const;
  bool ok_ = false;
};

}  // namespace hp
