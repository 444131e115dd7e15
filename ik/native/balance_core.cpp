// The balance step, one frame at a time, in C++: the algorithm of ik/balance_step.py (PythonBalanceStep),
// function for function.

#include "balance_core.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "wrench.hpp"

namespace balance {

namespace {
constexpr double kTolerance = 1e-3;  // a step meets a limit when it misses it by at most this
}  // namespace

BalanceCore::BalanceCore(const pinocchio::Model& model, const BalanceParameters& params, const VectorXd& q_start,
                         const Eigen::Matrix3d& base_orientation)
    : model_(model), p_(params), kin_(model), dyn_(model), jac_data_(model), base_target_(base_orientation),
      solver_(params.weights, params.regularisation, params.relax_weight, params.qp_preconditioner) {
  const int nv = model_.nv;
  if (q_start.size() != model_.nq) throw std::invalid_argument("q_start has the wrong size");
  if (p_.weights.size() != nv) throw std::invalid_argument("weights must have nv entries");
  const int nj = static_cast<int>(p_.idx_q.size());
  if (p_.idx_v.size() != nj || p_.lower.size() != nj || p_.upper.size() != nj || p_.vmax.size() != nj)
    throw std::invalid_argument("joint arrays disagree in size");
  dt_ = 1.0 / p_.fps;
  sole_targets_[0] = se3_of(p_.sole_target_0);
  sole_targets_[1] = se3_of(p_.sole_target_1);
  zmp_ref_ = p_.centre;
  integral_.setZero();
  if (p_.twist_rows.cols() != 6) p_.twist_rows.resize(0, 6);
  if (p_.friction_rows.cols() != 6) p_.friction_rows.resize(0, 6);
  jac_sole_.assign(2, MatrixXd::Zero(6, nv));
  if (has_contact_limit() && (p_.sole_cone_rows.cols() != 12 || p_.contact_torque_limits.size() != p_.contact_joints.size() ||
                              p_.split_scale.size() != nj || p_.split_rows.cols() != 12 || p_.split_loose.cols() != 12))
    throw std::invalid_argument("the loaded joints' torque rows disagree in size");
  update(q_start);
  history_.push_back(q_);
  com_history_.push_back(com_);
}

VectorXd BalanceCore::step(const VectorXd& joint_target, const VectorXd& joint_velocity,
                           const Eigen::Matrix3d* base_orientation) {
  const int nj = static_cast<int>(p_.idx_q.size());
  if (joint_target.size() != nj || joint_velocity.size() != nj)
    throw std::invalid_argument("joint target/velocity must have J entries");
  const double fps = p_.fps;
  const Eigen::Vector3d com = com_;
  Eigen::Vector3d com_vel = Eigen::Vector3d::Zero();
  if (com_history_.size() > 1) com_vel = (com - com_history_[com_history_.size() - 2]) * fps;
  const Eigen::Vector2d v_com_xy = lipm_step(com, com_vel, measured_zmp());
  MatrixXd a;
  VectorXd b;
  primary_task(v_com_xy, a, b);
  if (base_orientation != nullptr) base_target_ = *base_orientation;
  const VectorXd v_sec = imitation_velocity(joint_target, joint_velocity);
  const Bounds bounds = joint_velocity_bounds(p_, q_, model_.nv);
  VectorXd v_prev = VectorXd::Zero(model_.nv);
  if (history_.size() > 1) v_prev = pinocchio::difference(model_, history_[history_.size() - 2], history_.back()) * fps;
  soles_.reset();
  loaded_used_ = false;
  const StepCandidate best = best_step(a, b, v_sec, bounds, v_prev);
  loaded_frames_ += loaded_used_ ? 1 : 0;
  if (p_.use_qp && p_.zmp_margin > 0 && best.zmp_margin < p_.zmp_margin - kTolerance) ++margin_shortfalls_;
  relaxed_frames_ += best.result.relaxed ? 1 : 0;
  update(best.q);
  history_.push_back(q_);
  com_history_.push_back(com_);
  if (history_.size() > 3) {
    history_.pop_front();
    com_history_.pop_front();
  }
  return q_;
}

TrackedFrames BalanceCore::run(const MatrixXd& targets, const MatrixXd& velocities, const MatrixXd& orientations) {
  const int n = static_cast<int>(targets.rows());
  const bool has_base = orientations.rows() > 0;
  if (velocities.rows() != n || (has_base && orientations.rows() != 3 * n))
    throw std::invalid_argument("targets, velocities and orientations disagree in length");
  TrackedFrames out{MatrixXd(n, model_.nq), MatrixXd(n, 3), MatrixXd(n, 2)};
  out.configurations.row(0) = q_.transpose();
  out.com.row(0) = com_.transpose();
  out.zmp_reference.row(0) = zmp_ref_.transpose();
  for (int k = 0; k + 1 < n; ++k) {
    Eigen::Matrix3d rot;
    if (has_base) rot = orientations.middleRows(3 * (k + 1), 3);
    VectorXd target = targets.row(k).transpose(), velocity = velocities.row(k + 1).transpose();
    out.configurations.row(k + 1) = step(target, velocity, has_base ? &rot : nullptr).transpose();
    out.com.row(k + 1) = com_.transpose();
    out.zmp_reference.row(k + 1) = zmp_ref_.transpose();
  }
  return out;
}

MatrixXd BalanceCore::history() const {
  MatrixXd out(history_.size(), model_.nq);
  for (size_t i = 0; i < history_.size(); ++i) out.row(i) = history_[i].transpose();
  return out;
}

// kinematics of q (ik.tasks.Configuration.update)
void BalanceCore::update(const VectorXd& q) {
  q_ = q;
  pinocchio::computeJointJacobians(model_, kin_, q_);
  pinocchio::updateFramePlacements(model_, kin_);
  jcom_ = pinocchio::jacobianCenterOfMass(model_, kin_, false);
  com_ = kin_.com[0];
  for (int s = 0; s < 2; ++s) {
    jac_sole_[s].setZero();
    pinocchio::getFrameJacobian(model_, kin_, p_.sole_frames(s), pinocchio::LOCAL, jac_sole_[s]);
  }
}

// the placement error (6,) [m, rad] of sole s in its frame (ik.tasks.FrameTask.compute_error)
Eigen::Matrix<double, 6, 1> BalanceCore::sole_error(int s) const {
  return pinocchio::log6(sole_targets_[s].actInv(kin_.oMf[p_.sole_frames(s)])).toVector();
}

// one minimal-norm Gauss-Newton step on the sole errors, joints clamped (PythonBalanceStep._project_soles)
VectorXd BalanceCore::project_soles() {
  Eigen::Matrix<double, 12, 1> err;
  err.head<6>() = sole_error(0);
  err.tail<6>() = sole_error(1);
  if (err.cwiseAbs().maxCoeff() < 1e-10) return q_;
  MatrixXd jac(12, model_.nv);
  jac.topRows(6) = jac_sole_[0];
  jac.bottomRows(6) = jac_sole_[1];
  VectorXd step = -damped_solve(jac, err, 1e-9);
  VectorXd q = pinocchio::integrate(model_, q_, step);
  for (int j = 0; j < p_.idx_q.size(); ++j) {
    const int i = p_.idx_q(j);
    q(i) = std::min(std::max(q(i), p_.lower(j)), p_.upper(j));
  }
  return q;
}

// q_now moved by v for one frame, then (sole_projection) the soles put back (PythonBalanceStep._integrate)
VectorXd BalanceCore::integrate(const VectorXd& q_now, const VectorXd& v) {
  VectorXd q = pinocchio::integrate(model_, q_now, VectorXd(v * dt_));
  if (p_.sole_projection) {
    update(q);
    q = project_soles();
  }
  return q;
}

// the multibody ZMP of the previous frame (central differences), once three frames are known
std::optional<Eigen::Vector2d> BalanceCore::measured_zmp() {
  if (history_.size() != 3) return std::nullopt;
  const double dt = dt_;
  VectorXd s0 = pinocchio::difference(model_, history_[0], history_[1]) / dt;
  VectorXd s1 = pinocchio::difference(model_, history_[1], history_[2]) / dt;
  VectorXd v1 = 0.5 * (s0 + s1), a1 = (s1 - s0) / dt;
  return zmp_of(contact_wrench(model_, dyn_, history_[1], v1, a1), p_.z_ground);
}

// stabiliser.lipm.LipmController.step (CoM vertical acceleration taken as 0): the CoM velocity reference
Eigen::Vector2d BalanceCore::lipm_step(const Eigen::Vector3d& com, const Eigen::Vector3d& com_vel,
                                       const std::optional<Eigen::Vector2d>& zmp_measured) {
  const double w2 = p_.variable_height ? kGravity / std::max(com(2) - p_.z_ground, 1e-3) : kGravity / p_.com_height;
  const double omega = std::sqrt(w2);
  if (zmp_measured && p_.gamma > 0) {
    integral_ += p_.gamma * (p_.centre - *zmp_measured) * dt_;
    integral_ = integral_.cwiseMax(-p_.integral_limit).cwiseMin(p_.integral_limit);
  }
  const Eigen::Vector2d target = p_.centre + integral_;
  const Eigen::Vector2d xi = com.head<2>() + com_vel.head<2>() / omega;
  zmp_ref_ = xi + (p_.k_xi / omega) * (xi - target);
  const Eigen::Vector2d acc = w2 * (com.head<2>() - zmp_ref_);
  return com_vel.head<2>() + acc * dt_;
}

// A (15, nv), b (15,): the CoM velocity (3 rows), then both soles held (6 rows each)
void BalanceCore::primary_task(const Eigen::Vector2d& v_com_xy, MatrixXd& a, VectorXd& b) const {
  a.resize(15, model_.nv);
  b.resize(15);
  a.topRows(3) = jcom_;
  b.head<3>() << v_com_xy(0), v_com_xy(1), p_.com_height_gain * (p_.com_height - com_(2));
  for (int s = 0; s < 2; ++s) {
    a.middleRows(3 + 6 * s, 6) = jac_sole_[s];
    b.segment<6>(3 + 6 * s) = -p_.sole_gain * sole_error(s);
  }
}

// v_sec (nv,): posture imitation with feedforward, base orientation towards base_target_
VectorXd BalanceCore::imitation_velocity(const VectorXd& joint_target, const VectorXd& joint_velocity) const {
  VectorXd v_sec = VectorXd::Zero(model_.nv);
  for (int j = 0; j < p_.idx_q.size(); ++j)
    v_sec(p_.idx_v(j)) = joint_velocity(j) - p_.posture_gain * (q_(p_.idx_q(j)) - joint_target(j));
  v_sec.segment<3>(3) = -p_.base_gain * pinocchio::log3(Eigen::Matrix3d(base_target_.transpose() * base_rotation(q_)));
  return v_sec;
}

// first with the twist bound, then (where it cannot be met) with the lever between the feet
StepCandidate BalanceCore::best_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                                     const VectorXd& v_prev) {
  const bool use_zmp = p_.use_qp && p_.zmp_margin > 0;
  const VectorXd q_now = q_;
  frame_q_ = q_now;
  const bool two = use_zmp && p_.twist_rows.rows() > 0;
  const Probe probe = use_zmp ? probe_step(a, b, v_sec, bounds, q_now, v_prev) : Probe();
  StepCandidate best;
  for (int variant = two ? 0 : 1; variant < 2; ++variant) {
    const MatrixXd& friction = variant == 0 ? p_.twist_rows : p_.friction_rows;
    best = frame(a, b, v_sec, bounds, q_now, v_prev, use_zmp, friction, variant == 1, probe);
    if (!use_zmp || (!best.result.relaxed && best.shortfall <= kTolerance && best.excess <= kTolerance)) break;
  }
  return best;
}

