// The balance step, one frame at a time, in C++ (BalanceCore): the algorithm of ik/balance_step.py
// (PythonBalanceStep), so a clip converts without Python work per frame.
#pragma once

#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <deque>
#include <optional>
#include <vector>

#include "balance_parameters.hpp"
#include "common.hpp"
#include "contact_torque_limit.hpp"
#include "limits.hpp"
#include "solvers.hpp"

namespace balance {

// one candidate step of a frame (ik.balance_step.StepCandidate)
struct StepCandidate {
  double shortfall = 0.0;  // m by which its ZMP misses the required margin
  double excess = 0.0;     // friction excess per newton of normal force, or a torque's excess (fraction of limit)
  VectorXd q;              // (nq,) the configuration it reaches
  Solution result;
  double zmp_margin = 0.0;  // m its ZMP is inside the polygon
  // (relaxed, shortfall, excess) compared lexicographically (StepCandidate.rank)
  bool better_than(const StepCandidate& o) const {
    if (result.relaxed != o.result.relaxed) return !result.relaxed;
    if (shortfall != o.shortfall) return shortfall < o.shortfall;
    return excess < o.excess;
  }
};

// the equality-constrained step of a frame, its configuration and realised wrench (ik.balance_step.Probe)
struct Probe {
  bool ok = false;
  VectorXd v, q;
  Wrench wrench;
  VectorXd tau;    // (nv,) the motor torques of the step (inverse dynamics plus the joints' friction)
  VectorXd rigid;  // (nv,) its inverse dynamics
};

// (ZMP margin m, limit excess, the loaded joints' excess) of a realised step (PythonBalanceStep._margins)
struct Margins {
  double zmp = 0.0, excess = 0.0, loaded = -1.0;
};

// the block of frames BalanceCore::run returns: configurations (n, nq), com (n, 3), zmp_reference (n, 2)
struct TrackedFrames {
  MatrixXd configurations, com, zmp_reference;
};

class BalanceCore {
 public:
  BalanceCore(const pinocchio::Model& model, const BalanceParameters& params, const VectorXd& q_start,
              const Eigen::Matrix3d& base_orientation);

  // one frame: imitate joint_target (J,) with feedforward joint_velocity (J,); base_orientation (3, 3)
  // world reference, or null to keep the last; returns the next configuration (nq,)
  VectorXd step(const VectorXd& joint_target, const VectorXd& joint_velocity, const Eigen::Matrix3d* base_orientation);

  // frames 1 .. n-1 of a block: frame k+1 from targets[k], velocities[k+1], orientations rows 3(k+1)..
  // (orientations (3n, 3), or (0, 3) for none); row 0 is the current state
  TrackedFrames run(const MatrixXd& targets, const MatrixXd& velocities, const MatrixXd& orientations);

  VectorXd q() const { return q_; }
  Eigen::Vector3d com() const { return com_; }
  Eigen::Vector2d zmp_ref() const { return zmp_ref_; }
  Eigen::Vector2d integral() const { return integral_; }
  int relaxed_frames() const { return relaxed_frames_; }
  int margin_shortfalls() const { return margin_shortfalls_; }
  int loaded_frames() const { return loaded_frames_; }
  MatrixXd history() const;  // (up to 3, nq), oldest first

 private:
  void update(const VectorXd& q);
  Eigen::Matrix<double, 6, 1> sole_error(int s) const;
  VectorXd project_soles();
  VectorXd integrate(const VectorXd& q_now, const VectorXd& v);
  std::optional<Eigen::Vector2d> measured_zmp();
  Eigen::Vector2d lipm_step(const Eigen::Vector3d& com, const Eigen::Vector3d& com_vel,
                            const std::optional<Eigen::Vector2d>& zmp_measured);
  void primary_task(const Eigen::Vector2d& v_com_xy, MatrixXd& a, VectorXd& b) const;
  VectorXd imitation_velocity(const VectorXd& joint_target, const VectorXd& joint_velocity) const;
  StepCandidate best_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                          const VectorXd& v_prev);
  Probe probe_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                   const VectorXd& q_now, const VectorXd& v_prev);
  StepCandidate frame(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                      const VectorXd& q_now, const VectorXd& v_prev, bool use_zmp, const MatrixXd& friction,
                      bool may_coast, const Probe& probe);
  StepCandidate sequential_qp(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                              const VectorXd& q_now, const VectorXd& v_prev, bool use_zmp, const MatrixXd& friction,
                              bool loaded);
  std::vector<Constraint> inequalities(const VectorXd& q_now, const VectorXd& v_prev, const VectorXd& guess,
                                       const VectorXd& offset, double margin, const MatrixXd& friction, bool loaded);
  Solution solve(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                 const std::vector<Constraint>& inequalities, bool loaded);
  Wrench realised_wrench(const VectorXd& q_now, const VectorXd& q, const VectorXd& v_prev, VectorXd& tau,
                         VectorXd& rigid);
  // ZMP margin m; limit excess: friction per newton or a torque as a fraction of its limit, the largest
  Margins margins(const Wrench& wrench, const VectorXd& tau, const VectorXd& rigid, const MatrixXd& friction);
  const SoleJacobians& soles();  // the sole Jacobians at the frame's configuration, once per frame
  bool has_contact_limit() const { return p_.contact_joints.size() > 0; }

  pinocchio::Model model_;
  BalanceParameters p_;
  pinocchio::Data kin_, dyn_, jac_data_;
  double dt_ = 0.01;
  pinocchio::SE3 sole_targets_[2];
  Eigen::Matrix3d base_target_;
  VectorXd q_;
  Eigen::Vector3d com_;
  MatrixXd jcom_;
  std::vector<MatrixXd> jac_sole_;
  std::deque<VectorXd> history_;
  std::deque<Eigen::Vector3d> com_history_;
  Eigen::Vector2d zmp_ref_, integral_;
  QpSolver solver_;
  std::optional<SoleJacobians> soles_;  // of frame_q_ (contact_joints)
  VectorXd frame_q_;                    // the configuration the frame starts from
  int relaxed_frames_ = 0;
  int margin_shortfalls_ = 0;
  int loaded_frames_ = 0;     // frames whose QP carried the loaded joints' torque rows
  bool loaded_used_ = false;
};

}  // namespace balance