// the equality-constrained step inside the bounds, its configuration and realised wrench (PythonBalanceStep._probe)
Probe BalanceCore::probe_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                              const VectorXd& q_now, const VectorXd& v_prev) {
  Probe pr;
  if (!solver_.equality_step(a, b, v_sec, bounds, pr.v)) return pr;
  pr.q = integrate(q_now, pr.v);
  pr.wrench = realised_wrench(q_now, pr.q, v_prev, pr.tau, pr.rigid);
  pr.ok = true;
  return pr;
}

// the step with the given friction rows: probe, sequential QP, coasting (PythonBalanceStep._frame)
StepCandidate BalanceCore::frame(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                                 const VectorXd& q_now, const VectorXd& v_prev, bool use_zmp, const MatrixXd& friction,
                                 bool may_coast, const Probe& probe) {
  bool loaded = false;  // the loaded joints' torque rows are needed (their realised torques exceed)
  if (use_zmp && probe.ok) {
    const Margins m = margins(probe.wrench, probe.tau, probe.rigid, friction);
    if (m.zmp >= p_.zmp_margin - kTolerance && m.excess <= kTolerance) {
      solver_.accept(probe.v);
      return {0.0, 0.0, probe.q, {probe.v, false}, m.zmp};
    }
    loaded = m.loaded > kTolerance;
  }
  StepCandidate best = sequential_qp(a, b, v_sec, bounds, q_now, v_prev, use_zmp, friction, loaded);
  if (may_coast && use_zmp && (best.result.relaxed || best.shortfall > kTolerance)) {
    VectorXd coast = v_sec;
    for (int j = 0; j < p_.idx_v.size(); ++j) coast(p_.idx_v(j)) = v_prev(p_.idx_v(j));
    StepCandidate alt = sequential_qp(a, b, coast, bounds, q_now, v_prev, use_zmp, friction, loaded);
    if (alt.better_than(best)) best = alt;
  }
  return best;
}

// the best iterate of the sequential QP (PythonBalanceStep._sequential_qp)
StepCandidate BalanceCore::sequential_qp(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec,
                                         const Bounds& bounds, const VectorXd& q_now, const VectorXd& v_prev,
                                         bool use_zmp, const MatrixXd& friction, bool loaded) {
  const double fps = p_.fps;
  std::optional<VectorXd> guess;
  VectorXd offset = VectorXd::Zero(model_.nv);
  double margin = p_.zmp_margin;
  const double max_offset = p_.offsets.maxCoeff();
  bool have_best = false;
  StepCandidate best;
  const int iterations = use_zmp ? std::max(p_.zmp_iterations, 1) : 1;
  loaded = loaded && has_contact_limit();
  for (int it = 0; it < iterations; ++it) {
    const std::vector<Constraint> rows =
        use_zmp ? inequalities(q_now, v_prev, guess ? *guess : v_prev, offset, margin, friction, loaded)
                : std::vector<Constraint>();
    const Solution result = solve(a, b, v_sec, bounds, rows, loaded);
    const VectorXd q = integrate(q_now, result.v);
    if (!use_zmp) return {0.0, 0.0, q, result, std::numeric_limits<double>::infinity()};
    const VectorXd v_eff = pinocchio::difference(model_, q_now, q) * fps;
    VectorXd tau, rigid;
    const Wrench wrench = realised_wrench(q_now, q, v_prev, tau, rigid);
    const Margins m = margins(wrench, tau, rigid, friction);
    const double actual = m.zmp, slide = m.excess;
    loaded = loaded || (m.loaded > kTolerance && has_contact_limit());
    const double shortfall = std::max(p_.zmp_margin - actual, 0.0), excess = std::max(slide, 0.0);
    if (!have_best || shortfall < best.shortfall || (shortfall == best.shortfall && excess < best.excess)) {
      have_best = true;
      best = {shortfall, excess, q, result, actual};
    }
    if (result.relaxed || (actual >= p_.zmp_margin - kTolerance && slide <= kTolerance)) break;
    // sequential QP: re-linearise about what was realised; tighten the margin by what was missed
    offset = v_eff - result.v;
    guess = VectorXd(0.5 * (v_eff + (guess ? *guess : v_prev)));
    if (actual < p_.zmp_margin) margin = std::min(margin + (p_.zmp_margin - actual), 0.5 * max_offset);
  }
  return best;
}

// the frame's rows linearised about guess: ZMP, friction, the free joints' torques and (loaded) the
// soles' cones and the loaded joints' torques on [v, z], the others padded for z
// (PythonBalanceStep._inequalities)
std::vector<Constraint> BalanceCore::inequalities(const VectorXd& q_now, const VectorXd& v_prev, const VectorXd& guess,
                                                  const VectorXd& offset, double margin, const MatrixXd& friction,
                                                  bool loaded) {
  const Eigen::Index t = p_.torque_joints.size(), c = loaded ? p_.contact_joints.size() : 0;
  Eigen::VectorXi joints(t + (loaded ? 6 + c : 0));
  joints.head(t) = p_.torque_joints;
  if (loaded) {
    for (int i = 0; i < 6; ++i) joints(t + i) = i;
    joints.tail(c) = p_.contact_joints;
  }
  MatrixXd w_lin, t_lin;
  VectorXd w0, t0;
  linearised_wrench(model_, dyn_, q_now, v_prev, guess, dt_, joints, w_lin, w0, t_lin, t0);
  std::vector<Constraint> out;
  out.push_back(wrench_constraint(zmp_rows(p_, margin), w_lin, w0, offset));
  if (friction.rows() > 0) out.push_back(wrench_constraint(friction, w_lin, w0, offset));
  if (t > 0) out.push_back(torque_constraint(p_, t_lin.topRows(t), t0.head(t), offset, v_prev, guess));
  if (!loaded) return out;
  const Eigen::Index extra = 6 * p_.sole_frames.size(), nv = model_.nv;
  for (Constraint& row : out) {
    MatrixXd wide = MatrixXd::Zero(row.G.rows(), nv + extra);
    wide.leftCols(nv) = row.G;
    row.G = wide;
  }
  out.push_back(contact_torque_constraint(p_, soles(), t_lin.bottomRows(6 + c), t0.tail(6 + c), offset, v_prev, guess));
  return out;
}

// the solver's step: the QP with the inequalities (on [v, z], z free, when loaded), or the damped
// pseudo-inverse (ik.solvers; PythonBalanceStep._solve)
Solution BalanceCore::solve(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                            const std::vector<Constraint>& inequalities, bool loaded) {
  if (!p_.use_qp) return {v_sec + damped_solve(a, b - a * v_sec, p_.pinv_damping), false};
  if (!loaded) return solver_.solve(a, b, v_sec, bounds, 3, inequalities);
  loaded_used_ = true;
  const Eigen::Index extra = 6 * p_.sole_frames.size(), nv = model_.nv;
  MatrixXd wide_a = MatrixXd::Zero(a.rows(), nv + extra);
  wide_a.leftCols(nv) = a;
  VectorXd wide_sec = VectorXd::Zero(nv + extra);
  wide_sec.head(nv) = v_sec;
  Bounds wide{VectorXd::Constant(nv + extra, -std::numeric_limits<double>::infinity()),
              VectorXd::Constant(nv + extra, std::numeric_limits<double>::infinity())};
  wide.lower.head(nv) = bounds.lower;
  wide.upper.head(nv) = bounds.upper;
  VectorXd weights = VectorXd::Constant(nv + extra, p_.internal_wrench_weight);
  weights.head(nv) = p_.weights;
  Solution out = solver_.solve(wide_a, b, wide_sec, wide, 3, inequalities, &weights);
  if (!out.relaxed) {
    out.v = VectorXd(out.v.head(nv));
    return out;
  }
  // the loaded joints cannot be held with the primary task and the other rows: give them up (they
  // are the least important), not the CoM (the solver's order)
  std::vector<Constraint> narrow;
  for (size_t i = 0; i + 1 < inequalities.size(); ++i)
    narrow.push_back({inequalities[i].G.leftCols(nv), inequalities[i].h});
  return solver_.solve(a, b, v_sec, bounds, 3, narrow);
}

const SoleJacobians& BalanceCore::soles() {
  if (!soles_) soles_ = sole_jacobians(model_, jac_data_, frame_q_, p_);
  return *soles_;
}

// the ground wrench and motor torques tau (nv,) of this frame for the step q_now -> q
// (PythonBalanceStep._realised_dynamics)
Wrench BalanceCore::realised_wrench(const VectorXd& q_now, const VectorXd& q, const VectorXd& v_prev, VectorXd& tau,
                                    VectorXd& rigid) {
  const double fps = p_.fps;
  const VectorXd v_eff = pinocchio::difference(model_, q_now, q) * fps;
  const VectorXd v_c = 0.5 * (v_prev + v_eff);
  const Wrench wrench = contact_wrench(model_, dyn_, q_now, v_c, (v_eff - v_prev) * fps);
  rigid = dyn_.tau;                            // contact_wrench's RNEA
  tau = rigid + friction_torque(p_, v_c);      // plus the joints' friction
  return wrench;
}

// PythonBalanceStep._margins
Margins BalanceCore::margins(const Wrench& wrench, const VectorXd& tau, const VectorXd& rigid,
                             const MatrixXd& friction) {
  double excess = friction_excess(friction, wrench);
  if (p_.torque_joints.size() > 0) excess = std::max(excess, torque_excess(p_, tau));
  const double loaded = has_contact_limit() ? contact_torque_excess(p_, soles(), rigid, tau) : -1.0;
  return {zmp_margin_of(p_, wrench), std::max(excess, loaded), loaded};
}

}  // namespace balance
